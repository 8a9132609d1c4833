//! From `[environment]` to the render's [`Environment`]: the map read,
//! checked (equirectangular, finite) and scaled.

use super::{EnvironmentSource, EnvironmentSpec};
use crate::image::read::read_linear;
use crate::render::environment::{Environment, Map};
use glam::Vec3;
use std::path::PathBuf;

/// An `[environment]` map that cannot light a render.
#[derive(Debug, thiserror::Error)]
pub enum EnvironmentError {
    /// the file cannot be read as an image
    #[error("environment map {}: {msg}", path.display())]
    Read {
        /// the map
        path: PathBuf,
        /// the reader's message
        msg: String,
    },
    /// not twice as wide as high
    #[error("environment map {} is {width} × {height}: an equirectangular map is twice as wide as it is high", path.display())]
    NotEquirectangular {
        /// the map
        path: PathBuf,
        /// pixels across
        width: usize,
        /// pixels down
        height: usize,
    },
    /// a NaN or infinite texel
    #[error("environment map {}: pixel ({x}, {y}) is not finite: {value:?}", path.display())]
    NotFinite {
        /// the map
        path: PathBuf,
        /// column
        x: usize,
        /// row
        y: usize,
        /// its value
        value: [f32; 3],
    },
}

/// Builds the environment `spec` describes; errors name the map file.
pub fn load(spec: &EnvironmentSpec) -> Result<Environment, EnvironmentError> {
    let scale = spec.scale;
    match &spec.source {
        EnvironmentSource::Color(c) => Ok(Environment::uniform(Vec3::from_array(*c) * scale)),
        EnvironmentSource::Map(path) => {
            let img = read_linear(path).map_err(|msg| EnvironmentError::Read {
                path: path.clone(),
                msg,
            })?;
            if img.height == 0 || img.width != 2 * img.height {
                return Err(EnvironmentError::NotEquirectangular {
                    path: path.clone(),
                    width: img.width as usize,
                    height: img.height as usize,
                });
            }
            let mut texels = Vec::with_capacity(img.pixels.len());
            for (k, p) in img.pixels.iter().enumerate() {
                if p.iter().any(|x| !x.is_finite()) {
                    let w = img.width as usize;
                    return Err(EnvironmentError::NotFinite {
                        path: path.clone(),
                        x: k % w,
                        y: k / w,
                        value: *p,
                    });
                }
                // Negative radiance has no meaning; filters leave some behind.
                texels.push(Vec3::from_array(*p).max(Vec3::ZERO) * scale);
            }
            Ok(Environment::map(
                Map {
                    width: img.width as usize,
                    height: img.height as usize,
                    texels,
                },
                spec.rotation,
            ))
        }
    }
}

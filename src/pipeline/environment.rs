//! From `[environment]` to the render's [`Environment`]: the map read,
//! checked (equirectangular, finite) and scaled.

use super::{EnvironmentSource, EnvironmentSpec};
use crate::image::read::read_linear;
use crate::render::environment::{Environment, Map};
use glam::Vec3;

/// Builds the environment `spec` describes; errors name the map file.
pub fn load(spec: &EnvironmentSpec) -> Result<Environment, String> {
    let scale = spec.scale;
    match &spec.source {
        EnvironmentSource::Color(c) => Ok(Environment::uniform(Vec3::from_array(*c) * scale)),
        EnvironmentSource::Map(path) => {
            let at = path.display();
            let img = read_linear(path).map_err(|e| format!("environment map {at}: {e}"))?;
            if img.height == 0 || img.width != 2 * img.height {
                return Err(format!(
                    "environment map {at} is {} × {}: an equirectangular map is twice as wide as it is high",
                    img.width, img.height
                ));
            }
            let mut texels = Vec::with_capacity(img.pixels.len());
            for (k, p) in img.pixels.iter().enumerate() {
                if p.iter().any(|x| !x.is_finite()) {
                    let w = img.width as usize;
                    return Err(format!(
                        "environment map {at}: pixel ({}, {}) is not finite: {p:?}",
                        k % w,
                        k / w
                    ));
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

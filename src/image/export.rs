//! Writing images: a temporary file in the same directory, then a rename, so
//! a reader never sees half a file and a crash never leaves one.

use super::tonemap::ToneMap;
use crate::files::{WriteError, atomic_write};
use std::path::Path;

/// Image formats snell writes.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Format {
    /// OpenEXR, linear f32 RGB
    Exr,
    /// PNG, tone-mapped 8-bit sRGB
    Png,
}

impl Format {
    /// The format for a file name's extension.
    pub fn from_path(path: &Path) -> Option<Format> {
        match crate::files::extension(path).as_str() {
            "exr" => Some(Format::Exr),
            "png" => Some(Format::Png),
            _ => None,
        }
    }
}

/// Writes `rgb` (`width` × `height`, linear) as `format`; PNG through `tonemap`.
pub fn write(
    format: Format,
    path: &Path,
    width: u32,
    height: u32,
    rgb: &[[f32; 3]],
    tonemap: &ToneMap,
) -> Result<(), WriteError> {
    match format {
        Format::Exr => write_exr(path, width, height, rgb),
        Format::Png => write_png(path, width, height, rgb, tonemap),
    }
}

/// Writes linear RGB to an EXR file (f32 channels).
pub fn write_exr(path: &Path, width: u32, height: u32, rgb: &[[f32; 3]]) -> Result<(), WriteError> {
    atomic_write(path, |tmp| {
        exr::prelude::write_rgb_file(tmp, width as usize, height as usize, |x, y| {
            let p = rgb[y * width as usize + x];
            (p[0], p[1], p[2])
        })
        .map_err(|e| e.to_string())
    })
}

/// Tone-maps linear RGB and writes an 8-bit sRGB PNG.
pub fn write_png(
    path: &Path,
    width: u32,
    height: u32,
    rgb: &[[f32; 3]],
    tm: &ToneMap,
) -> Result<(), WriteError> {
    write_rgb8(path, width, height, &tm.to_srgb8(rgb))
}

/// Writes 8-bit sRGB pixels (RGB triples, row-major) as a PNG.
pub fn write_rgb8(path: &Path, width: u32, height: u32, bytes: &[u8]) -> Result<(), WriteError> {
    atomic_write(path, |tmp| {
        image::save_buffer_with_format(
            tmp,
            bytes,
            width,
            height,
            image::ColorType::Rgb8,
            image::ImageFormat::Png,
        )
        .map_err(|e| e.to_string())
    })
}

//! Writing images: a temporary file in the same directory, then a rename, so
//! a reader never sees half a file and a crash never leaves one.

use super::tonemap::ToneMap;
use std::path::{Path, PathBuf};

/// An image file could not be written.
#[derive(Debug, thiserror::Error)]
#[error("{}: {message}", path.display())]
pub struct ExportError {
    /// the target file
    pub path: PathBuf,
    /// what went wrong
    pub message: String,
}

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
        match crate::scene::extension(path).as_str() {
            "exr" => Some(Format::Exr),
            "png" => Some(Format::Png),
            _ => None,
        }
    }
}

/// Writes `path` by calling `write` on a temporary sibling, then renaming it.
pub fn atomic_write(
    path: &Path,
    write: impl FnOnce(&Path) -> Result<(), String>,
) -> Result<(), ExportError> {
    let err = |message: String| ExportError {
        path: path.to_path_buf(),
        message,
    };
    let dir = path
        .parent()
        .filter(|p| !p.as_os_str().is_empty())
        .unwrap_or(Path::new("."));
    std::fs::create_dir_all(dir).map_err(|e| err(format!("cannot create directory: {e}")))?;
    let name = path.file_name().and_then(|n| n.to_str()).unwrap_or("out");
    // Keep the extension last: some encoders look at it.
    let tmp = dir.join(format!(".{}.tmp-{}.{name}", std::process::id(), unique()));
    if let Err(e) = write(&tmp) {
        let _ = std::fs::remove_file(&tmp);
        return Err(err(e));
    }
    std::fs::rename(&tmp, path).map_err(|e| {
        let _ = std::fs::remove_file(&tmp);
        err(format!("cannot move the finished file into place: {e}"))
    })
}

fn unique() -> u64 {
    use std::sync::atomic::{AtomicU64, Ordering};
    static N: AtomicU64 = AtomicU64::new(0);
    N.fetch_add(1, Ordering::Relaxed)
}

/// Writes linear RGB to an EXR file (f32 channels).
pub fn write_exr(
    path: &Path,
    width: u32,
    height: u32,
    rgb: &[[f32; 3]],
) -> Result<(), ExportError> {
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
) -> Result<(), ExportError> {
    write_rgb8(path, width, height, &tm.to_srgb8(rgb))
}

/// Writes 8-bit sRGB pixels (RGB triples, row-major) as a PNG.
pub fn write_rgb8(path: &Path, width: u32, height: u32, bytes: &[u8]) -> Result<(), ExportError> {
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

/// Reads an EXR file back as linear RGB (for tests and references).
pub fn read_exr(path: &Path) -> Result<(u32, u32, Vec<[f32; 3]>), ExportError> {
    use exr::prelude::*;
    let img = read_first_rgba_layer_from_file(
        path,
        |res, _| (res.width(), vec![[0f32; 3]; res.width() * res.height()]),
        |(w, px), pos, (r, g, b, _a): (f32, f32, f32, f32)| px[pos.y() * *w + pos.x()] = [r, g, b],
    )
    .map_err(|e| ExportError {
        path: path.to_path_buf(),
        message: e.to_string(),
    })?;
    let size = img.layer_data.size;
    Ok((
        size.width() as u32,
        size.height() as u32,
        img.layer_data.channel_data.pixels.1,
    ))
}

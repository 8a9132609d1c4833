//! Reading linear-radiance images: OpenEXR, and Radiance HDR (`.hdr`).

use std::path::Path;

/// A linear RGB image, row-major from the top row.
pub struct LinearImage {
    /// pixels per row
    pub width: u32,
    /// rows
    pub height: u32,
    /// linear RGB
    pub pixels: Vec<[f32; 3]>,
}

/// Reads an OpenEXR file's first RGB(A) layer as linear RGB: width, height, pixels.
pub fn read_exr(path: &Path) -> Result<(u32, u32, Vec<[f32; 3]>), String> {
    use exr::prelude::*;
    let img = read_first_rgba_layer_from_file(
        path,
        |res, _| (res.width(), vec![[0f32; 3]; res.width() * res.height()]),
        |(w, px), pos, (r, g, b, _a): (f32, f32, f32, f32)| px[pos.y() * *w + pos.x()] = [r, g, b],
    )
    .map_err(|e| format!("{}: {e}", path.display()))?;
    let size = img.layer_data.size;
    Ok((
        size.width() as u32,
        size.height() as u32,
        img.layer_data.channel_data.pixels.1,
    ))
}

/// Reads `path` as linear RGB by its extension (`.exr` or `.hdr`).
pub fn read_linear(path: &Path) -> Result<LinearImage, String> {
    let ext = path
        .extension()
        .and_then(|e| e.to_str())
        .map(str::to_ascii_lowercase);
    match ext.as_deref() {
        Some("exr") => {
            let (width, height, pixels) = read_exr(path)?;
            Ok(LinearImage {
                width,
                height,
                pixels,
            })
        }
        Some("hdr") => {
            let img = image::ImageReader::open(path)
                .map_err(|e| e.to_string())?
                .with_guessed_format()
                .map_err(|e| e.to_string())?
                .decode()
                .map_err(|e| format!("not a Radiance HDR image: {e}"))?
                .into_rgb32f();
            let (width, height) = img.dimensions();
            let pixels = img.pixels().map(|p| p.0).collect();
            Ok(LinearImage {
                width,
                height,
                pixels,
            })
        }
        _ => Err("an environment map must be an .exr or .hdr file".into()),
    }
}

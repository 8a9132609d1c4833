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

/// Reads `path` as linear RGB by its extension (`.exr` or `.hdr`).
pub fn read_linear(path: &Path) -> Result<LinearImage, String> {
    let ext = path
        .extension()
        .and_then(|e| e.to_str())
        .map(str::to_ascii_lowercase);
    match ext.as_deref() {
        Some("exr") => {
            let (width, height, pixels) =
                super::export::read_exr(path).map_err(|e| e.message.clone())?;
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

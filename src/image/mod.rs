//! Tone mapping and image export (EXR linear, PNG sRGB), written atomically.

pub mod export;
pub mod read;
pub mod tev;
pub mod tonemap;

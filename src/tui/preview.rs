//! The image preview as unicode half-blocks: each cell shows two pixels,
//! the upper as the foreground of `▀` and the lower as its background, in
//! 24-bit colour (or the nearest of xterm's 256), tone-mapped like the
//! pipeline's PNG; or, for terminals without colour, a plain-ASCII ramp.

use super::PreviewImage;
use crate::image::tonemap::{ToneMap, srgb_encode};
use ratatui::buffer::Buffer;
use ratatui::layout::Rect;
use ratatui::style::Color;
use ratatui::widgets::Widget;

/// How the preview is drawn.
#[derive(Clone, Copy, Debug, PartialEq, Eq, clap::ValueEnum)]
pub enum PreviewMode {
    /// truecolor if `$COLORTERM` says so, else 256 colours if `$TERM` has them, else ASCII
    Auto,
    /// half-blocks in 24-bit colour
    Truecolor,
    /// half-blocks in xterm's 256 colours
    #[value(name = "256")]
    Ansi256,
    /// a luminance ramp in plain ASCII
    Ascii,
    /// sixel graphics (through ratatui-image)
    Sixel,
    /// the kitty graphics protocol
    Kitty,
    /// iTerm2 inline images
    Iterm2,
    /// no preview
    None,
}

impl PreviewMode {
    /// Resolves `Auto` from the environment.
    pub fn resolve(self) -> PreviewMode {
        if self != PreviewMode::Auto {
            return self;
        }
        let colorterm = std::env::var("COLORTERM").unwrap_or_default();
        let term = std::env::var("TERM").unwrap_or_default();
        if colorterm == "truecolor" || colorterm == "24bit" {
            PreviewMode::Truecolor
        } else if term.contains("256color")
            || term.starts_with("tmux")
            || term.starts_with("screen")
        {
            PreviewMode::Ansi256
        } else {
            PreviewMode::Ascii
        }
    }
}

/// The nearest colour of xterm's 256-colour palette (6×6×6 cube or grey ramp).
pub fn ansi256(r: u8, g: u8, b: u8) -> u8 {
    const LEVELS: [i32; 6] = [0, 95, 135, 175, 215, 255];
    let near = |v: u8| {
        (0..6)
            .min_by_key(|&i| (LEVELS[i] - v as i32).abs())
            .unwrap()
    };
    let (ri, gi, bi) = (near(r), near(g), near(b));
    let cube = (LEVELS[ri], LEVELS[gi], LEVELS[bi]);
    let dist = |c: (i32, i32, i32)| {
        (c.0 - r as i32).pow(2) + (c.1 - g as i32).pow(2) + (c.2 - b as i32).pow(2)
    };
    let grey_i = ((r as i32 + g as i32 + b as i32) / 3 - 8).clamp(0, 230) / 10;
    let grey = 8 + 10 * grey_i;
    if dist((grey, grey, grey)) < dist(cube) {
        (232 + grey_i) as u8
    } else {
        (16 + 36 * ri + 6 * gi + bi) as u8
    }
}

impl PreviewMode {
    /// The ratatui-image protocol for the graphics modes.
    pub fn graphics(self) -> Option<ratatui_image::picker::ProtocolType> {
        use ratatui_image::picker::ProtocolType;
        match self {
            PreviewMode::Sixel => Some(ProtocolType::Sixel),
            PreviewMode::Kitty => Some(ProtocolType::Kitty),
            PreviewMode::Iterm2 => Some(ProtocolType::Iterm2),
            _ => None,
        }
    }
}

/// A graphics-protocol preview: the terminal's picker and the encoded image,
/// re-encoded only when the image or its display transform changed.
pub struct Graphics {
    /// protocol and font size, from querying the terminal
    pub picker: ratatui_image::picker::Picker,
    /// the encoded image
    pub state: Option<ratatui_image::protocol::StatefulProtocol>,
    /// the image changed since it was encoded
    pub dirty: bool,
}

impl std::fmt::Debug for Graphics {
    fn fmt(&self, f: &mut std::fmt::Formatter) -> std::fmt::Result {
        write!(f, "Graphics({:?})", self.picker.protocol_type())
    }
}

/// The preview as an 8-bit sRGB image for the graphics protocols.
pub fn to_dynamic(img: &PreviewImage, tm: &ToneMap) -> image::DynamicImage {
    let bytes = tm.to_srgb8(&img.rgb);
    let buf = image::RgbImage::from_raw(img.width.max(1), img.height.max(1), bytes)
        .unwrap_or_else(|| image::RgbImage::new(1, 1));
    image::DynamicImage::ImageRgb8(buf)
}

/// The ASCII ramp, dark to bright.
const RAMP: &[u8] = b" .:-=+*#%@";

/// The half-block preview widget.
pub struct HalfBlocks<'a> {
    /// the image
    pub image: &'a PreviewImage,
    /// display transform
    pub tonemap: ToneMap,
    /// drawing mode (already resolved)
    pub mode: PreviewMode,
}

impl HalfBlocks<'_> {
    /// Box-filtered, tone-mapped sRGB colour of the image region `[x0,x1) × [y0,y1)` (in image pixels).
    fn colour(&self, x0: f32, x1: f32, y0: f32, y1: f32) -> [u8; 3] {
        let img = self.image;
        let span = |a: f32, b: f32, n: u32| {
            let lo = (a as u32).min(n - 1);
            (lo, (b.ceil() as u32).min(n).max(lo + 1))
        };
        let (xa, xb) = span(x0, x1, img.width);
        let (ya, yb) = span(y0, y1, img.height);
        let mut sum = [0.0f32; 3];
        let mut n = 0.0f32;
        for y in ya..yb {
            for x in xa..xb {
                let p = img.rgb[(y * img.width + x) as usize];
                for c in 0..3 {
                    sum[c] += p[c];
                }
                n += 1.0;
            }
        }
        sum.map(|s| (srgb_encode(self.tonemap.apply(s / n.max(1.0))) * 255.0 + 0.5) as u8)
    }
}

impl Widget for HalfBlocks<'_> {
    fn render(self, area: Rect, buf: &mut Buffer) {
        let img = self.image;
        if img.width == 0
            || img.height == 0
            || area.width == 0
            || area.height == 0
            || self.mode == PreviewMode::None
        {
            return;
        }
        // Fit the image into the area keeping its aspect (a cell is 1 × 2 pixels).
        let (cols, rows2) = (area.width as f32, 2.0 * area.height as f32);
        let scale = (cols / img.width as f32).min(rows2 / img.height as f32);
        let (w, h2) = (
            (img.width as f32 * scale).max(1.0),
            (img.height as f32 * scale).max(2.0),
        );
        let (ox, oy) = ((cols - w) / 2.0, ((rows2 - h2) / 4.0).floor());
        let sx = img.width as f32 / w;
        let sy = img.height as f32 / h2;
        for cy in 0..(h2 / 2.0).ceil() as u16 {
            for cx in 0..w as u16 {
                let (x, y) = (area.x + ox as u16 + cx, area.y + oy as u16 + cy);
                if x >= area.right() || y >= area.bottom() {
                    continue;
                }
                let px0 = cx as f32 * sx;
                let px1 = (cx + 1) as f32 * sx;
                let top = self.colour(px0, px1, (2 * cy) as f32 * sy, (2 * cy + 1) as f32 * sy);
                let bottom =
                    self.colour(px0, px1, (2 * cy + 1) as f32 * sy, (2 * cy + 2) as f32 * sy);
                let cell = &mut buf[(x, y)];
                match self.mode {
                    PreviewMode::Ascii
                    | PreviewMode::None
                    | PreviewMode::Auto
                    | PreviewMode::Sixel
                    | PreviewMode::Kitty
                    | PreviewMode::Iterm2 => {
                        let l = |c: [u8; 3]| {
                            0.2126 * c[0] as f32 + 0.7152 * c[1] as f32 + 0.0722 * c[2] as f32
                        };
                        let lum = (l(top) + l(bottom)) / (2.0 * 255.0);
                        let i = ((lum * RAMP.len() as f32) as usize).min(RAMP.len() - 1);
                        cell.set_char(RAMP[i] as char);
                    }
                    PreviewMode::Truecolor => {
                        cell.set_symbol("▀")
                            .set_fg(Color::Rgb(top[0], top[1], top[2]))
                            .set_bg(Color::Rgb(bottom[0], bottom[1], bottom[2]));
                    }
                    PreviewMode::Ansi256 => {
                        cell.set_symbol("▀")
                            .set_fg(Color::Indexed(ansi256(top[0], top[1], top[2])))
                            .set_bg(Color::Indexed(ansi256(bottom[0], bottom[1], bottom[2])));
                    }
                }
            }
        }
    }
}

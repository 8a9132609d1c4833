//! The image preview as unicode half-blocks: each cell shows two pixels,
//! the upper as the foreground of `▀` and the lower as its background, in
//! 24-bit colour, tone-mapped like the pipeline's PNG.

use super::PreviewImage;
use crate::image::tonemap::{ToneMap, srgb_encode};
use ratatui::buffer::Buffer;
use ratatui::layout::Rect;
use ratatui::style::Color;
use ratatui::widgets::Widget;

/// The half-block preview widget.
pub struct HalfBlocks<'a> {
    /// the image
    pub image: &'a PreviewImage,
    /// display transform
    pub tonemap: ToneMap,
}

impl HalfBlocks<'_> {
    /// Box-filtered, tone-mapped colour of the image region `[x0,x1) × [y0,y1)` (in image pixels).
    fn colour(&self, x0: f32, x1: f32, y0: f32, y1: f32) -> Color {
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
        let v = sum.map(|s| (srgb_encode(self.tonemap.apply(s / n.max(1.0))) * 255.0 + 0.5) as u8);
        Color::Rgb(v[0], v[1], v[2])
    }
}

impl Widget for HalfBlocks<'_> {
    fn render(self, area: Rect, buf: &mut Buffer) {
        let img = self.image;
        if img.width == 0 || img.height == 0 || area.width == 0 || area.height == 0 {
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
                buf[(x, y)].set_symbol("▀").set_fg(top).set_bg(bottom);
            }
        }
    }
}

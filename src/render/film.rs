//! The film: per-pixel f64 sums, sums of squares and sample counts, so mean,
//! variance and standard error come for free to tests, reports and previews.

use snell_plugin::Rgb;

/// One pixel's accumulated samples.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct Pixel {
    /// sum of samples
    pub sum: [f64; 3],
    /// sum of squared samples
    pub sum_sq: [f64; 3],
    /// samples accumulated
    pub n: u32,
}

/// The accumulated image.
#[derive(Clone, Debug, PartialEq)]
pub struct Film {
    /// width in pixels
    pub width: u32,
    /// height in pixels
    pub height: u32,
    /// pixels, row-major from the top
    pub pixels: Vec<Pixel>,
}

impl Pixel {
    /// Adds one sample.
    #[inline]
    pub fn add(&mut self, l: Rgb) {
        let v = [l.r as f64, l.g as f64, l.b as f64];
        for ((s, s2), x) in self.sum.iter_mut().zip(&mut self.sum_sq).zip(v) {
            *s += x;
            *s2 += x * x;
        }
        self.n += 1;
    }
    /// Mean of the samples (black if none).
    pub fn mean(&self) -> [f64; 3] {
        if self.n == 0 {
            return [0.0; 3];
        }
        let n = self.n as f64;
        self.sum.map(|s| s / n)
    }
    /// Unbiased sample variance per channel (0 below two samples).
    pub fn variance(&self) -> [f64; 3] {
        if self.n < 2 {
            return [0.0; 3];
        }
        let n = self.n as f64;
        std::array::from_fn(|c| {
            ((self.sum_sq[c] - self.sum[c] * self.sum[c] / n) / (n - 1.0)).max(0.0)
        })
    }
}

impl Film {
    /// A black film.
    pub fn new(width: u32, height: u32) -> Film {
        Film {
            width,
            height,
            pixels: vec![Pixel::default(); width as usize * height as usize],
        }
    }

    /// Mean radiance per pixel as f32 RGB triples.
    pub fn mean_rgb(&self) -> Vec<[f32; 3]> {
        self.pixels
            .iter()
            .map(|p| p.mean().map(|v| v as f32))
            .collect()
    }

    /// Mean and standard error of the mean over a pixel region's average,
    /// treating pixels as independent estimates (channel `c`).
    pub fn region_mean(&self, x0: u32, y0: u32, x1: u32, y1: u32, c: usize) -> (f64, f64) {
        let mut sum = 0.0;
        let mut var = 0.0;
        let mut k = 0.0;
        for y in y0..y1 {
            for x in x0..x1 {
                let p = &self.pixels[(y * self.width + x) as usize];
                sum += p.mean()[c];
                var += p.variance()[c] / p.n.max(1) as f64;
                k += 1.0;
            }
        }
        (sum / k, var.sqrt() / k)
    }
}

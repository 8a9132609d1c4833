//! The film: per-pixel f64 sums, sums of squares and sample counts, so mean,
//! variance and standard error come for free to tests, reports and previews;
//! and the firefly census of the samples added to it.

use crate::report::sci;
use rayon::prelude::*;
use serde::{Deserialize, Serialize};
use snell_plugin::Rgb;

/// A sample is counted as a firefly when its largest channel exceeds this
/// many times the larger of its pixel's running mean and the image mean:
/// noise at a few samples per pixel stays below it, a sample weighed by the
/// reciprocal of a tiny probability does not.
pub const FIREFLY_FACTOR: f64 = 100.0;

/// Pixels per parallel work item when adding a pass.
const CHUNK: usize = 4096;

/// The brightest samples of a pass or a run, so that fireflies can be told
/// from noise. Sample values are their largest channel.
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize, Deserialize)]
#[serde(default)]
pub struct Census {
    /// the largest single sample
    pub largest: f32,
    /// its pixel (x, y), row 0 at the top
    pub at: (u32, u32),
    /// the pass it was drawn in (1-based)
    pub pass: u32,
    /// samples above [`FIREFLY_FACTOR`] × max(pixel mean, image mean)
    pub fireflies: u64,
    /// the image mean after the pass: the pixels' largest-channel means, averaged (see [`Totals`])
    pub image_mean: f64,
}

impl Census {
    /// The census of both: the larger sample, the fireflies of both, `later`'s image mean.
    pub fn merge(self, later: Census) -> Census {
        let top = if later.largest > self.largest {
            later
        } else {
            self
        };
        Census {
            largest: top.largest,
            at: top.at,
            pass: top.pass,
            fireflies: self.fireflies + later.fireflies,
            image_mean: later.image_mean,
        }
    }
    /// The largest sample as a multiple of the image mean (0 for a black image).
    pub fn ratio(&self) -> f64 {
        if self.image_mean > 0.0 {
            self.largest as f64 / self.image_mean
        } else {
            0.0
        }
    }
    /// One line for logs: "largest sample 1.3e8 (2.6e8 × the image mean) at pixel (x, y) …".
    pub fn summary(&self) -> String {
        format!(
            "largest sample {} ({} × the image mean) at pixel ({}, {}) in pass {}; {} firefl{} above {}× the pixel's mean",
            sci(self.largest as f64),
            sci(self.ratio()),
            self.at.0,
            self.at.1,
            self.pass,
            self.fireflies,
            if self.fireflies == 1 { "y" } else { "ies" },
            FIREFLY_FACTOR
        )
    }
}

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

/// Samples in a film and the sum over its pixels of their largest channel's
/// sum: their ratio is the image mean the census compares samples with.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct Totals {
    /// samples accumulated
    pub samples: u64,
    /// Σ over pixels of max over channels of the pixel's sum
    pub sum: f64,
}

impl Totals {
    /// The image mean (0 with no samples).
    pub fn mean(&self) -> f64 {
        if self.samples > 0 {
            self.sum / self.samples as f64
        } else {
            0.0
        }
    }
}

impl Pixel {
    /// The largest channel of the sum of samples.
    #[inline]
    pub fn largest_sum(&self) -> f64 {
        // Plain comparisons: the sums are never NaN (only finite samples are
        // added), and `f64::max`'s NaN handling costs the census per pixel.
        let [r, g, b] = self.sum;
        let m = if r > g { r } else { g };
        if m > b { m } else { b }
    }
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

    /// Adds one pass of samples (one per pixel, row-major), skipping NaN/Inf
    /// ones, and returns the pass's firefly census; `pass` is 1-based and
    /// `totals` the film's [`Film::totals`], kept up to date.
    pub fn add_pass(&mut self, samples: &[Rgb], pass: u32, totals: &mut Totals) -> Census {
        let image_mean = totals.mean();
        let w = self.width.max(1) as usize;
        // The pass's census so far, with the growth of the totals.
        let zero = (
            Census {
                pass,
                ..Census::default()
            },
            Totals::default(),
        );
        // Chunks with a plain loop inside: rayon's per-item fold closure is
        // not inlined and cost more than the census itself.
        let acc = self
            .pixels
            .par_chunks_mut(CHUNK)
            .zip(samples.par_chunks(CHUNK))
            .enumerate()
            .map(|(k, (pixels, samples))| {
                let (mut a, mut grown) = zero;
                // (the largest sample's index, turned into (x, y) once per chunk)
                let mut at = 0;
                for (j, (p, l)) in pixels.iter_mut().zip(samples).enumerate() {
                    if !l.is_finite() {
                        continue;
                    }
                    let m = if l.r > l.g { l.r } else { l.g };
                    let v = if m > l.b { m } else { l.b };
                    let v = if v > 0.0 { v } else { 0.0 };
                    let before = p.largest_sum();
                    // v > F max(before / n, image mean), multiplied out by
                    // n (1 for an empty pixel, whose `before` is 0). Before
                    // the first pass no mean exists to compare with.
                    let n = (p.n as f64).max(1.0);
                    if image_mean > 0.0
                        && v as f64 * n > FIREFLY_FACTOR * before.max(image_mean * n)
                    {
                        a.fireflies += 1;
                    }
                    if v > a.largest {
                        (a.largest, at) = (v, k * CHUNK + j);
                    }
                    p.add(*l);
                    grown.sum += p.largest_sum() - before;
                    grown.samples += 1;
                }
                a.at = ((at % w) as u32, (at / w) as u32);
                (a, grown)
            })
            .reduce(
                || zero,
                |(a, ga), (b, gb)| {
                    (
                        a.merge(b),
                        Totals {
                            samples: ga.samples + gb.samples,
                            sum: ga.sum + gb.sum,
                        },
                    )
                },
            );
        let (census, grown) = acc;
        totals.samples += grown.samples;
        totals.sum += grown.sum;
        Census {
            image_mean: totals.mean(),
            ..census
        }
    }

    /// The brightest pixel: its mean's largest channel and (x, y).
    pub fn brightest(&self) -> (f64, (u32, u32)) {
        let w = self.width.max(1) as usize;
        let (i, v) = self
            .pixels
            .iter()
            .map(|p| p.mean().iter().fold(0.0f64, |m, &x| m.max(x)))
            .enumerate()
            .fold(
                (0, 0.0),
                |best, (i, v)| if v > best.1 { (i, v) } else { best },
            );
        (v, ((i % w) as u32, (i / w) as u32))
    }

    /// The totals the image mean is taken from.
    pub fn totals(&self) -> Totals {
        self.pixels.iter().fold(Totals::default(), |t, p| Totals {
            samples: t.samples + p.n as u64,
            sum: t.sum + p.largest_sum(),
        })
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

/// A downsampled copy of the film's mean, for the preview.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct PreviewImage {
    /// width in pixels
    pub width: u32,
    /// height in pixels
    pub height: u32,
    /// linear RGB, row-major from the top
    pub rgb: Vec<[f32; 3]>,
}

/// Box-filters the film's mean down to at most `max` pixels a side.
pub fn downsample(film: &Film, max: u32) -> PreviewImage {
    downsample_with(film, max, |p| p.mean())
}

/// The per-pixel standard error of the mean, box-filtered like [`downsample`]:
/// where the image is still noisy.
pub fn downsample_std_error(film: &Film, max: u32) -> PreviewImage {
    downsample_with(film, max, |p| {
        let n = p.n.max(1) as f64;
        p.variance().map(|v| (v / n).sqrt())
    })
}

fn downsample_with(film: &Film, max: u32, value: impl Fn(&Pixel) -> [f64; 3]) -> PreviewImage {
    let f = film.width.max(film.height).div_ceil(max).max(1);
    let (w, h) = (film.width.div_ceil(f), film.height.div_ceil(f));
    let mut rgb = vec![[0.0f32; 3]; (w * h) as usize];
    let mut n = vec![0u32; (w * h) as usize];
    for y in 0..film.height {
        for x in 0..film.width {
            let i = ((y / f) * w + x / f) as usize;
            let m = value(&film.pixels[(y * film.width + x) as usize]);
            for c in 0..3 {
                rgb[i][c] += m[c] as f32;
            }
            n[i] += 1;
        }
    }
    for (p, k) in rgb.iter_mut().zip(n) {
        *p = p.map(|v| v / k.max(1) as f32);
    }
    PreviewImage {
        width: w,
        height: h,
        rgb,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_census_finds_the_firefly_and_its_pixel() {
        let mut film = Film::new(4, 2);
        let mut totals = film.totals();
        let flat = vec![Rgb::splat(0.5); 8];
        let first = film.add_pass(&flat, 1, &mut totals);
        assert_eq!((first.largest, first.fireflies), (0.5, 0));
        assert_eq!(totals, film.totals());
        let mut spike = flat.clone();
        spike[6] = Rgb::new(0.0, 80.0, 1.0);
        spike[1] = Rgb::splat(f32::NAN);
        let c = film.add_pass(&spike, 2, &mut totals);
        assert_eq!((c.largest, c.at, c.pass, c.fireflies), (80.0, (2, 1), 2, 1));
        assert_eq!(film.pixels[1].n, 1, "NaN samples are not added");
        assert_eq!(totals, film.totals());
        assert!((c.image_mean - film.totals().mean()).abs() < 1e-12);
        // 40 is 80× the pixel's running mean of 0.5: noise, not a firefly.
        let mut high = flat.clone();
        high[3] = Rgb::splat(40.0);
        assert_eq!(film.add_pass(&high, 3, &mut totals).fireflies, 0);
        let run = first.merge(c);
        assert_eq!((run.largest, run.pass, run.fireflies), (80.0, 2, 1));
    }
}

//! Image error metrics against a reference: RMSE, relative MSE, mean
//! absolute error, and FLIP (Andersson et al. 2020, via `nv-flip`).

use crate::image::tonemap::ToneMap;

/// The ε in relMSE's denominator, `(x − r)² / (r² + ε)`: keeps black
/// reference pixels from dominating (the value of Rousselle et al. 2011).
pub const REL_EPSILON: f64 = 1e-2;

/// Errors of one image against the reference, over all pixels and channels.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct Errors {
    /// root mean squared error
    pub rmse: f64,
    /// mean of (x − r)² / (r² + ε)
    pub relmse: f64,
    /// mean absolute error
    pub mae: f64,
}

impl Errors {
    /// The metrics of `image` against `reference` (same size).
    pub fn of(image: &[[f32; 3]], reference: &[[f32; 3]]) -> Errors {
        let (mut se, mut rel, mut ae) = (0.0f64, 0.0f64, 0.0f64);
        for (x, r) in image.iter().zip(reference) {
            for c in 0..3 {
                let (x, r) = (x[c] as f64, r[c] as f64);
                let d = x - r;
                se += d * d;
                rel += d * d / (r * r + REL_EPSILON);
                ae += d.abs();
            }
        }
        let n = (3 * image.len().max(1)) as f64;
        Errors {
            rmse: (se / n).sqrt(),
            relmse: rel / n,
            mae: ae / n,
        }
    }
}

/// Mean FLIP error of `image` against `reference`, both tone-mapped by `tm`
/// to 8-bit sRGB (LDR-FLIP), at the default 67 pixels per degree.
pub fn flip(
    image: &[[f32; 3]],
    reference: &[[f32; 3]],
    width: u32,
    height: u32,
    tm: &ToneMap,
) -> f64 {
    let a = nv_flip::FlipImageRgb8::with_data(width, height, &tm.to_srgb8(reference));
    let b = nv_flip::FlipImageRgb8::with_data(width, height, &tm.to_srgb8(image));
    let err = nv_flip::flip(a, b, nv_flip::DEFAULT_PIXELS_PER_DEGREE);
    nv_flip::FlipPool::from_image(&err).mean() as f64
}

/// Per-pixel absolute error, averaged over the channels.
pub fn error_map(image: &[[f32; 3]], reference: &[[f32; 3]]) -> Vec<f32> {
    image
        .iter()
        .zip(reference)
        .map(|(x, r)| ((x[0] - r[0]).abs() + (x[1] - r[1]).abs() + (x[2] - r[2]).abs()) / 3.0)
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn metrics_of_known_differences() {
        let r = vec![[1.0f32, 1.0, 1.0], [0.0, 0.0, 0.0]];
        let x = vec![[1.5f32, 1.0, 1.0], [0.0, 0.0, 0.3]];
        let e = Errors::of(&x, &r);
        assert!((e.rmse - ((0.25 + 0.09) / 6.0f64).sqrt()).abs() < 1e-7);
        assert!((e.mae - 0.8 / 6.0).abs() < 1e-7);
        let rel = (0.25 / 1.01 + 0.09f64 / 0.01) / 6.0;
        assert!((e.relmse - rel).abs() < 1e-6, "{} vs {rel}", e.relmse);
        assert_eq!(Errors::of(&r, &r), Errors::default());
        let tm = ToneMap {
            operator: crate::image::tonemap::Operator::Linear,
            exposure: 0.0,
        };
        assert_eq!(flip(&r, &r, 2, 1, &tm), 0.0);
        assert!(flip(&x, &r, 2, 1, &tm) > 0.0);
    }
}

//! Warping uniform numbers to directions.

use crate::math::V3;
use std::f32::consts::PI;
use std::ops::{Add, Mul};

/// sin x and cos x for |x| ≤ π, as polynomials (minimax fits of degree 13
/// and 12, within 5e-7 of the exact values; 3.9e-7 and 4.3e-7 measured),
/// in any type with `f32`'s arithmetic lane by lane. The same operations
/// run on an `f32` and on each lane of a SIMD vector, so the host's lanes
/// and the plugins' scalar code draw the same directions bit for bit,
/// where libm's `sincosf` would be one call per lane.
#[inline(always)]
pub fn sin_cos<T>(x: T) -> (T, T)
where
    T: Copy + Add<Output = T> + Mul<Output = T> + From<f32>,
{
    let k = |c: f32| T::from(c);
    let z = x * x;
    let sin = ((((((k(1.361_156_7e-10) * z + k(-2.472_831_9e-8)) * z + k(2.753_578_9e-6)) * z
        + k(-1.984_053_1e-4))
        * z
        + k(8.333_321e-3))
        * z
        + k(-0.166_666_66))
        * z
        + k(1.0))
        * x;
    let cos = (((((k(1.724_76e-9) * z + k(-2.707_977_3e-7)) * z + k(2.476_996_6e-5)) * z
        + k(-1.388_780_8e-3))
        * z
        + k(4.166_649e-2))
        * z
        + k(-0.499_999_88))
        * z
        + k(1.0);
    (sin, cos)
}

/// Cosine-weighted direction on the +Z hemisphere (Malley's method over
/// Shirley & Chiu's concentric disk mapping, which keeps strata compact).
pub fn cosine_hemisphere(u1: f32, u2: f32) -> V3 {
    let (a, b) = (2.0 * u1 - 1.0, 2.0 * u2 - 1.0);
    let (r, phi) = if a == 0.0 && b == 0.0 {
        (0.0, 0.0)
    } else if a * a > b * b {
        (a, (PI / 4.0) * (b / a))
    } else {
        (b, (PI / 2.0) - (PI / 4.0) * (a / b))
    };
    let (sin, cos) = sin_cos(phi);
    let (x, y) = (r * cos, r * sin);
    V3::new(x, y, (1.0 - x * x - y * y).max(0.0).sqrt())
}

#[cfg(test)]
mod sin_cos_tests {
    use super::sin_cos;
    use std::f32::consts::PI;

    /// Within 5e-7 of f64's sine and cosine over the whole range [−π, π],
    /// exact at 0 (sin 0 = 0 with its sign, cos 0 = 1).
    #[test]
    fn sin_cos_is_within_its_bound() {
        let mut worst = (0.0f64, 0.0f64);
        for i in 0..=400_000 {
            let x = -PI + 2.0 * PI * i as f32 / 400_000.0;
            let x = x.clamp(-PI, PI);
            let (s, c) = sin_cos(x);
            let (ws, wc) = (x as f64).sin_cos();
            worst.0 = worst.0.max((s as f64 - ws).abs());
            worst.1 = worst.1.max((c as f64 - wc).abs());
        }
        assert!(worst.0 < 5e-7 && worst.1 < 5e-7, "{worst:?}");
        assert_eq!(sin_cos(0.0f32), (0.0, 1.0));
        assert_eq!(sin_cos(-0.0f32).0.to_bits(), (-0.0f32).to_bits());
    }
}

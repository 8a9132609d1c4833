//! Warping uniform numbers to directions.

use crate::math::V3;
use std::f32::consts::PI;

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
    let (x, y) = (r * phi.cos(), r * phi.sin());
    V3::new(x, y, (1.0 - x * x - y * y).max(0.0).sqrt())
}

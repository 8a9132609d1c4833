//! Ray–sphere intersection and sphere sampling.

use glam::Vec3;
use std::f32::consts::PI;

/// Closest `t` in `(0, tmax)` for a ray with unit direction `d`.
///
/// Uses the discriminant `r² − |f − (f·d) d|²` (Haines et al., Ray Tracing
/// Gems ch. 7), which keeps precision when the sphere is small or far away,
/// and the stable form of the quadratic roots.
#[inline]
pub fn intersect(center: Vec3, radius: f32, o: Vec3, d: Vec3, tmax: f32) -> Option<f32> {
    let f = o - center;
    let b = f.dot(d);
    let l = f - b * d;
    let disc = radius * radius - l.dot(l);
    if disc < 0.0 {
        return None;
    }
    let c = f.dot(f) - radius * radius;
    let q = -b - disc.sqrt().copysign(b);
    let (t0, t1) = if q != 0.0 { (c / q, q) } else { (0.0, 0.0) };
    let (t0, t1) = if t0 < t1 { (t0, t1) } else { (t1, t0) };
    if t0 > 0.0 && t0 < tmax {
        Some(t0)
    } else if t1 > 0.0 && t1 < tmax {
        Some(t1)
    } else {
        None
    }
}

/// A uniform direction on the unit sphere.
pub fn uniform_direction(u1: f32, u2: f32) -> Vec3 {
    let z = 1.0 - 2.0 * u1;
    let r = (1.0 - z * z).max(0.0).sqrt();
    let phi = 2.0 * PI * u2;
    Vec3::new(r * phi.cos(), r * phi.sin(), z)
}

/// Solid-angle pdf of uniform cone sampling; `1 − cos` is computed from
/// `sin²` so tiny, far spheres keep their precision.
#[inline]
pub fn cone_pdf(radius: f32, dist2: f32) -> f32 {
    let sin2 = (radius * radius / dist2).min(1.0);
    // 1 - sqrt(1 - s) = s / (1 + sqrt(1 - s))
    let one_minus_cos = sin2 / (1.0 + (1.0 - sin2).sqrt());
    1.0 / (2.0 * PI * one_minus_cos)
}

/// A direction uniformly inside the cone around `axis` with `1 − cos θmax` given
/// by the sphere's geometry, as local (cos θ, sin θ, φ), φ in [−π, π).
#[inline]
pub fn sample_cone(radius: f32, dist2: f32, u1: f32, u2: f32) -> (f32, f32, f32) {
    let sin2 = (radius * radius / dist2).min(1.0);
    let one_minus_cos_max = sin2 / (1.0 + (1.0 - sin2).sqrt());
    // With h = 1 − cos θ, sin²θ = h (2 − h): for a light at r/D = 1e-4, h
    // is 5e-9 and cos θ rounds to 1, but sin θ keeps its precision, so the
    // samples still cover the cone instead of collapsing onto its axis.
    let h = u1 * one_minus_cos_max;
    let sin_theta = (h * (2.0 - h)).max(0.0).sqrt();
    // φ in [−π, π), the range of `sin_cos`.
    (1.0 - h, sin_theta, 2.0 * PI * u2 - PI)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn hits_from_outside_and_inside() {
        let c = Vec3::new(0.0, 0.0, -5.0);
        let t = intersect(c, 1.0, Vec3::ZERO, Vec3::new(0.0, 0.0, -1.0), f32::INFINITY).unwrap();
        assert!((t - 4.0).abs() < 1e-5);
        let t = intersect(c, 1.0, c, Vec3::new(0.0, 1.0, 0.0), f32::INFINITY).unwrap();
        assert!((t - 1.0).abs() < 1e-5);
        assert!(intersect(c, 1.0, Vec3::ZERO, Vec3::new(0.0, 1.0, 0.0), f32::INFINITY).is_none());
        assert!(intersect(c, 1.0, Vec3::ZERO, Vec3::new(0.0, 0.0, 1.0), f32::INFINITY).is_none());
    }

    #[test]
    fn tiny_far_sphere_keeps_precision() {
        // radius 1e-3 at distance 1e4: the naive quadratic loses the hit.
        let c = Vec3::new(0.0, 0.0, -1e4);
        let t = intersect(
            c,
            1e-3,
            Vec3::ZERO,
            Vec3::new(0.0, 0.0, -1.0),
            f32::INFINITY,
        )
        .unwrap();
        assert!((t - (1e4 - 1e-3)).abs() < 2e-3, "{t}");
        let p = cone_pdf(1e-3, 1e8);
        let exact = 1.0 / (2.0 * std::f64::consts::PI * (1.0 - (1.0 - 1e-14f64).sqrt()));
        assert!(((p as f64 - exact) / exact).abs() < 1e-3);
    }
}

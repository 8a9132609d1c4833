//! Axis-aligned boxes: slab intersection, face normals, area sampling.

use super::SurfacePoint;
use glam::Vec3;

/// Closest `t` in `(0, tmax)`: the entry point, or the exit point from inside.
#[inline]
pub fn intersect(min: Vec3, max: Vec3, o: Vec3, inv_d: Vec3, tmax: f32) -> Option<f32> {
    let t0 = (min - o) * inv_d;
    let t1 = (max - o) * inv_d;
    let near = t0.min(t1).max_element();
    let far = t0.max(t1).min_element();
    if near > far {
        return None;
    }
    if near > 0.0 && near < tmax {
        Some(near)
    } else if far > 0.0 && far < tmax && near <= 0.0 {
        Some(far)
    } else {
        None
    }
}

/// Outward normal of the face nearest to `p`.
#[inline]
pub fn normal(min: Vec3, max: Vec3, p: Vec3) -> Vec3 {
    let half = (max - min) * 0.5;
    let c = (min + max) * 0.5;
    // Distance to each face relative to the box's size along that axis.
    let q = (p - c) / half;
    let a = q.abs();
    if a.x >= a.y && a.x >= a.z {
        Vec3::new(q.x.signum(), 0.0, 0.0)
    } else if a.y >= a.z {
        Vec3::new(0.0, q.y.signum(), 0.0)
    } else {
        Vec3::new(0.0, 0.0, q.z.signum())
    }
}

/// A uniform point on the surface: a face chosen by area with `u[2]`.
pub fn sample(min: Vec3, max: Vec3, u: [f32; 3]) -> SurfacePoint {
    let e = max - min;
    let areas = [e.y * e.z, e.z * e.x, e.x * e.y];
    let total = areas[0] + areas[1] + areas[2];
    // Each axis has two faces of equal area; pick one of six.
    let mut x = u[2] * 2.0 * total;
    let mut face = 5;
    for (i, a) in [areas[0], areas[0], areas[1], areas[1], areas[2], areas[2]]
        .iter()
        .enumerate()
    {
        if x < *a {
            face = i;
            break;
        }
        x -= a;
    }
    let axis = face / 2;
    let high = face % 2 == 1;
    let (ua, ub) = ((axis + 1) % 3, (axis + 2) % 3);
    let mut p = min;
    p[axis] = if high { max[axis] } else { min[axis] };
    p[ua] = min[ua] + u[0] * e[ua];
    p[ub] = min[ub] + u[1] * e[ub];
    let mut n = Vec3::ZERO;
    n[axis] = if high { 1.0 } else { -1.0 };
    SurfacePoint { p, n }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn enters_and_exits() {
        let (lo, hi) = (Vec3::splat(-1.0), Vec3::splat(1.0));
        let d = Vec3::new(0.0, 0.0, -1.0);
        let t = intersect(lo, hi, Vec3::new(0.0, 0.0, 5.0), d.recip(), f32::INFINITY).unwrap();
        assert!((t - 4.0).abs() < 1e-6);
        let t = intersect(lo, hi, Vec3::ZERO, d.recip(), f32::INFINITY).unwrap();
        assert!((t - 1.0).abs() < 1e-6);
        assert_eq!(
            normal(lo, hi, Vec3::new(0.2, 0.1, -1.0)),
            Vec3::new(0.0, 0.0, -1.0)
        );
        let miss = intersect(lo, hi, Vec3::new(3.0, 0.0, 5.0), d.recip(), f32::INFINITY);
        assert!(miss.is_none());
    }

    #[test]
    fn samples_lie_on_faces() {
        let (lo, hi) = (Vec3::new(0.0, 0.0, 0.0), Vec3::new(1.0, 2.0, 3.0));
        for i in 0..100 {
            let u = [
                (i as f32 * 0.37) % 1.0,
                (i as f32 * 0.71) % 1.0,
                i as f32 / 100.0,
            ];
            let s = sample(lo, hi, u);
            assert_eq!(normal(lo, hi, s.p), s.n);
        }
    }
}

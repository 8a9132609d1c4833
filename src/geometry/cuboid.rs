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

/// Every face of a box, as a [`faces_towards`] mask.
pub const ALL_FACES: u32 = 0b11_1111;

/// The faces of the box whose outward normals point towards `p` (the ones
/// a point outside sees; a convex box hides the others behind them): bit
/// `2·axis` for the face at `min[axis]`, bit `2·axis + 1` for the one at
/// `max[axis]`. 0 where `p` is inside the box or on its surface.
#[inline]
pub fn faces_towards(min: Vec3, max: Vec3, p: Vec3) -> u32 {
    let mut mask = 0;
    for axis in 0..3 {
        if p[axis] < min[axis] {
            mask |= 1 << (2 * axis);
        } else if p[axis] > max[axis] {
            mask |= 2 << (2 * axis);
        }
    }
    mask
}

/// The face (a [`faces_towards`] bit index) whose outward normal is `n`.
#[inline]
pub fn face_of_normal(n: Vec3) -> u32 {
    let axis = n.abs().max_position();
    2 * axis as u32 + (n[axis] > 0.0) as u32
}

/// The areas of the faces of an axis: each axis has two of equal area.
#[inline]
fn face_areas(min: Vec3, max: Vec3) -> [f32; 3] {
    let e = max - min;
    [e.y * e.z, e.z * e.x, e.x * e.y]
}

/// The total area of the faces in `mask`.
#[inline]
pub fn faces_area(min: Vec3, max: Vec3, mask: u32) -> f32 {
    let areas = face_areas(min, max);
    (0..6)
        .filter(|f| mask & (1 << f) != 0)
        .map(|f| areas[f / 2])
        .sum()
}

/// A uniform point on the surface: a face chosen by area with `u[2]`.
pub fn sample(min: Vec3, max: Vec3, u: [f32; 3]) -> SurfacePoint {
    sample_faces(min, max, ALL_FACES, u)
}

/// A uniform point on the faces in `mask` (not 0) together: a face chosen
/// by area with `u[2]`, the point on it with `u[0]`, `u[1]`.
pub fn sample_faces(min: Vec3, max: Vec3, mask: u32, u: [f32; 3]) -> SurfacePoint {
    debug_assert!(mask != 0 && mask & !ALL_FACES == 0, "face mask {mask:#b}");
    let e = max - min;
    let areas = face_areas(min, max);
    let mut x = u[2] * faces_area(min, max, mask);
    // The last face of the mask, should rounding carry `x` past them all.
    let mut face = 31 - mask.leading_zeros() as usize;
    for f in (0..6).filter(|f| mask & (1 << f) != 0) {
        if x < areas[f / 2] {
            face = f;
            break;
        }
        x -= areas[f / 2];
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

    /// From each of the 26 regions around a box (and inside it), the faces
    /// that face the point are exactly those whose plane it lies beyond,
    /// and the samples on them land on those faces only, in proportion to
    /// their areas.
    #[test]
    fn visible_faces_are_sampled_by_area() {
        let (lo, hi) = (Vec3::new(0.0, 0.0, 0.0), Vec3::new(1.0, 2.0, 3.0));
        let areas = [6.0f32, 6.0, 3.0, 3.0, 2.0, 2.0];
        for i in 0..27 {
            let at = |k: usize, a: usize| [-1.0, 0.5 * hi[a], hi[a] + 1.0][k];
            let p = Vec3::new(at(i % 3, 0), at(i / 3 % 3, 1), at(i / 9, 2));
            let mask = faces_towards(lo, hi, p);
            for f in 0..6u32 {
                let n = {
                    let mut n = Vec3::ZERO;
                    n[(f / 2) as usize] = if f % 2 == 1 { 1.0 } else { -1.0 };
                    n
                };
                assert_eq!(face_of_normal(n), f);
                let q = if f % 2 == 1 { hi } else { lo };
                let beyond = (p - q).dot(n) > 0.0;
                assert_eq!(mask & (1 << f) != 0, beyond, "point {p}, face {f}");
            }
            if mask == 0 {
                assert_eq!(p, Vec3::new(0.5, 1.0, 1.5));
                continue;
            }
            let total = faces_area(lo, hi, mask);
            let mut hits = [0u32; 6];
            let n = 1200;
            for j in 0..n {
                let u = [0.5, 0.5, (j as f32 + 0.5) / n as f32];
                let s = sample_faces(lo, hi, mask, u);
                let f = face_of_normal(s.n);
                assert!(mask & (1 << f) != 0, "sampled a hidden face from {p}");
                assert_eq!(normal(lo, hi, s.p), s.n);
                hits[f as usize] += 1;
            }
            for f in 0..6 {
                let want = if mask & (1 << f) != 0 {
                    areas[f] / total
                } else {
                    0.0
                };
                let got = hits[f] as f32 / n as f32;
                assert!(
                    (got - want).abs() < 2.0 / n as f32,
                    "face {f}: {got} vs {want}"
                );
            }
        }
    }
}

//! Capped cylinders: base centre, axis vector (base to top), radius.

use super::SurfacePoint;
use glam::Vec3;
use std::f32::consts::PI;

/// A capped cylinder with its local frame precomputed.
#[derive(Clone, Copy, Debug)]
pub struct Cylinder {
    base: Vec3,
    u: Vec3,
    v: Vec3,
    w: Vec3,
    height: f32,
    radius: f32,
}

impl Cylinder {
    /// Builds the cylinder; `axis` must be non-zero.
    pub fn new(base: Vec3, axis: Vec3, radius: f32) -> Cylinder {
        let height = axis.length();
        let w = axis / height;
        let (u, v) = w.any_orthonormal_pair();
        Cylinder {
            base,
            u,
            v,
            w,
            height,
            radius,
        }
    }

    fn local(&self, p: Vec3) -> Vec3 {
        Vec3::new(p.dot(self.u), p.dot(self.v), p.dot(self.w))
    }

    /// Closest `t` in `(0, tmax)` on the side or the caps.
    #[inline]
    pub fn intersect(&self, o: Vec3, d: Vec3, tmax: f32) -> Option<f32> {
        let o = self.local(o - self.base);
        let d = self.local(d);
        let mut best = tmax;
        let r2 = self.radius * self.radius;
        // Side: (ox + t dx)^2 + (oy + t dy)^2 = r^2, 0 <= z <= h.
        let a = d.x * d.x + d.y * d.y;
        if a > 0.0 {
            let b = o.x * d.x + o.y * d.y;
            // Discriminant in the form that keeps precision far from the axis.
            let (lx, ly) = (o.x - b / a * d.x, o.y - b / a * d.y);
            let disc = r2 - (lx * lx + ly * ly);
            // A line that passes the axis farther than the radius meets
            // neither the side nor a cap (the caps lie within the radius).
            if disc < 0.0 {
                return None;
            }
            let c = o.x * o.x + o.y * o.y - r2;
            let q = -b - (a * disc).sqrt().copysign(b);
            for t in [c / q, q / a] {
                if t > 0.0 && t < best {
                    let z = o.z + t * d.z;
                    if (0.0..=self.height).contains(&z) {
                        best = t;
                    }
                }
            }
        }
        if d.z != 0.0 {
            for zc in [0.0, self.height] {
                let t = (zc - o.z) / d.z;
                if t > 0.0 && t < best {
                    let (x, y) = (o.x + t * d.x, o.y + t * d.y);
                    if x * x + y * y <= r2 {
                        best = t;
                    }
                }
            }
        }
        (best < tmax).then_some(best)
    }

    /// Outward normal at a surface point.
    pub fn normal(&self, p: Vec3) -> Vec3 {
        let l = self.local(p - self.base);
        let radial = (l.x * l.x + l.y * l.y).sqrt();
        // Whichever surface the point is closest to, relative to its size.
        let d_side = (radial - self.radius).abs() / self.radius;
        let d_base = l.z.abs() / self.height.max(self.radius);
        let d_top = (l.z - self.height).abs() / self.height.max(self.radius);
        if d_base < d_side && d_base <= d_top {
            -self.w
        } else if d_top < d_side {
            self.w
        } else {
            ((self.u * l.x + self.v * l.y) / radial.max(f32::MIN_POSITIVE)).normalize()
        }
    }

    /// Side plus both caps.
    pub fn area(&self) -> f32 {
        2.0 * PI * self.radius * self.height + 2.0 * PI * self.radius * self.radius
    }

    /// A uniform point on the surface; `u[2]` picks side or cap by area.
    pub fn sample(&self, u: [f32; 3]) -> SurfacePoint {
        let side = 2.0 * PI * self.radius * self.height;
        let cap = PI * self.radius * self.radius;
        let x = u[2] * (side + 2.0 * cap);
        let phi = 2.0 * PI * u[1];
        let (s, c) = phi.sin_cos();
        if x < side {
            let radial = self.u * c + self.v * s;
            SurfacePoint {
                p: self.base + self.w * (u[0] * self.height) + radial * self.radius,
                n: radial,
            }
        } else {
            let top = x >= side + cap;
            let r = self.radius * u[0].sqrt();
            let z = if top { self.height } else { 0.0 };
            SurfacePoint {
                p: self.base + self.w * z + (self.u * c + self.v * s) * r,
                n: if top { self.w } else { -self.w },
            }
        }
    }

    /// Axis-aligned bounds of both caps.
    pub fn bounds(&self) -> (Vec3, Vec3) {
        let e = self.radius * (Vec3::ONE - self.w * self.w).max(Vec3::ZERO).sqrt();
        let top = self.base + self.w * self.height;
        (self.base.min(top) - e, self.base.max(top) + e)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn side_and_caps() {
        let c = Cylinder::new(Vec3::ZERO, Vec3::new(0.0, 2.0, 0.0), 0.5);
        // from +Z towards the axis at y = 1: hits the side at z = 0.5
        let t = c
            .intersect(
                Vec3::new(0.0, 1.0, 3.0),
                Vec3::new(0.0, 0.0, -1.0),
                f32::INFINITY,
            )
            .unwrap();
        assert!((t - 2.5).abs() < 1e-5);
        let n = c.normal(Vec3::new(0.0, 1.0, 0.5));
        assert!((n - Vec3::Z).length() < 1e-5);
        // from above: hits the top cap
        let t = c
            .intersect(
                Vec3::new(0.1, 5.0, 0.0),
                Vec3::new(0.0, -1.0, 0.0),
                f32::INFINITY,
            )
            .unwrap();
        assert!((t - 3.0).abs() < 1e-5);
        assert!((c.normal(Vec3::new(0.1, 2.0, 0.0)) - Vec3::Y).length() < 1e-5);
        // from inside: exits through the side
        let t = c
            .intersect(
                Vec3::new(0.0, 1.0, 0.0),
                Vec3::new(1.0, 0.0, 0.0),
                f32::INFINITY,
            )
            .unwrap();
        assert!((t - 0.5).abs() < 1e-5);
        // misses above the top
        assert!(
            c.intersect(
                Vec3::new(0.0, 3.0, 3.0),
                Vec3::new(0.0, 0.0, -1.0),
                f32::INFINITY
            )
            .is_none()
        );
        let expected = 2.0 * PI * 0.5 * 2.0 + 2.0 * PI * 0.25;
        assert!((c.area() - expected).abs() < 1e-5);
    }

    /// A slanted line from above that passes the axis just within the
    /// radius enters through the top cap; just beyond it, it meets nothing
    /// (the early return for lines beyond the radius keeps the caps' hits).
    #[test]
    fn slanted_rays_by_the_rim() {
        let c = Cylinder::new(Vec3::ZERO, Vec3::new(0.0, 2.0, 0.0), 0.5);
        let d = Vec3::new(0.0, -1.0, -1.0).normalize();
        for (x, hit) in [(0.49, true), (0.51, false), (-0.49, true), (-0.51, false)] {
            // Through (x, 2, 0) on the top cap's plane, from 1 above it.
            let o = Vec3::new(x, 3.0, 1.0);
            let t = c.intersect(o, d, f32::INFINITY);
            assert_eq!(t.is_some(), hit, "x = {x}: {t:?}");
            if let Some(t) = t {
                assert!((o + d * t - Vec3::new(x, 2.0, 0.0)).length() < 1e-5);
            }
        }
    }

    #[test]
    fn samples_lie_on_the_surface() {
        let c = Cylinder::new(Vec3::new(1.0, 0.0, 0.0), Vec3::new(0.0, 1.0, 1.0), 0.3);
        for i in 0..200 {
            // Stay off the rims, where side and cap meet and either normal is right.
            let u = [
                0.01 + 0.98 * ((i as f32 * 0.618) % 1.0),
                (i as f32 * 0.414) % 1.0,
                (i as f32 + 0.5) / 200.0,
            ];
            let s = c.sample(u);
            assert!(
                (c.normal(s.p) - s.n).length() < 1e-3,
                "{i} {:?} {:?}",
                c.normal(s.p),
                s.n
            );
        }
    }
}

//! The environment light: radiance arriving from infinitely far away, for
//! every direction a path escapes along. Uniform, or an equirectangular map
//! with Mitsuba 3's `envmap` mapping, so the two renderers can be compared:
//! the direction (x, y, z) is at u = atan2(x, −z)/2π wrapped to [0, 1),
//! v = acos(y)/π, row 0 at +Y, after undoing the rotation about +Y.
//!
//! A map is looked up bilinearly between texel centres and importance-sampled
//! by a piecewise-constant density over its texels, each weighted by the
//! largest luminance the bilinear lookup can reach inside it (so the density
//! is positive wherever the radiance is) times sin θ (the texel's solid
//! angle). The solid-angle pdf of a map point is p(u, v) / (2π² sin θ).

use super::distribution::Distribution2D;
use glam::Vec3;
use std::f32::consts::PI;

/// An equirectangular radiance map, row-major, `width = 2 × height`.
#[derive(Clone, Debug)]
pub struct Map {
    /// texels per row
    pub width: usize,
    /// rows
    pub height: usize,
    /// linear radiance, already scaled
    pub texels: Vec<Vec3>,
}

#[derive(Clone, Debug)]
enum Radiance {
    Uniform(Vec3),
    Map { map: Map, dist: Distribution2D },
}

/// Radiance from every direction no surface blocks.
#[derive(Clone, Debug)]
pub struct Environment {
    radiance: Radiance,
    /// cos and sin of the rotation about +Y (map frame → world)
    cos_r: f32,
    sin_r: f32,
    /// mean radiance over the sphere of directions
    mean: Vec3,
}

/// Rec. 709 luminance.
fn luminance(c: Vec3) -> f32 {
    0.2126 * c.x + 0.7152 * c.y + 0.0722 * c.z
}

impl Environment {
    /// The same radiance `le` from every direction.
    pub fn uniform(le: Vec3) -> Environment {
        Environment {
            radiance: Radiance::Uniform(le),
            cos_r: 1.0,
            sin_r: 0.0,
            mean: le,
        }
    }

    /// A map (texels already scaled), turned by `rotation` degrees about +Y.
    pub fn map(map: Map, rotation_deg: f32) -> Environment {
        let (w, h) = (map.width, map.height);
        let at = |i: isize, j: isize| {
            let i = i.rem_euclid(w as isize) as usize;
            let j = j.clamp(0, h as isize - 1) as usize;
            luminance(map.texels[j * w + i]).max(0.0)
        };
        let mut weight = Vec::with_capacity(w * h);
        let mut mean = glam::DVec3::ZERO;
        let mut solid = 0.0f64;
        for j in 0..h {
            let sin_t = (PI * (j as f32 + 0.5) / h as f32).sin();
            for i in 0..w {
                let (ii, jj) = (i as isize, j as isize);
                let mut m = 0.0f32;
                for dj in -1..=1 {
                    for di in -1..=1 {
                        m = m.max(at(ii + di, jj + dj));
                    }
                }
                weight.push(m * sin_t);
                mean += map.texels[j * w + i].as_dvec3() * sin_t as f64;
                solid += sin_t as f64;
            }
        }
        let dist = Distribution2D::new(&weight, w, h);
        let (s, c) = rotation_deg.to_radians().sin_cos();
        Environment {
            radiance: Radiance::Map { map, dist },
            cos_r: c,
            sin_r: s,
            mean: (mean / solid.max(f64::MIN_POSITIVE)).as_vec3(),
        }
    }

    /// Mean radiance over all directions.
    pub fn mean(&self) -> Vec3 {
        self.mean
    }

    /// Light-selection weight on the scale of an area light's luminance ×
    /// area (a two-sided emitter's power / 2π): the power the environment
    /// sends into the scene's bounding sphere of radius `r`, 4π·πr²·L̄, / 2π.
    pub fn selection_weight(&self, r: f32) -> f32 {
        2.0 * PI * r * r * luminance(self.mean).max(0.0)
    }

    /// World direction → map frame.
    #[inline]
    fn to_map(&self, d: Vec3) -> Vec3 {
        Vec3::new(
            d.x * self.cos_r - d.z * self.sin_r,
            d.y,
            d.x * self.sin_r + d.z * self.cos_r,
        )
    }

    /// Map frame → world direction.
    #[inline]
    fn to_world(&self, d: Vec3) -> Vec3 {
        Vec3::new(
            d.x * self.cos_r + d.z * self.sin_r,
            d.y,
            -d.x * self.sin_r + d.z * self.cos_r,
        )
    }

    /// (u, v) of a map-frame direction, and sin θ.
    #[inline]
    fn uv(d: Vec3) -> (f32, f32, f32) {
        let mut u = d.x.atan2(-d.z) / (2.0 * PI);
        if u < 0.0 {
            u += 1.0;
        }
        let u = if u >= 1.0 { 0.0 } else { u };
        let y = d.y.clamp(-1.0, 1.0);
        let v = (y.acos() / PI).min(1.0 - f32::EPSILON / 2.0);
        (u, v, (1.0 - y * y).max(0.0).sqrt())
    }

    /// Radiance arriving along `-d`, i.e. seen looking towards world direction `d`.
    #[inline]
    pub fn le(&self, d: Vec3) -> Vec3 {
        match &self.radiance {
            Radiance::Uniform(l) => *l,
            Radiance::Map { map, .. } => {
                let (u, v, _) = Self::uv(self.to_map(d));
                map.bilinear(u, v)
            }
        }
    }

    /// Samples a direction: `(wi, radiance, solid-angle pdf)`.
    #[inline]
    pub fn sample(&self, u1: f32, u2: f32) -> Option<(Vec3, Vec3, f32)> {
        match &self.radiance {
            Radiance::Uniform(l) => {
                let z = 1.0 - 2.0 * u1;
                let r = (1.0 - z * z).max(0.0).sqrt();
                let phi = 2.0 * PI * u2;
                Some((Vec3::new(r * phi.cos(), r * phi.sin(), z), *l, 0.25 / PI))
            }
            Radiance::Map { map, dist } => {
                let ([u, v], p) = dist.sample(u1, u2);
                let (theta, phi) = (PI * v, 2.0 * PI * u);
                let sin_t = theta.sin();
                if !(p > 0.0) || !(sin_t > 0.0) {
                    return None;
                }
                let d = Vec3::new(sin_t * phi.sin(), theta.cos(), -sin_t * phi.cos());
                let pdf = p / (2.0 * PI * PI * sin_t);
                Some((self.to_world(d), map.bilinear(u, v), pdf))
            }
        }
    }

    /// Solid-angle pdf that [`Environment::sample`] picks world direction `d`.
    #[inline]
    pub fn pdf(&self, d: Vec3) -> f32 {
        match &self.radiance {
            Radiance::Uniform(_) => 0.25 / PI,
            Radiance::Map { dist, .. } => {
                let (u, v, sin_t) = Self::uv(self.to_map(d));
                if !(sin_t > 0.0) {
                    return 0.0;
                }
                dist.pdf(u, v) / (2.0 * PI * PI * sin_t)
            }
        }
    }

    /// Bytes held by the map and its sampling tables.
    pub fn bytes(&self) -> usize {
        match &self.radiance {
            Radiance::Uniform(_) => 0,
            // texels, plus per texel a weight and a CDF entry
            Radiance::Map { map, .. } => map.texels.len() * (12 + 8),
        }
    }
}

impl Map {
    /// Bilinear lookup between texel centres (wrapping in u, clamped in v).
    #[inline]
    pub fn bilinear(&self, u: f32, v: f32) -> Vec3 {
        let (w, h) = (self.width, self.height);
        let x = u * w as f32 - 0.5;
        let y = (v * h as f32 - 0.5).clamp(0.0, (h - 1) as f32);
        let (x0, y0) = (x.floor(), y.floor());
        let (fx, fy) = (x - x0, y - y0);
        let i0 = (x0 as isize).rem_euclid(w as isize) as usize;
        let i1 = (i0 + 1) % w;
        let j0 = y0 as usize;
        let j1 = (j0 + 1).min(h - 1);
        let t = |i: usize, j: usize| self.texels[j * w + i];
        (t(i0, j0) * (1.0 - fx) + t(i1, j0) * fx) * (1.0 - fy)
            + (t(i0, j1) * (1.0 - fx) + t(i1, j1) * fx) * fy
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A map of `f(direction)` at texel centres.
    fn map_of(w: usize, f: impl Fn(Vec3) -> Vec3) -> Map {
        let h = w / 2;
        let mut texels = Vec::with_capacity(w * h);
        for j in 0..h {
            for i in 0..w {
                let (theta, phi) = (
                    PI * (j as f32 + 0.5) / h as f32,
                    2.0 * PI * (i as f32 + 0.5) / w as f32,
                );
                let d = Vec3::new(
                    theta.sin() * phi.sin(),
                    theta.cos(),
                    -theta.sin() * phi.cos(),
                );
                texels.push(f(d));
            }
        }
        Map {
            width: w,
            height: h,
            texels,
        }
    }

    #[test]
    fn the_mapping_is_mitsubas() {
        // +Y is row 0; −Z is u = 0 (the left edge); +X is u = 1/4.
        let m = map_of(64, |d| {
            Vec3::new(d.x.max(0.0), d.y.max(0.0), (-d.z).max(0.0))
        });
        let env = Environment::map(m, 0.0);
        assert!(env.le(Vec3::Y).y > 0.99);
        assert!(env.le(Vec3::X).x > 0.99);
        assert!(env.le(-Vec3::Z).z > 0.99);
        // Rotated by 90° about +Y, what was at +X is now at −Z.
        let m = map_of(64, |d| Vec3::splat(d.x.max(0.0)));
        let env = Environment::map(m, 90.0);
        assert!(env.le(-Vec3::Z).x > 0.99, "{:?}", env.le(-Vec3::Z));
        assert!(env.le(Vec3::X).x < 0.05);
    }

    #[test]
    fn sampling_is_unbiased_and_pdf_matches() {
        // A bright spot and a dim sky: E[L/pdf] is ∫L dω, computed by quadrature.
        let sun = Vec3::new(0.3, 0.8, -0.5).normalize();
        let f = |d: Vec3| {
            Vec3::new(0.2 + d.y.max(0.0), 0.5, 0.1)
                + Vec3::splat(if d.dot(sun) > 0.99 { 50.0 } else { 0.0 })
        };
        for rot in [0.0, 37.0] {
            let env = Environment::map(map_of(128, f), rot);
            let n = 512usize;
            let mut quad = 0.0f64;
            for j in 0..n {
                for i in 0..2 * n {
                    let (theta, phi) = (
                        PI * (j as f32 + 0.5) / n as f32,
                        2.0 * PI * (i as f32 + 0.5) / (2 * n) as f32,
                    );
                    let d = Vec3::new(
                        theta.sin() * phi.cos(),
                        theta.cos(),
                        theta.sin() * phi.sin(),
                    );
                    let dw = (PI / n as f32) * (PI / n as f32) * theta.sin();
                    quad += (luminance(env.le(d)) * dw) as f64;
                }
            }
            let m = 400usize;
            let (mut est, mut mismatched) = (0.0f64, 0usize);
            for a in 0..m {
                for b in 0..m {
                    let (u1, u2) = ((a as f32 + 0.5) / m as f32, (b as f32 + 0.5) / m as f32);
                    let (wi, le, pdf) = env.sample(u1, u2).unwrap();
                    // Rounding may move a point on a texel's edge to its neighbour.
                    if (pdf - env.pdf(wi)).abs() > 2e-3 * pdf {
                        mismatched += 1;
                    }
                    assert!(
                        (le - env.le(wi)).abs().max_element() <= 1e-3 * (1.0 + le.max_element())
                    );
                    est += (luminance(le) / pdf) as f64;
                }
            }
            est /= (m * m) as f64;
            assert!(mismatched * 1000 < m * m, "{mismatched} pdfs disagree");
            assert!(
                (est / quad - 1.0).abs() < 5e-3,
                "rot {rot}: {est} vs {quad}"
            );
        }
    }

    #[test]
    fn a_uniform_environment_samples_the_sphere() {
        let env = Environment::uniform(Vec3::new(1.0, 2.0, 3.0));
        let (wi, le, pdf) = env.sample(0.3, 0.6).unwrap();
        assert!((wi.length() - 1.0).abs() < 1e-6);
        assert_eq!(le, Vec3::new(1.0, 2.0, 3.0));
        assert!((pdf * 4.0 * PI - 1.0).abs() < 1e-6);
        assert_eq!(env.pdf(wi), pdf);
    }
}

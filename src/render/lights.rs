//! Area lights: every emitting primitive, chosen in proportion to its power,
//! sampled by area — except spheres seen from outside, which are sampled
//! uniformly over the cone they subtend (no samples wasted on the far side),
//! and boxes seen from outside, sampled by area over the faces turned
//! towards the shading point (at most three of six: the others lie behind them).
//! An environment, if any, is one more light, chosen by the power it sends
//! into the scene's bounding sphere.

use super::environment::Environment;
use crate::accel::Accel;
use crate::geometry::{Prim, cuboid, sphere};
use glam::Vec3;

/// One emitting primitive.
#[derive(Clone, Copy, Debug)]
pub struct Light {
    /// primitive index in BVH order
    pub prim: u32,
    /// emitted radiance
    pub le: Vec3,
    /// emits from both sides, or only along its outward normal
    pub two_sided: bool,
    /// surface area
    pub area: f32,
}

/// All lights with their selection probabilities.
#[derive(Clone, Debug, Default)]
pub struct Lights {
    /// the lights
    pub lights: Vec<Light>,
    pmf: Vec<f32>,
    cdf: Vec<f32>,
    /// the environment and the probability of choosing it
    environment: Option<(Environment, f32)>,
}

/// The primitive index [`Sampled::light_prim`] holds for an environment sample.
pub const ENVIRONMENT: u32 = u32::MAX;

/// A light point sampled from a shading point.
#[derive(Clone, Copy, Debug)]
pub struct Sampled {
    /// the point on the light
    pub p: Vec3,
    /// unit direction from the shading point to it
    pub wi: Vec3,
    /// distance from the shading point to it
    pub dist: f32,
    /// radiance towards the shading point
    pub le: Vec3,
    /// solid-angle pdf including light selection
    pub pdf: f32,
    /// the light's primitive (BVH order), or [`ENVIRONMENT`]
    pub light_prim: u32,
    /// true if the point is by construction the first surface of the light
    /// along its direction (a sphere's cone sample), false for area samples,
    /// which may lie on a face the light's own front hides
    pub front: bool,
}

/// Rec. 709 luminance, the light-selection weight per unit area.
fn luminance(c: Vec3) -> f32 {
    0.2126 * c.x + 0.7152 * c.y + 0.0722 * c.z
}

/// The bounds of a box light and the faces it turns towards `p`, where
/// `p` is outside it: there [`Lights::sample`] and [`Lights::pdf`] take
/// those faces alone, the others lying behind them (`None` for any other
/// shape, and from inside the box, where all six are sampled).
#[inline]
fn shown_faces(prim: &Prim, p: Vec3) -> Option<(Vec3, Vec3, u32)> {
    match *prim {
        Prim::Cuboid { min, max } => {
            let faces = cuboid::faces_towards(min, max, p);
            (faces != 0).then_some((min, max, faces))
        }
        _ => None,
    }
}

impl Lights {
    /// Selection by power (luminance × area); uniform if all are black.
    pub fn new(lights: Vec<Light>) -> Lights {
        let mut w: Vec<f32> = lights
            .iter()
            .map(|l| luminance(l.le).max(0.0) * l.area)
            .collect();
        let total: f64 = w.iter().map(|&x| x as f64).sum();
        if !(total > 0.0) || !total.is_finite() {
            w = vec![1.0; lights.len()];
        }
        let total: f64 = w.iter().map(|&x| x as f64).sum();
        let pmf: Vec<f32> = w.iter().map(|&x| (x as f64 / total) as f32).collect();
        let mut acc = 0.0f64;
        let cdf = w
            .iter()
            .map(|&x| {
                acc += x as f64 / total;
                acc as f32
            })
            .collect();
        Lights {
            lights,
            pmf,
            cdf,
            environment: None,
        }
    }

    /// Adds an environment to the lights of a scene whose bounding sphere has radius `r`.
    pub fn with_environment(mut self, env: Environment, r: f32) -> Lights {
        let area: f64 = self
            .lights
            .iter()
            .map(|l| (luminance(l.le).max(0.0) * l.area) as f64)
            .sum();
        let e = env.selection_weight(r) as f64;
        let p = if self.lights.is_empty() {
            1.0
        } else if e + area > 0.0 && (e + area).is_finite() {
            // Neither may starve: each keeps at least 10% of the samples.
            (e / (e + area)).clamp(0.1, 0.9) as f32
        } else {
            0.5
        };
        self.environment = Some((env, p));
        self
    }

    /// The environment, if the scene has one.
    pub fn environment(&self) -> Option<&Environment> {
        self.environment.as_ref().map(|(e, _)| e)
    }

    /// Radiance seen looking along `d` into the environment, and the
    /// solid-angle pdf that [`Lights::sample`] picks `d` (black and 0 without one).
    #[inline]
    pub fn environment_le(&self, d: Vec3) -> (Vec3, f32) {
        match &self.environment {
            Some((env, p)) => (env.le(d), p * env.pdf(d)),
            None => (Vec3::ZERO, 0.0),
        }
    }

    /// Probability of choosing among the area lights (1 without an environment).
    #[inline]
    fn area_share(&self) -> f32 {
        self.environment.as_ref().map_or(1.0, |(_, p)| 1.0 - p)
    }

    /// Bytes held: the lights and their selection tables.
    pub fn bytes(&self) -> usize {
        use std::mem::size_of_val;
        size_of_val(self.lights.as_slice())
            + size_of_val(self.pmf.as_slice())
            + size_of_val(self.cdf.as_slice())
            + self.environment.as_ref().map_or(0, |(e, _)| e.bytes())
    }

    /// The centre, radius and radiance of the scene's one light if it is a
    /// sphere and there is no environment (what the diffuse kernel samples
    /// eight lanes at a time; `sample` picks it with probability 1 then).
    pub fn lone_sphere(&self, accel: &Accel) -> Option<(Vec3, f32, Vec3)> {
        match (self.lights.as_slice(), &self.environment) {
            ([l], None) => match accel.prims()[l.prim as usize] {
                Prim::Sphere { center, radius } => Some((center, radius, l.le)),
                _ => None,
            },
            _ => None,
        }
    }

    /// True if the scene has no lights and no environment.
    pub fn is_empty(&self) -> bool {
        self.lights.is_empty() && self.environment.is_none()
    }

    /// Picks a light with `u`, returning it, its probability and `u` rescaled to `[0, 1)`.
    #[inline]
    fn pick(&self, u: f32) -> (usize, f32, f32) {
        if self.lights.len() == 1 {
            // The common case: no search, and `u` is already uniform.
            return (0, 1.0, u);
        }
        let i = self
            .cdf
            .partition_point(|&c| c <= u)
            .min(self.lights.len() - 1);
        let lo = if i == 0 { 0.0 } else { self.cdf[i - 1] };
        let p = self.pmf[i];
        let ur = if p > 0.0 {
            ((u - lo) / p).clamp(0.0, 0.999_999_94)
        } else {
            0.0
        };
        (i, p, ur)
    }

    /// Samples a light point as seen from `p`.
    pub fn sample(&self, accel: &Accel, p: Vec3, u: [f32; 3]) -> Option<Sampled> {
        let mut u2 = u[2];
        let mut share = 1.0;
        if let Some((env, p_env)) = &self.environment {
            if u2 < *p_env || self.lights.is_empty() {
                let (wi, le, pdf) = env.sample(u[0], u[1])?;
                return Some(Sampled {
                    p: p + wi * f32::MAX.sqrt(),
                    wi,
                    dist: f32::INFINITY,
                    le,
                    pdf: p_env * pdf,
                    light_prim: ENVIRONMENT,
                    front: true,
                });
            }
            share = 1.0 - p_env;
            u2 = ((u2 - p_env) / share).clamp(0.0, 0.999_999_94);
        }
        if self.lights.is_empty() {
            return None;
        }
        let (i, sel, u3) = self.pick(u2);
        let sel = sel * share;
        let light = &self.lights[i];
        let prim = &accel.prims()[light.prim as usize];
        if let Prim::Sphere { center, radius } = *prim {
            let to_c = center - p;
            let dist2 = to_c.length_squared();
            if dist2 > radius * radius * 1.0001 {
                let dc = dist2.sqrt();
                let w = to_c / dc;
                let (cos_t, sin_t, phi) = sphere::sample_cone(radius, dist2, u[0], u[1]);
                let (a, b) = w.any_orthonormal_pair();
                let (sin, cos) = snell_plugin::sampling::sin_cos(phi);
                let dir = (a * (sin_t * cos) + b * (sin_t * sin) + w * cos_t).normalize();
                // Distance to the near side of the sphere along `dir`.
                let ds = dc * cos_t - (radius * radius - dist2 * sin_t * sin_t).max(0.0).sqrt();
                return Some(Sampled {
                    p: p + dir * ds,
                    wi: dir,
                    dist: ds,
                    le: light.le,
                    pdf: sel * sphere::cone_pdf(radius, dist2),
                    light_prim: light.prim,
                    front: true,
                });
            }
        }
        let (point, area) = match shown_faces(prim, p) {
            Some((min, max, faces)) => (
                cuboid::sample_faces(min, max, faces, [u[0], u[1], u3]),
                cuboid::faces_area(min, max, faces),
            ),
            None => (
                prim.sample_area([u[0], u[1], u3], &accel.cylinders),
                light.area,
            ),
        };
        let d = point.p - p;
        let dist2 = d.length_squared();
        let dist = dist2.sqrt();
        let cos_l = point.n.dot(d).abs() / dist;
        if !(cos_l > 0.0) || !(dist2 > 0.0) {
            return None;
        }
        // The back of a one-sided emitter sends nothing.
        if !light.two_sided && point.n.dot(d) > 0.0 {
            return None;
        }
        Some(Sampled {
            p: point.p,
            wi: d / dist,
            dist,
            le: light.le,
            pdf: sel * dist2 / (area * cos_l),
            light_prim: light.prim,
            front: false,
        })
    }

    /// Solid-angle pdf that [`Lights::sample`] from `p` picks point `q` (normal `nq`) on `light`.
    pub fn pdf(&self, accel: &Accel, light: u32, p: Vec3, q: Vec3, nq: Vec3) -> f32 {
        let Some(l) = self.lights.get(light as usize) else {
            return 0.0;
        };
        let sel = self.pmf[light as usize] * self.area_share();
        if let Prim::Sphere { center, radius } = accel.prims()[l.prim as usize] {
            let dist2 = (center - p).length_squared();
            if dist2 > radius * radius * 1.0001 {
                return sel * sphere::cone_pdf(radius, dist2);
            }
        }
        let area = match shown_faces(&accel.prims()[l.prim as usize], p) {
            // A face turned away, which `sample` never picks from `p`.
            Some((_, _, faces)) if faces & (1 << cuboid::face_of_normal(nq)) == 0 => return 0.0,
            Some((min, max, faces)) => cuboid::faces_area(min, max, faces),
            None => l.area,
        };
        let d = q - p;
        let dist2 = d.length_squared();
        let cos_l = nq.dot(d).abs() / dist2.sqrt();
        if !(cos_l > 0.0) {
            return 0.0;
        }
        sel * dist2 / (area * cos_l)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::accel::Quality;

    /// A box light seen from outside (from beyond one, two and three of
    /// its face planes): every sample lands on a face turned towards the
    /// point, `pdf` gives each sample's own pdf, and the mean of 1/pdf is
    /// the solid angle the box subtends (counted independently, by
    /// uniform directions that hit it), so no sample is wasted and the
    /// estimator is unbiased.
    #[test]
    fn box_light_samples_only_the_faces_it_shows() {
        let (min, max) = (Vec3::new(-0.5, 1.0, -0.3), Vec3::new(0.5, 1.2, 0.3));
        let accel = Accel::build(vec![Prim::Cuboid { min, max }], vec![], Quality::High);
        let lights = Lights::new(vec![Light {
            prim: 0,
            le: Vec3::ONE,
            two_sided: false,
            area: cuboid::faces_area(min, max, cuboid::ALL_FACES),
        }]);
        let mut rng = snell_plugin::Sampler::for_pixel(5, 0, 0);
        for p in [
            Vec3::new(0.1, 0.0, 0.05),
            Vec3::new(1.5, 0.2, 0.1),
            Vec3::new(-1.2, 2.0, 1.4),
        ] {
            let faces = cuboid::faces_towards(min, max, p);
            let n = 40_000;
            let mut inv_pdf = 0.0f64;
            for _ in 0..n {
                let u = [rng.next_f32(), rng.next_f32(), rng.next_f32()];
                let s = lights
                    .sample(&accel, p, u)
                    .expect("a face turned towards p");
                let q = s.p;
                let nq = cuboid::normal(min, max, q);
                assert!(faces & (1 << cuboid::face_of_normal(nq)) != 0);
                assert!(nq.dot(p - q) > 0.0, "{q} faces away from {p}");
                let pdf = lights.pdf(&accel, 0, p, q, nq);
                assert!((pdf - s.pdf).abs() <= 1e-4 * s.pdf, "{pdf} vs {}", s.pdf);
                inv_pdf += 1.0 / s.pdf as f64;
            }
            // A point on a face turned away has pdf 0: no ray from `p`
            // reaches it first, and `sample` never picks it.
            for f in (0..6).filter(|f| faces & (1 << f) == 0) {
                let mut nq = Vec3::ZERO;
                nq[f / 2] = if f % 2 == 1 { 1.0 } else { -1.0 };
                let q = (min + max) * 0.5 + nq * (max - min) * 0.5;
                assert_eq!(lights.pdf(&accel, 0, p, q, nq), 0.0, "face {f} from {p}");
            }
            let omega = inv_pdf / n as f64;
            let mut seen = 0u32;
            let m = 400_000;
            for _ in 0..m {
                let d = sphere::uniform_direction(rng.next_f32(), rng.next_f32());
                if cuboid::intersect(min, max, p, d.recip(), f32::INFINITY).is_some() {
                    seen += 1;
                }
            }
            let expected = 4.0 * std::f64::consts::PI * seen as f64 / m as f64;
            let se = 4.0
                * std::f64::consts::PI
                * (expected / (4.0 * std::f64::consts::PI) / m as f64).sqrt();
            assert!(
                (omega - expected).abs() < 4.0 * se + 0.01 * expected,
                "from {p}: mean 1/pdf {omega}, solid angle {expected} ± {se}"
            );
        }
    }
}

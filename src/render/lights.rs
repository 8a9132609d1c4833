//! Area lights: every emitting primitive, chosen by what the shading point
//! may receive from it (a [`LightTree`] over their bounds, power and
//! emission cones; a lone light is always chosen), sampled by area — except
//! spheres seen from outside, which are sampled uniformly over the cone
//! they subtend (no samples wasted on the far side), and boxes seen from
//! outside, sampled by area over the faces turned towards the shading
//! point (at most three of six: the others lie behind them).
//! An environment, if any, is one more light, chosen by the power it sends
//! into the scene's bounding sphere.

use super::environment::Environment;
use super::light_tree::{LightBounds, LightTree};
use crate::accel::Accel;
use crate::geometry::{Prim, cuboid, sphere};
use glam::Vec3;
use rayon::prelude::*;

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

/// All lights, and how a shading point chooses among them.
#[derive(Clone, Debug, Default)]
pub struct Lights {
    /// the lights (private: the tree is built over them)
    lights: Vec<Light>,
    /// the choice among two or more lights
    tree: LightTree,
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

/// A light's bounds for the tree: its primitive's box and power, and the
/// cone of its normals (a flat triangle's one normal; every direction for
/// the closed shapes).
fn bounds_of(l: &Light, prim: &Prim, accel: &Accel) -> LightBounds {
    let (min, max) = prim.bounds(&accel.cylinders);
    let (w, cos_o) = match prim {
        Prim::Triangle(v) => ((v[1] - v[0]).cross(v[2] - v[0]).normalize_or(Vec3::Z), 1.0),
        _ => (Vec3::Z, -1.0),
    };
    LightBounds {
        min,
        max,
        phi: luminance(l.le).max(0.0) * l.area,
        w,
        cos_o,
        cos_e: 0.0,
        two_sided: l.two_sided,
    }
}

impl Lights {
    /// The lights of the primitives of `accel`, chosen by a light tree
    /// when there are two or more.
    pub fn new(lights: Vec<Light>, accel: &Accel) -> Lights {
        let tree = if lights.len() > 1 {
            let bounds: Vec<LightBounds> = lights
                .par_iter()
                .map(|l| bounds_of(l, &accel.prims()[l.prim as usize], accel))
                .collect();
            LightTree::new(&bounds)
        } else {
            LightTree::default()
        };
        Lights {
            lights,
            tree,
            environment: None,
        }
    }

    /// The lights, in the order the tree's leaves name them.
    pub fn lights(&self) -> &[Light] {
        &self.lights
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
            + self.tree.bytes()
            + self.environment.as_ref().map_or(0, |(e, _)| e.bytes())
    }

    /// The centre, radius and radiance of the scene's one light if it is a
    /// sphere and there is no environment (what the path kernel samples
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

    /// Picks a light for the point `p` with normal `n` with `u`, returning
    /// it, its probability and `u` rescaled to `[0, 1)`.
    #[inline]
    fn pick(&self, p: Vec3, n: Vec3, u: f32) -> Option<(usize, f32, f32)> {
        if self.lights.len() == 1 {
            // The common case: no choice, and `u` is already uniform.
            return Some((0, 1.0, u));
        }
        self.tree.sample(p, n, u)
    }

    /// The probability that [`Lights::pick`] picks `light` for `p`, `n`.
    #[inline]
    fn pick_pmf(&self, light: usize, p: Vec3, n: Vec3) -> f32 {
        if self.lights.len() == 1 {
            return 1.0;
        }
        self.tree.pmf(light, p, n)
    }

    /// Samples a light point as seen from `p`, a point with (shading)
    /// normal `n` (0 where there is none).
    pub fn sample(&self, accel: &Accel, p: Vec3, n: Vec3, u: [f32; 3]) -> Option<Sampled> {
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
        let (i, sel, u3) = self.pick(p, n, u2)?;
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

    /// Solid-angle pdf that [`Lights::sample`] from `p` (normal `n`) picks
    /// point `q` (normal `nq`) on `light`.
    pub fn pdf(&self, accel: &Accel, light: u32, p: Vec3, n: Vec3, q: Vec3, nq: Vec3) -> f32 {
        let Some(l) = self.lights.get(light as usize) else {
            return 0.0;
        };
        let sel = self.pick_pmf(light as usize, p, n) * self.area_share();
        if !(sel > 0.0) {
            return 0.0;
        }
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
        let lights = Lights::new(
            vec![Light {
                prim: 0,
                le: Vec3::ONE,
                two_sided: false,
                area: cuboid::faces_area(min, max, cuboid::ALL_FACES),
            }],
            &accel,
        );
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
                    .sample(&accel, p, Vec3::ZERO, u)
                    .expect("a face turned towards p");
                let q = s.p;
                let nq = cuboid::normal(min, max, q);
                assert!(faces & (1 << cuboid::face_of_normal(nq)) != 0);
                assert!(nq.dot(p - q) > 0.0, "{q} faces away from {p}");
                let pdf = lights.pdf(&accel, 0, p, Vec3::ZERO, q, nq);
                assert!((pdf - s.pdf).abs() <= 1e-4 * s.pdf, "{pdf} vs {}", s.pdf);
                inv_pdf += 1.0 / s.pdf as f64;
            }
            // A point on a face turned away has pdf 0: no ray from `p`
            // reaches it first, and `sample` never picks it.
            for f in (0..6).filter(|f| faces & (1 << f) == 0) {
                let mut nq = Vec3::ZERO;
                nq[f / 2] = if f % 2 == 1 { 1.0 } else { -1.0 };
                let q = (min + max) * 0.5 + nq * (max - min) * 0.5;
                assert_eq!(
                    lights.pdf(&accel, 0, p, Vec3::ZERO, q, nq),
                    0.0,
                    "face {f} from {p}"
                );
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

    /// Several lights of every kind (spheres, a box, one-sided triangles
    /// facing towards and away from the point, a two-sided one), chosen by
    /// the tree: light sampling's estimate of the light arriving at a point,
    /// weighted by the cosine at its normal, equals a count by uniform
    /// directions (each light on its own, occlusion left out on both
    /// sides), and `pdf` gives each sample's own pdf. A light the tree left
    /// out where it can light the point, or a selection probability that
    /// `pdf` did not retrace, would fail it.
    #[test]
    fn many_lights_estimate_what_arrives() {
        use crate::geometry::triangle::RayPre;
        let tri = |a: Vec3, b: Vec3, c: Vec3| Prim::Triangle([a, b, c]);
        let prims = vec![
            Prim::Sphere {
                center: Vec3::new(0.0, 1.5, 0.0),
                radius: 0.3,
            },
            Prim::Sphere {
                center: Vec3::new(3.0, 0.5, -1.0),
                radius: 0.6,
            },
            Prim::Cuboid {
                min: Vec3::new(-1.5, 0.2, -0.5),
                max: Vec3::new(-1.0, 0.9, 0.4),
            },
            // Faces the point (its normal points to +z, the point is in front).
            tri(
                Vec3::new(-0.5, 0.0, -1.0),
                Vec3::new(0.5, 0.0, -1.0),
                Vec3::new(0.0, 1.0, -1.0),
            ),
            // Faces away from the point: it sends it nothing.
            tri(
                Vec3::new(-0.5, 0.0, 1.2),
                Vec3::new(0.5, 0.0, 1.2),
                Vec3::new(0.0, 1.0, 1.2),
            ),
            // Two-sided, seen from its back.
            tri(
                Vec3::new(1.0, 0.0, 0.8),
                Vec3::new(1.0, 1.0, 0.8),
                Vec3::new(1.8, 0.0, 0.8),
            ),
        ];
        let accel = Accel::build(prims, vec![], Quality::High);
        let le_of = |prim: &Prim| match prim {
            Prim::Sphere { radius, .. } => Vec3::splat(2.0 / radius),
            Prim::Cuboid { .. } => Vec3::new(1.0, 3.0, 0.5),
            Prim::Triangle(v) => Vec3::splat(1.0 + v[0].z.abs()),
            Prim::Cylinder(_) => unreachable!(),
        };
        let two_sided_of = |prim: &Prim| matches!(prim, Prim::Triangle(v) if v[0].x == 1.0);
        let list: Vec<Light> = accel
            .prims()
            .iter()
            .enumerate()
            .map(|(i, prim)| Light {
                prim: i as u32,
                le: le_of(prim),
                two_sided: two_sided_of(prim),
                area: prim.area(&accel.cylinders),
            })
            .collect();
        let lights = Lights::new(list.clone(), &accel);
        let p = Vec3::new(0.1, 0.4, 0.1);
        let n = Vec3::new(0.2, 1.0, 0.3).normalize();
        let mut rng = snell_plugin::Sampler::for_pixel(9, 0, 0);
        let m = 400_000;
        let (mut sum, mut sum2) = (0.0f64, 0.0f64);
        for _ in 0..m {
            let u = [rng.next_f32(), rng.next_f32(), rng.next_f32()];
            let Some(s) = lights.sample(&accel, p, n, u) else {
                continue;
            };
            let i = list.iter().position(|l| l.prim == s.light_prim).unwrap();
            let q = s.p;
            let nq = accel.prims()[i].normal(q, &accel.cylinders);
            let pdf = lights.pdf(&accel, i as u32, p, n, q, nq);
            assert!(
                (pdf - s.pdf).abs() <= 1e-3 * s.pdf,
                "light {i}: {pdf} vs {}",
                s.pdf
            );
            let f = (luminance(s.le) * s.wi.dot(n).abs() / s.pdf) as f64;
            sum += f;
            sum2 += f * f;
        }
        let estimate = sum / m as f64;
        let se_light = ((sum2 / m as f64 - estimate * estimate) / m as f64).sqrt();
        // The same by uniform directions, each light counted where the
        // direction meets its emitting side.
        let k = 2_000_000;
        let (mut sum, mut sum2) = (0.0f64, 0.0f64);
        for _ in 0..k {
            let d = sphere::uniform_direction(rng.next_f32(), rng.next_f32());
            let pre = RayPre::new(p, d);
            let mut f = 0.0f64;
            for (prim, l) in accel.prims().iter().zip(&list) {
                if prim
                    .intersect(&pre, f32::INFINITY, &accel.cylinders)
                    .is_none()
                {
                    continue;
                }
                if let Prim::Triangle(v) = prim {
                    let nl = (v[1] - v[0]).cross(v[2] - v[0]);
                    if !l.two_sided && nl.dot(d) > 0.0 {
                        continue;
                    }
                }
                f += (luminance(l.le) * d.dot(n).abs()) as f64 * 4.0 * std::f64::consts::PI;
            }
            sum += f;
            sum2 += f * f;
        }
        let expected = sum / k as f64;
        let se_dir = ((sum2 / k as f64 - expected * expected) / k as f64).sqrt();
        let se = (se_light * se_light + se_dir * se_dir).sqrt();
        assert!(
            (estimate - expected).abs() < 4.0 * se,
            "light sampling {estimate} ± {se_light}, directions {expected} ± {se_dir}"
        );
        // The light turned away is never chosen.
        let away = accel
            .prims()
            .iter()
            .position(|prim| matches!(prim, Prim::Triangle(v) if v[0].z == 1.2))
            .unwrap();
        assert_eq!(lights.tree.pmf(away, p, n), 0.0);
    }
}

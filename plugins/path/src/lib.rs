//! Integrator plugin `path`: unidirectional path tracing with explicit light
//! connection and BRDF sampling combined by multiple importance sampling
//! (Veach 1995), and Russian roulette.
//!
//! Options (`[render.params]`):
//! - `mis = "power" | "balance" | "half"` (default `"power"`). `"half"` is
//!   the seed's "no MIS adjust": both strategies weighted 1/2 where both apply.
//! - `rr = 0.8`: probability of continuing a path once Russian roulette is active.
//! - `rr_depth = 2`: number of bounces before Russian roulette starts.
//! - `rr_in_mis = false`: multiply the BRDF pdf by the continuation probability
//!   inside the MIS weights, as the seed does.
//! - `max_depth = 0`: longest path in segments from the camera; 0 is unbounded
//!   (Russian roulette alone ends paths and the estimator stays unbiased).
//!
//! Beer's law: after a BRDF sample transmits into an object, every segment
//! until the path leaves it is attenuated by `attenuation^t` per channel
//! (`exp(t ln Kt)` for the seed's materials), computed with `powf`, so a zero
//! channel gives 0 and `t = 0` gives 1, never NaN. Paths that never transmit
//! only test an empty `Option` per hit.

// Negated comparisons (`!(x > 0.0)`) are deliberate: they also reject NaN.
#![allow(clippy::neg_cmp_op_on_partial_ord)]

use snell_plugin::{Host, Integrator, Lobes, Params, Ray, Rgb, Sampler, export_integrator};

/// How the two strategies' contributions are weighted.
#[derive(Clone, Copy, Debug, PartialEq)]
enum Mis {
    Power,
    Balance,
    Half,
}

impl Mis {
    /// Weight of a sample drawn with pdf `p` when the other strategy has pdf `q`.
    #[inline]
    fn weight(self, p: f32, q: f32) -> f32 {
        if q <= 0.0 || !q.is_finite() && p.is_infinite() {
            return 1.0;
        }
        if p.is_infinite() {
            return 1.0;
        }
        match self {
            Mis::Power => {
                let (p2, q2) = (p * p, q * q);
                if p2.is_infinite() || q2.is_infinite() {
                    // Ratios survive where squares overflow.
                    let r = q / p;
                    1.0 / (1.0 + r * r)
                } else {
                    p2 / (p2 + q2)
                }
            }
            Mis::Balance => p / (p + q),
            Mis::Half => 0.5,
        }
    }
}

/// Transmittance `a^t` per channel over a distance `t` inside a medium.
#[inline]
fn beer(a: Rgb, t: f32) -> Rgb {
    Rgb::new(a.r.powf(t), a.g.powf(t), a.b.powf(t))
}

/// The `path` integrator.
pub struct Path {
    mis: Mis,
    rr: f32,
    rr_depth: u32,
    rr_in_mis: bool,
    max_depth: u32,
}

impl Integrator for Path {
    const NAME: &'static str = "path";
    const DESCRIPTION: &'static str =
        "path tracing: light sampling + BRDF sampling with MIS, Russian roulette";
    const OPTIONS: &'static [&'static str] = &["mis", "rr", "rr_depth", "rr_in_mis", "max_depth"];

    fn create(options: &mut Params) -> Result<Self, String> {
        let mis = match options.string("mis")?.unwrap_or("power") {
            "power" => Mis::Power,
            "balance" => Mis::Balance,
            "half" => Mis::Half,
            other => {
                return Err(format!(
                    "option `mis` must be \"power\", \"balance\" or \"half\", got \"{other}\""
                ));
            }
        };
        let rr = options.number("rr")?.unwrap_or(0.8);
        if !(rr > 0.0 && rr <= 1.0) {
            return Err(format!("option `rr` must be in (0, 1], got {rr}"));
        }
        let whole = |v: Option<f64>, key: &str, default: u32| -> Result<u32, String> {
            match v {
                None => Ok(default),
                Some(x) if x >= 0.0 && x.fract() == 0.0 && x <= u32::MAX as f64 => Ok(x as u32),
                Some(x) => Err(format!(
                    "option `{key}` must be a whole number >= 0, got {x}"
                )),
            }
        };
        Ok(Path {
            mis,
            rr: rr as f32,
            rr_depth: whole(options.number("rr_depth")?, "rr_depth", 2)?,
            rr_in_mis: options.bool("rr_in_mis")?.unwrap_or(false),
            max_depth: whole(options.number("max_depth")?, "max_depth", 0)?,
        })
    }

    fn li(&self, host: &Host, camera_ray: Ray, s: &mut Sampler) -> Rgb {
        let mut l = Rgb::BLACK;
        let mut beta = Rgb::WHITE;
        let mut ray = camera_ray;
        // The previous vertex, the pdf its BRDF sampled `ray` with, and
        // whether that was a delta lobe (no light sampling competes then).
        let mut prev: Option<(snell_plugin::Hit, f32, bool)> = None;
        let within = |segments: u32| self.max_depth == 0 || segments <= self.max_depth;
        let mut depth = 1u32; // segments from the camera to the current vertex
        // Attenuation per unit distance of the object the path is inside.
        let mut medium: Option<Rgb> = None;
        while let Some(hit) = host.trace(&ray) {
            let hit = hit.facing(-ray.d);
            if let Some(a) = medium {
                beta *= beer(a, hit.c.t);
            }
            if hit.is_light() {
                let le = hit.le();
                let w = match prev {
                    None => 1.0,
                    Some((_, _, true)) => 1.0,
                    Some((ref from, pdf, false)) => {
                        self.mis.weight(pdf, host.light_pdf(from, &hit, ray.d))
                    }
                };
                l += beta * le * w;
            }
            let Some(bsdf) = hit.bsdf() else { break };
            let wo = hit.to_local(-ray.d);
            let rr_active = depth >= self.rr_depth && self.rr < 1.0;
            let q_rr = if rr_active && self.rr_in_mis {
                self.rr
            } else {
                1.0
            };

            // Explicit light connection.
            if bsdf.lobes().has_non_delta()
                && within(depth + 1)
                && let Some(ls) = host.sample_light(&hit, s.next_u3())
            {
                let wi = hit.to_local(ls.wi);
                let f = bsdf.eval(wo, wi);
                if !f.is_black() && !host.occluded(hit.spawn_origin(ls.wi), ls.wi, ls.tmax) {
                    let w = self.mis.weight(ls.pdf, bsdf.pdf(wo, wi) * q_rr);
                    let tr = medium.map_or(Rgb::WHITE, |a| beer(a, ls.tmax));
                    l += beta * tr * f * ls.le * (wi.z.abs() * w / ls.pdf);
                }
            }

            // Continue the path by sampling the BRDF.
            if !within(depth + 1) {
                break;
            }
            let Some(bs) = bsdf.sample(wo, s.next_u3()) else {
                break;
            };
            if !(bs.pdf > 0.0) || bs.weight.is_black() {
                break;
            }
            beta *= bs.weight;
            if rr_active {
                if s.next_f32() >= self.rr {
                    break;
                }
                beta = beta / self.rr;
            }
            let wi = hit.to_world(bs.wi);
            if bs.lobe.has(Lobes::TRANSMISSION) {
                medium = (wi.dot(hit.c.ng) < 0.0).then(|| hit.attenuation());
            }
            prev = Some((hit, bs.pdf * q_rr, bs.lobe.has(Lobes::SPECULAR)));
            ray = hit.spawn_ray(wi);
            depth += 1;
        }
        l
    }
}

export_integrator!(Path);

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn beer_has_no_nan_at_the_edges() {
        let a = Rgb::new(0.0, 0.5, 1.0);
        assert_eq!(beer(a, 0.0), Rgb::WHITE);
        assert_eq!(beer(a, 2.0), Rgb::new(0.0, 0.25, 1.0));
        assert!(beer(a, f32::INFINITY).is_finite());
    }

    #[test]
    fn mis_weights_sum_to_one_and_survive_extremes() {
        for mis in [Mis::Power, Mis::Balance, Mis::Half] {
            for (p, q) in [
                (1.0, 2.0),
                (0.3, 0.3),
                (1e-30, 5.0),
                (1e30, 1e25),
                (4.0, 1e-38),
            ] {
                let s = mis.weight(p, q) + mis.weight(q, p);
                assert!((s - 1.0).abs() < 1e-5, "{mis:?} {p} {q} {s}");
            }
            assert_eq!(mis.weight(1.0, 0.0), 1.0);
            assert_eq!(mis.weight(f32::INFINITY, 3.0), 1.0);
            assert!(mis.weight(2.0, 3.0).is_finite());
        }
    }
}

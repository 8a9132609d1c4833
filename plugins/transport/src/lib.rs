//! The unidirectional path-tracing estimator behind the `path`, `bsdf` and
//! `direct` integrator plugins: one loop, three strategy choices, so the
//! three differ only in which samples they take and how they weight them.
//!
//! Each plugin is a `cdylib` exporting one entry symbol; they share this
//! code as an ordinary library, compiled into each.
//!
//! Beer's law: after a BRDF sample transmits into an object, every segment
//! until the path leaves it is attenuated by `attenuation^t` per channel
//! (`exp(t ln Kt)` for the seed's materials), computed with `powf`, so a zero
//! channel gives 0 and `t = 0` gives 1, never NaN. Paths that never transmit
//! only test an empty `Option` per hit. A shadow ray is attenuated by the
//! medium it travels through, which is the path's own unless it crosses
//! the surface (see [`shadow_medium`]).
//!
//! A path that escapes the scene sees the environment, if the host has one
//! (ABI v1.3), MIS-weighted against the light sample that could have chosen
//! the same direction.

// Negated comparisons (`!(x > 0.0)`) are deliberate: they also reject NaN.
#![allow(clippy::neg_cmp_op_on_partial_ord)]

use snell_plugin::abi::HitC;
use snell_plugin::integrator::li_n_from_first_hits;
use snell_plugin::{Hit, Host, Lobes, Params, Ray, Rgb, Sampler};

/// How the two strategies' contributions are weighted.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Mis {
    /// Veach's power heuristic (β = 2)
    Power,
    /// Veach's balance heuristic
    Balance,
    /// the seed's "no MIS adjust": each strategy weighted 1/2 where both apply
    Half,
}

impl Mis {
    /// Weight of a sample drawn with pdf `p` when the other strategy has pdf `q`.
    #[inline]
    pub fn weight(self, p: f32, q: f32) -> f32 {
        if q <= 0.0 || p.is_infinite() {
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

/// Which samples reach a light.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Strategy {
    /// explicit light connection and BRDF sampling, combined by MIS
    Mis(Mis),
    /// explicit light connection only; BRDF-sampled paths count emission
    /// only where no light sample could compete (camera rays, delta lobes)
    Light,
    /// BRDF sampling only: every path counts the emission it hits
    Bsdf,
}

impl Strategy {
    /// Parses the `mis` option: a heuristic, or `"light"`/`"bsdf"` for one strategy alone.
    pub fn parse(s: &str) -> Result<Strategy, String> {
        Ok(match s {
            "power" => Strategy::Mis(Mis::Power),
            "balance" => Strategy::Mis(Mis::Balance),
            "half" => Strategy::Mis(Mis::Half),
            "light" => Strategy::Light,
            "bsdf" => Strategy::Bsdf,
            other => {
                return Err(format!(
                    "option `mis` must be \"power\", \"balance\", \"half\", \"light\" or \"bsdf\", got \"{other}\""
                ));
            }
        })
    }
    /// Weight of a light sample with pdf `p_light` against the BRDF's `p_bsdf`.
    #[inline]
    pub fn light_weight(self, p_light: f32, p_bsdf: f32) -> f32 {
        match self {
            Strategy::Mis(m) => m.weight(p_light, p_bsdf),
            Strategy::Light => 1.0,
            Strategy::Bsdf => 0.0,
        }
    }
    /// Weight of emission found by a BRDF sample with pdf `p_bsdf` against `p_light`.
    #[inline]
    pub fn bsdf_weight(self, p_bsdf: f32, p_light: f32) -> f32 {
        match self {
            Strategy::Mis(m) => m.weight(p_bsdf, p_light),
            Strategy::Light => 0.0,
            Strategy::Bsdf => 1.0,
        }
    }
}

/// Whether a direction leaves by the side of the face that the shading
/// frame says it does (`wi` local, `wi_world` the same in world space). With
/// shading normals the two can disagree: a reflection about the shading
/// normal may point into the geometry, and continuing it would enter a
/// closed opaque mesh, where the path bounces unseen (and, with Russian
/// roulette's 1/q, grows) until it leaks out as a firefly. Such directions
/// carry nothing, as in Veach's thesis (§5.3) and pbrt: the reflection or
/// transmission is decided by the geometric normal. (`facing` already put wo
/// on the same side in both.)
#[inline]
pub fn agrees_with_face(hit: &Hit, wi: snell_plugin::V3, wi_world: snell_plugin::V3) -> bool {
    (wi.z > 0.0) == (wi_world.dot(hit.c.ng) > 0.0)
}

/// The medium a shadow ray from `hit` along `wi` travels through, given
/// the medium `arrived` on the side of `wo` the path came from: the same
/// one if `wi` leaves by that side; across the surface, the object's inside
/// if `wi` enters it, air if it leaves it (media are not nested).
#[inline]
pub fn shadow_medium(
    hit: &Hit,
    arrived: Option<Rgb>,
    wo: snell_plugin::V3,
    wi: snell_plugin::V3,
) -> Option<Rgb> {
    let (o, i) = (wo.dot(hit.c.ng), wi.dot(hit.c.ng));
    if (o > 0.0) == (i > 0.0) {
        arrived
    } else if i < 0.0 {
        Some(hit.attenuation())
    } else {
        None
    }
}

/// Transmittance `a^t` per channel over a distance `t` inside a medium.
#[inline]
pub fn beer(a: Rgb, t: f32) -> Rgb {
    Rgb::new(a.r.powf(t), a.g.powf(t), a.b.powf(t))
}

/// A whole-number option (`None` → `default`).
pub fn whole(v: Option<f64>, key: &str, default: u32) -> Result<u32, String> {
    match v {
        None => Ok(default),
        Some(x) if x >= 0.0 && x.fract() == 0.0 && x <= u32::MAX as f64 => Ok(x as u32),
        Some(x) => Err(format!(
            "option `{key}` must be a whole number >= 0, got {x}"
        )),
    }
}

/// When a path may stop early (Russian roulette, after `rr_depth` bounces).
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Roulette {
    /// continue with this fixed probability (the seed's 0.8; 1: never stop)
    Fixed(f32),
    /// continue with probability min(0.95, `rr_scale` · max(β) η²), β
    /// before this vertex's BRDF weight: paths that carry little are
    /// ended, bright ones kept (`rr_scale` 1 is Mitsuba 3's factor, which
    /// it applies to β after the weight; η² undoes the radiance scaling of
    /// refraction so glass does not end paths)
    Throughput,
}

/// The estimator's settings.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct PathTracer {
    /// which samples reach a light, and their weights
    pub strategy: Strategy,
    /// Russian roulette once `rr_depth` bounces are done
    pub rr: Roulette,
    /// bounces before Russian roulette starts
    pub rr_depth: u32,
    /// the throughput rule's factor on max(β) η² (2 by default: 1.10–1.32×
    /// the efficiency of Mitsuba's 1 on four of five measured scenes)
    pub rr_scale: f32,
    /// the seed's variant: the continuation probability enters the MIS pdfs
    pub rr_in_mis: bool,
    /// longest path in segments from the camera; 0 is unbounded
    pub max_depth: u32,
}

/// The options the `path` plugin reads (its `[render.params]` keys).
pub const PATH_OPTIONS: &[&str] = &[
    "mis",
    "rr",
    "rr_depth",
    "rr_scale",
    "rr_in_mis",
    "max_depth",
];

impl PathTracer {
    /// The `path` plugin's estimator for `options`: power-heuristic MIS and
    /// the shipped defaults, overridden by the options it names. The host's
    /// path kernel reads a pipeline's options with this same function,
    /// so the two cannot disagree on what an option means.
    pub fn path(options: &mut Params) -> Result<PathTracer, String> {
        PathTracer::new(Strategy::Mis(Mis::Power)).read(options, PATH_OPTIONS)
    }

    /// The shipped defaults for `strategy`: throughput Russian roulette
    /// (`rr_scale` 2) from the second bounce, the continuation probability outside the MIS
    /// pdfs, unbounded paths.
    pub fn new(strategy: Strategy) -> PathTracer {
        PathTracer {
            strategy,
            rr: Roulette::Throughput,
            rr_depth: 2,
            rr_scale: 2.0,
            rr_in_mis: false,
            max_depth: 0,
        }
    }

    /// Reads the options named in `keys` from `options` over `self`'s defaults.
    pub fn read(mut self, options: &mut Params, keys: &[&str]) -> Result<Self, String> {
        if keys.contains(&"mis")
            && let Some(s) = options.string("mis")?
        {
            self.strategy = Strategy::parse(s)?;
        }
        if keys.contains(&"rr") {
            if options.is_string("rr") {
                match options.string("rr")? {
                    Some("throughput") => self.rr = Roulette::Throughput,
                    other => {
                        return Err(format!(
                            "option `rr` must be a probability in (0, 1] or \"throughput\", got {other:?}"
                        ));
                    }
                }
            } else if let Some(rr) = options.number("rr")? {
                if !(rr > 0.0 && rr <= 1.0) {
                    return Err(format!("option `rr` must be in (0, 1], got {rr}"));
                }
                self.rr = Roulette::Fixed(rr as f32);
            }
        }
        if keys.contains(&"rr_depth") {
            self.rr_depth = whole(options.number("rr_depth")?, "rr_depth", self.rr_depth)?;
        }
        if keys.contains(&"rr_scale")
            && let Some(x) = options.number("rr_scale")?
        {
            // Checked as the f32 it is used as: 1e-50 would be 0 and end
            // every path at `rr_depth`.
            let k = x as f32;
            if !(k > 0.0 && k.is_finite()) {
                return Err(format!("option `rr_scale` must be a number > 0, got {x}"));
            }
            self.rr_scale = k;
        }
        if keys.contains(&"rr_in_mis") {
            self.rr_in_mis = options.bool("rr_in_mis")?.unwrap_or(self.rr_in_mis);
        }
        if keys.contains(&"max_depth") {
            self.max_depth = whole(options.number("max_depth")?, "max_depth", self.max_depth)?;
        }
        Ok(self)
    }

    /// Weight of emission (a light or the environment) found by the BRDF
    /// sample that left `prev` (its vertex, pdf, and whether the lobe was a
    /// delta), against `q(vertex)`, the pdf a light sample from that vertex
    /// would have had for the same point. Camera rays and delta lobes have
    /// no competing strategy: weight 1.
    #[inline]
    fn found_weight(&self, prev: &Option<(Hit, f32, bool)>, q: impl FnOnce(&Hit) -> f32) -> f32 {
        match prev {
            None | Some((_, _, true)) => 1.0,
            Some((from, pdf, false)) => {
                let q = if self.strategy != Strategy::Bsdf {
                    q(from)
                } else {
                    0.0
                };
                self.strategy.bsdf_weight(*pdf, q)
            }
        }
    }

    /// The probability of continuing past a vertex `depth` segments from
    /// the camera, reached with throughput `beta` and η² product `eta2`:
    /// 1 before `rr_depth`. The host's path kernel calls it too, so the
    /// two make the same decision bit for bit.
    #[inline]
    pub fn continuation(&self, depth: u32, beta: Rgb, eta2: f32) -> f32 {
        if depth < self.rr_depth {
            return 1.0;
        }
        match self.rr {
            Roulette::Fixed(q) => q,
            Roulette::Throughput => {
                (self.rr_scale * beta.r.max(beta.g).max(beta.b) * eta2).min(0.95)
            }
        }
    }

    /// Radiance arriving at the camera along `camera_ray`.
    pub fn li(&self, host: &Host, camera_ray: Ray, s: &mut Sampler) -> Rgb {
        self.li_after(host, camera_ray, None, s)
    }

    /// [`PathTracer::li`] for several camera rays at once (ABI v1.7): their
    /// first hits from one [`Host::trace_n`] call (which traces rays from
    /// one point together), then each path alone, as `li` follows it.
    pub fn li_n(&self, host: &Host, rays: &[Ray], samplers: &mut [Sampler], out: &mut [Rgb]) {
        li_n_from_first_hits(host, rays, samplers, out, |ray, hit, s| {
            self.li_after(host, *ray, Some(hit), s)
        });
    }

    /// [`PathTracer::li`] along `camera_ray`, whose first hit's record
    /// (what `host.trace` finds along it) is `first` if given; `None`
    /// traces it.
    pub fn li_after(
        &self,
        host: &Host,
        camera_ray: Ray,
        first: Option<Option<&HitC>>,
        s: &mut Sampler,
    ) -> Rgb {
        let mut l = Rgb::BLACK;
        let mut beta = Rgb::WHITE;
        let mut ray = camera_ray;
        // The previous vertex, the pdf its BRDF sampled `ray` with, and
        // whether that was a delta lobe (no light sampling competes then).
        let mut prev: Option<(Hit, f32, bool)> = None;
        let within = |segments: u32| self.max_depth == 0 || segments <= self.max_depth;
        let mut depth = 1u32; // segments from the camera to the current vertex
        // Attenuation per unit distance of the object the path is inside.
        let mut medium: Option<Rgb> = None;
        // Product of η² over the refractions so far (for throughput roulette).
        let mut eta2 = 1.0f32;
        let sample_lights = self.strategy != Strategy::Bsdf;
        let mut first = first;
        loop {
            let hit = match first.take() {
                Some(c) => c.map(|c| Hit::of(*c)),
                None => host.trace(&ray),
            };
            let Some(hit) = hit else {
                // Escaped: the environment, weighed against the light
                // sample that could have found the same direction.
                if let Some((le, q)) = host.environment(ray.d) {
                    let w = self.found_weight(&prev, |_| q);
                    // An open mesh may let a path escape from inside a medium.
                    let tr = medium.map_or(Rgb::WHITE, |a| beer(a, f32::INFINITY));
                    if w > 0.0 {
                        l += beta * tr * le * w;
                    }
                }
                break;
            };
            let hit = hit.facing(-ray.d);
            if let Some(a) = medium {
                beta *= beer(a, hit.c.t);
            }
            if hit.is_light() {
                let w = self.found_weight(&prev, |from| host.light_pdf(from, &hit, ray.d));
                if w > 0.0 {
                    l += beta * hit.le() * w;
                }
            } else if !hit.le().is_black() {
                // Emission light sampling cannot pick (a texture varies it):
                // paths alone find it, so it keeps their whole weight.
                l += beta * hit.le();
            }
            let Some(bsdf) = hit.bsdf() else { break };
            let wo = hit.to_local(-ray.d);
            let q_cont = self.continuation(depth, beta, eta2);
            let rr_active = q_cont < 1.0;
            let q_rr = if rr_active && self.rr_in_mis {
                q_cont
            } else {
                1.0
            };

            // Explicit light connection.
            if sample_lights
                && bsdf.lobes().has_non_delta()
                && within(depth + 1)
                && let Some(ls) = host.sample_light(&hit, s.next_u3())
            {
                let wi = hit.to_local(ls.wi);
                let f = if agrees_with_face(&hit, wi, ls.wi) {
                    bsdf.eval(wo, wi)
                } else {
                    Rgb::BLACK
                };
                if !f.is_black() && !host.occluded(hit.spawn_origin(ls.wi), ls.wi, ls.tmax) {
                    let w = self.strategy.light_weight(ls.pdf, bsdf.pdf(wo, wi) * q_rr);
                    let tr = shadow_medium(&hit, medium, -ray.d, ls.wi)
                        .map_or(Rgb::WHITE, |a| beer(a, ls.tmax));
                    l += beta * tr * f * ls.le * (wi.z.abs() * w / ls.pdf);
                }
            }

            // Continue the path by sampling the BRDF.
            if !within(depth + 1) {
                break;
            }
            let (u_bsdf, u_rr) = s.next_u3_and_1d();
            let Some(bs) = bsdf.sample(wo, u_bsdf) else {
                break;
            };
            if !(bs.pdf > 0.0) || bs.weight.is_black() {
                break;
            }
            let wi = hit.to_world(bs.wi);
            if !agrees_with_face(&hit, bs.wi, wi) {
                break;
            }
            beta *= bs.weight;
            if rr_active {
                if !(u_rr < q_cont) {
                    break;
                }
                beta = beta / q_cont;
            }
            if bs.lobe.has(Lobes::TRANSMISSION) {
                medium = (wi.dot(hit.c.ng) < 0.0).then(|| hit.attenuation());
                eta2 *= bs.eta * bs.eta;
            }
            prev = Some((hit, bs.pdf * q_rr, bs.lobe.has(Lobes::SPECULAR)));
            ray = hit.spawn_ray(wi);
            depth += 1;
        }
        l
    }
}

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

    #[test]
    fn single_strategies_weigh_all_or_nothing() {
        for (p, q) in [(1.0, 2.0), (3.0, 0.0)] {
            assert_eq!(Strategy::Light.light_weight(p, q), 1.0);
            assert_eq!(Strategy::Light.bsdf_weight(p, q), 0.0);
            assert_eq!(Strategy::Bsdf.bsdf_weight(p, q), 1.0);
        }
        assert!(Strategy::parse("nope").unwrap_err().contains("\"bsdf\""));
    }
}

//! Integrator plugin `path`: unidirectional path tracing with explicit light
//! connection and BRDF sampling combined by multiple importance sampling
//! (Veach 1995), and Russian roulette.
//!
//! Options (`[render.params]`):
//! - `mis = "power" | "balance" | "half" | "light" | "bsdf"` (default
//!   `"power"`). `"half"` is the seed's "no MIS adjust": both strategies
//!   weighted 1/2 where both apply; `"light"` and `"bsdf"` use one strategy alone.
//! - `rr = "throughput"`: continue with probability
//!   min(0.95, `rr_scale` · max(β) η²) once Russian roulette is active, or
//!   a fixed probability (the seed's 0.8).
//! - `rr_depth = 2`: number of bounces before Russian roulette starts.
//! - `rr_scale = 2`: the throughput rule's factor, on β before the
//!   vertex's BRDF weight (1 is Mitsuba 3's factor, which it applies after
//!   the weight; 2 was 10–32% more efficient than 1 on four of five
//!   measured scenes, docs/performance.md, "Russian roulette by efficiency").
//! - `rr_in_mis = false`: multiply the BRDF pdf by the continuation probability
//!   inside the MIS weights, as the seed does (both are unbiased; measured in
//!   docs/convergence.md).
//! - `max_depth = 0`: longest path in segments from the camera; 0 is unbounded
//!   (Russian roulette alone ends paths and the estimator stays unbiased).

use snell_plugin::{Host, Integrator, Params, Ray, Rgb, Sampler, export_integrator};
use snell_transport::{PATH_OPTIONS, PathTracer};

/// The `path` integrator.
pub struct Path(PathTracer);

impl Integrator for Path {
    const NAME: &'static str = "path";
    const DESCRIPTION: &'static str =
        "path tracing: light sampling + BRDF sampling with MIS, Russian roulette";
    const OPTIONS: &'static [&'static str] = PATH_OPTIONS;

    fn create(options: &mut Params) -> Result<Self, String> {
        Ok(Path(PathTracer::path(options)?))
    }

    fn li(&self, host: &Host, ray: Ray, s: &mut Sampler) -> Rgb {
        self.0.li(host, ray, s)
    }

    fn li_n(&self, host: &Host, rays: &[Ray], samplers: &mut [Sampler], out: &mut [Rgb]) {
        self.0.li_n(host, rays, samplers, out)
    }
}

export_integrator!(Path);

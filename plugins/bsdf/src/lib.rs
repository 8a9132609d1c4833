//! Integrator plugin `bsdf`: path tracing by BRDF sampling alone, with no
//! light connection. Slow to converge under small lights, but it has no MIS
//! weights or light pdfs to get wrong, so it is the reference the other
//! integrators are held against.
//!
//! Options (`[render.params]`): `rr = "throughput"`, `rr_depth = 2`, `rr_scale = 2`, `max_depth = 0`
//! (unbounded), as for `path`.

use snell_plugin::{Host, Integrator, Params, Ray, Rgb, Sampler, export_integrator};
use snell_transport::{PathTracer, Strategy};

/// The `bsdf` integrator.
pub struct BsdfOnly(PathTracer);

/// Options `bsdf` reads.
const KEYS: &[&str] = &["rr", "rr_depth", "rr_scale", "max_depth"];

impl Integrator for BsdfOnly {
    const NAME: &'static str = "bsdf";
    const DESCRIPTION: &'static str = "path tracing by BRDF sampling only (the reference strategy)";
    const OPTIONS: &'static [&'static str] = KEYS;

    fn create(options: &mut Params) -> Result<Self, String> {
        let defaults = PathTracer::new(Strategy::Bsdf);
        Ok(BsdfOnly(defaults.read(options, KEYS)?))
    }

    fn li(&self, host: &Host, ray: Ray, s: &mut Sampler) -> Rgb {
        self.0.li(host, ray, s)
    }

    fn li_n(&self, host: &Host, rays: &[Ray], samplers: &mut [Sampler], out: &mut [Rgb]) {
        self.0.li_n(host, rays, samplers, out)
    }
}

export_integrator!(BsdfOnly);

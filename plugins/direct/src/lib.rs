//! Integrator plugin `direct`: direct lighting only — emission seen from the
//! camera plus one bounce towards the lights, light sampling and BRDF
//! sampling combined by MIS. Paths are two segments long (`max_depth = 2` of
//! `path`), with no Russian roulette.
//!
//! Options (`[render.params]`): `mis = "power" | "balance" | "half" | "light" | "bsdf"`.

use snell_plugin::{Host, Integrator, Params, Ray, Rgb, Sampler, export_integrator};
use snell_transport::{Mis, PathTracer, Roulette, Strategy};

/// The `direct` integrator.
pub struct Direct(PathTracer);

/// Options `direct` reads.
const KEYS: &[&str] = &["mis"];

impl Integrator for Direct {
    const NAME: &'static str = "direct";
    const DESCRIPTION: &'static str = "direct lighting: one bounce, light + BRDF sampling with MIS";
    const OPTIONS: &'static [&'static str] = KEYS;

    fn create(options: &mut Params) -> Result<Self, String> {
        // One bounce, so no path is ended early.
        let defaults = PathTracer {
            rr: Roulette::Fixed(1.0),
            rr_depth: 0,
            max_depth: 2,
            ..PathTracer::new(Strategy::Mis(Mis::Power))
        };
        Ok(Direct(defaults.read(options, KEYS)?))
    }

    fn li(&self, host: &Host, ray: Ray, s: &mut Sampler) -> Rgb {
        self.0.li(host, ray, s)
    }

    fn li_n(&self, host: &Host, rays: &[Ray], samplers: &mut [Sampler], out: &mut [Rgb]) {
        self.0.li_n(host, rays, samplers, out)
    }
}

export_integrator!(Direct);

//! BRDF plugin `beckmann`: the seed's material with the Beckmann
//! distribution — Kd/π + micro-facet reflection + micro-facet transmission
//! (Walter et al. 2007). See `snell_plugin::microfacet` for the model.
//!
//! Options: `fresnel = "schlick" | "dielectric"` (default schlick, the seed),
//! `roughness = a` (default from the Phong exponent: a = sqrt(2/(alpha+2))),
//! `sampling = "seed"` (the only one: Beckmann has no visible-normal sampler here).

use snell_plugin::microfacet::{Beckmann as BeckmannD, Microfacet, OPTIONS, Sampling};
use snell_plugin::{Brdf, BrdfSample, Lobes, MaterialParams, Params, Rgb, V3, export_brdf};

/// The seed's material with Beckmann.
pub struct Beckmann(Microfacet<BeckmannD>);

impl Brdf for Beckmann {
    const NAME: &'static str = "beckmann";
    const DESCRIPTION: &'static str =
        "seed material: Kd/pi + Beckmann reflection and transmission (Walter 2007)";
    const OPTIONS: &'static [&'static str] = OPTIONS;

    fn create(m: &MaterialParams, options: &mut Params) -> Result<Self, String> {
        Microfacet::create(m, options, Sampling::Seed, |a, _| BeckmannD { a }).map(Beckmann)
    }
    fn lobes(&self) -> Lobes {
        self.0.lobes()
    }
    fn eval(&self, wo: V3, wi: V3) -> Rgb {
        self.0.eval(wo, wi)
    }
    fn pdf(&self, wo: V3, wi: V3) -> f32 {
        self.0.pdf(wo, wi)
    }
    fn sample(&self, wo: V3, u: [f32; 3]) -> Option<BrdfSample> {
        self.0.sample(wo, u)
    }
}

export_brdf!(Beckmann);

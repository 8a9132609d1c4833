//! BRDF plugin `phong`: the seed's material with the normalised Phong
//! distribution — Kd/π + micro-facet reflection + micro-facet transmission
//! (Walter et al. 2007). See `snell_plugin::microfacet` for the model.
//!
//! Options: `fresnel = "schlick" | "dielectric"` (default schlick, the seed),
//! `roughness = a` (sets the exponent alpha = 2/a² − 2; default: the material's alpha),
//! `sampling = "seed"` (cos θm = u^(1/(alpha+2)), the density D(m) cos θm).

use snell_plugin::microfacet::{Microfacet, OPTIONS, Phong as PhongD, Sampling};
use snell_plugin::{Brdf, BrdfSample, Lobes, MaterialParams, Params, Rgb, V3, export_brdf};

/// The seed's material with Phong.
pub struct Phong(Microfacet<PhongD>);

impl Brdf for Phong {
    const NAME: &'static str = "phong";
    const DESCRIPTION: &'static str =
        "seed material: Kd/pi + Phong reflection and transmission (Walter 2007)";
    const OPTIONS: &'static [&'static str] = OPTIONS;

    fn create(m: &MaterialParams, options: &mut Params) -> Result<Self, String> {
        Microfacet::create(m, options, Sampling::Seed, |_, alpha| PhongD { alpha }).map(Phong)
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

export_brdf!(Phong);

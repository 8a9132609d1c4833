//! BRDF plugin `phong`: the seed's material with the normalised Phong distribution —
//! `f = Kd/π + D G F / (4 |wi·N| |wo·N|) + transmission` (Walter et al. 2007).
//! The model, its conventions and its sampling are in `snell-microfacet`
//! and docs/model.md.
//!
//! | parameter (scene material) | meaning | range |
//! |---|---|---|
//! | `Kd` | diffuse reflectance (Lambert) | finite, ≥ 0 |
//! | `Ks` | specular reflectance; Schlick's F0 | finite, ≥ 0 |
//! | `Kt` | transmittance of the interface | finite, ≥ 0 |
//! | `alpha` | Phong exponent; the distribution's exponent, D = (alpha+2)/(2π) cos^alpha θm | ≥ 0 |
//! | `ior` | index of refraction inside | > 0 |
//!
//! | option (`[materials.params]`) | values | default |
//! |---|---|---|
//! | `fresnel` | `"schlick"` (the seed) or `"dielectric"` (exact, unpolarised) | `"schlick"` |
//! | `roughness` | a width a (≥ 0) that sets alpha = 2/a² − 2 (a ≥ 1 gives alpha = 0, the roughest Phong lobe) | the material's alpha |
//! | `sampling` | `"seed"` only (cos θm = u^(1/(alpha+2)), the density D(m) cos θm) | `"seed"` |
//!
//! A roughness below `SMOOTH_A` (1e-4) is a perfect mirror and smooth
//! refraction, sampled exactly.

use snell_microfacet::{Microfacet, Phong, Sampling};
use snell_plugin::{Brdf, BrdfSample, Lobes, MaterialParams, Params, Rgb, V3, export_brdf};

/// The seed's micro-facet material over the normalised Phong distribution.
pub struct PhongBrdf(Microfacet<Phong>);

impl Brdf for PhongBrdf {
    const NAME: &'static str = "phong";
    const DESCRIPTION: &'static str =
        "seed material: Kd/pi + Phong reflection and transmission (Walter 2007)";
    const OPTIONS: &'static [&'static str] = snell_microfacet::OPTIONS;

    fn create(m: &MaterialParams, options: &mut Params) -> Result<Self, String> {
        // `create` hands over the roughness a and the Phong exponent alpha, one derived from the other.
        Microfacet::create(m, options, Sampling::Seed, |_a, alpha| Phong { alpha }).map(PhongBrdf)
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

export_brdf!(PhongBrdf);

/// The battery `snell brdf phong check` runs through the ABI, run on this
/// file's own `create`: a wrong distribution or default here fails it even
/// where the shared model's own tests pass.
#[cfg(test)]
mod tests {
    use super::*;
    use snell_brdf_test::{Config, assert_conforms, coated_glass};

    #[test]
    fn phong_passes_the_conformance_battery() {
        let glass = coated_glass();
        let brdf = PhongBrdf::create(&glass, &mut Params::none()).unwrap();
        assert_conforms(&brdf, &Config::for_material(&glass, false));
    }
}

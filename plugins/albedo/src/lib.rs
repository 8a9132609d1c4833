//! AOV integrator `albedo`: the directional albedo `ρ(wo) = ∫ f |cos θi| dwi`
//! of the material at the first hit, estimated by one BRDF sample per pass
//! (the sample's weight `f |cos θi| / pdf` is an unbiased estimate of it, so
//! passes average to the exact value; for a Lambert surface it is exact
//! after one pass). Light sources without a BRDF show their emission scaled
//! to at most 1 per channel; escaped rays are black.

use snell_plugin::integrator::li_n_from_first_hits;
use snell_plugin::{Hit, Host, Integrator, Params, Ray, Rgb, Sampler, export_integrator};

/// The `albedo` integrator.
pub struct Albedo;

impl Integrator for Albedo {
    const NAME: &'static str = "albedo";
    const DESCRIPTION: &'static str = "AOV: directional albedo at the first hit (BRDF-sampled)";

    fn create(_options: &mut Params) -> Result<Self, String> {
        Ok(Albedo)
    }

    fn li(&self, host: &Host, ray: Ray, s: &mut Sampler) -> Rgb {
        self.at(&ray, host.trace(&ray), s)
    }

    fn li_n(&self, host: &Host, rays: &[Ray], samplers: &mut [Sampler], out: &mut [Rgb]) {
        li_n_from_first_hits(host, rays, samplers, out, |ray, hit, s| {
            self.at(ray, hit.map(|c| Hit::of(*c)), s)
        });
    }
}

impl Albedo {
    /// The estimate for `ray`, whose first hit is `hit`.
    fn at(&self, ray: &Ray, hit: Option<Hit>, s: &mut Sampler) -> Rgb {
        let Some(hit) = hit else {
            return Rgb::BLACK;
        };
        let hit = hit.facing(-ray.d);
        let Some(bsdf) = hit.bsdf() else {
            let le = hit.le();
            let m = le.r.max(le.g).max(le.b);
            return if m > 1.0 { le / m } else { le };
        };
        let wo = hit.to_local(-ray.d);
        match bsdf.sample(wo, s.next_u3()) {
            Some(bs) if bs.pdf > 0.0 => bs.weight,
            _ => Rgb::BLACK,
        }
    }
}

export_integrator!(Albedo);

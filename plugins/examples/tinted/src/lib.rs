//! BRDF plugin `tinted`: Lambertian reflection times a tint — the template
//! for writing a BRDF plugin with the safe API (no `unsafe`).
//!
//! | parameter (scene material) | meaning | range |
//! |---|---|---|
//! | `Kd` | diffuse reflectance, before the tint | finite, ≥ 0 |
//!
//! | option (`[materials.params]`) | meaning | values | default |
//! |---|---|---|---|
//! | `tint` | scales Kd | [0, 1] | 1 |

use snell_plugin::abi::{LANES, RgbLanes, V3Lanes};
use snell_plugin::brdf::Batch;
use snell_plugin::sampling::cosine_hemisphere;
use snell_plugin::{Brdf, BrdfSample, Lobes, MaterialParams, Params, Rgb, V3, export_brdf};
use std::f32::consts::FRAC_1_PI;

/// Lambert times a tint.
pub struct Tinted {
    kd: Rgb,
}

impl Brdf for Tinted {
    const NAME: &'static str = "tinted";
    const DESCRIPTION: &'static str = "example: Lambert times a tint";
    const OPTIONS: &'static [&'static str] = &["tint"];

    fn create(m: &MaterialParams, options: &mut Params) -> Result<Self, String> {
        let tint = options.number("tint")?.unwrap_or(1.0) as f32;
        if !(0.0..=1.0).contains(&tint) {
            return Err(format!("option `tint` must be in [0, 1], got {tint}"));
        }
        Ok(Tinted { kd: m.kd * tint })
    }

    fn lobes(&self) -> Lobes {
        Lobes(Lobes::DIFFUSE | Lobes::REFLECTION)
    }

    /// Local frame, N = +Z; f without the cosine; reflects on wo's side.
    fn eval(&self, wo: V3, wi: V3) -> Rgb {
        if wo.z * wi.z > 0.0 {
            self.kd * FRAC_1_PI
        } else {
            Rgb::BLACK
        }
    }

    /// Batch calls (ABI v1.6) take up to 16 lanes, each with its own
    /// instance. Every `*_n` entry has a default that calls the scalar one
    /// lane by lane; override one where the lanes can be computed together.
    /// Here: each active lane's Kd first, then one branch-free pass over
    /// all lanes, which the compiler vectorises. It must give what `eval`
    /// gives (`snell brdf tinted check` compares them).
    fn eval_n(batch: &Batch<Self>, wo: &V3Lanes, wi: &V3Lanes, out: &mut RgbLanes) {
        let mut kd = RgbLanes::default();
        for (i, b) in batch.lanes() {
            kd.set(i, b.kd);
        }
        for i in 0..LANES {
            // A select, not a multiply by 0, so the black is `eval`'s own.
            let same_side = wo.z.0[i] * wi.z.0[i] > 0.0;
            let f = |k: f32| if same_side { k * FRAC_1_PI } else { 0.0 };
            out.r.0[i] = f(kd.r.0[i]);
            out.g.0[i] = f(kd.g.0[i]);
            out.b.0[i] = f(kd.b.0[i]);
        }
    }

    fn pdf(&self, wo: V3, wi: V3) -> f32 {
        if wo.z * wi.z > 0.0 {
            wi.z.abs() * FRAC_1_PI
        } else {
            0.0
        }
    }

    /// Cosine sampling: weight = f |cos| / pdf = Kd·tint.
    fn sample(&self, wo: V3, u: [f32; 3]) -> Option<BrdfSample> {
        if wo.z == 0.0 {
            return None;
        }
        let mut wi = cosine_hemisphere(u[0], u[1]);
        if wo.z < 0.0 {
            wi.z = -wi.z;
        }
        let pdf = wi.z.abs() * FRAC_1_PI;
        (pdf > 0.0).then_some(BrdfSample {
            wi,
            weight: self.kd,
            pdf,
            lobe: self.lobes(),
            eta: 1.0,
        })
    }
}

export_brdf!(Tinted);

/// The battery `snell brdf tinted check` runs through the ABI, run here on
/// the Rust type: chi-square sampling, pdf normalisation, consistency,
/// energy and reciprocity from every outgoing direction of the grid.
#[cfg(test)]
mod tests {
    use super::*;
    use snell_brdf_test::{Config, assert_conforms};

    #[test]
    fn tinted_passes_the_conformance_battery() {
        let mut options = Params::none();
        let material = MaterialParams {
            kd: Rgb::splat(0.8),
            ks: Rgb::BLACK,
            alpha: 0.0,
            kt: Rgb::BLACK,
            ior: 1.0,
            attenuation: Rgb::WHITE,
        };
        let brdf = Tinted::create(&material, &mut options).unwrap();
        assert_conforms(&brdf, &Config::for_material(&material, true));
    }
}

//! BRDF plugin `tinted`: Lambertian reflection times a tint — the template
//! for writing a BRDF plugin with the safe API (no `unsafe`).
//!
//! Options: `tint = 1.0` (scales Kd).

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

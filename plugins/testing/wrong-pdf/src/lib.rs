//! Test fixture BRDF `test-wrong-pdf`: Lambert that samples cosine-weighted
//! directions but reports the uniform pdf 1/(2π) (and weights consistent
//! with that wrong pdf). Only a chi-square test of sampling against the pdf
//! can catch it; `snell brdf test-wrong-pdf check` must fail. Not shipped.

use snell_plugin::sampling::cosine_hemisphere;
use snell_plugin::{Brdf, BrdfSample, Lobes, MaterialParams, Params, Rgb, V3, export_brdf};
use std::f32::consts::{FRAC_1_PI, PI};

/// A Lambertian BRDF whose pdf does not match its sampling.
pub struct WrongPdf {
    kd: Rgb,
}

impl Brdf for WrongPdf {
    const NAME: &'static str = "test-wrong-pdf";
    const DESCRIPTION: &'static str = "test fixture: cosine sampling reported with a uniform pdf";

    fn create(m: &MaterialParams, _options: &mut Params) -> Result<Self, String> {
        Ok(WrongPdf { kd: m.kd })
    }
    fn lobes(&self) -> Lobes {
        Lobes(Lobes::DIFFUSE | Lobes::REFLECTION)
    }
    fn eval(&self, wo: V3, wi: V3) -> Rgb {
        if wo.z * wi.z > 0.0 {
            self.kd * FRAC_1_PI
        } else {
            Rgb::BLACK
        }
    }
    fn pdf(&self, wo: V3, wi: V3) -> f32 {
        if wo.z * wi.z > 0.0 {
            1.0 / (2.0 * PI)
        } else {
            0.0
        }
    }
    fn sample(&self, wo: V3, u: [f32; 3]) -> Option<BrdfSample> {
        if wo.z == 0.0 {
            return None;
        }
        let mut wi = cosine_hemisphere(u[0], u[1]);
        if wo.z < 0.0 {
            wi.z = -wi.z;
        }
        let pdf = self.pdf(wo, wi);
        Some(BrdfSample {
            wi,
            weight: self.kd * FRAC_1_PI * (wi.z.abs() / pdf),
            pdf,
            lobe: self.lobes(),
            eta: 1.0,
        })
    }
}

export_brdf!(WrongPdf);

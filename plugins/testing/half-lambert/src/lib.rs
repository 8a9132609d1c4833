//! Test fixture BRDF `test-half-lambert`: Lambert with half the material's Kd.
//!
//! Exists so the host's tests can swap one BRDF plugin for another by name
//! and see the image change by a known factor. With `poison = true` its
//! `eval` returns NaN, so tests can check that such samples are dropped and
//! counted. Not shipped with snell.

use snell_plugin::{Brdf, BrdfSample, Lobes, MaterialParams, Params, Rgb, V3, export_brdf};
use std::f32::consts::{FRAC_1_PI, PI};

/// Lambertian reflector with albedo Kd/2.
pub struct HalfLambert {
    kd: Rgb,
    poison: bool,
}

impl Brdf for HalfLambert {
    const NAME: &'static str = "test-half-lambert";
    const DESCRIPTION: &'static str = "test fixture: Lambert with albedo Kd/2, uniform sampling";
    const OPTIONS: &'static [&'static str] = &["scale", "poison"];

    fn create(material: &MaterialParams, options: &mut Params) -> Result<Self, String> {
        let scale = options.number("scale")?.unwrap_or(0.5) as f32;
        Ok(HalfLambert {
            kd: material.kd * scale,
            poison: options.bool("poison")?.unwrap_or(false),
        })
    }
    fn lobes(&self) -> Lobes {
        Lobes(Lobes::DIFFUSE | Lobes::REFLECTION)
    }
    fn eval(&self, wo: V3, wi: V3) -> Rgb {
        if self.poison {
            return Rgb::splat(f32::NAN);
        }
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
    // Uniform hemisphere sampling: a different strategy from `diffuse`,
    // so the swap test also exercises MIS with another pdf.
    fn sample(&self, wo: V3, u: [f32; 3]) -> Option<BrdfSample> {
        if wo.z == 0.0 {
            return None;
        }
        let z = u[0];
        let r = (1.0 - z * z).max(0.0).sqrt();
        let phi = 2.0 * PI * u[1];
        let wi = V3::new(
            r * phi.cos(),
            r * phi.sin(),
            if wo.z > 0.0 { z } else { -z },
        );
        let pdf = 1.0 / (2.0 * PI);
        Some(BrdfSample {
            wi,
            weight: self.kd * FRAC_1_PI * z / pdf,
            pdf,
            lobe: Lobes(Lobes::DIFFUSE | Lobes::REFLECTION),
            eta: 1.0,
        })
    }
}

export_brdf!(HalfLambert);

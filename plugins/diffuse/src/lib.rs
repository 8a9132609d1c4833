//! BRDF plugin `diffuse`: Lambertian reflection, `f = Kd / π`.
//!
//! Reflects on the side `wo` is on (two-sided), samples `wi` with a cosine
//! distribution so `weight = Kd` exactly. Takes no options; uses only the
//! material's `Kd` (Ks, Kt, alpha and ior belong to the micro-facet plugins).

// Negated comparisons (`!(x > 0.0)`) are deliberate: they also reject NaN.
#![allow(clippy::neg_cmp_op_on_partial_ord)]

use snell_plugin::abi::{F32Lanes, LANES, RgbLanes, V3Lanes};
use snell_plugin::brdf::Batch;
use snell_plugin::sampling::cosine_hemisphere;
use snell_plugin::{Brdf, BrdfSample, Lobes, MaterialParams, Params, Rgb, V3, export_brdf};
use std::f32::consts::FRAC_1_PI;

/// Lambertian reflector.
pub struct Diffuse {
    kd: Rgb,
}

impl Brdf for Diffuse {
    const NAME: &'static str = "diffuse";
    const DESCRIPTION: &'static str = "Lambertian reflection Kd/pi with cosine sampling";

    fn create(material: &MaterialParams, _options: &mut Params) -> Result<Self, String> {
        let kd = material.kd;
        if !kd.is_finite() || kd.r < 0.0 || kd.g < 0.0 || kd.b < 0.0 {
            return Err(format!("Kd must be finite and >= 0, got {kd}"));
        }
        Ok(Diffuse { kd })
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
            wi.z.abs() * FRAC_1_PI
        } else {
            0.0
        }
    }

    /// Kd/π where both directions are on one side: the lanes' Kd gathered
    /// first, then one branch-free pass over every lane that the compiler
    /// vectorises (the same arithmetic as `eval`, so the same bits).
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

    /// |cos θi|/π on `wo`'s side, every lane in one pass (the pdf needs no instance).
    fn pdf_n(_batch: &Batch<Self>, wo: &V3Lanes, wi: &V3Lanes, out: &mut F32Lanes) {
        for i in 0..LANES {
            let same_side = wo.z.0[i] * wi.z.0[i] > 0.0;
            out.0[i] = if same_side {
                wi.z.0[i].abs() * FRAC_1_PI
            } else {
                0.0
            };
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
        let pdf = wi.z.abs() * FRAC_1_PI;
        if pdf <= 0.0 {
            return None;
        }
        Some(BrdfSample {
            wi,
            weight: self.kd,
            pdf,
            lobe: Lobes(Lobes::DIFFUSE | Lobes::REFLECTION),
            eta: 1.0,
        })
    }
}

export_brdf!(Diffuse);

#[cfg(test)]
mod tests {
    use super::*;
    use std::f32::consts::PI;

    fn lambert(kd: f32) -> Diffuse {
        Diffuse { kd: Rgb::splat(kd) }
    }

    #[test]
    fn sampling_matches_eval_and_pdf() {
        let b = lambert(0.7);
        let wo = V3::new(0.3, 0.1, 0.9).normalize();
        let mut rng = snell_plugin::Sampler::for_pixel(3, 0, 0);
        for _ in 0..10_000 {
            let (u1, u2) = rng.next_2d();
            let s = b.sample(wo, [u1, u2, 0.5]).unwrap();
            assert!((s.wi.length() - 1.0).abs() < 1e-5);
            assert!(s.wi.z >= 0.0);
            let pdf = b.pdf(wo, s.wi);
            assert!((pdf - s.pdf).abs() <= 1e-5 * pdf.max(1.0));
            let w = b.eval(wo, s.wi) * s.wi.z.abs() / s.pdf;
            assert!((w.r - 0.7).abs() < 1e-4, "{w:?}");
        }
    }

    #[test]
    fn pdf_integrates_to_one() {
        // midpoint rule over (cos θ, φ): ∫ pdf dω = ∫∫ pdf d(cos θ) dφ
        let b = lambert(0.5);
        let wo = V3::new(0.0, 0.6, 0.8);
        let n = 400;
        let mut sum = 0.0f64;
        for i in 0..n {
            let ct = (i as f32 + 0.5) / n as f32;
            let st = (1.0 - ct * ct).sqrt();
            for j in 0..n {
                let phi = 2.0 * PI * (j as f32 + 0.5) / n as f32;
                let wi = V3::new(st * phi.cos(), st * phi.sin(), ct);
                sum += b.pdf(wo, wi) as f64;
            }
        }
        let integral = sum * (1.0 / n as f64) * (2.0 * std::f64::consts::PI / n as f64);
        assert!((integral - 1.0).abs() < 1e-3, "{integral}");
    }

    #[test]
    fn inside_reflects_inside_and_never_transmits() {
        let b = lambert(1.0);
        let wo = V3::new(0.0, 0.0, -1.0);
        let s = b.sample(wo, [0.2, 0.7, 0.0]).unwrap();
        assert!(s.wi.z < 0.0);
        assert_eq!(b.eval(V3::Z, -V3::Z), Rgb::BLACK);
        assert_eq!(b.pdf(V3::Z, -V3::Z), 0.0);
        assert!(b.sample(V3::new(1.0, 0.0, 0.0), [0.1, 0.1, 0.1]).is_none());
    }
}

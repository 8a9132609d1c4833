//! The dielectric coat's directional albedo `E(cos θ, roughness)`: how much
//! of the light arriving from one direction the coat reflects, so that the
//! diffuse base under it can take exactly the rest.
//!
//! `E(μ) = ∫ F(wo·h) D G / (4 μ_o μ_i) μ_i dwi`, by the visible-normal
//! estimator `E = E_m[F(wo·m) G1(wi)]` over 24 × 24 stratified micro-normals,
//! on a grid of 32 cosines × 17 roughness values, for one ior (with
//! `specular = 1`; the coat's `specular` factor scales F and so E). Tables
//! are made once per ior (to 1e-4) and shared by every material using it.

use snell_microfacet::{Distribution, Ggx, SMOOTH_A, fresnel_dielectric};
use snell_plugin::V3;
use std::sync::Mutex;

const N_COS: usize = 32;
const N_ROUGH: usize = 17;
const STRATA: usize = 24;

/// `E` on the grid, and its cosine-weighted hemispherical mean per roughness.
#[derive(Debug)]
pub struct CoatAlbedo {
    e: [[f32; N_COS]; N_ROUGH],
    mean: [f32; N_ROUGH],
}

/// Cosine of grid node `i` (cell centres in (0, 1)).
fn node_cos(i: usize) -> f32 {
    (i as f32 + 0.5) / N_COS as f32
}

impl CoatAlbedo {
    fn new(ior: f32) -> CoatAlbedo {
        let mut e = [[0.0f32; N_COS]; N_ROUGH];
        let mut mean = [0.0f32; N_ROUGH];
        for (k, row) in e.iter_mut().enumerate() {
            let r = k as f32 / (N_ROUGH - 1) as f32;
            let dist = Ggx {
                a: (r * r).max(SMOOTH_A),
            };
            for (i, cell) in row.iter_mut().enumerate() {
                let c = node_cos(i);
                let wo = V3::new((1.0 - c * c).sqrt(), 0.0, c);
                let mut sum = 0.0f64;
                for s in 0..STRATA * STRATA {
                    let u1 = ((s / STRATA) as f32 + 0.5) / STRATA as f32;
                    let u2 = ((s % STRATA) as f32 + 0.5) / STRATA as f32;
                    let Some(m) = dist.sample_visible(wo, u1, u2) else {
                        continue;
                    };
                    let wi = m * (2.0 * wo.dot(m)) - wo;
                    if wi.z > 0.0 {
                        sum += (fresnel_dielectric(wo.dot(m), ior) * dist.g1(wi, m)) as f64;
                    }
                }
                *cell = (sum / (STRATA * STRATA) as f64) as f32;
            }
        }
        let mut t = CoatAlbedo { e, mean };
        // 2 ∫ E(μ) μ dμ of E as `e` interpolates it (so the diffuse base's
        // normalisation matches the function it normalises), on fine steps.
        const FINE: usize = 2048;
        for (k, m) in mean.iter_mut().enumerate() {
            let r = k as f32 / (N_ROUGH - 1) as f32;
            *m = (0..FINE)
                .map(|j| {
                    let mu = (j as f32 + 0.5) / FINE as f32;
                    2.0 * t.e(mu, r) * mu / FINE as f32
                })
                .sum();
        }
        t.mean = mean;
        t
    }

    /// The table for `ior`, made on first use.
    pub fn for_ior(ior: f32) -> &'static CoatAlbedo {
        static TABLES: Mutex<Vec<(i64, &'static CoatAlbedo)>> = Mutex::new(Vec::new());
        let key = (ior as f64 * 1e4).round() as i64;
        let mut tables = TABLES.lock().unwrap_or_else(|e| e.into_inner());
        if let Some((_, t)) = tables.iter().find(|(k, _)| *k == key) {
            return t;
        }
        // Leaked on purpose: one small table per ior for the process's life.
        let t: &'static CoatAlbedo = Box::leak(Box::new(CoatAlbedo::new(key as f32 * 1e-4)));
        tables.push((key, t));
        t
    }

    /// Fractional grid position of roughness `r` in [0, 1].
    #[inline]
    fn rough_at(r: f32) -> (usize, f32) {
        let x = r.clamp(0.0, 1.0) * (N_ROUGH - 1) as f32;
        let k = (x as usize).min(N_ROUGH - 2);
        (k, x - k as f32)
    }

    /// `E(μ)` for roughness `r`, bilinear between nodes (clamped at the
    /// grid's first and last cosines).
    #[inline]
    pub fn e(&self, mu: f32, r: f32) -> f32 {
        let (k, fr) = Self::rough_at(r);
        let x = (mu.abs().min(1.0) * N_COS as f32 - 0.5).clamp(0.0, (N_COS - 1) as f32);
        let i = (x as usize).min(N_COS - 2);
        let fc = x - i as f32;
        let row = |k: usize| self.e[k][i] * (1.0 - fc) + self.e[k][i + 1] * fc;
        row(k) * (1.0 - fr) + row(k + 1) * fr
    }

    /// The hemispherical mean `2 ∫ E μ dμ` for roughness `r`.
    #[inline]
    pub fn mean(&self, r: f32) -> f32 {
        let (k, fr) = Self::rough_at(r);
        self.mean[k] * (1.0 - fr) + self.mean[k + 1] * fr
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_smooth_coat_reflects_fresnel_and_a_rough_one_no_more_than_a_mirror_at_the_normal() {
        let t = CoatAlbedo::for_ior(1.5);
        for mu in [0.9f32, 0.5, 0.2] {
            let f = fresnel_dielectric(node_cos((mu * N_COS as f32) as usize), 1.5);
            let e = t.e(node_cos((mu * N_COS as f32) as usize), 0.0);
            assert!((e - f).abs() < 1e-3, "μ {mu}: E {e} vs F {f}");
        }
        // Rough: between 0 and 1, and the mean about the hemispherical Fresnel (0.092).
        assert!(t.mean(0.0) > 0.085 && t.mean(0.0) < 0.1, "{}", t.mean(0.0));
        for r in [0.3, 0.7, 1.0] {
            assert!(
                t.e(0.5, r) > 0.0 && t.e(0.5, r) < 0.2,
                "r {r}: {}",
                t.e(0.5, r)
            );
        }
        assert!(
            std::ptr::eq(t, CoatAlbedo::for_ior(1.5)),
            "tables are shared"
        );
    }
}

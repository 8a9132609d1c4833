//! BRDF plugin `gltf-pbr`: glTF 2.0's metallic-roughness material, with
//! `KHR_materials_transmission`, `_ior`, `_specular` and `_volume`.
//!
//! | glTF input | here |
//! |---|---|
//! | `baseColorFactor` × texture | `base` |
//! | `metallicFactor` × texture (B) | `metallic` |
//! | `roughnessFactor` × texture (G) | GGX `a = roughness²` (below 1e-4: smooth, delta lobes) |
//! | `KHR_materials_ior` | `ior` (1.5) |
//! | `KHR_materials_transmission` | `transmission` |
//! | `KHR_materials_specular` | `specular`, `specular_color` |
//! | `KHR_materials_volume` absent or thickness 0 | thin-walled |
//!
//! The model, in the local frame (`N = +Z`, `c_o = |wo·N|`):
//!
//! ```text
//! f = metallic · F_m(wo·h) D G / (4 c_o c_i)                 metal: F_m Schlick from base
//!   + (1 − metallic) · [ F_d(wo·h) D G / (4 c_o c_i)          dielectric coat: F_d exact
//!        + (1 − tr) base/π (1 − E(c_o)) (1 − E(c_i)) / (1 − Ē)  Fresnel for ior, × specular
//!        + tr base · BTDF ]
//! ```
//!
//! The BTDF is Walter et al. 2007's rough refraction weighted by
//! `1 − F_d(wo·m)`, tinted by the base colour (a volume), or for a
//! thin-walled material the coat's reflection mirrored through the surface
//! (no bending). The diffuse base takes exactly what the coat does not
//! reflect: `E(μ)` is the coat's directional albedo (tabulated per ior,
//! [`albedo`]) and `Ē` its hemispherical mean, so the diffuse albedo is
//! `(1 − tr) base (1 − E(c_o))`, the sum stays reciprocal and never
//! reflects more than arrives (`snell brdf gltf-pbr check` measures it), and
//! a white plastic reflects all but what the coat's roughness loses. Beer's law
//! (`attenuationColor`, `attenuationDistance`) is the integrator's.
//!
//! Options: `roughness = r` replaces every material's roughness.
//!
//! Seed (`.scn`, OBJ) materials map as `base = Kd` (`Kt` where `Kd` is 0),
//! `metallic = 0`, `roughness = a^½` from the Phong exponent,
//! `transmission = |Kt| / (|Kd| + |Kt|)`.

// Negated comparisons (`!(x > 0.0)`) are deliberate: they also reject NaN.
#![allow(clippy::neg_cmp_op_on_partial_ord)]

pub mod albedo;

use albedo::CoatAlbedo;
use snell_microfacet::{
    Distribution, Ggx, SMOOTH_A, fresnel_dielectric, refract, refraction_half, refraction_jacobian,
    refraction_term,
};
use snell_plugin::brdf::{GltfBrdf, GltfMaterial, Texel};
use snell_plugin::sampling::cosine_hemisphere;
use snell_plugin::{Brdf, BrdfSample, Lobes, MaterialParams, Params, Rgb, V3, export_gltf_brdf};
use std::f32::consts::FRAC_1_PI;

/// glTF's material at one point (factors times textures).
#[derive(Clone, Copy, Debug)]
pub struct GltfPbr {
    /// the file's factors, which `bind` multiplies by texture values
    factors: GltfMaterial,
    /// `roughness` option, replacing the file's
    roughness_override: Option<f32>,
    base: Rgb,
    metallic: f32,
    /// GGX distribution (`a = roughness²`, at least [`SMOOTH_A`])
    dist: Ggx,
    /// roughness below [`SMOOTH_A`]: mirror and refraction are deltas
    smooth: bool,
    /// glTF roughness (the coat albedo table's coordinate)
    roughness: f32,
    /// the coat's directional albedo for this ior
    coat: &'static CoatAlbedo,
    ior: f32,
    specular: f32,
    specular_color: Rgb,
    thin: bool,
    /// weights of the diffuse and transmitted parts: (1 − metallic)(1 − tr),
    /// (1 − metallic) tr, zero when the base colour is black
    w_diffuse: f32,
    w_transmit: f32,
}

/// Luminance weights of linear sRGB (for choosing lobes).
fn luminance(c: Rgb) -> f32 {
    0.2126 * c.r + 0.7152 * c.g + 0.0722 * c.b
}

fn one_minus(c: Rgb) -> Rgb {
    Rgb::new(1.0 - c.r, 1.0 - c.g, 1.0 - c.b)
}

fn reflect(wo: V3, m: V3) -> V3 {
    m * (2.0 * wo.dot(m)) - wo
}

/// `v` seen from the other side of the surface.
fn mirror_z(v: V3) -> V3 {
    V3::new(v.x, v.y, -v.z)
}

/// Lobe probabilities at one `wo`: coat reflection, diffuse, transmission.
#[derive(Clone, Copy, Debug)]
struct Choice {
    coat: f32,
    diffuse: f32,
    transmit: f32,
}

impl GltfPbr {
    fn from_factors(
        factors: GltfMaterial,
        roughness_override: Option<f32>,
        texel: &Texel,
        coat: &'static CoatAlbedo,
    ) -> GltfPbr {
        let clamp01 = |v: f32| if v > 0.0 { v.min(1.0) } else { 0.0 };
        let base = factors.base_color * texel.base_color;
        let base = Rgb::new(clamp01(base.r), clamp01(base.g), clamp01(base.b));
        let metallic = clamp01(factors.metallic * texel.metallic);
        let roughness = clamp01(roughness_override.unwrap_or(factors.roughness * texel.roughness));
        let transmission = clamp01(factors.transmission * texel.transmission);
        let a = roughness * roughness;
        let colored = luminance(base) > 0.0;
        GltfPbr {
            factors,
            roughness_override,
            base,
            metallic,
            dist: Ggx { a: a.max(SMOOTH_A) },
            smooth: !(a >= SMOOTH_A),
            roughness,
            coat,
            ior: factors.ior,
            specular: clamp01(factors.specular),
            specular_color: factors.specular_color,
            thin: factors.thin != 0,
            w_diffuse: if colored {
                (1.0 - metallic) * (1.0 - transmission)
            } else {
                0.0
            },
            w_transmit: if colored {
                (1.0 - metallic) * transmission
            } else {
                0.0
            },
        }
    }

    /// A volume that refracts: light inside it sees the interface from
    /// the denser side. Opaque and thin-walled materials have no inside.
    #[inline]
    fn volumetric(&self) -> bool {
        self.w_transmit > 0.0 && !self.thin
    }

    /// Index-matched volume: transmission is straight through.
    #[inline]
    fn index_matched(&self) -> bool {
        (self.ior - 1.0).abs() < 1e-4
    }

    /// (η_o, η_i) for `wo` in the frame where `wo.z > 0` after [`Self::orient`].
    #[inline]
    fn etas(&self, inside: bool) -> (f32, f32) {
        if inside {
            (self.ior, 1.0)
        } else {
            (1.0, self.ior)
        }
    }

    /// Turns the pair so that `wo.z > 0`; true if `wo` was inside a volume.
    #[inline]
    fn orient(&self, wo: V3, wi: V3) -> (V3, V3, bool) {
        if wo.z >= 0.0 {
            (wo, wi, false)
        } else {
            (mirror_z(wo), mirror_z(wi), self.volumetric())
        }
    }

    /// The coat's Fresnel at cosine `c` to a (micro-)normal: exact
    /// dielectric Fresnel for the ior, scaled by `specular` and its colour.
    #[inline]
    fn f_coat(&self, c: f32, inside: bool) -> Rgb {
        let (eo, ei) = self.etas(inside);
        let f = fresnel_dielectric(c.abs(), ei / eo) * self.specular;
        let s = self.specular_color;
        Rgb::new((f * s.r).min(1.0), (f * s.g).min(1.0), (f * s.b).min(1.0))
    }

    /// Scalar coat Fresnel (the mean over channels), for choices.
    #[inline]
    fn q_coat(&self, c: f32, inside: bool) -> f32 {
        let f = self.f_coat(c, inside);
        ((f.r + f.g + f.b) / 3.0).clamp(0.0, 1.0)
    }

    /// The coat's directional albedo from outside at cosine `mu` (scaled
    /// by `specular` and its colour's mean, as F is).
    #[inline]
    fn e_coat(&self, mu: f32) -> f32 {
        (self.coat.e(mu, self.roughness) * self.specular_scale()).min(1.0)
    }

    /// How `specular` and its colour scale the coat's reflectance.
    #[inline]
    fn specular_scale(&self) -> f32 {
        let s = self.specular_color;
        self.specular * (s.r + s.g + s.b) / 3.0
    }

    /// The metal's Fresnel (Schlick from the base colour, glTF's form).
    #[inline]
    fn f_metal(&self, c: f32) -> Rgb {
        let d = (1.0 - c.abs()).clamp(0.0, 1.0);
        let d5 = d * d * d * d * d;
        self.base + one_minus(self.base) * d5
    }

    /// Both reflections at micro-normal cosine `c`.
    #[inline]
    fn f_reflect(&self, c: f32, inside: bool) -> Rgb {
        self.f_metal(c) * self.metallic + self.f_coat(c, inside) * (1.0 - self.metallic)
    }

    /// Lobe probabilities for `wo` (oriented), each over their sum, so an
    /// absent lobe has probability exactly 0.
    fn choice(&self, co: f32, inside: bool) -> Choice {
        let fq = self.q_coat(co, inside);
        let lum = luminance(self.base);
        let diffuse = if inside {
            0.0
        } else {
            self.w_diffuse * lum * (1.0 - self.e_coat(co))
        };
        // A volume's transmission lobe reflects by the coat's F at each
        // micro-normal itself (and beyond the critical angle wholly), so it
        // is never chosen by the macro-normal's F, which is 1 under total
        // internal reflection while rough facets still refract. The coat
        // lobe then samples only the reflection over the diffuse part.
        let (coat_dielectric, transmit) = if self.volumetric() {
            (1.0 - self.metallic - self.w_transmit, self.w_transmit * lum)
        } else {
            (1.0 - self.metallic, self.w_transmit * lum * (1.0 - fq))
        };
        let coat = self.metallic * luminance(self.f_metal(co)).max(1e-3) + coat_dielectric * fq;
        let sum = coat + diffuse + transmit;
        if !(sum > 0.0) {
            return Choice {
                coat: 1.0,
                diffuse: 0.0,
                transmit: 0.0,
            };
        }
        Choice {
            coat: coat / sum,
            diffuse: diffuse / sum,
            transmit: transmit / sum,
        }
    }

    /// Density of the visible micro-normal `m` seen from `wo` (`wo.z > 0`).
    #[inline]
    fn pdf_m(&self, wo: V3, m: V3) -> f32 {
        self.dist.g1(wo, m) * wo.dot(m).max(0.0) * self.dist.d(m) / wo.z
    }

    /// `D G / (4 c_o c_i)` for the reflection pair (wo, wi), both above.
    #[inline]
    fn glossy(&self, wo: V3, wi: V3, m: V3) -> f32 {
        let s = self.dist.d(m) * self.dist.g1(wo, m) * self.dist.g1(wi, m) / (4.0 * wo.z * wi.z);
        if s > 0.0 && s.is_finite() { s } else { 0.0 }
    }

    /// The generalised half vector of a refraction pair (oriented).
    #[inline]
    fn half_t(&self, wo: V3, wi: V3, inside: bool) -> Option<V3> {
        let (eo, ei) = self.etas(inside);
        refraction_half(wo, wi, eo, ei)
    }

    /// `f` for an oriented pair (`wo.z > 0`).
    fn eval_oriented(&self, wo: V3, wi: V3, inside: bool) -> Rgb {
        let (co, ci) = (wo.z, wi.z);
        if co == 0.0 || ci == 0.0 {
            return Rgb::BLACK;
        }
        if ci > 0.0 {
            let mut f = Rgb::BLACK;
            if !self.smooth {
                let m = (wo + wi).normalize();
                if m.z > 0.0 {
                    f += self.f_reflect(wo.dot(m), inside) * self.glossy(wo, wi, m);
                }
            }
            if self.w_diffuse > 0.0 && !inside {
                let e_mean = (self.coat.mean(self.roughness) * self.specular_scale()).min(1.0);
                if e_mean < 1.0 {
                    let k = (1.0 - self.e_coat(co)) * (1.0 - self.e_coat(ci)) / (1.0 - e_mean);
                    f += self.base * (self.w_diffuse * k * FRAC_1_PI);
                }
            }
            return f;
        }
        if self.w_transmit <= 0.0 || self.smooth || (self.volumetric() && self.index_matched()) {
            return Rgb::BLACK;
        }
        let tint = self.base * self.w_transmit;
        if !self.volumetric() {
            // Thin-walled: the coat's reflection, mirrored to the other side.
            let wr = mirror_z(wi);
            let m = (wo + wr).normalize();
            if !(m.z > 0.0) {
                return Rgb::BLACK;
            }
            let t = 1.0 - self.q_coat(wo.dot(m), false);
            return tint * (t * self.glossy(wo, wr, m));
        }
        let Some(m) = self.half_t(wo, wi, inside) else {
            return Rgb::BLACK;
        };
        let q = self.q_coat(wo.dot(m), inside);
        if q >= 1.0 {
            return Rgb::BLACK;
        }
        let (eo, ei) = self.etas(inside);
        tint * ((1.0 - q) * refraction_term(&self.dist, wo, wi, m, eo, ei))
    }

    /// The pdf of an oriented pair (non-delta lobes only).
    fn pdf_oriented(&self, wo: V3, wi: V3, inside: bool) -> f32 {
        let (co, ci) = (wo.z, wi.z);
        if co == 0.0 || ci == 0.0 {
            return 0.0;
        }
        let p = self.choice(co, inside);
        if ci > 0.0 {
            let mut pdf = p.diffuse * ci * FRAC_1_PI;
            if !self.smooth {
                let m = (wo + wi).normalize();
                if m.z > 0.0 && wo.dot(m) > 0.0 {
                    // The transmission lobe of a volume reflects with the coat's F.
                    let q = if self.volumetric() && !self.index_matched() {
                        p.coat + p.transmit * self.q_coat(wo.dot(m), inside)
                    } else {
                        p.coat
                    };
                    let pr = self.pdf_m(wo, m) / (4.0 * wi.dot(m).abs());
                    if pr.is_finite() {
                        pdf += q * pr;
                    }
                }
            }
            return pdf;
        }
        if p.transmit <= 0.0 || self.smooth || (self.volumetric() && self.index_matched()) {
            return 0.0;
        }
        if !self.volumetric() {
            let wr = mirror_z(wi);
            let m = (wo + wr).normalize();
            if !(m.z > 0.0) || wo.dot(m) <= 0.0 {
                return 0.0;
            }
            let pr = p.transmit * self.pdf_m(wo, m) / (4.0 * wr.dot(m).abs());
            return if pr.is_finite() { pr } else { 0.0 };
        }
        let Some(m) = self.half_t(wo, wi, inside) else {
            return 0.0;
        };
        let (eo, ei) = self.etas(inside);
        let jac = refraction_jacobian(wo, wi, m, eo, ei);
        let pt = p.transmit * (1.0 - self.q_coat(wo.dot(m), inside)) * self.pdf_m(wo, m) * jac;
        if pt.is_finite() { pt.max(0.0) } else { 0.0 }
    }

    /// Samples an oriented `wo`; the returned direction is oriented too.
    fn sample_oriented(
        &self,
        wo: V3,
        u: [f32; 3],
        inside: bool,
    ) -> Option<(V3, u32, Rgb, f32, f32)> {
        let p = self.choice(wo.z, inside);
        let (eo, ei) = self.etas(inside);
        let straight = self.w_transmit > 0.0
            && ((self.volumetric() && self.index_matched()) || (!self.volumetric() && self.smooth));
        // Pick a lobe with the third uniform, then rescale it within the lobe.
        let (lobe, ul) = if u[2] < p.diffuse {
            (1, u[2] / p.diffuse)
        } else if u[2] < p.diffuse + p.transmit || p.coat == 0.0 {
            (2, ((u[2] - p.diffuse) / p.transmit).clamp(0.0, 1.0))
        } else {
            (
                0,
                ((u[2] - p.diffuse - p.transmit) / p.coat).clamp(0.0, 1.0),
            )
        };
        if lobe == 1 {
            let wi = cosine_hemisphere(u[0], u[1]);
            return self.weighed(wo, wi, inside, Lobes::DIFFUSE | Lobes::REFLECTION);
        }
        if lobe == 2 && straight {
            // Straight through: a delta of probability p_transmit.
            let f = self.base * (self.w_transmit * (1.0 - self.q_coat(wo.z, inside)));
            return Some((
                -wo,
                Lobes::SPECULAR | Lobes::TRANSMISSION,
                f / p.transmit,
                p.transmit,
                1.0,
            ));
        }
        if self.smooth {
            // Mirror with the coat (and the volume's own reflection), else refract.
            let q = if lobe == 2 {
                self.q_coat(wo.z, inside)
            } else {
                0.0
            };
            let p_mirror = p.coat
                + p.transmit
                    * if self.volumetric() {
                        self.q_coat(wo.z, inside)
                    } else {
                        0.0
                    };
            if lobe == 0 || ul < q {
                let f = self.f_reflect(wo.z, inside);
                return Some((
                    mirror_z(-wo),
                    Lobes::SPECULAR | Lobes::REFLECTION,
                    f / p_mirror,
                    p_mirror,
                    1.0,
                ));
            }
            let p_refract = p.transmit * (1.0 - q);
            let wi = refract(wo, V3::Z, eo / ei)?;
            let r = eo / ei;
            let f = self.base * (self.w_transmit * (1.0 - q) * r * r);
            return Some((
                wi,
                Lobes::SPECULAR | Lobes::TRANSMISSION,
                f / p_refract,
                p_refract,
                ei / eo,
            ));
        }
        let m = self.dist.sample_visible(wo, u[0], u[1])?;
        if wo.dot(m) <= 0.0 {
            return None;
        }
        let wr = reflect(wo, m);
        if lobe == 0 {
            return self.weighed(wo, wr, inside, Lobes::GLOSSY | Lobes::REFLECTION);
        }
        if !self.volumetric() {
            return self.weighed(
                wo,
                mirror_z(wr),
                inside,
                Lobes::GLOSSY | Lobes::TRANSMISSION,
            );
        }
        if ul < self.q_coat(wo.dot(m), inside) {
            return self.weighed(wo, wr, inside, Lobes::GLOSSY | Lobes::REFLECTION);
        }
        match refract(wo, m, eo / ei) {
            Some(wi) => self.weighed(wo, wi, inside, Lobes::GLOSSY | Lobes::TRANSMISSION),
            None => self.weighed(wo, wr, inside, Lobes::GLOSSY | Lobes::REFLECTION),
        }
    }

    /// `f |cos| / pdf` of the full mixture for a sampled (oriented) `wi`.
    fn weighed(&self, wo: V3, wi: V3, inside: bool, lobe: u32) -> Option<(V3, u32, Rgb, f32, f32)> {
        if !wi.is_finite() || wi.z == 0.0 {
            return None;
        }
        if (wi.z < 0.0) != (lobe & Lobes::TRANSMISSION != 0) {
            return None;
        }
        let pdf = self.pdf_oriented(wo, wi, inside);
        if !(pdf > 0.0) || !pdf.is_finite() {
            return None;
        }
        let w = self.eval_oriented(wo, wi, inside) * (wi.z.abs() / pdf);
        if !w.is_finite() {
            return None;
        }
        let (eo, ei) = self.etas(inside);
        let eta = if wi.z < 0.0 && self.volumetric() {
            ei / eo
        } else {
            1.0
        };
        Some((wi, lobe, w, pdf, eta))
    }
}

impl Brdf for GltfPbr {
    const NAME: &'static str = "gltf-pbr";
    const DESCRIPTION: &'static str =
        "glTF 2.0 metallic-roughness: diffuse + GGX coat and metal, transmission, ior, specular";
    const OPTIONS: &'static [&'static str] = &["roughness"];

    fn create(m: &MaterialParams, options: &mut Params) -> Result<Self, String> {
        let (nd, nt) = (m.kd.norm(), m.kt.norm());
        let a = (2.0 / (m.alpha + 2.0)).sqrt();
        let factors = GltfMaterial {
            base_color: if nd > 0.0 { m.kd } else { m.kt },
            metallic: 0.0,
            roughness: if a.is_finite() { a.sqrt() } else { 0.0 },
            ior: m.ior,
            transmission: if nd + nt > 0.0 { nt / (nd + nt) } else { 0.0 },
            specular: 1.0,
            specular_color: Rgb::WHITE,
            thin: 0,
        };
        Self::create_gltf(m, &factors, options)
    }

    fn lobes(&self) -> Lobes {
        let glossy = if self.smooth {
            Lobes::SPECULAR
        } else {
            Lobes::GLOSSY
        };
        let mut l = glossy | Lobes::REFLECTION;
        if self.w_diffuse > 0.0 {
            l |= Lobes::DIFFUSE;
        }
        if self.w_transmit > 0.0 {
            let straight =
                (self.volumetric() && self.index_matched()) || (!self.volumetric() && self.smooth);
            l |= Lobes::TRANSMISSION | if straight { Lobes::SPECULAR } else { glossy };
        }
        Lobes(l)
    }

    fn eval(&self, wo: V3, wi: V3) -> Rgb {
        let (wo, wi, inside) = self.orient(wo, wi);
        self.eval_oriented(wo, wi, inside)
    }

    fn pdf(&self, wo: V3, wi: V3) -> f32 {
        let (wo, wi, inside) = self.orient(wo, wi);
        self.pdf_oriented(wo, wi, inside)
    }

    fn sample(&self, wo: V3, u: [f32; 3]) -> Option<BrdfSample> {
        if wo.z == 0.0 {
            return None;
        }
        let flip = wo.z < 0.0;
        let (wo_o, _, inside) = self.orient(wo, V3::Z);
        let (wi, lobe, weight, pdf, eta) = self.sample_oriented(wo_o, u, inside)?;
        Some(BrdfSample {
            wi: if flip { mirror_z(wi) } else { wi },
            weight,
            pdf,
            lobe: Lobes(lobe),
            eta,
        })
    }
}

impl GltfBrdf for GltfPbr {
    fn create_gltf(
        _material: &MaterialParams,
        gltf: &GltfMaterial,
        options: &mut Params,
    ) -> Result<Self, String> {
        let roughness = match options.number("roughness")? {
            Some(r) if (0.0..=1.0).contains(&r) => Some(r as f32),
            Some(r) => return Err(format!("option `roughness` must be in [0, 1], got {r}")),
            None => None,
        };
        // glTF's ior is at least 1; a seed material may be the denser
        // side's (ior < 1: total internal reflection from outside).
        if !(gltf.ior > 0.0) || !gltf.ior.is_finite() {
            return Err(format!("ior must be > 0 and finite, got {}", gltf.ior));
        }
        let c = gltf.base_color;
        if !c.is_finite() || c.r < 0.0 || c.g < 0.0 || c.b < 0.0 {
            return Err(format!(
                "base colour must be finite and non-negative, got [{}, {}, {}]",
                c.r, c.g, c.b
            ));
        }
        let coat = CoatAlbedo::for_ior(gltf.ior);
        Ok(GltfPbr::from_factors(*gltf, roughness, &Texel::ONE, coat))
    }

    fn bind(&self, texel: &Texel) -> Self {
        GltfPbr::from_factors(self.factors, self.roughness_override, texel, self.coat)
    }
}

export_gltf_brdf!(GltfPbr);

#[cfg(test)]
mod tests;

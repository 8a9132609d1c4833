//! The seed's micro-facet material, shared by the `phong`, `ggx` and
//! `beckmann` plugins (and open to any plugin with another distribution):
//! `f = Kd/π + reflection + transmission`, with reflection
//! `D G F / (4 |wi·N| |wo·N|)` and transmission after Walter et al. 2007.
//!
//! Conventions (local frame, `N = +Z` the outward normal; `wo` to the viewer,
//! `wi` to the light): `η_o` is the index on `wo`'s side, `η_i` on `wi`'s.
//! The transmission term is the radiance form of Walter's eq. 21,
//! `|wi·m||wo·m| η_o² (1−F) D G / (|wi·N||wo·N| (η_i (wi·m) + η_o (wo·m))²)`,
//! which satisfies `f(wo, wi)/η_o² = f(wi, wo)/η_i²`. (The seed's report
//! writes the numerator with the index of `wi`'s side, the adjoint,
//! importance form; this module follows the paper, see docs/model.md.)
//! Beer's law is the integrator's.
//!
//! Lobes are chosen as the seed does, by `|Kd|`, `|Ks|`, `|Kt|`, each over
//! their sum, so an absent lobe has probability exactly 0; the
//! transmission lobe turns into reflection under total internal reflection
//! and, in both Fresnel modes, also reflects with probability `F` (the mean
//! of Schlick's RGB), so that the glass's own reflection is sampled even
//! when `Ks = 0`. `pdf` is
//! always the full mixture, and `sample`'s weight is `f |cos| / pdf`.

// Negated comparisons (`!(x > 0.0)`) are deliberate: they also reject NaN.
#![allow(clippy::neg_cmp_op_on_partial_ord)]
#![warn(missing_docs)]

use snell_plugin::Params;
use snell_plugin::{BrdfSample, Lobes, MaterialParams};
use snell_plugin::{Rgb, V3};
use std::f32::consts::{FRAC_1_PI, PI};

/// A micro-facet normal distribution with its Smith shadowing term.
pub trait Distribution: Copy + Send + Sync + 'static {
    /// True if [`Distribution::sample_visible`] is implemented.
    const HAS_VNDF: bool = false;
    /// `D(m)`, zero for `m.z <= 0`.
    fn d(&self, m: V3) -> f32;
    /// Smith `G1(v, m)`, zero when `(v·m)/(v·N) <= 0`.
    fn g1(&self, v: V3, m: V3) -> f32;
    /// Samples `m` with density `D(m) |m·N|`.
    fn sample_m(&self, u1: f32, u2: f32) -> V3;
    /// Samples `m` with density `G1(v, m) max(0, v·m) D(m) / v.z` for `v.z > 0`
    /// (visible normals), if the distribution supports it.
    fn sample_visible(&self, _v: V3, _u1: f32, _u2: f32) -> Option<V3> {
        None
    }
}

/// tan²θ from the components: `1 − cos²` would cancel near the normal,
/// where smooth surfaces put all their mass.
#[inline]
fn tan2(v: V3) -> f32 {
    (v.x * v.x + v.y * v.y) / (v.z * v.z)
}

#[inline]
fn chi_plus(v: V3, m: V3) -> bool {
    v.dot(m) * v.z > 0.0
}

/// The rational approximation of Smith's G1 for Beckmann-like distributions (Walter et al. 2007, eq. 27).
#[inline]
fn rational_g1(b: f32) -> f32 {
    if b >= 1.6 {
        1.0
    } else {
        (3.535 * b + 2.181 * b * b) / (1.0 + 2.276 * b + 2.577 * b * b)
    }
}

#[inline]
fn spherical(cos_t: f32, phi: f32) -> V3 {
    let sin_t = (1.0 - cos_t * cos_t).max(0.0).sqrt();
    V3::new(sin_t * phi.cos(), sin_t * phi.sin(), cos_t)
}

/// Normalised Phong distribution, `D = (α+2)/(2π) cos^α θm`.
#[derive(Clone, Copy, Debug)]
pub struct Phong {
    /// the Phong exponent
    pub alpha: f32,
}

impl Distribution for Phong {
    fn d(&self, m: V3) -> f32 {
        if m.z <= 0.0 {
            return 0.0;
        }
        (self.alpha + 2.0) / (2.0 * PI) * m.z.powf(self.alpha)
    }
    fn g1(&self, v: V3, m: V3) -> f32 {
        if !chi_plus(v, m) {
            return 0.0;
        }
        let t = tan2(v).sqrt();
        if t == 0.0 {
            return 1.0;
        }
        rational_g1((self.alpha / 2.0 + 1.0).sqrt() / t)
    }
    /// cos θm = u^(1/(α+2)): the density D(m) cos θm that `pdf` assumes.
    /// (The seed's report gives u^(1/(α+1)), which has density ∝ cos^α θm
    /// and disagrees with its own pdf; the chi-square test tells them
    /// apart. See docs/model.md.)
    fn sample_m(&self, u1: f32, u2: f32) -> V3 {
        spherical(u1.powf(1.0 / (self.alpha + 2.0)), 2.0 * PI * u2)
    }
}

/// Beckmann distribution, `D = exp(−tan²θm / a²) / (π a² cos⁴θm)`.
#[derive(Clone, Copy, Debug)]
pub struct Beckmann {
    /// roughness
    pub a: f32,
}

impl Distribution for Beckmann {
    fn d(&self, m: V3) -> f32 {
        if m.z <= 0.0 {
            return 0.0;
        }
        let a2 = self.a * self.a;
        let c2 = m.z * m.z;
        let v = (-tan2(m) / a2).exp() / (PI * a2 * c2 * c2);
        if v.is_finite() { v } else { 0.0 }
    }
    fn g1(&self, v: V3, m: V3) -> f32 {
        if !chi_plus(v, m) {
            return 0.0;
        }
        let t = tan2(v).sqrt();
        if t == 0.0 {
            return 1.0;
        }
        rational_g1(1.0 / (self.a * t))
    }
    fn sample_m(&self, u1: f32, u2: f32) -> V3 {
        let t2 = -self.a * self.a * (1.0 - u1).max(f32::MIN_POSITIVE).ln();
        spherical(1.0 / (1.0 + t2).sqrt(), 2.0 * PI * u2)
    }
}

/// GGX (Trowbridge–Reitz), `D = a² / (π cos⁴θm (a² + tan²θm)²)`.
#[derive(Clone, Copy, Debug)]
pub struct Ggx {
    /// roughness
    pub a: f32,
}

impl Distribution for Ggx {
    const HAS_VNDF: bool = true;
    fn d(&self, m: V3) -> f32 {
        if m.z <= 0.0 {
            return 0.0;
        }
        // a² / (π (a² cos²θm + sin²θm)²), with sin² from the components so
        // that it stays exact for tiny a near the normal.
        let a2 = self.a * self.a;
        let k = a2 * m.z * m.z + (m.x * m.x + m.y * m.y);
        a2 / (PI * k * k)
    }
    fn g1(&self, v: V3, m: V3) -> f32 {
        if !chi_plus(v, m) {
            return 0.0;
        }
        2.0 / (1.0 + (1.0 + self.a * self.a * tan2(v)).sqrt())
    }
    fn sample_m(&self, u1: f32, u2: f32) -> V3 {
        // tan θ = a sqrt(u1 / (1 − u1)), written through cos² to avoid 0/0.
        let a2 = self.a * self.a;
        let c2 = (1.0 - u1) / (1.0 + (a2 - 1.0) * u1);
        spherical(c2.max(0.0).sqrt(), 2.0 * PI * u2)
    }
    /// Heitz 2018, "Sampling the GGX distribution of visible normals".
    fn sample_visible(&self, v: V3, u1: f32, u2: f32) -> Option<V3> {
        let vh = V3::new(self.a * v.x, self.a * v.y, v.z).normalize();
        let l2 = vh.x * vh.x + vh.y * vh.y;
        let t1 = if l2 > 0.0 {
            V3::new(-vh.y, vh.x, 0.0) * (1.0 / l2.sqrt())
        } else {
            V3::new(1.0, 0.0, 0.0)
        };
        let t2 = vh.cross(t1);
        let r = u1.sqrt();
        let phi = 2.0 * PI * u2;
        let p1 = r * phi.cos();
        let s = 0.5 * (1.0 + vh.z);
        let p2 = (1.0 - s) * (1.0 - p1 * p1).max(0.0).sqrt() + s * r * phi.sin();
        let nh = t1 * p1 + t2 * p2 + vh * (1.0 - p1 * p1 - p2 * p2).max(0.0).sqrt();
        let m = V3::new(self.a * nh.x, self.a * nh.y, nh.z.max(0.0)).normalize();
        (m.z > 0.0).then_some(m)
    }
}

/// How reflectance at a micro-facet is computed.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Fresnel {
    /// the seed: Schlick's approximation with `F0 = Ks`
    Schlick,
    /// exact dielectric Fresnel from the material's ior
    Dielectric,
}

/// How micro-facet normals are sampled.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Sampling {
    /// the seed: `D(m) |m·N|`
    Seed,
    /// visible normals (Heitz 2018), where the distribution has it
    Vndf,
}

/// Exact Fresnel reflectance of a dielectric interface for `cos_i` on the
/// side of index 1, `eta` the other side's index relative to it; 1 under
/// total internal reflection.
#[inline]
pub fn fresnel_dielectric(cos_i: f32, eta: f32) -> f32 {
    let (cos_i, eta) = if cos_i < 0.0 {
        (-cos_i, 1.0 / eta)
    } else {
        (cos_i, eta)
    };
    let sin2_t = (1.0 - cos_i * cos_i).max(0.0) / (eta * eta);
    if sin2_t >= 1.0 {
        return 1.0;
    }
    let cos_t = (1.0 - sin2_t).max(0.0).sqrt();
    let r_par = (eta * cos_i - cos_t) / (eta * cos_i + cos_t);
    let r_perp = (cos_i - eta * cos_t) / (cos_i + eta * cos_t);
    0.5 * (r_par * r_par + r_perp * r_perp)
}

/// A cosine-distributed direction on `wo`'s side of the surface.
#[inline]
fn lambert_direction(wo: V3, u: [f32; 3]) -> V3 {
    let mut wi = snell_plugin::sampling::cosine_hemisphere(u[0], u[1]);
    if wo.z < 0.0 {
        wi.z = -wi.z;
    }
    wi
}

/// Refracts `wo` through the micro-normal `m` (Snell's law); `eta` = η_o/η_i.
/// `None` under total internal reflection.
#[inline]
pub fn refract(wo: V3, m: V3, eta: f32) -> Option<V3> {
    let c = wo.dot(m);
    let r = 1.0 - eta * eta * (1.0 - c * c);
    if r < 0.0 {
        return None;
    }
    // wi = (η c − sign(c) √r) m − η wo, the seed's formula with the sign taken
    // from wo·m (the side of the micro-facet wo sees).
    let s = if c >= 0.0 { 1.0 } else { -1.0 };
    Some((m * (eta * c - s * r.sqrt()) - wo * eta).normalize())
}

/// The generalised half vector of a refraction pair (Walter et al. 2007,
/// eq. 16), facing +Z; `eo`, `ei` are the indices on wo's and wi's sides.
/// `None` if the pair is not a consistent refraction (back-facing micro-facets).
#[inline]
pub fn refraction_half(wo: V3, wi: V3, eo: f32, ei: f32) -> Option<V3> {
    let mut m = (wo * eo + wi * ei).normalize();
    if !(m.length() > 0.0) {
        return None;
    }
    if m.z < 0.0 {
        m = -m;
    }
    if wo.dot(m) * wo.z <= 0.0 || wi.dot(m) * wi.z <= 0.0 || m.z == 0.0 {
        return None;
    }
    Some(m)
}

/// Walter et al.'s rough refraction at micro-normal `m` without its
/// Fresnel factor, in radiance form:
/// `|wi·m||wo·m| η_o² D G / (|wi·N||wo·N| (η_i wi·m + η_o wo·m)²)`;
/// 0 where that is not a positive finite number.
#[inline]
pub fn refraction_term<D: Distribution>(dist: &D, wo: V3, wi: V3, m: V3, eo: f32, ei: f32) -> f32 {
    let (dm_i, dm_o) = (wi.dot(m), wo.dot(m));
    let denom = ei * dm_i + eo * dm_o;
    if denom == 0.0 {
        return 0.0;
    }
    let g = dist.g1(wo, m) * dist.g1(wi, m);
    let t = (dm_i * dm_o).abs() * eo * eo * dist.d(m) * g / ((wi.z * wo.z).abs() * denom * denom);
    if t > 0.0 && t.is_finite() { t } else { 0.0 }
}

/// `dω_m / dω_i` of a refraction pair: `η_i² |wi·m| / (η_i wi·m + η_o wo·m)²`.
#[inline]
pub fn refraction_jacobian(wo: V3, wi: V3, m: V3, eo: f32, ei: f32) -> f32 {
    let denom = ei * wi.dot(m) + eo * wo.dot(m);
    ei * ei * wi.dot(m).abs() / (denom * denom)
}

#[inline]
fn reflect(wo: V3, m: V3) -> V3 {
    m * (2.0 * wo.dot(m)) - wo
}

/// The three lobes of the seed's material.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
enum Lobe {
    Diffuse,
    Reflection,
    Transmission,
}

/// Lobe probabilities proportional to the lobes' weights `|Kd|`, `|Ks|`,
/// `|Kt|`, each divided by their sum: a zero weight gives exactly zero (never
/// a rounding residue of `1 − p_d − p_s`, whose reciprocal would weigh a
/// sample of an absent lobe by ~1e8). A material with no lobe is diffuse.
pub fn lobe_probabilities(nd: f32, ns: f32, nt: f32) -> [f32; 3] {
    let sum = nd + ns + nt;
    if sum > 0.0 && sum.is_finite() {
        [nd / sum, ns / sum, nt / sum]
    } else {
        [1.0, 0.0, 0.0]
    }
}

/// Picks a lobe with probabilities `p` by the uniform `u` and returns `u`
/// rescaled to a uniform within that lobe. The last lobe present takes
/// whatever rounding leaves of `[0, 1)`, so an absent lobe (probability 0) is
/// never picked, even where `p` sums to 1 − 1 ulp.
#[inline]
fn pick_lobe(p: [f32; 3], u: f32) -> (Lobe, f32) {
    let [pd, pr, pt] = p;
    let within = |lo: f32, w: f32| {
        if w > 0.0 {
            ((u - lo) / w).clamp(0.0, 1.0 - f32::EPSILON / 2.0)
        } else {
            0.0
        }
    };
    if u < pd || (pr == 0.0 && pt == 0.0) {
        (Lobe::Diffuse, within(0.0, pd))
    } else if u < pd + pr || pt == 0.0 {
        (Lobe::Reflection, within(pd, pr))
    } else {
        (Lobe::Transmission, within(pd + pr, pt))
    }
}

/// The seed's full material with distribution `D`.
#[derive(Clone, Copy, Debug)]
pub struct Microfacet<D: Distribution> {
    /// diffuse reflectance
    pub kd: Rgb,
    /// specular reflectance (Schlick's F0)
    pub ks: Rgb,
    /// index of refraction inside
    pub ior: f32,
    /// the distribution
    pub dist: D,
    /// Fresnel mode
    pub fresnel: Fresnel,
    /// sampling of micro-normals
    pub sampling: Sampling,
    /// lobe probabilities (diffuse, reflection, transmission)
    pub p: [f32; 3],
    /// roughness below [`SMOOTH_A`]: the glossy lobes are their delta
    /// limits (a perfect mirror and smooth refraction), sampled exactly
    pub smooth: bool,
}

/// Roughness below which a surface is perfectly smooth. Finite lobes this
/// narrow are spikes no light sample can find and f32 cannot resolve; their
/// delta limits give the same images with no noise and no huge values.
pub const SMOOTH_A: f32 = 1e-4;

/// Options shared by the micro-facet plugins, read from `[materials.params]`.
pub const OPTIONS: &[&str] = &["fresnel", "roughness", "sampling"];

impl<D: Distribution> Microfacet<D> {
    /// Builds the material; `make` turns (roughness a, Phong exponent) into the distribution.
    pub fn create(
        m: &MaterialParams,
        options: &mut Params,
        default_sampling: Sampling,
        make: impl Fn(f32, f32) -> D,
    ) -> Result<Self, String> {
        let fresnel = match options.string("fresnel")?.unwrap_or("schlick") {
            "schlick" => Fresnel::Schlick,
            "dielectric" => Fresnel::Dielectric,
            o => {
                return Err(format!(
                    "option `fresnel` must be \"schlick\" or \"dielectric\", got \"{o}\""
                ));
            }
        };
        let sampling = match options.string("sampling")? {
            None => default_sampling,
            Some("seed") => Sampling::Seed,
            Some("vndf") if D::HAS_VNDF => Sampling::Vndf,
            Some("vndf") => return Err("option `sampling = \"vndf\"` needs a distribution with visible-normal sampling (ggx)".into()),
            Some(o) => return Err(format!("option `sampling` must be \"seed\" or \"vndf\", got \"{o}\"")),
        };
        // Roughness directly, or the seed's a = sqrt(2 / (alpha + 2)).
        let (a, alpha) = match options.number("roughness")? {
            Some(r) if r > 0.0 && r.is_finite() => (r as f32, 2.0 / (r * r) as f32 - 2.0),
            Some(0.0) => (0.0, f32::INFINITY),
            Some(r) => return Err(format!("option `roughness` must be >= 0, got {r}")),
            None => ((2.0 / (m.alpha + 2.0)).sqrt(), m.alpha),
        };
        if !(m.ior > 0.0) {
            return Err(format!("ior must be > 0, got {}", m.ior));
        }
        for (name, k) in [("Kd", m.kd), ("Ks", m.ks), ("Kt", m.kt)] {
            if !k.is_finite() || k.r < 0.0 || k.g < 0.0 || k.b < 0.0 {
                return Err(format!("{name} must be finite and >= 0, got {k}"));
            }
        }
        if !(m.alpha >= 0.0) {
            return Err(format!("alpha must be >= 0, got {}", m.alpha));
        }
        let p = lobe_probabilities(m.kd.norm(), m.ks.norm(), m.kt.norm());
        Ok(Microfacet {
            kd: m.kd,
            ks: m.ks,
            ior: m.ior,
            dist: make(
                a.max(SMOOTH_A),
                alpha.clamp(0.0, 2.0 / (SMOOTH_A * SMOOTH_A)),
            ),
            fresnel,
            sampling,
            p,
            smooth: !(a >= SMOOTH_A),
        })
    }

    /// Only the Lambert lobe is present (Ks = Kt = 0): the seed's material
    /// reduces to `diffuse`, and costs what it costs.
    #[inline]
    fn lambert_only(&self) -> bool {
        self.p[1] == 0.0 && self.p[2] == 0.0
    }

    /// Index-matched: refraction leaves every direction unchanged, whatever
    /// the micro-normal, so transmission is the delta lobe wi = −wo (and the
    /// generalised half vector, undefined there, is never formed).
    #[inline]
    fn index_matched(&self) -> bool {
        (self.ior - 1.0).abs() < 1e-4
    }

    /// Lobe flags.
    pub fn lobes(&self) -> Lobes {
        let mut l = 0;
        if self.p[0] > 0.0 {
            l |= Lobes::DIFFUSE | Lobes::REFLECTION;
        }
        let glossy = if self.smooth {
            Lobes::SPECULAR
        } else {
            Lobes::GLOSSY
        };
        if self.p[1] > 0.0 || self.p[2] > 0.0 {
            l |= glossy | Lobes::REFLECTION;
        }
        if self.p[2] > 0.0 {
            l |= Lobes::TRANSMISSION
                | if self.index_matched() {
                    Lobes::SPECULAR
                } else {
                    glossy
                };
        }
        Lobes(l)
    }

    /// (η_o, η_i): indices on wo's side and on the other side. An opaque
    /// material (no transmission lobe) has no inside: seen from behind (a
    /// flat label, a backdrop, an open mesh) it is the same interface from
    /// air, not the inside of a dielectric, whose total internal reflection
    /// would reflect everything beyond the critical angle and raise its
    /// albedo to Kd + 1.
    #[inline]
    fn etas(&self, wo: V3) -> (f32, f32) {
        if wo.z > 0.0 || self.p[2] == 0.0 {
            (1.0, self.ior)
        } else {
            (self.ior, 1.0)
        }
    }

    /// Whether the reflection term is in `f`: the reflection lobe, or the
    /// interface of a transmissive material, which reflects the F its
    /// transmission loses (in both Fresnel modes: the seed's Schlick form
    /// scaled transmission by 1 − F and reflected F nowhere, so Ks = 0
    /// glass lost F at every crossing and everything beyond the critical
    /// angle — its flux albedo from inside at cos −0.6 was 0.14, not 0.88).
    #[inline]
    fn has_reflection(&self) -> bool {
        self.p[1] > 0.0 || self.p[2] > 0.0
    }

    /// Fresnel reflectance at micro-normal `m` seen from `wo` (RGB for Schlick).
    #[inline]
    fn f_term(&self, wo: V3, m: V3) -> Rgb {
        match self.fresnel {
            Fresnel::Schlick => {
                // Schlick's curve in the cosine of the lower-index side (1
                // beyond the critical angle): the same value for a facet's
                // reflection and refraction and for both directions of a
                // refraction pair, so energy and reciprocity hold.
                let (eo, ei) = self.etas(wo);
                let c = wo.dot(m).abs();
                let c = if eo > ei {
                    let sin2_t = (eo / ei) * (eo / ei) * (1.0 - c * c);
                    if sin2_t >= 1.0 {
                        return Rgb::WHITE;
                    }
                    (1.0 - sin2_t).sqrt()
                } else {
                    c
                };
                let d = (1.0 - c).clamp(0.0, 1.0);
                let d5 = d * d * d * d * d;
                self.ks + (Rgb::WHITE + self.ks * -1.0) * d5
            }
            Fresnel::Dielectric => {
                let (eo, ei) = self.etas(wo);
                Rgb::splat(fresnel_dielectric(wo.dot(m).abs(), ei / eo))
            }
        }
    }

    /// Probability that the transmission lobe reflects at `m`: its Fresnel
    /// reflectance (the mean of Schlick's RGB; 1 beyond the critical angle).
    #[inline]
    fn q_reflect(&self, wo: V3, m: V3) -> f32 {
        match self.fresnel {
            Fresnel::Dielectric => {
                let (eo, ei) = self.etas(wo);
                fresnel_dielectric(wo.dot(m).abs(), ei / eo)
            }
            Fresnel::Schlick => {
                let f = self.f_term(wo, m);
                ((f.r + f.g + f.b) / 3.0).clamp(0.0, 1.0)
            }
        }
    }

    /// Density of the sampled micro-normal `m` given `wo`.
    #[inline]
    fn pdf_m(&self, wo: V3, m: V3) -> f32 {
        if self.sampling == Sampling::Vndf {
            let v = if wo.z < 0.0 { -wo } else { wo };
            return self.dist.g1(v, m) * v.dot(m).max(0.0) * self.dist.d(m) / v.z;
        }
        self.dist.d(m) * m.z
    }

    #[inline]
    fn sample_m(&self, wo: V3, u1: f32, u2: f32) -> Option<V3> {
        if self.sampling == Sampling::Vndf {
            let v = if wo.z < 0.0 { -wo } else { wo };
            return self.dist.sample_visible(v, u1, u2);
        }
        let m = self.dist.sample_m(u1, u2);
        (m.z > 0.0).then_some(m)
    }

    /// The generalised half vector of a refraction pair ([`refraction_half`]).
    #[inline]
    fn half_t(&self, wo: V3, wi: V3) -> Option<V3> {
        let (eo, ei) = self.etas(wo);
        refraction_half(wo, wi, eo, ei)
    }

    /// `f(wo, wi)` without the cosine.
    pub fn eval(&self, wo: V3, wi: V3) -> Rgb {
        let (co, ci) = (wo.z, wi.z);
        if co == 0.0 || ci == 0.0 {
            return Rgb::BLACK;
        }
        if co * ci > 0.0 {
            let mut f = self.kd * FRAC_1_PI;
            if self.has_reflection() && !self.smooth {
                let mut m = (wo + wi).normalize();
                if m.z < 0.0 {
                    m = -m;
                }
                if m.z > 0.0 {
                    let g = self.dist.g1(wo, m) * self.dist.g1(wi, m);
                    let s = self.dist.d(m) * g / (4.0 * ci.abs() * co.abs());
                    if s > 0.0 && s.is_finite() {
                        f += self.f_term(wo, m) * s;
                    }
                }
            }
            return f;
        }
        if self.p[2] <= 0.0 || self.index_matched() || self.smooth {
            return Rgb::BLACK;
        }
        let Some(m) = self.half_t(wo, wi) else {
            return Rgb::BLACK;
        };
        // A refraction pair at the critical angle can test as total internal
        // reflection in floating point; it then carries no transmission,
        // exactly as `pdf` sees it.
        if self.q_reflect(wo, m) >= 1.0 {
            return Rgb::BLACK;
        }
        let (eo, ei) = self.etas(wo);
        let t = refraction_term(&self.dist, wo, wi, m, eo, ei);
        if t == 0.0 {
            return Rgb::BLACK;
        }
        (Rgb::WHITE + self.f_term(wo, m) * -1.0) * t
    }

    /// Solid-angle pdf of `sample` producing `wi` (the full lobe mixture).
    pub fn pdf(&self, wo: V3, wi: V3) -> f32 {
        let (co, ci) = (wo.z, wi.z);
        if co == 0.0 || ci == 0.0 {
            return 0.0;
        }
        if co * ci > 0.0 {
            let mut pdf = self.p[0] * ci.abs() * FRAC_1_PI;
            if self.lambert_only() {
                return pdf;
            }
            let mut m = (wo + wi).normalize();
            if m.z < 0.0 {
                m = -m;
            }
            if m.z > 0.0 && wo.dot(m) * co > 0.0 && !self.smooth {
                let q = self.p[1] + self.p[2] * self.q_reflect(wo, m);
                if q > 0.0 {
                    let pr = self.pdf_m(wo, m) / (4.0 * wi.dot(m).abs());
                    if pr.is_finite() {
                        pdf += q * pr;
                    }
                }
            }
            return pdf;
        }
        if self.p[2] <= 0.0 || self.index_matched() || self.smooth {
            return 0.0;
        }
        let Some(m) = self.half_t(wo, wi) else {
            return 0.0;
        };
        let (eo, ei) = self.etas(wo);
        let jac = refraction_jacobian(wo, wi, m, eo, ei);
        let pt = self.p[2] * (1.0 - self.q_reflect(wo, m)) * self.pdf_m(wo, m) * jac;
        if pt.is_finite() { pt.max(0.0) } else { 0.0 }
    }

    /// Samples `wi`: lobe by `u[2]`, then the lobe's direction.
    pub fn sample(&self, wo: V3, u: [f32; 3]) -> Option<BrdfSample> {
        if wo.z == 0.0 {
            return None;
        }
        let pt = self.p[2];
        if self.lambert_only() {
            // Model only what the material needs: f cos / pdf = Kd exactly.
            let wi = lambert_direction(wo, u);
            if wi.z == 0.0 {
                return None;
            }
            return Some(BrdfSample {
                wi,
                weight: self.kd,
                pdf: wi.z.abs() * FRAC_1_PI,
                lobe: Lobes(Lobes::DIFFUSE | Lobes::REFLECTION),
                eta: 1.0,
            });
        }
        let (lobe, u_lobe) = pick_lobe(self.p, u[2]);
        if self.index_matched() && lobe == Lobe::Transmission {
            // Straight through; its probability is the lobe's, p_t.
            let f = Rgb::WHITE + self.f_term(wo, V3::Z) * -1.0;
            return Some(BrdfSample {
                wi: -wo,
                weight: f * (1.0 / pt),
                pdf: pt,
                lobe: Lobes(Lobes::SPECULAR | Lobes::TRANSMISSION),
                eta: 1.0,
            });
        }
        if self.smooth && lobe != Lobe::Diffuse {
            return self.sample_smooth(wo, lobe, u_lobe);
        }
        let (wi, lobe) = if lobe == Lobe::Diffuse {
            (lambert_direction(wo, u), Lobes::DIFFUSE | Lobes::REFLECTION)
        } else {
            let m = self.sample_m(wo, u[0], u[1])?;
            // A micro-facet that faces away from wo scatters nothing (the
            // pdf counts only facets wo can see).
            if wo.dot(m) * wo.z <= 0.0 {
                return None;
            }
            if lobe == Lobe::Reflection {
                (reflect(wo, m), Lobes::GLOSSY | Lobes::REFLECTION)
            } else {
                // Reuse the lobe uniform to choose reflection at the interface.
                let (eo, ei) = self.etas(wo);
                if u_lobe < self.q_reflect(wo, m) {
                    (reflect(wo, m), Lobes::GLOSSY | Lobes::REFLECTION)
                } else {
                    match refract(wo, m, eo / ei) {
                        Some(wi) => (wi, Lobes::GLOSSY | Lobes::TRANSMISSION),
                        None => (reflect(wo, m), Lobes::GLOSSY | Lobes::REFLECTION),
                    }
                }
            }
        };
        if !wi.is_finite() || wi.z == 0.0 {
            return None;
        }
        // Reflections must stay on wo's side and refractions cross over.
        let crossed = wi.z * wo.z < 0.0;
        if crossed != (lobe & Lobes::TRANSMISSION != 0) {
            return None;
        }
        let pdf = self.pdf(wo, wi);
        if !(pdf > 0.0) || !pdf.is_finite() {
            return None;
        }
        let weight = self.eval(wo, wi) * (wi.z.abs() / pdf);
        if !weight.is_finite() {
            return None;
        }
        let (eo, ei) = self.etas(wo);
        Some(BrdfSample {
            wi,
            weight,
            pdf,
            lobe: Lobes(lobe),
            eta: if wo.z * wi.z < 0.0 { ei / eo } else { 1.0 },
        })
    }
}

impl<D: Distribution> Microfacet<D> {
    /// Samples the delta lobes of a smooth surface: the mirror direction
    /// with probability `p_r + p_t F` (the ks lobe, and the interface's
    /// Fresnel reflection within the transmission lobe), else the refracted
    /// one; `u` is uniform within the chosen `lobe`. The returned pdf is that
    /// discrete probability, the weight the delta mass over it: `F / p` for
    /// the mirror, `(1 − F) (η_o/η_i)² / p` for refraction (radiance form).
    fn sample_smooth(&self, wo: V3, lobe: Lobe, u: f32) -> Option<BrdfSample> {
        let [_, pr, pt] = self.p;
        let q = if pt > 0.0 {
            self.q_reflect(wo, V3::Z)
        } else {
            0.0
        };
        let p_reflect = pr + pt * q;
        if lobe == Lobe::Reflection || u < q {
            let wi = V3::new(-wo.x, -wo.y, wo.z);
            let f = if self.has_reflection() {
                self.f_term(wo, V3::Z)
            } else {
                Rgb::BLACK
            };
            return Some(BrdfSample {
                wi,
                weight: f * (1.0 / p_reflect),
                pdf: p_reflect,
                lobe: Lobes(Lobes::SPECULAR | Lobes::REFLECTION),
                eta: 1.0,
            });
        }
        let p_refract = pt * (1.0 - q);
        if !(p_refract > 0.0) {
            return None;
        }
        let (eo, ei) = self.etas(wo);
        let wi = refract(wo, V3::Z, eo / ei)?;
        let f = Rgb::WHITE + self.f_term(wo, V3::Z) * -1.0;
        let r = eo / ei;
        Some(BrdfSample {
            wi,
            weight: f * (r * r / p_refract),
            pdf: p_refract,
            lobe: Lobes(Lobes::SPECULAR | Lobes::TRANSMISSION),
            eta: ei / eo,
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use snell_brdf_test::{self as conformance, Config, Subject};

    impl<D: Distribution> Subject for Microfacet<D> {
        fn eval(&self, wo: V3, wi: V3) -> Rgb {
            Microfacet::eval(self, wo, wi)
        }
        fn pdf(&self, wo: V3, wi: V3) -> f32 {
            Microfacet::pdf(self, wo, wi)
        }
        fn sample(&self, wo: V3, u: [f32; 3]) -> Option<BrdfSample> {
            Microfacet::sample(self, wo, u)
        }
    }

    fn material<D: Distribution>(
        dist: D,
        kd: f32,
        ks: f32,
        kt: f32,
        ior: f32,
        fresnel: Fresnel,
        sampling: Sampling,
    ) -> Microfacet<D> {
        let s = kd + ks + kt;
        Microfacet {
            kd: Rgb::splat(kd),
            ks: Rgb::splat(ks),
            ior,
            dist,
            fresnel,
            sampling,
            p: [kd / s, ks / s, kt / s],
            smooth: false,
        }
    }

    /// Flux albedo from `wo` by the material's own samples (64³ midpoints).
    fn flux_albedo<D: Distribution>(m: &Microfacet<D>, wo: V3) -> f64 {
        let n = 64;
        let mut sum = 0.0f64;
        for k in 0..n * n * n {
            let u = [k % n, k / n % n, k / (n * n)].map(|i| (i as f32 + 0.5) / n as f32);
            if let Some(s) = m.sample(wo, u) {
                sum += (s.weight.r * conformance::flux_factor(wo, s.wi, m.ior)) as f64;
            }
        }
        sum / (n * n * n) as f64
    }

    #[test]
    fn schlick_glass_reflects_what_it_does_not_transmit() {
        // Ks = 0 glass (GGX a = 0.2): the seed's Schlick form reflected no
        // F and nothing past the critical angle, so from inside at cos −0.5
        // its flux albedo was 0.078; reflecting them, it loses only what
        // single scattering loses, as exact Fresnel does.
        let c = 0.5f32;
        for wo in [
            V3::new((1.0 - c * c).sqrt(), 0.0, -c),
            V3::new((1.0 - c * c).sqrt(), 0.0, c),
        ] {
            let [schlick, dielectric] = [Fresnel::Schlick, Fresnel::Dielectric].map(|f| {
                flux_albedo(
                    &material(Ggx { a: 0.2 }, 0.0, 0.0, 1.0, 1.5, f, Sampling::Vndf),
                    wo,
                )
            });
            assert!(schlick > 0.85 && schlick <= 1.0, "wo {wo:?}: {schlick}");
            assert!(
                (schlick - dielectric).abs() < 0.03,
                "wo {wo:?}: {schlick} vs {dielectric}"
            );
        }
    }

    /// Weak white furnace: ∫ G1(wo, m) max(0, wo·m) D(m) dm = cos θo.
    fn weak_furnace<D: Distribution>(d: D, name: &str) {
        for cos_o in [1.0f32, 0.7, 0.3, 0.05] {
            let wo = V3::new((1.0 - cos_o * cos_o).sqrt(), 0.0, cos_o);
            let (nt, np) = (2000, 200);
            let mut sum = 0.0f64;
            for i in 0..nt {
                // integrate over cos θm in (0, 1], finer near 1 where D peaks
                let t = (i as f64 + 0.5) / nt as f64;
                let cm = 1.0 - t * t;
                let dcm = 2.0 * t / nt as f64;
                for j in 0..np {
                    let phi = (j as f64 + 0.5) / np as f64 * 2.0 * std::f64::consts::PI;
                    let sm = (1.0 - cm * cm).max(0.0).sqrt();
                    let m = V3::new((sm * phi.cos()) as f32, (sm * phi.sin()) as f32, cm as f32);
                    let v = d.g1(wo, m) as f64 * (wo.dot(m).max(0.0) as f64) * d.d(m) as f64;
                    sum += v * dcm * (2.0 * std::f64::consts::PI / np as f64);
                }
            }
            // GGX's G1 is exact and Beckmann's is Walter's rational fit
            // (within 1e-3). Phong's D is not Beckmann's, yet the seed puts
            // its exponent into that fit: exact at the normal, it is off by
            // 0.0105 at cos 0.3 and 0.0047 at cos 0.05 for alpha = 6
            // (a = 0.5; measured), so its tolerance grows away from the
            // normal as 0.1 cos (1 − cos).
            let c = cos_o as f64;
            let tol = if name == "phong" {
                1e-3 + 0.1 * c * (1.0 - c)
            } else {
                1e-3
            };
            eprintln!("weak furnace {name} cos {cos_o}: {sum:.5}");
            assert!(
                (sum - cos_o as f64).abs() < tol,
                "{name}: cos {cos_o}: {sum}"
            );
        }
    }

    #[test]
    fn distributions_pass_the_weak_white_furnace() {
        for a in [0.2, 0.5] {
            weak_furnace(Ggx { a }, "ggx");
            weak_furnace(Beckmann { a }, "beckmann");
            weak_furnace(
                Phong {
                    alpha: 2.0 / (a * a) - 2.0,
                },
                "phong",
            );
        }
    }

    fn battery<D: Distribution>(m: &Microfacet<D>, name: &str, energy: bool) {
        let cfg = Config {
            samples: 200_000,
            chi2_tests: 40,
            ior: m.ior,
            energy_conserving: energy,
        };
        for (label, wo) in conformance::wo_grid() {
            for r in conformance::run(m, &format!("{name} {label}"), wo, &cfg) {
                assert!(
                    r.pass,
                    "{} | {} | {} | {}",
                    r.test, r.setting, r.statistic, r.threshold
                );
            }
        }
    }

    #[test]
    fn models_pass_the_battery() {
        for fresnel in [Fresnel::Schlick, Fresnel::Dielectric] {
            // The seed adds Kd/π to the specular terms without weighting, so
            // materials with a diffuse part can exceed albedo 1 at grazing
            // angles (Kd + F > 1): their albedo is reported, not bounded.
            battery(
                &material(Ggx { a: 0.3 }, 0.4, 0.3, 0.0, 1.5, fresnel, Sampling::Vndf),
                "ggx plastic vndf",
                false,
            );
            // A glTF base colour of 0.7 with its 4% specular.
            battery(
                &material(
                    Beckmann { a: 0.5 },
                    0.7,
                    0.04,
                    0.0,
                    1.5,
                    fresnel,
                    Sampling::Seed,
                ),
                "beckmann gltf plastic",
                false,
            );
            battery(
                &material(
                    Ggx { a: 0.3 },
                    0.0,
                    0.04,
                    0.96,
                    1.5,
                    fresnel,
                    Sampling::Seed,
                ),
                "ggx glass seed",
                true,
            );
            battery(
                &material(
                    Ggx { a: 0.3 },
                    0.0,
                    0.04,
                    0.96,
                    1.5,
                    fresnel,
                    Sampling::Vndf,
                ),
                "ggx glass vndf",
                true,
            );
            battery(
                &material(
                    Beckmann { a: 0.4 },
                    0.0,
                    0.04,
                    0.96,
                    0.7,
                    fresnel,
                    Sampling::Seed,
                ),
                "beckmann ior<1",
                true,
            );
            battery(
                &material(
                    Phong { alpha: 20.0 },
                    0.3,
                    0.2,
                    0.5,
                    1.33,
                    fresnel,
                    Sampling::Seed,
                ),
                "phong mix",
                false,
            );
        }
    }

    /// A lobe of zero weight has probability exactly 0 and is never picked,
    /// for the base colours glTF files use most (Ks 0.04 beside Kd 0.3 … 1,
    /// where `1 − p_d − p_s` rounds to 2.6e-8 in f32), and the probabilities
    /// sum to 1 within an ulp.
    #[test]
    fn absent_lobes_have_probability_zero() {
        let one_minus = 1.0 - f32::EPSILON / 2.0;
        for kd in [0.3f32, 0.5, 0.7, 0.8, 1.0] {
            for ks in [0.0f32, 0.04, 0.5] {
                let mp = MaterialParams {
                    kd: Rgb::splat(kd),
                    ks: Rgb::splat(ks),
                    alpha: 50.0,
                    kt: Rgb::BLACK,
                    ior: 1.5,
                    attenuation: Rgb::WHITE,
                };
                for fresnel in [Fresnel::Schlick, Fresnel::Dielectric] {
                    let empty = snell_plugin::abi::ParamList {
                        ptr: std::ptr::null(),
                        len: 0,
                    };
                    // SAFETY: an empty list.
                    let mut options = unsafe { Params::from_abi(empty) };
                    let mut m =
                        Microfacet::create(&mp, &mut options, Sampling::Vndf, |a, _| Ggx { a })
                            .unwrap();
                    m.fresnel = fresnel;
                    assert_eq!(m.p[2], 0.0, "kd {kd} ks {ks}");
                    assert!((m.p.iter().sum::<f32>() - 1.0).abs() <= f32::EPSILON);
                    assert_eq!(m.lobes().0 & Lobes::TRANSMISSION, 0, "kd {kd} ks {ks}");
                    for wo in [V3::new(0.6, 0.0, 0.8), V3::new(0.0, 0.6, -0.8)] {
                        for u2 in [0.0, 0.5, 0.99, one_minus] {
                            if let Some(smp) = Microfacet::sample(&m, wo, [0.4, 0.6, u2]) {
                                assert!(smp.wi.z * wo.z > 0.0, "kd {kd} ks {ks} u2 {u2}");
                                // (the seed's Kd + Ks is not energy-conserving: bounded, not by 1)
                                assert!(smp.weight.max_channel() <= 4.0, "{:?}", smp.weight);
                            }
                        }
                    }
                }
            }
        }
        assert_eq!(
            pick_lobe([0.5, 0.5 - 3e-8, 0.0], one_minus).0,
            Lobe::Reflection
        );
        assert_eq!(
            pick_lobe([1.0 - 3e-8, 0.0, 0.0], one_minus).0,
            Lobe::Diffuse
        );
        assert_eq!(pick_lobe([0.0, 0.0, 1.0], 0.0).0, Lobe::Transmission);
        assert_eq!(lobe_probabilities(0.0, 0.0, 0.0), [1.0, 0.0, 0.0]);
    }

    /// An opaque material has no inside: seen from behind it reflects as
    /// from the front, f(wo, wi) = f(wo', wi') with both mirrored through
    /// the surface. (Read as the inside of a dielectric, total internal
    /// reflection made Kd 0.96 + Ks 0.04 reflect 1.40 at cos −0.2.)
    #[test]
    fn opaque_materials_are_the_same_from_behind() {
        let flip = |v: V3| V3::new(v.x, v.y, -v.z);
        for fresnel in [Fresnel::Schlick, Fresnel::Dielectric] {
            let mut m = material(
                Ggx { a: 0.4 },
                0.96,
                0.04,
                0.0,
                1.5,
                fresnel,
                Sampling::Vndf,
            );
            m.p = lobe_probabilities(Rgb::splat(0.96).norm(), Rgb::splat(0.04).norm(), 0.0);
            for (wo, wi) in [
                (V3::new(0.98, 0.0, 0.2), V3::new(-0.9, 0.1, 0.42)),
                (V3::new(0.3, 0.4, 0.866), V3::new(-0.5, -0.2, 0.843)),
                (V3::new(0.6, 0.0, 0.8), V3::new(0.0, 0.995, 0.1)),
            ] {
                let (wo, wi) = (wo.normalize(), wi.normalize());
                let front = Microfacet::eval(&m, wo, wi);
                let back = Microfacet::eval(&m, flip(wo), flip(wi));
                assert!(
                    (front.g - back.g).abs() <= 1e-6 * front.g,
                    "{fresnel:?}: {front:?} vs {back:?}"
                );
                let (pf, pb) = (
                    Microfacet::pdf(&m, wo, wi),
                    Microfacet::pdf(&m, flip(wo), flip(wi)),
                );
                assert!(
                    (pf - pb).abs() <= 1e-6 * pf,
                    "{fresnel:?}: pdf {pf} vs {pb}"
                );
            }
        }
    }

    /// The battery's rare-lobe test catches the defect that exact lobe
    /// probabilities fix: a transmission lobe whose probability is the
    /// rounding residue `1 − p_d − p_s` of an opaque material, evaluated at
    /// full strength and, where the residue makes the lobe reachable,
    /// sampled with weight ~1/residue.
    #[test]
    fn battery_fails_a_rounding_residue_lobe() {
        let cfg = Config {
            samples: 20_000,
            chi2_tests: 1,
            ior: 1.5,
            energy_conserving: false,
        };
        for kd in [0.3f32, 0.7] {
            let (nd, ns) = (Rgb::splat(kd).norm(), Rgb::splat(0.04).norm());
            let (pd, ps) = (nd / (nd + ns), ns / (nd + ns));
            let mut m = material(
                Ggx { a: 0.3 },
                kd,
                0.04,
                0.0,
                1.5,
                Fresnel::Dielectric,
                Sampling::Vndf,
            );
            m.p = [pd, ps, (1.0 - pd - ps).max(0.0)];
            assert!(m.p[2] > 0.0, "kd {kd}: no residue to test");
            let (_, wo) = conformance::wo_grid()[0];
            let rows = conformance::run(&m, "residue", wo, &cfg);
            let rare = rows.iter().find(|r| r.test == "rare lobe").unwrap();
            assert!(
                !rare.pass,
                "kd {kd}: {} | {}",
                rare.statistic, rare.threshold
            );
            // The same material with exact probabilities passes.
            m.p = lobe_probabilities(nd, ns, 0.0);
            let rows = conformance::run(&m, "exact", wo, &cfg);
            let rare = rows.iter().find(|r| r.test == "rare lobe").unwrap();
            assert!(
                rare.pass,
                "kd {kd}: {} | {}",
                rare.statistic, rare.threshold
            );
        }
    }

    /// Roughness 0: a perfect mirror and smooth glass, as delta lobes. Every
    /// sample lands exactly on the mirror or refraction direction, and the
    /// expected weight is F + (1 − F)(η_o/η_i)² (radiance form).
    #[test]
    fn smooth_surfaces_are_delta_lobes() {
        let mut m = material(
            Ggx { a: SMOOTH_A },
            0.0,
            0.0,
            1.0,
            1.5,
            Fresnel::Dielectric,
            Sampling::Vndf,
        );
        m.smooth = true;
        assert!(!m.lobes().has_non_delta());
        for wo in [V3::new(0.6, 0.0, 0.8), V3::new(0.0, 0.3, -(0.91f32).sqrt())] {
            let (eo, ei) = m.etas(wo);
            let f = fresnel_dielectric(wo.z.abs(), ei / eo);
            let n = 1000;
            let mut e = 0.0;
            for k in 0..n {
                let u = (k as f32 + 0.5) / n as f32;
                let s = Microfacet::sample(&m, wo, [0.3, 0.7, u]).unwrap();
                assert!(s.lobe.has(Lobes::SPECULAR));
                if s.wi.z * wo.z > 0.0 {
                    assert_eq!(s.wi, V3::new(-wo.x, -wo.y, wo.z));
                } else {
                    let t = refract(wo, V3::Z, eo / ei).unwrap();
                    assert!((s.wi - t).length() < 1e-6);
                }
                e += s.weight.g as f64 / n as f64;
                assert_eq!(Microfacet::eval(&m, wo, s.wi), Rgb::BLACK);
                assert_eq!(Microfacet::pdf(&m, wo, s.wi), 0.0);
            }
            let r = (eo / ei) as f64;
            let want = f as f64 + (1.0 - f as f64) * r * r;
            assert!((e - want).abs() < 2e-3, "{e} vs {want}");
        }
        // A smooth mirror (Schlick, F0 = 1) returns exactly its radiance.
        let mut mirror = material(
            Ggx { a: SMOOTH_A },
            0.0,
            1.0,
            0.0,
            1.5,
            Fresnel::Schlick,
            Sampling::Vndf,
        );
        mirror.smooth = true;
        let s = Microfacet::sample(&mirror, V3::new(0.6, 0.0, 0.8), [0.1, 0.2, 0.5]).unwrap();
        assert_eq!((s.weight, s.pdf), (Rgb::WHITE, 1.0));
    }

    /// Hard case: roughness near zero. Values stay finite and sampling still
    /// finds the mirror and the refraction direction of the mean surface.
    #[test]
    fn near_smooth_surfaces_sample_the_specular_directions() {
        let wo = V3::new(0.6, 0.0, 0.8);
        let mirror = V3::new(-0.6, 0.0, 0.8);
        let refracted = refract(wo, V3::Z, 1.0 / 1.5).unwrap();
        for fresnel in [Fresnel::Schlick, Fresnel::Dielectric] {
            for (name, m) in [
                (
                    "ggx",
                    &material(
                        Ggx { a: 1e-4 },
                        0.0,
                        0.04,
                        0.96,
                        1.5,
                        fresnel,
                        Sampling::Vndf,
                    ) as &dyn conformance::Subject,
                ),
                (
                    "beckmann",
                    &material(
                        Beckmann { a: 1e-4 },
                        0.0,
                        0.04,
                        0.96,
                        1.5,
                        fresnel,
                        Sampling::Seed,
                    ),
                ),
                (
                    "phong",
                    &material(
                        Phong { alpha: 1e6 },
                        0.0,
                        0.04,
                        0.96,
                        1.5,
                        fresnel,
                        Sampling::Seed,
                    ),
                ),
            ] {
                let mut rng = snell_plugin::sampler::Sampler::for_pixel(4, 4, 4);
                let (mut hits, mut n) = (0, 0);
                for _ in 0..10_000 {
                    let u = [rng.next_f32(), rng.next_f32(), rng.next_f32()];
                    if let Some(s) = m.sample(wo, u) {
                        n += 1;
                        assert!(
                            s.weight.is_finite() && s.pdf.is_finite() && s.pdf > 0.0,
                            "{name}: {s:?}"
                        );
                        if (s.wi - mirror).length() < 1e-2 || (s.wi - refracted).length() < 1e-2 {
                            hits += 1;
                        }
                    }
                }
                assert!(
                    n > 9_000 && hits == n,
                    "{name} {fresnel:?}: {hits} of {n} samples near the specular directions"
                );
                for wi in [
                    mirror,
                    refracted,
                    V3::new(0.0, 0.6, 0.8),
                    V3::new(0.0, 0.0, -1.0),
                ] {
                    assert!(
                        m.eval(wo, wi).is_finite() && m.pdf(wo, wi).is_finite(),
                        "{name}"
                    );
                }
            }
        }
    }

    /// Hard cases: grazing (cos 1e-6) and exactly tangent wo, ior = 1
    /// (straight-through transmission), ior < 1, Kt with a zero channel.
    #[test]
    fn degenerate_configurations_stay_finite() {
        let glass = |ior| {
            material(
                Ggx { a: 0.2 },
                0.1,
                0.04,
                0.86,
                ior,
                Fresnel::Dielectric,
                Sampling::Vndf,
            )
        };
        let mut rng = snell_plugin::sampler::Sampler::for_pixel(5, 5, 5);
        for ior in [1.0, 0.7, 1.5] {
            let m = glass(ior);
            for wo in [
                V3::new(1.0, 0.0, 1e-6).normalize(),
                V3::new(1.0, 0.0, 0.0),
                V3::new(0.0, 0.0, 1.0),
                V3::new(0.3, 0.0, -1e-6).normalize(),
            ] {
                for _ in 0..2000 {
                    let u = [rng.next_f32(), rng.next_f32(), rng.next_f32()];
                    if let Some(s) = m.sample(wo, u) {
                        assert!(
                            s.weight.is_finite() && s.pdf.is_finite() && s.wi.is_finite(),
                            "ior {ior} wo {wo:?}: {s:?}"
                        );
                        assert!(m.eval(wo, s.wi).is_finite() && m.pdf(wo, s.wi).is_finite());
                    }
                }
            }
        }
        // Index-matched: transmission is straight through, a delta lobe that
        // carries everything the interface does not reflect (F = 0 here).
        let m = glass(1.0);
        let wo = V3::new(0.0, 0.6, 0.8);
        let s = m.sample(wo, [0.3, 0.3, 0.99]).unwrap();
        assert_eq!(s.wi, -wo);
        assert!(s.lobe.has(Lobes::SPECULAR | Lobes::TRANSMISSION));
        assert!((s.weight.r * s.pdf - 1.0).abs() < 1e-5, "{s:?}");
        assert_eq!(m.eval(wo, -wo), Rgb::BLACK);
    }

    #[test]
    fn dielectric_fresnel_limits() {
        assert!((fresnel_dielectric(1.0, 1.5) - 0.04).abs() < 1e-6);
        assert_eq!(fresnel_dielectric(0.1, 1.0 / 1.5), 1.0); // TIR from inside
        assert!((fresnel_dielectric(1.0, 1.0)).abs() < 1e-7); // index-matched
        assert!((fresnel_dielectric(0.0, 1.5) - 1.0).abs() < 1e-6);
    }
}

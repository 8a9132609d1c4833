//! A conformance battery for any BRDF: sampling against the pdf (chi-square,
//! as Mitsuba 3 tests its BSDFs), pdf normalisation, weight and pdf
//! consistency, support, finiteness, energy and reciprocity.
//!
//! It sees a BRDF only through [`Subject`] (eval, pdf, sample), so the same
//! battery runs on a plugin through the C ABI (`snell brdf … check`) and on
//! the model code directly (unit tests).
//!
//! Plugin authors add it as a dev-dependency and call [`assert_conforms`]
//! on their material in a unit test (see the template in
//! `plugins/examples/tinted`).

// Negated comparisons (`!(x > bound)`) are deliberate: they also fail on NaN.
#![allow(clippy::neg_cmp_op_on_partial_ord)]
#![warn(missing_docs)]

use snell_plugin::Sampler;
use snell_plugin::{BrdfSample, Lobes};
use snell_plugin::{MaterialParams, Rgb, V3};
use std::f64::consts::PI;

/// What the battery calls.
pub trait Subject {
    /// `f(wo, wi)` without the cosine
    fn eval(&self, wo: V3, wi: V3) -> Rgb;
    /// solid-angle pdf
    fn pdf(&self, wo: V3, wi: V3) -> f32;
    /// a sample
    fn sample(&self, wo: V3, u: [f32; 3]) -> Option<BrdfSample>;
}

/// A plugin's own [`Brdf`](snell_plugin::Brdf) is a subject as it is, so a
/// plugin's unit tests run the battery on it before it is ever built.
impl<B: snell_plugin::Brdf> Subject for B {
    fn eval(&self, wo: V3, wi: V3) -> Rgb {
        snell_plugin::Brdf::eval(self, wo, wi)
    }
    fn pdf(&self, wo: V3, wi: V3) -> f32 {
        snell_plugin::Brdf::pdf(self, wo, wi)
    }
    fn sample(&self, wo: V3, u: [f32; 3]) -> Option<BrdfSample> {
        snell_plugin::Brdf::sample(self, wo, u)
    }
}

/// One line of the report.
#[derive(Clone, Debug)]
pub struct Row {
    /// test name
    pub test: &'static str,
    /// parameter set and direction
    pub setting: String,
    /// the measured statistic
    pub statistic: String,
    /// what it had to satisfy
    pub threshold: String,
    /// verdict (true for a skipped test, which checked nothing)
    pub pass: bool,
    /// the test could not run here and checked nothing (reported, not passed)
    pub skipped: bool,
}

/// The battery's settings.
#[derive(Clone, Copy, Debug)]
pub struct Config {
    /// samples per chi-square test
    pub samples: usize,
    /// chi-square tests in the whole run (for the significance correction)
    pub chi2_tests: usize,
    /// index of refraction inside (for the transmission reciprocity rule)
    pub ior: f32,
    /// whether albedo must stay ≤ 1.01
    pub energy_conserving: bool,
}

impl Config {
    /// The settings of a plugin's own test of material `m`: 200 000
    /// samples per chi-square test, one test per direction of [`wo_grid`],
    /// `m`'s index of refraction.
    pub fn for_material(m: &MaterialParams, energy_conserving: bool) -> Config {
        Config {
            samples: 200_000,
            chi2_tests: wo_grid().len(),
            ior: m.ior,
            energy_conserving,
        }
    }
}

/// The material the micro-facet plugins test their own `create` on: a
/// rough coated glass with every lobe on (diffuse 0.1, specular 0.3 at
/// exponent 50, transmission 0.6, ior 1.5), so a wrong distribution,
/// default or lobe weight in any of them fails.
pub fn coated_glass() -> MaterialParams {
    MaterialParams {
        kd: Rgb::splat(0.1),
        ks: Rgb::splat(0.3),
        alpha: 50.0,
        kt: Rgb::splat(0.6),
        ior: 1.5,
        attenuation: Rgb::WHITE,
    }
}

/// Cells in cos θ (odd, so the horizon cos θ = 0 is a cell's middle, not an edge).
const N_COS: usize = 41;
/// Cells in φ.
const N_PHI: usize = 21;
/// Sub-cells in φ when integrating the pdf over a cell.
const SUB: usize = 12;
/// Sub-cells in cos θ when integrating the pdf over a cell.
const SUB_COS: usize = 32;

/// The outgoing directions every parameter set is tested from: above
/// (including grazing at cos θ = 0.05 and 0.001) and inside (including a
/// grazing angle that totally reflects in glass).
pub fn wo_grid() -> Vec<(&'static str, V3)> {
    let d = |c: f32| {
        let s = (1.0 - c * c).max(0.0).sqrt();
        V3::new(s * 0.3f32.cos(), s * 0.3f32.sin(), c)
    };
    vec![
        ("cos 0.9", d(0.9)),
        ("cos 0.5", d(0.5)),
        ("grazing cos 0.05", d(0.05)),
        ("grazing cos 0.001", d(0.001)),
        ("inside cos -0.6", d(-0.6)),
        ("inside TIR cos -0.2", d(-0.2)),
    ]
}

/// Integration nodes in cos θ with their weights: `SUB` midpoints per cell,
/// except in the cell holding the horizon, where grazing lobes pile up
/// against cos θ = 0: there each half is integrated with nodes crowding
/// towards 0 (cos = ±h t², t uniform).
fn cos_nodes() -> Vec<(f64, f64)> {
    let w = 2.0 / N_COS as f64;
    let mid = N_COS / 2;
    let mut nodes = Vec::new();
    for c in 0..N_COS {
        let lo = -1.0 + c as f64 * w;
        if c == mid {
            let (h, k) = (w / 2.0, 256);
            for i in 0..k {
                let t = (i as f64 + 0.5) / k as f64;
                let (x, dx) = (h * t * t, h * 2.0 * t / k as f64);
                nodes.push((x, dx));
                nodes.push((-x, dx));
            }
        } else {
            for i in 0..SUB_COS {
                nodes.push((
                    lo + (i as f64 + 0.5) * w / SUB_COS as f64,
                    w / SUB_COS as f64,
                ));
            }
        }
    }
    nodes
}

fn dir(cos_t: f64, phi: f64) -> V3 {
    let s = (1.0 - cos_t * cos_t).max(0.0).sqrt();
    V3::new((s * phi.cos()) as f32, (s * phi.sin()) as f32, cos_t as f32)
}

fn cell_of(w: V3) -> usize {
    let c = (((w.z as f64 + 1.0) * 0.5 * N_COS as f64) as usize).min(N_COS - 1);
    let mut phi = (w.y as f64).atan2(w.x as f64);
    if phi < 0.0 {
        phi += 2.0 * PI;
    }
    let p = ((phi / (2.0 * PI) * N_PHI as f64) as usize).min(N_PHI - 1);
    c * N_PHI + p
}

fn finite_nonneg(c: Rgb) -> bool {
    c.is_finite() && c.r >= 0.0 && c.g >= 0.0 && c.b >= 0.0
}

/// The factor that turns a sample's weight from radiance into flux:
/// radiance across an interface scales by (η_o/η_i)², energy is conserved in
/// flux, so a transmitted weight counts (η_i/η_o)² (1 for a reflection);
/// `ior` is the index inside (below +Z).
pub fn flux_factor(wo: V3, wi: V3, ior: f32) -> f32 {
    if wi.z * wo.z >= 0.0 {
        return 1.0;
    }
    let (eo, ei) = if wo.z > 0.0 { (1.0, ior) } else { (ior, 1.0) };
    (ei / eo) * (ei / eo)
}

/// Runs the battery from every direction of [`wo_grid`] and panics, naming
/// the test, on any failure, or when nothing could run: the whole test a
/// plugin's own `cargo test` needs.
#[track_caller]
pub fn assert_conforms(s: &dyn Subject, cfg: &Config) {
    let mut ran = 0;
    for (label, wo) in wo_grid() {
        for row in run(s, label, wo, cfg) {
            assert!(
                row.pass,
                "{} {}: {} ({})",
                row.test, row.setting, row.statistic, row.threshold
            );
            ran += usize::from(!row.skipped);
        }
    }
    assert!(ran > 0, "the battery checked nothing");
}
/// Runs every test for one parameter set and direction; `label` names them.
pub fn run(s: &dyn Subject, label: &str, wo: V3, cfg: &Config) -> Vec<Row> {
    let mut rows = Vec::new();
    let mut row = |test, statistic: String, threshold: String, pass| {
        rows.push(Row {
            test,
            setting: label.to_string(),
            statistic,
            threshold,
            pass,
            skipped: false,
        })
    };

    // Integrate the pdf over each cell; check support and finiteness on the way.
    let mut expected = vec![0.0f64; N_COS * N_PHI];
    let (mut bad_values, mut unsupported) = (0usize, 0usize);
    // The largest weight f |cos| / pdf a sample towards a grid direction would have.
    let mut grid_max = 0.0f32;
    for (cos_t, dc) in cos_nodes() {
        let ci = ((cos_t + 1.0) * 0.5 * N_COS as f64) as usize;
        // Grazing lobes of grazing wo have a 1/r peak at the horizon: resolve
        // it finely in φ there.
        let sub = if cos_t.abs() < 0.02 {
            SUB * 16
        } else if cos_t.abs() < 0.15 {
            SUB * 4
        } else {
            SUB
        };
        let dp = 2.0 * PI / (N_PHI * sub) as f64;
        for pi in 0..N_PHI * sub {
            let wi = dir(cos_t, (pi as f64 + 0.5) * dp);
            let (f, pdf) = (s.eval(wo, wi), s.pdf(wo, wi));
            if !finite_nonneg(f) || !pdf.is_finite() || pdf < 0.0 {
                bad_values += 1;
                continue;
            }
            // (f below 1e-20 is underflow of D at cos θm → 0, not a missing lobe)
            if f.max_channel() > 1e-20 && pdf == 0.0 {
                unsupported += 1;
            }
            if pdf > 0.0 {
                grid_max = grid_max.max(f.max_channel() * wi.z.abs() / pdf);
            }
            expected[ci.min(N_COS - 1) * N_PHI + pi / sub] += pdf as f64 * dc * dp;
        }
    }
    // The grid above checks values; the expected counts come from adaptive
    // integration per cell, which follows the 1/r peaks that grazing lobes
    // have at the horizon (a fixed grid over- or under-shoots them by ~10%).
    let (wc, wp) = (2.0 / N_COS as f64, 2.0 * PI / N_PHI as f64);
    let pdf_at = |c: f64, p: f64| {
        let v = s.pdf(wo, dir(c, p));
        if v.is_finite() && v > 0.0 {
            v as f64
        } else {
            0.0
        }
    };
    for (k, e) in expected.iter_mut().enumerate() {
        let (c0, p0) = (-1.0 + (k / N_PHI) as f64 * wc, (k % N_PHI) as f64 * wp);
        *e = adaptive(&pdf_at, [c0, c0 + wc, p0, p0 + wp], 10);
    }
    let integral: f64 = expected.iter().sum();

    // Sample.
    let mut rng = Sampler::for_pixel(0x5eed, (wo.z.to_bits() as u64) << 1, 0);
    let mut observed = vec![0u64; N_COS * N_PHI];
    // Samples where the pdf itself is zero: a hard failure wherever they land.
    let mut zero_pdf_samples = 0u64;
    let (mut valid, mut delta) = (0usize, 0usize);
    let (mut inconsistent, mut bad_samples) = (0usize, 0usize);
    let mut albedo = [0.0f64; 3];
    // Samples per lobe kind and the largest weight, for the rare-lobe test.
    let mut kinds: Vec<(u32, u64)> = Vec::new();
    let mut bulk_max = 0.0f32;
    let one_minus = 1.0 - f32::EPSILON / 2.0; // 1 − 2^−24, the largest u below 1
    for k in 0..cfg.samples {
        let u = match k {
            0 => [one_minus, one_minus, one_minus],
            1 => [0.0, 0.0, 0.0],
            2 => [one_minus, 0.0, 0.5],
            _ => [rng.next_f32(), rng.next_f32(), rng.next_f32()],
        };
        let Some(smp) = s.sample(wo, u) else { continue };
        if !smp.wi.is_finite()
            || !finite_nonneg(smp.weight)
            || !smp.pdf.is_finite()
            || smp.pdf < 0.0
        {
            bad_samples += 1;
            continue;
        }
        let flux = flux_factor(wo, smp.wi, cfg.ior) as f64;
        bulk_max = bulk_max.max(smp.weight.max_channel());
        match kinds.iter_mut().find(|(l, _)| *l == smp.lobe.0) {
            Some((_, n)) => *n += 1,
            None => kinds.push((smp.lobe.0, 1)),
        }
        albedo[0] += smp.weight.r as f64 * flux;
        albedo[1] += smp.weight.g as f64 * flux;
        albedo[2] += smp.weight.b as f64 * flux;
        if smp.lobe.has(Lobes::SPECULAR) {
            delta += 1;
            continue;
        }
        valid += 1;
        observed[cell_of(smp.wi)] += 1;
        if s.pdf(wo, smp.wi) <= 0.0 {
            zero_pdf_samples += 1;
        }
        if k < 20_000 {
            let pdf = s.pdf(wo, smp.wi);
            let f = s.eval(wo, smp.wi);
            let w = f * (smp.wi.z.abs() / pdf);
            let close = |a: f32, b: f32| (a - b).abs() <= 1e-3 * a.abs().max(b.abs()) + 1e-6;
            if !close(pdf, smp.pdf)
                || !close(w.r, smp.weight.r)
                || !close(w.g, smp.weight.g)
                || !close(w.b, smp.weight.b)
            {
                inconsistent += 1;
            }
        }
    }
    let n = cfg.samples as f64;
    rows_rare_lobes(s, wo, &kinds, (bulk_max, grid_max), cfg.samples, &mut row);
    row(
        "finite",
        format!("{bad_values} bad eval/pdf, {bad_samples} bad samples"),
        "0 NaN/Inf/negative, incl. u = 1-2^-24".into(),
        bad_values == 0 && bad_samples == 0,
    );
    row(
        "support",
        format!("{unsupported} directions with f > 0, pdf = 0"),
        "0".into(),
        unsupported == 0,
    );
    row(
        "consistency",
        format!("{inconsistent} samples"),
        "weight = f|cos|/pdf and pdf = pdf(wi) within 1e-3".into(),
        inconsistent == 0,
    );
    let frac = valid as f64 / n;
    let tol = 0.01 + 4.0 * (frac * (1.0 - frac) / n).sqrt();
    row(
        "pdf integral",
        format!(
            "{integral:.4} (sampled non-delta fraction {frac:.4}, delta {:.4})",
            delta as f64 / n
        ),
        format!("= sampled fraction ± {tol:.3}, <= 1.1"),
        (integral - frac).abs() <= tol.max(0.02 * frac) && integral <= 1.1,
    );
    let a = albedo.map(|x| x / n);
    let amax = a[0].max(a[1]).max(a[2]);
    row(
        "albedo (flux)",
        format!("{:.4} {:.4} {:.4}", a[0], a[1], a[2]),
        if cfg.energy_conserving {
            "<= 1.01".into()
        } else {
            "reported (parameters not energy-conserving)".into()
        },
        !cfg.energy_conserving || amax <= 1.01,
    );

    // Chi-square of sample counts against integrated pdf.
    let scale = valid as f64 / integral.max(1e-300);
    let (mut chi2, mut dof, mut pooled_e, mut pooled_o, mut impossible) =
        (0.0, 0i64, 0.0, 0.0, 0u64);
    for (e, &o) in expected.iter().zip(&observed) {
        let e = e * scale;
        if e == 0.0 {
            // A sliver of support the cell integration missed: pool it (a
            // sample where the pdf really is zero fails below).
            impossible += o;
            pooled_o += o as f64;
        } else if e < 5.0 {
            pooled_e += e;
            pooled_o += o as f64;
        } else {
            chi2 += (o as f64 - e).powi(2) / e;
            dof += 1;
        }
    }
    if pooled_e > 0.0 {
        chi2 += (pooled_o - pooled_e).powi(2) / pooled_e;
        dof += 1;
    }
    dof -= 1;
    let alpha = 1.0 - (1.0f64 - 0.01).powf(1.0 / cfg.chi2_tests.max(1) as f64);
    // The cell integrals must be right for the test to mean anything: check
    // the grid's total against a Monte Carlo integral of the pdf. At extreme
    // grazing angles a reflection lobe peaks like 1/r at the horizon, finer
    // than the grid; then the chi-square test is reported as unresolved.
    let (mc, mc_se) = {
        let k = 400_000;
        let (mut s1, mut s2) = (0.0f64, 0.0f64);
        for _ in 0..k {
            let w = dir(
                rng.next_f32() as f64 * 2.0 - 1.0,
                rng.next_f32() as f64 * 2.0 * PI,
            );
            let v = s.pdf(wo, w) as f64 * 4.0 * PI;
            s1 += v;
            s2 += v * v;
        }
        let m = s1 / k as f64;
        (m, ((s2 / k as f64 - m * m).max(0.0) / k as f64).sqrt())
    };
    let resolved = (integral - mc).abs() <= 4.0 * mc_se + 2e-3 * mc;
    let mut chi2_skipped = false;
    if valid == 0 || !resolved {
        let statistic = if valid == 0 {
            "no non-delta samples".into()
        } else {
            format!("unresolved: cell integral {integral:.4} vs Monte Carlo {mc:.4} ± {mc_se:.4}")
        };
        row(
            "chi2",
            statistic,
            "skipped: nothing to test, or a lobe finer than the integration grid".into(),
            true,
        );
        chi2_skipped = true;
    } else {
        let p = if dof > 0 {
            gamma_q(dof as f64 / 2.0, chi2 / 2.0)
        } else {
            1.0
        };
        row(
            "chi2",
            format!(
                "chi2 {chi2:.1}, dof {dof}, p {p:.3e}; {zero_pdf_samples} samples where pdf = 0 ({impossible} in cells integrating to 0)"
            ),
            format!("p >= {alpha:.2e}, no samples where pdf = 0"),
            p >= alpha && zero_pdf_samples == 0,
        );
    }

    // Reciprocity on random pairs. Walter's rule for f(wo, wi) (light from
    // wi to the viewer at wo): f(wo, wi)/η_o² = f(wi, wo)/η_i²; plain
    // symmetry for reflection. Values below 1e-3 of the largest are compared
    // absolutely: they are grazing refraction pairs, where 1 − F is
    // proportional to a cosine near 0 and f32 rounding of the half vector
    // (about 1e-7) becomes a relative error of a few 1e-3.
    let ior = cfg.ior as f64;
    let eta = |w: V3| if w.z > 0.0 { 1.0 } else { ior };
    let pairs: Vec<(f64, f64)> = (0..4000)
        .map(|_| {
            let a = dir(
                rng.next_f32() as f64 * 2.0 - 1.0,
                rng.next_f32() as f64 * 2.0 * PI,
            );
            let b = dir(
                rng.next_f32() as f64 * 2.0 - 1.0,
                rng.next_f32() as f64 * 2.0 * PI,
            );
            let (fab, fba) = (
                s.eval(a, b).max_channel() as f64,
                s.eval(b, a).max_channel() as f64,
            );
            (fab / (eta(a) * eta(a)), fba / (eta(b) * eta(b)))
        })
        .filter(|(l, r)| l.is_finite() && r.is_finite())
        .collect();
    let fmax = pairs.iter().map(|(l, r)| l.max(*r)).fold(0.0, f64::max);
    let worst = pairs
        .iter()
        .map(|(l, r)| (l - r).abs() / (l.max(*r)).max(1e-3 * fmax).max(1e-30))
        .fold(0.0, f64::max);
    row(
        "reciprocity",
        format!(
            "worst relative difference {worst:.2e} over {} pairs",
            pairs.len()
        ),
        "<= 1e-3 (of max(f, 1e-3 f_max))".into(),
        worst <= 1e-3,
    );
    if chi2_skipped {
        for r in rows.iter_mut().filter(|r| r.test == "chi2") {
            r.skipped = true;
        }
    }
    rows
}

/// Largest weight a sample of a rarely chosen lobe may have, as a multiple
/// of the largest weight of the bulk samples (and at least this itself).
pub const RARE_LOBE_BOUND: f32 = 16.0;
/// A lobe kind picked by fewer than this fraction of the bulk samples is rare.
pub const RARE_LOBE_PROBABILITY: f64 = 1e-6;

/// Probes the ends of the lobe-selection uniform (u₂ = 0, 2⁻²⁴, 1 − 2⁻¹⁹,
/// 1 − 2⁻²⁴): a lobe picked there that the bulk samples (almost) never
/// picked has a tiny selection probability. Its weight `f |cos| / pdf` must
/// then stay within [`RARE_LOBE_BOUND`] × the bulk's largest weight; and
/// `f |cos| / pdf` at every direction of the integration grid (a lobe that
/// `eval` has but `sample` almost never picks) within that or
/// 1/[`RARE_LOBE_PROBABILITY`], the weight of a lobe picked with probability
/// 1e-6 for a unit of reflectance (seed-sampled grazing lobes reach ~1e3,
/// which is variance, not a missing probability). A lobe whose
/// probability is a rounding residue (`1 − p_d − p_s` ≈ 2.6e-8 for a
/// material without that lobe) weighs its samples by ~1e7 and fails here,
/// while a real lobe of small weight has a probability to match.
fn rows_rare_lobes(
    s: &dyn Subject,
    wo: V3,
    kinds: &[(u32, u64)],
    (bulk_max, grid_max): (f32, f32),
    samples: usize,
    row: &mut dyn FnMut(&'static str, String, String, bool),
) {
    let bound = RARE_LOBE_BOUND * bulk_max.max(1.0);
    let rare_below = (RARE_LOBE_PROBABILITY * samples as f64).max(1.0);
    let (mut probes, mut rare, mut worst) = (0u32, 0u32, 0.0f32);
    for u2 in [
        0.0,
        f32::EPSILON / 2.0,
        1.0 - 16.0 * f32::EPSILON,
        1.0 - f32::EPSILON / 2.0,
    ] {
        for (u0, u1) in [(0.5, 0.5), (0.25, 0.75), (0.1, 0.9), (0.9, 0.3)] {
            let Some(smp) = s.sample(wo, [u0, u1, u2]) else {
                continue;
            };
            probes += 1;
            let seen = kinds
                .iter()
                .find(|(l, _)| *l == smp.lobe.0)
                .map_or(0, |k| k.1);
            if (seen as f64) < rare_below {
                rare += 1;
                worst = worst.max(smp.weight.max_channel());
            }
        }
    }
    row(
        "rare lobe",
        format!(
            "{rare} of {probes} edge samples in lobes picked by < {RARE_LOBE_PROBABILITY:e} of the bulk, largest weight {worst:.3e}; largest f|cos|/pdf on the grid {grid_max:.3e}"
        ),
        format!(
            "edge weight <= {RARE_LOBE_BOUND} × max(1, bulk's largest weight) = {bound:.3e}, grid <= max(that, 1/{RARE_LOBE_PROBABILITY:e})"
        ),
        // NaN weights fail here too.
        !(worst > bound) && !(grid_max > bound.max(1.0 / RARE_LOBE_PROBABILITY as f32)),
    );
}

/// 4 × 4 midpoint rule over `r = [c0, c1, p0, p1]`.
fn midpoint(f: &dyn Fn(f64, f64) -> f64, r: [f64; 4]) -> f64 {
    let (dc, dp) = ((r[1] - r[0]) / 4.0, (r[3] - r[2]) / 4.0);
    let mut sum = 0.0;
    for i in 0..4 {
        for j in 0..4 {
            sum += f(r[0] + (i as f64 + 0.5) * dc, r[2] + (j as f64 + 0.5) * dp);
        }
    }
    sum * dc * dp
}

/// Integral of `f` over `r` by quadtree refinement: always split twice (so
/// no cell is judged on fewer than 16 × 16 points: a narrow lobe can hide
/// between 4 × 4), then split a quadrant again while its four children
/// disagree with it by more than 1e-4 relative (1e-9 absolute), up to
/// `depth` levels.
fn adaptive(f: &dyn Fn(f64, f64) -> f64, r: [f64; 4], depth: u32) -> f64 {
    fn rec(f: &dyn Fn(f64, f64) -> f64, r: [f64; 4], whole: f64, level: u32, depth: u32) -> f64 {
        let (cm, pm) = (0.5 * (r[0] + r[1]), 0.5 * (r[2] + r[3]));
        let quads = [
            [r[0], cm, r[2], pm],
            [cm, r[1], r[2], pm],
            [r[0], cm, pm, r[3]],
            [cm, r[1], pm, r[3]],
        ];
        let parts = quads.map(|q| midpoint(f, q));
        let sum: f64 = parts.iter().sum();
        if level >= depth || (level >= 2 && (sum - whole).abs() <= 1e-4 * sum.abs() + 1e-9) {
            return sum;
        }
        quads
            .iter()
            .zip(parts)
            .map(|(q, w)| rec(f, *q, w, level + 1, depth))
            .sum()
    }
    rec(f, r, midpoint(f, r), 0, depth)
}

/// Regularised upper incomplete gamma function Q(a, x) (series for x < a+1,
/// Lentz's continued fraction otherwise; Numerical Recipes §6.2).
pub fn gamma_q(a: f64, x: f64) -> f64 {
    if x <= 0.0 {
        return 1.0;
    }
    let gln = ln_gamma(a);
    if x < a + 1.0 {
        let (mut sum, mut del, mut ap) = (1.0 / a, 1.0 / a, a);
        for _ in 0..10_000 {
            ap += 1.0;
            del *= x / ap;
            sum += del;
            if del.abs() < sum.abs() * 1e-15 {
                break;
            }
        }
        1.0 - (sum * (-x + a * x.ln() - gln).exp())
    } else {
        let tiny = 1e-300;
        let mut b = x + 1.0 - a;
        let mut c = 1.0 / tiny;
        let mut d = 1.0 / b;
        let mut h = d;
        for i in 1..10_000 {
            let an = -(i as f64) * (i as f64 - a);
            b += 2.0;
            d = an * d + b;
            if d.abs() < tiny {
                d = tiny;
            }
            c = b + an / c;
            if c.abs() < tiny {
                c = tiny;
            }
            d = 1.0 / d;
            let del = d * c;
            h *= del;
            if (del - 1.0).abs() < 1e-15 {
                break;
            }
        }
        (-x + a * x.ln() - gln).exp() * h
    }
}

/// ln Γ(x) for x > 0 (Lanczos, g = 7).
fn ln_gamma(x: f64) -> f64 {
    const C: [f64; 9] = [
        0.999_999_999_999_809_9,
        676.520_368_121_885_1,
        -1_259.139_216_722_402_8,
        771.323_428_777_653_1,
        -176.615_029_162_140_6,
        12.507_343_278_686_905,
        -0.138_571_095_265_720_12,
        9.984_369_578_019_572e-6,
        1.505_632_735_149_311_6e-7,
    ];
    if x < 0.5 {
        return (PI / (PI * x).sin()).ln() - ln_gamma(1.0 - x);
    }
    let x = x - 1.0;
    let mut a = C[0];
    let t = x + 7.5;
    for (i, c) in C.iter().enumerate().skip(1) {
        a += c / (x + i as f64);
    }
    0.5 * (2.0 * PI).ln() + (x + 0.5) * t.ln() - t + a.ln()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn gamma_q_matches_known_values() {
        // Q(1, x) = e^-x; chi-square with 2 dof at 5.991 has p = 0.05.
        assert!((gamma_q(1.0, 2.0) - (-2.0f64).exp()).abs() < 1e-12);
        assert!((gamma_q(1.0, 5.991 / 2.0) - 0.05).abs() < 1e-4);
        // chi-square, 10 dof, 18.307 → p = 0.05; 100 dof, 124.342 → 0.05
        assert!((gamma_q(5.0, 18.307 / 2.0) - 0.05).abs() < 1e-4);
        assert!((gamma_q(50.0, 124.342 / 2.0) - 0.05).abs() < 1e-4);
        assert!((ln_gamma(5.0) - 24f64.ln()).abs() < 1e-12);
    }
}

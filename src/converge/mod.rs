//! `snell converge`: how fast does each variant of a pipeline get how close
//! to the reference? Renders every variant pass by pass, measures its error
//! after each pass, and writes a CSV, a log-log plot, error heat maps and a
//! Markdown report.
//!
//! Variants are overrides of one pipeline (another integrator, another BRDF
//! plugin or option), from `--integrator a,b`, or the pipeline's
//! `[[converge.variant]]` tables. Render time counts only the passes, not
//! the measuring between them.

pub mod metrics;
pub mod plot;

use crate::files::{self, WriteError};
use crate::image::export;
use crate::pipeline::run::{self, Observer, Prepared, RunOptions, Stage};
use crate::pipeline::{Pipeline, PipelineError, VariantSpec};
use crate::render::film::Film;
use crate::render::{self, Control, Job, PassStats};
use metrics::Errors;
use std::fmt::Write as _;
use std::path::{Path, PathBuf};
use std::sync::atomic::Ordering;
use std::time::Duration;

/// Error levels measured after one pass.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Sample {
    /// passes done
    pub spp: u32,
    /// render time so far, seconds
    pub seconds: f64,
    /// errors against the reference
    pub errors: Errors,
    /// mean FLIP, measured at powers of two and the last pass
    pub flip: Option<f64>,
}

/// What `snell converge` was asked to do.
#[derive(Clone, Debug, Default)]
pub struct Options {
    /// the pipeline file
    pub pipeline: PathBuf,
    /// overrides for every variant
    pub sets: Vec<String>,
    /// variants; empty: the pipeline's `[[converge.variant]]`, or the pipeline as it is
    pub variants: Vec<VariantSpec>,
    /// reference EXR; none: render one
    pub reference: Option<PathBuf>,
    /// passes of a rendered reference
    pub reference_passes: Option<u32>,
    /// passes per variant
    pub passes: Option<u32>,
    /// render time per variant, seconds (instead of a pass count)
    pub time_budget: Option<f64>,
    /// output directory (default: the pipeline's output_dir/converge)
    pub out: Option<PathBuf>,
    /// allow plugins given by a path
    pub allow_plugin_path: bool,
    /// set (by Ctrl-C) to stop after the current pass
    pub stop: std::sync::Arc<std::sync::atomic::AtomicBool>,
}

/// Why a convergence run failed.
#[derive(Debug, thiserror::Error)]
pub enum ConvergeError {
    /// a bad pipeline or override
    #[error("{0}")]
    Pipeline(#[from] PipelineError),
    /// a variant failed to load or render
    #[error("variant `{variant}`: {message}")]
    Variant {
        /// its name
        variant: String,
        /// what went wrong
        message: String,
    },
    /// the reference image
    #[error("reference: {0}")]
    Reference(String),
    /// writing an output
    #[error("{0}")]
    Export(#[from] WriteError),
    /// stopped by Ctrl-C
    #[error("stopped")]
    Stopped,
}

impl ConvergeError {
    /// A failed write is a failure while running; the rest is found before the variants render.
    pub fn failure(&self) -> crate::report::Failure {
        match self {
            ConvergeError::Export(_) => crate::report::Failure::Running,
            _ => crate::report::Failure::Input,
        }
    }
}

/// One variant's result.
#[derive(Clone, Debug)]
pub struct VariantResult {
    /// its name
    pub name: String,
    /// one sample per pass
    pub samples: Vec<Sample>,
    /// per-sample variance of the estimator, averaged over pixels and
    /// channels (from the film's sums of squares: needs no reference)
    pub variance: f64,
}

/// The reference the variants were measured against.
#[derive(Clone, Debug)]
pub struct Reference {
    /// where it came from
    pub source: String,
    /// RMSE of its own noise (standard error of its mean), if it was rendered here
    pub noise_rmse: Option<f64>,
}

/// A finished comparison.
#[derive(Clone, Debug)]
pub struct Outcome {
    /// the variants, in order
    pub variants: Vec<VariantResult>,
    /// the reference
    pub reference: Reference,
    /// files written
    pub files: Vec<PathBuf>,
}

/// Forwards warnings to the log, drops the rest.
struct Forward<'a>(&'a mut dyn FnMut(&str));

impl Observer for Forward<'_> {
    fn stage_done(&mut self, _: Stage, _: Duration, _: &str) {}
    fn warning(&mut self, w: &str) {
        (self.0)(&format!("warning: {w}"));
    }
    fn pass_done(&mut self, _: &PassStats, _: &Film) -> Control {
        Control::Continue
    }
}

/// A file-name-safe form of a variant name.
pub fn slug(name: &str) -> String {
    let s: String = name
        .chars()
        .map(|c| {
            if c.is_ascii_alphanumeric() {
                c.to_ascii_lowercase()
            } else {
                '-'
            }
        })
        .collect();
    let s = s
        .split('-')
        .filter(|p| !p.is_empty())
        .collect::<Vec<_>>()
        .join("-");
    if s.is_empty() { "variant".into() } else { s }
}

/// The pipeline of `variant`: the shared overrides, then its own; a new
/// integrator starts with only the options the variant sets.
fn variant_pipeline(opts: &Options, v: &VariantSpec) -> Result<Pipeline, ConvergeError> {
    let sets: Vec<String> = opts.sets.iter().chain(&v.sets).cloned().collect();
    let mut p = Pipeline::load(&opts.pipeline, &sets).map_err(|e| ConvergeError::Variant {
        variant: v.name.clone(),
        message: e.to_string(),
    })?;
    if let Some(i) = &v.integrator {
        p.integrator.spec = i.clone();
        p.integrator.params.retain(|k, _| {
            v.sets
                .iter()
                .any(|s| s.starts_with(&format!("render.params.{k}=")))
        });
    }
    Ok(p)
}

/// True where FLIP is measured: powers of two and the last pass.
fn flip_pass(pass: u32, last: bool) -> bool {
    last || pass.is_power_of_two()
}

/// How long a measured render runs, and what failures are called.
struct Run<'a> {
    seed: u64,
    passes: u32,
    budget: Option<f64>,
    /// names a failure of this render
    fail: &'a dyn Fn(String) -> ConvergeError,
}

/// Loads `p` for measured renders (`fail` names a failure), checking its
/// size against the reference's where `size` gives it and what renders.
fn prepare_measured(
    p: &Pipeline,
    opts: &Options,
    size: Option<((u32, u32), String)>,
    fail: &dyn Fn(String) -> ConvergeError,
    log: &mut dyn FnMut(&str),
) -> Result<Prepared, ConvergeError> {
    let ro = RunOptions {
        allow_plugin_path: opts.allow_plugin_path,
        ..RunOptions::default()
    };
    let prep = run::prepare(p, &ro, &mut Forward(log)).map_err(|e| fail(e.to_string()))?;
    if let Some(((rw, rh), what)) = size
        && (prep.width, prep.height) != (rw, rh)
    {
        return Err(ConvergeError::Reference(format!(
            "the reference is {rw} × {rh} but {what} renders {} × {}",
            prep.width, prep.height
        )));
    }
    Ok(prep)
}

/// Renders `p`, loaded as `prep`, for up to `run.passes` passes or
/// `run.budget` seconds, calling `measure(pass, seconds, film, last)` after
/// each pass.
fn render_measured(
    prep: &Prepared,
    p: &Pipeline,
    opts: &Options,
    run: Run,
    measure: &mut dyn FnMut(u32, f64, &Film, bool),
) -> Result<Film, ConvergeError> {
    let Run {
        seed,
        passes,
        budget,
        fail,
    } = run;
    let mut film = Film::new(prep.width, prep.height);
    let job = Job {
        seed,
        passes: if budget.is_some() {
            crate::pipeline::MAX_PASSES
        } else {
            passes
        },
        ..prep.job(p)
    };
    let stop = opts.stop.clone();
    let mut seconds = 0.0;
    render::render(&job, &mut film, 0, &mut |s, film| {
        seconds += s.pass_time.as_secs_f64();
        let out_of_time = budget.is_some_and(|b| seconds >= b);
        let last = s.pass == job.passes || out_of_time;
        measure(s.pass, seconds, film, last);
        if last || stop.load(Ordering::Relaxed) {
            Control::Stop
        } else {
            Control::Continue
        }
    })
    .map_err(|e| fail(e.to_string()))?;
    if stop.load(Ordering::Relaxed) {
        return Err(ConvergeError::Stopped);
    }
    Ok(film)
}

/// Mean over pixels and channels of the per-sample variance.
fn mean_variance(film: &Film) -> f64 {
    let s: f64 = film.pixels.iter().flat_map(|p| p.variance()).sum();
    s / (3 * film.pixels.len().max(1)) as f64
}

/// RMSE of the noise of the mean of two independent estimates `a` and `b`
/// of one image: E[(a − b)²] = 2 var(a), and their mean has var(a) / 2.
fn halves_noise_rmse(a: &[[f32; 3]], b: &[[f32; 3]]) -> f64 {
    let (mut s, mut count) = (0.0, 0usize);
    for (x, y) in a.iter().zip(b) {
        for c in 0..3 {
            let d = x[c] as f64 - y[c] as f64;
            if d.is_finite() {
                s += d * d;
                count += 1;
            }
        }
    }
    (s / (4 * count.max(1)) as f64).sqrt()
}

/// The RMSE with the reference's noise taken out (errors add in squares),
/// where it is resolved: None where the measured error is within it.
pub fn net_rmse(rmse: f64, noise: f64) -> Option<f64> {
    let mse = rmse * rmse - noise * noise;
    (mse > 0.0).then(|| mse.sqrt())
}

/// Runs the comparison; progress lines go to `log`.
pub fn converge(opts: &Options, log: &mut dyn FnMut(&str)) -> Result<Outcome, ConvergeError> {
    let base = Pipeline::load(&opts.pipeline, &opts.sets)?;
    let spec = &base.converge;
    let variants: Vec<VariantSpec> = if !opts.variants.is_empty() {
        opts.variants.clone()
    } else if !spec.variants.is_empty() {
        spec.variants.clone()
    } else {
        vec![VariantSpec {
            name: base.integrator.spec.clone(),
            integrator: None,
            sets: vec![],
        }]
    };
    // Every variant's pipeline and plugins are checked before anything
    // renders: a typo in the last must not cost the reference's render.
    let mut sizes = Vec::with_capacity(variants.len());
    for v in &variants {
        let p = variant_pipeline(opts, v)?;
        run::check_plugins(&p, opts.allow_plugin_path).map_err(|e| ConvergeError::Variant {
            variant: v.name.clone(),
            message: e.to_string(),
        })?;
        sizes.push((v.name.clone(), p.size));
    }
    let budget = opts.time_budget.or(spec.time_budget);
    let passes = opts.passes.or(spec.passes).unwrap_or(base.passes);
    let out = opts
        .out
        .clone()
        .unwrap_or_else(|| base.output_dir.join("converge"));
    let mut files = Vec::new();

    // The reference: given, or rendered now with its own seed, so its noise
    // is independent of every variant's.
    let (ref_rgb, (rw, rh), reference) = match opts.reference.clone().or(spec.reference.clone()) {
        Some(path) => {
            let (w, h, rgb) =
                crate::image::read::read_exr(&path).map_err(ConvergeError::Reference)?;
            // Where a variant's pipeline sets its size, a reference of
            // another is refused now (the others once their scenes load).
            if let Some((name, (vw, vh))) = sizes.iter().find_map(|(n, size)| match *size {
                (Some(vw), Some(vh)) if (vw, vh) != (w, h) => Some((n, (vw, vh))),
                _ => None,
            }) {
                return Err(ConvergeError::Reference(format!(
                    "the reference is {w} × {h} but variant `{name}` renders {vw} × {vh}"
                )));
            }
            let source = path.display().to_string();
            (
                rgb,
                (w, h),
                Reference {
                    source,
                    noise_rmse: None,
                },
            )
        }
        None => {
            let n = opts
                .reference_passes
                .or(spec.reference_passes)
                .unwrap_or_else(|| passes.saturating_mul(16).min(4096));
            // Two halves with independent seeds: their difference measures
            // the noise of their mean for any sampler (a film's own
            // variance overstates it for stratified samples), so that the
            // report can take it out of every variant's MSE.
            let half = n.div_ceil(2);
            let seeds = [
                base.seed ^ 0x9e37_79b9_7f4a_7c15,
                base.seed ^ 0x6a09_e667_f3bc_c909,
            ];
            log(&format!(
                "reference: {} ({}), 2 × {half} passes, seeds {} and {}",
                base.integrator.spec,
                base.scene.display(),
                seeds[0],
                seeds[1]
            ));
            // Loaded once: the halves differ only in their seeds.
            let prep = prepare_measured(&base, opts, None, &ConvergeError::Reference, log)?;
            let mut halves = Vec::with_capacity(2);
            for seed in seeds {
                let run = Run {
                    seed,
                    passes: half,
                    budget: None,
                    fail: &ConvergeError::Reference,
                };
                halves.push(render_measured(
                    &prep,
                    &base,
                    opts,
                    run,
                    &mut |_, _, _, _| {},
                )?);
            }
            let (a, b) = (halves[0].mean_rgb(), halves[1].mean_rgb());
            let (width, height) = (halves[0].width, halves[0].height);
            let rgb: Vec<[f32; 3]> = a
                .iter()
                .zip(&b)
                .map(|(x, y)| std::array::from_fn(|c| 0.5 * (x[c] + y[c])))
                .collect();
            let path = out.join("reference.exr");
            export::write_exr(&path, width, height, &rgb)?;
            files.push(path.clone());
            let noise = halves_noise_rmse(&a, &b);
            log(&format!("reference noise: RMSE {noise:.3e}"));
            (
                rgb,
                (width, height),
                Reference {
                    source: format!(
                        "rendered here: `{}`, 2 × {half} passes, seeds {} and {} ({})",
                        base.integrator.spec,
                        seeds[0],
                        seeds[1],
                        path.display()
                    ),
                    noise_rmse: Some(noise),
                },
            )
        }
    };

    let mut results = Vec::new();
    let mut maps = Vec::new();
    for v in &variants {
        let p = variant_pipeline(opts, v)?;
        log(&format!(
            "variant `{}`: integrator {} · brdf {} · {}",
            v.name,
            p.integrator.spec,
            p.brdf.spec,
            match budget {
                Some(b) => format!("{b} s"),
                None => format!("{passes} passes"),
            }
        ));
        let mut samples = Vec::new();
        let fail = |message| ConvergeError::Variant {
            variant: v.name.clone(),
            message,
        };
        let size = Some(((rw, rh), format!("variant `{}`", v.name)));
        let prep = prepare_measured(&p, opts, size, &fail, log)?;
        let run = Run {
            seed: p.seed,
            passes,
            budget,
            fail: &fail,
        };
        let film = render_measured(&prep, &p, opts, run, &mut |pass, seconds, film, last| {
            let rgb = film.mean_rgb();
            samples.push(Sample {
                spp: pass,
                seconds,
                errors: Errors::of(&rgb, &ref_rgb),
                flip: flip_pass(pass, last)
                    .then(|| metrics::flip(&rgb, &ref_rgb, rw, rh, &p.tonemap)),
            });
        })?;
        if let Some(last) = samples.last() {
            log(&format!(
                "  {} passes in {:.2} s: RMSE {:.4e}, relMSE {:.4e}, FLIP {:.4}",
                last.spp,
                last.seconds,
                last.errors.rmse,
                last.errors.relmse,
                last.flip.unwrap_or(f64::NAN)
            ));
        }
        let rgb = film.mean_rgb();
        let path = out.join(format!("{}.exr", slug(&v.name)));
        export::write_exr(&path, film.width, film.height, &rgb)?;
        files.push(path);
        maps.push(metrics::error_map(&rgb, &ref_rgb));
        results.push(VariantResult {
            name: v.name.clone(),
            samples,
            variance: mean_variance(&film),
        });
    }

    // One colour scale for every heat map: the 99th percentile of all errors.
    let mut all: Vec<f32> = maps
        .iter()
        .flatten()
        .copied()
        .filter(|e| e.is_finite())
        .collect();
    let scale = if all.is_empty() {
        1.0
    } else {
        let k = (all.len() - 1) * 99 / 100;
        *all.select_nth_unstable_by(k, |a, b| a.total_cmp(b)).1
    };
    for (r, m) in results.iter().zip(&maps) {
        let path = out.join(format!("error-{}.png", slug(&r.name)));
        plot::error_map(&path, rw, rh, m, scale)?;
        files.push(path);
    }

    let csv = out.join("convergence.csv");
    files::atomic_write(&csv, |tmp| {
        std::fs::write(tmp, csv_text(&results)).map_err(|e| e.to_string())
    })?;
    files.push(csv);
    let png = out.join("convergence.png");
    let title = format!(
        "{} · {} × {}",
        opts.pipeline
            .file_name()
            .and_then(|n| n.to_str())
            .unwrap_or("pipeline"),
        rw,
        rh
    );
    let series: Vec<(String, Vec<Sample>)> = results
        .iter()
        .map(|r| (r.name.clone(), r.samples.clone()))
        .collect();
    plot::convergence(&png, &title, &series)?;
    files.push(png);
    let outcome = Outcome {
        variants: results,
        reference,
        files,
    };
    let md = out.join("report.md");
    let text = report(&opts.pipeline, (rw, rh), scale, &outcome);
    files::atomic_write(&md, |tmp| {
        std::fs::write(tmp, text).map_err(|e| e.to_string())
    })?;
    let mut outcome = outcome;
    outcome.files.push(md);
    Ok(outcome)
}

/// `convergence.csv`: one row per variant and pass.
pub fn csv_text(results: &[VariantResult]) -> String {
    let mut s = String::from("variant,spp,seconds,rmse,relmse,mae,flip\n");
    for r in results {
        for x in &r.samples {
            let _ = writeln!(
                s,
                "\"{}\",{},{:.6},{:.6e},{:.6e},{:.6e},{}",
                r.name.replace('"', "'"),
                x.spp,
                x.seconds,
                x.errors.rmse,
                x.errors.relmse,
                x.errors.mae,
                x.flip.map(|f| format!("{f:.6}")).unwrap_or_default()
            );
        }
    }
    s
}

/// Render time at which a variant's RMSE first reached `level`.
fn time_to(samples: &[Sample], level: f64) -> Option<f64> {
    samples
        .iter()
        .find(|s| s.errors.rmse <= level)
        .map(|s| s.seconds)
}

/// `report.md`: the summary table, times to error levels, and the pictures.
pub fn report(pipeline: &Path, (w, h): (u32, u32), scale: f32, o: &Outcome) -> String {
    let mut s = String::new();
    let _ = writeln!(s, "# Convergence: `{}`\n", pipeline.display());
    let _ = writeln!(s, "{w} × {h} pixels. Reference: {}.", o.reference.source);
    let noise = o.reference.noise_rmse;
    if let Some(n) = noise {
        let _ = writeln!(
            s,
            "The reference's own noise is RMSE {n:.3e} (from its two independent halves): \
             measured MSE includes its square, which pulls every efficiency ratio towards 1, \
             so the last columns take it out (— where the error is within it)."
        );
    }
    let _ = writeln!(
        s,
        "\nEfficiency is 1 / (MSE × render time) at the last pass (higher is better); \
         relMSE uses ε = {} in (x − r)² / (r² + ε); FLIP is LDR-FLIP after the pipeline's tone map; \
         σ² per sample is the estimator's own variance from the film (no reference involved).\n",
        metrics::REL_EPSILON
    );
    let (head, rule) = if noise.is_some() {
        (
            " RMSE, noise out | efficiency, noise out | relative |",
            "---:|---:|---:|",
        )
    } else {
        ("", "")
    };
    let _ = writeln!(
        s,
        "| variant | passes | time (s) | samples/s | RMSE | relMSE | MAE | FLIP | σ² per sample | efficiency | relative |{head}"
    );
    let _ = writeln!(
        s,
        "|---|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|{rule}"
    );
    let eff = |rmse: f64, x: &Sample| 1.0 / (rmse * rmse * x.seconds).max(1e-300);
    let net = |x: &Sample| noise.and_then(|n| net_rmse(x.errors.rmse, n));
    let best = o
        .variants
        .iter()
        .filter_map(|r| r.samples.last().map(|x| eff(x.errors.rmse, x)))
        .fold(0.0f64, f64::max);
    let best_net = o
        .variants
        .iter()
        .filter_map(|r| r.samples.last().and_then(|x| net(x).map(|m| eff(m, x))))
        .fold(0.0f64, f64::max);
    for r in &o.variants {
        let Some(x) = r.samples.last() else { continue };
        let extra = match (noise, net(x)) {
            (None, _) => String::new(),
            (Some(_), None) => " — | — | — |".into(),
            (Some(_), Some(m)) => format!(
                " {m:.4e} | {:.4e} | {:.2} |",
                eff(m, x),
                eff(m, x) / best_net.max(1e-300)
            ),
        };
        let _ = writeln!(
            s,
            "| {} | {} | {:.2} | {:.3e} | {:.4e} | {:.4e} | {:.4e} | {} | {:.4e} | {:.4e} | {:.2} |{extra}",
            r.name,
            x.spp,
            x.seconds,
            (x.spp as f64 * (w * h) as f64) / x.seconds.max(1e-9),
            x.errors.rmse,
            x.errors.relmse,
            x.errors.mae,
            x.flip.map(|f| format!("{f:.4}")).unwrap_or("—".into()),
            r.variance,
            eff(x.errors.rmse, x),
            eff(x.errors.rmse, x) / best.max(1e-300)
        );
    }
    // Error levels: twice the worst final RMSE, the worst, and the best.
    let finals: Vec<f64> = o
        .variants
        .iter()
        .filter_map(|r| r.samples.last().map(|x| x.errors.rmse))
        .collect();
    let worst = finals.iter().copied().fold(0.0f64, f64::max);
    let best_rmse = finals.iter().copied().fold(f64::INFINITY, f64::min);
    if worst > 0.0 && best_rmse.is_finite() {
        let levels = [2.0 * worst, worst, best_rmse];
        let _ = writeln!(s, "\nRender time (s) until RMSE first reaches a level:\n");
        let _ = writeln!(
            s,
            "| variant | ≤ {:.3e} | ≤ {:.3e} | ≤ {:.3e} |",
            levels[0], levels[1], levels[2]
        );
        let _ = writeln!(s, "|---|---:|---:|---:|");
        for r in &o.variants {
            let cells: Vec<String> = levels
                .iter()
                .map(|&l| time_to(&r.samples, l).map_or("—".into(), |t| format!("{t:.2}")))
                .collect();
            let _ = writeln!(s, "| {} | {} |", r.name, cells.join(" | "));
        }
    }
    let _ = writeln!(
        s,
        "\n![RMSE against time and samples per pixel](convergence.png)\n\nDashed: the ideal slope −1/2 through each variant's first pass.\n"
    );
    let _ = writeln!(
        s,
        "Absolute error per pixel (mean over channels; full red = {scale:.3e}, the 99th percentile over all variants):\n"
    );
    for r in &o.variants {
        let _ = writeln!(s, "- {}: ![](error-{}.png)", r.name, slug(&r.name));
    }
    s
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn slugs_are_file_names() {
        assert_eq!(slug("MIS (power)"), "mis-power");
        assert_eq!(slug("no MIS adjust / seed"), "no-mis-adjust-seed");
        assert_eq!(slug("***"), "variant");
    }

    /// Two estimates of one image with independent noise of standard
    /// deviation σ: the noise of their mean is σ/√2, within the sampling
    /// error of 200 000 values (about 0.3%); NaN differences are left out.
    #[test]
    fn the_halves_measure_the_noise_of_their_mean() {
        let mut state = 0x853c_49e6_748f_ea9bu64;
        let mut normal = || {
            // Box–Muller from two 53-bit uniforms of a 64-bit LCG.
            let mut u = || {
                state = state
                    .wrapping_mul(6_364_136_223_846_793_005)
                    .wrapping_add(1_442_695_040_888_963_407);
                ((state >> 11) as f64 + 0.5) / (1u64 << 53) as f64
            };
            let (u1, u2) = (u(), u());
            (-2.0 * u1.ln()).sqrt() * (std::f64::consts::TAU * u2).cos()
        };
        let sigma = 0.05;
        let truth = |i: usize| [0.2 + (i % 7) as f32 * 0.1, 0.5, 1.5];
        let noisy =
            |i: usize, n: &mut dyn FnMut() -> f64| truth(i).map(|t| t + (sigma * n()) as f32);
        let n = 200_000 / 3;
        let mut a: Vec<[f32; 3]> = (0..n).map(|i| noisy(i, &mut normal)).collect();
        let b: Vec<[f32; 3]> = (0..n).map(|i| noisy(i, &mut normal)).collect();
        let want = sigma / 2f64.sqrt();
        let got = halves_noise_rmse(&a, &b);
        assert!((got / want - 1.0).abs() < 0.01, "{got} vs {want}");
        a[0][0] = f32::NAN;
        let with_nan = halves_noise_rmse(&a, &b);
        assert!((with_nan / got - 1.0).abs() < 1e-3, "{with_nan} vs {got}");
        // Errors add in squares; an error within the noise is not resolved.
        assert!((net_rmse(0.05, 0.03).unwrap() - 0.04).abs() < 1e-12);
        assert_eq!(net_rmse(0.03, 0.03), None);
    }

    #[test]
    fn time_to_level_finds_the_first_crossing() {
        let s = |spp, seconds, rmse| Sample {
            spp,
            seconds,
            errors: Errors {
                rmse,
                relmse: 0.0,
                mae: 0.0,
            },
            flip: None,
        };
        let v = [s(1, 0.1, 1.0), s(2, 0.2, 0.5), s(4, 0.4, 0.2)];
        assert_eq!(time_to(&v, 0.5), Some(0.2));
        assert_eq!(time_to(&v, 0.1), None);
        let csv = csv_text(&[VariantResult {
            name: "a".into(),
            samples: v.to_vec(),
            variance: 0.0,
        }]);
        assert_eq!(csv.lines().count(), 4);
        assert!(
            csv.lines()
                .nth(1)
                .unwrap()
                .starts_with("\"a\",1,0.100000,1.000000e0,")
        );
    }
}

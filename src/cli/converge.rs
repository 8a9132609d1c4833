//! `snell converge`: compare variants of a pipeline by error against time: CSV, plot, heat maps, report.

use super::{exit, install_stop_handler, set_threads};
use std::io::Write;
use std::path::PathBuf;

/// The arguments of `snell converge`.
#[derive(clap::Args, Debug)]
pub struct Args {
    /// the pipeline file
    pipeline: PathBuf,
    /// reference image (EXR, linear)
    #[arg(long, value_name = "REF.exr")]
    reference: Option<PathBuf>,
    /// passes of the reference rendered when none is given, in two halves (default 16 × --passes, at most 4096; an odd count rounds up)
    #[arg(long, value_name = "N")]
    reference_passes: Option<u32>,
    /// one variant per integrator, each with default options
    #[arg(long, value_name = "A,B,…", value_delimiter = ',')]
    integrator: Vec<String>,
    /// a variant: NAME:KEY=VALUE[;KEY=VALUE…] (overrides over the pipeline)
    #[arg(long, value_name = "NAME:SETS")]
    variant: Vec<String>,
    /// override a pipeline key for every variant
    #[arg(long = "set", value_name = "KEY=VALUE")]
    sets: Vec<String>,
    /// render time per variant: 60s, 2m, 1.5 (seconds)
    #[arg(long, value_name = "TIME", conflicts_with = "passes")]
    time_budget: Option<String>,
    /// passes per variant
    #[arg(long, value_name = "N")]
    passes: Option<u32>,
    /// output directory (default: the pipeline's output_dir/converge)
    #[arg(long, value_name = "DIR")]
    out: Option<PathBuf>,
    /// worker threads, 1 to 1024 (default: all cores)
    #[arg(long, value_name = "N")]
    threads: Option<usize>,
    /// allow plugins given by a path outside the plugin search path
    #[arg(long)]
    allow_plugin_path: bool,
}

/// Runs `snell converge`; returns the exit code.
pub fn run(args: Args) -> i32 {
    let Args {
        pipeline,
        reference,
        reference_passes,
        integrator,
        variant,
        sets,
        time_budget,
        passes,
        out,
        threads,
        allow_plugin_path,
    } = args;

    let time_budget = match time_budget.as_deref().map(parse_seconds).transpose() {
        Ok(t) => t,
        Err(e) => {
            esay!("error: --time-budget: {e}");
            return exit::input();
        }
    };
    for (flag, n) in [
        ("--passes", passes),
        ("--reference-passes", reference_passes),
    ] {
        if let Some(n) = n
            && !(1..=crate::pipeline::MAX_PASSES).contains(&n)
        {
            esay!(
                "error: {flag} must be 1..={}, got {n}",
                crate::pipeline::MAX_PASSES
            );
            return exit::input();
        }
    }
    let mut variants: Vec<_> = integrator
        .iter()
        .map(|i| crate::pipeline::VariantSpec {
            name: i.clone(),
            integrator: Some(i.clone()),
            sets: vec![],
        })
        .collect();
    for v in &variant {
        match parse_variant(v) {
            Ok(v) => variants.push(v),
            Err(e) => {
                esay!("error: --variant {v}: {e}");
                return exit::input();
            }
        }
    }
    let opts = crate::converge::Options {
        pipeline,
        sets,
        variants,
        reference,
        reference_passes,
        passes,
        time_budget,
        out,
        allow_plugin_path,
        stop: Default::default(),
    };
    install_stop_handler(true, &opts.stop);
    if let Err(e) = set_threads(threads) {
        esay!("error: {e}");
        return exit::input();
    }
    match crate::converge::converge(&opts, &mut |line| say!("{line}")) {
        Ok(o) => {
            for f in &o.files {
                say!("wrote {}", f.display());
            }
            exit::DONE
        }
        Err(crate::converge::ConvergeError::Stopped) => {
            esay!("stopped");
            exit::STOPPED
        }
        Err(e) => {
            esay!("error: {e}");
            exit::of(e.failure())
        }
    }
}

/// Seconds from `60s`, `2m`, `1h` or a bare number.
fn parse_seconds(s: &str) -> Result<f64, String> {
    let s = s.trim();
    let (num, unit) = match s.char_indices().find(|(_, c)| c.is_ascii_alphabetic()) {
        Some((i, _)) => (&s[..i], &s[i..]),
        None => (s, "s"),
    };
    let x: f64 = num
        .trim()
        .parse()
        .map_err(|_| format!("`{s}` is not a duration (e.g. 60s, 2m, 1.5)"))?;
    let k = match unit {
        "s" => 1.0,
        "m" | "min" => 60.0,
        "h" => 3600.0,
        _ => return Err(format!("`{s}`: unknown unit `{unit}` (s, m, h)")),
    };
    if !(x > 0.0 && x.is_finite()) {
        return Err(format!("`{s}` must be positive"));
    }
    Ok(x * k)
}

/// `NAME:KEY=VALUE;KEY=VALUE` as a variant.
fn parse_variant(s: &str) -> Result<crate::pipeline::VariantSpec, String> {
    let (name, sets) = s
        .split_once(':')
        .ok_or("expected NAME:KEY=VALUE[;KEY=VALUE…]")?;
    if name.trim().is_empty() {
        return Err("the variant needs a name before `:`".into());
    }
    Ok(crate::pipeline::VariantSpec {
        name: name.trim().to_string(),
        integrator: None,
        sets: sets
            .split(';')
            .map(str::trim)
            .filter(|x| !x.is_empty())
            .map(String::from)
            .collect(),
    })
}

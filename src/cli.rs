//! Command-line interface: `snell run`, `snell validate`, `snell plugins`.

use crate::pipeline::Pipeline;
use crate::pipeline::run::{self, Observer, RunOptions, Stage};
use crate::plugin;
use crate::render::film::Film;
use crate::render::{Control, PassStats};
use crate::report::{fmt_duration, fmt_rate, sci};
use clap::{Parser, Subcommand};
use std::io::{IsTerminal, Write};
use std::path::PathBuf;
use std::time::Duration;

/// Prints a line to stdout, ignoring a closed pipe (`snell … | head` must not panic).
macro_rules! say {
    ($($t:tt)*) => {{
        let _ = writeln!(std::io::stdout(), $($t)*);
    }};
}

/// Prints a line to stderr, ignoring a closed stream.
macro_rules! esay {
    ($($t:tt)*) => {{
        let _ = writeln!(std::io::stderr(), $($t)*);
    }};
}

/// What each exit code means, for every command's `--help`.
const EXIT_CODES: &str = "Exit codes:
  0    done (for `run`: every pass rendered and every output written)
  1    a failure while running: a plugin failed or hung, an output could not be written,
       or `brdf check` found a failing test; outputs of earlier runs are kept
  2    bad input, found before anything is rendered: a pipeline, scene or argument error,
       an output that cannot be written, a render too big for the memory left, or a run
       that would replace a checkpoint's passes (the message names --resume and --fresh)
  130  stopped by `q` in the dashboard, Ctrl-C or SIGTERM after the current pass: the
       checkpoint and outputs hold every finished pass, and `--resume` continues";

/// snell: a physically based path tracer driven by TOML pipelines.
#[derive(Parser, Debug)]
#[command(name = "snell", version, about, after_help = EXIT_CODES)]
pub struct Cli {
    #[command(subcommand)]
    command: Command,
}

#[derive(Subcommand, Debug)]
enum Command {
    /// Run a pipeline: load, build the BVH, render, tone-map, export.
    #[command(after_help = EXIT_CODES)]
    Run {
        /// the pipeline file
        pipeline: PathBuf,
        /// override a pipeline key: --set render.passes=16 (TOML value; bare words are strings)
        #[arg(long = "set", value_name = "KEY=VALUE")]
        sets: Vec<String>,
        /// write outputs here instead of the pipeline's output_dir
        #[arg(long, value_name = "DIR")]
        out: Option<PathBuf>,
        /// plain progress lines instead of the dashboard
        #[arg(long)]
        headless: bool,
        /// worker threads (default: all cores)
        #[arg(long, value_name = "N")]
        threads: Option<usize>,
        /// allow plugins given by a path outside the plugin search path (loading runs their code)
        #[arg(long)]
        allow_plugin_path: bool,
        /// continue from the checkpoint in the output directory
        #[arg(long)]
        resume: bool,
        /// start over, replacing a checkpoint that holds passes this run would lose
        #[arg(long, conflicts_with = "resume")]
        fresh: bool,
        /// how the dashboard draws the image
        #[arg(long, value_enum, default_value = "auto")]
        preview: crate::tui::preview::PreviewMode,
        /// also stream the image to the tev HDR viewer at HOST:PORT (tev listens on 14158)
        #[arg(long, value_name = "HOST:PORT", value_parser = crate::image::tev::parse_address)]
        display_server: Option<String>,
        /// render only passes with pass % N == I and write a film file for `snell merge`
        #[arg(long, value_name = "I/N", conflicts_with = "shard_from_env")]
        shard: Option<String>,
        /// take the shard index I from this environment variable (e.g. SLURM_ARRAY_TASK_ID, JOB_COMPLETION_INDEX)
        #[arg(long, value_name = "VAR", requires = "shards")]
        shard_from_env: Option<String>,
        /// the shard count N for --shard-from-env
        #[arg(long, value_name = "N")]
        shards: Option<u32>,
    },
    /// Sum shard films and tone-map and export the result.
    Merge {
        /// film files written by `snell run --shard`
        #[arg(required = true)]
        films: Vec<PathBuf>,
        /// where to write the outputs
        #[arg(long, value_name = "DIR")]
        out: PathBuf,
        /// the pipeline the shards ran: its exports and tone map, and a check that the films belong to it
        #[arg(long, value_name = "PIPELINE")]
        pipeline: Option<PathBuf>,
    },
    /// Check a pipeline, its scene and its plugins without rendering.
    Validate {
        /// the pipeline file
        pipeline: PathBuf,
        /// override a pipeline key
        #[arg(long = "set", value_name = "KEY=VALUE")]
        sets: Vec<String>,
        /// allow plugins given by an explicit path
        #[arg(long)]
        allow_plugin_path: bool,
    },
    /// Check a BRDF plugin, or query it: `check`, `eval`, `sample`.
    ///
    /// Material parameters are `--param kd=R,G,B`, `ks=…`, `kt=…`, `alpha=…`,
    /// `ior=…`; any other key is a plugin option (`--param fresnel=dielectric`).
    Brdf {
        /// plugin name or path
        plugin: String,
        /// material parameter or plugin option
        #[arg(long = "param", value_name = "KEY=VALUE")]
        params: Vec<String>,
        /// also search this directory for plugins
        #[arg(long = "dir", value_name = "DIR")]
        dirs: Vec<PathBuf>,
        /// allow a plugin given by an explicit path
        #[arg(long)]
        allow_plugin_path: bool,
        #[command(subcommand)]
        action: BrdfAction,
    },
    /// Follow a render running elsewhere through its output directory.
    Watch {
        /// the render's output directory (holding status.json)
        dir: PathBuf,
        /// how the image is drawn
        #[arg(long, value_enum, default_value = "auto")]
        preview: crate::tui::preview::PreviewMode,
    },
    /// Compare variants of a pipeline by error against time: CSV, plot, heat maps, report.
    ///
    /// Variants come from --integrator, --variant, or the pipeline's
    /// [[converge.variant]] tables; without --reference a reference is
    /// rendered first (its own noise is reported).
    Converge {
        /// the pipeline file
        pipeline: PathBuf,
        /// reference image (EXR, linear)
        #[arg(long, value_name = "REF.exr")]
        reference: Option<PathBuf>,
        /// passes of the reference rendered when none is given (default 16 × --passes, at most 4096)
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
        /// worker threads (default: all cores)
        #[arg(long, value_name = "N")]
        threads: Option<usize>,
        /// allow plugins given by a path outside the plugin search path
        #[arg(long)]
        allow_plugin_path: bool,
    },
    /// Measure load, BVH build, traversal, end-to-end speed and memory on the bench scenes.
    Bench {
        /// room, transmission, mesh (igea 268k if ../shared/assets is present, else generated 200k), gen:N, or a scene file; repeatable
        #[arg(long = "scene", value_name = "SCENE")]
        scenes: Vec<String>,
        /// samples per pixel of the end-to-end render
        #[arg(long, default_value_t = 16)]
        spp: u32,
        /// image size WxH of the primary rays and the end-to-end render
        #[arg(long, default_value = "320x240", value_name = "WxH")]
        size: String,
        /// incoherent rays per traversal figure
        #[arg(long, default_value_t = 1 << 21)]
        rays: usize,
        /// integrator of the end-to-end render
        #[arg(long, default_value = "path")]
        integrator: String,
        /// BVH build preset
        #[arg(long, value_enum, default_value = "high")]
        quality: crate::accel::Quality,
        /// print JSON instead of a table
        #[arg(long)]
        json: bool,
        /// instead: sweep resolution, spp and triangle count (1k–1M), write scaling.csv and scaling.png here
        #[arg(long, value_name = "DIR")]
        scaling: Option<PathBuf>,
        /// worker threads (default: all cores)
        #[arg(long, value_name = "N")]
        threads: Option<usize>,
    },
    /// List the plugins on the search path.
    Plugins {
        /// also search this directory
        #[arg(long = "dir", value_name = "DIR")]
        dirs: Vec<PathBuf>,
    },
}

#[derive(Subcommand, Debug)]
enum BrdfAction {
    /// Run the conformance battery and print a table; exit 1 on a failure.
    Check {
        /// samples per chi-square test
        #[arg(long, default_value_t = 1_000_000)]
        samples: usize,
    },
    /// Print {"f":[r,g,b],"pdf":p} for one pair (local frame, N = +Z; f without the cosine).
    Eval {
        /// outgoing direction X,Y,Z (towards the viewer)
        #[arg(long, allow_hyphen_values = true)]
        wo: String,
        /// incoming direction X,Y,Z (towards the light)
        #[arg(long, allow_hyphen_values = true)]
        wi: String,
    },
    /// Print {"wi":[…],"weight":[…],"pdf":p,"lobe":"…"} for one sample (weight = f|cos|/pdf).
    Sample {
        /// outgoing direction X,Y,Z
        #[arg(long, allow_hyphen_values = true)]
        wo: String,
        /// three uniforms U1,U2,U3 in [0, 1)
        #[arg(long)]
        u: String,
    },
}

/// Plain-line progress for pipes, logs and `--headless`.
pub struct LogObserver<W: Write> {
    out: W,
    last_print: Option<std::time::Instant>,
}

impl<W: Write> LogObserver<W> {
    /// Logs to `out`.
    pub fn new(out: W) -> Self {
        LogObserver {
            out,
            last_print: None,
        }
    }
}

impl<W: Write> Observer for LogObserver<W> {
    fn stage_done(&mut self, stage: Stage, time: Duration, detail: &str) {
        let _ = writeln!(self.out, "[{stage}] {detail} ({})", fmt_duration(time));
    }
    fn warning(&mut self, message: &str) {
        let _ = writeln!(self.out, "warning: {message}");
    }
    fn pass_done(&mut self, s: &PassStats, _film: &Film) -> Control {
        let now = std::time::Instant::now();
        let (done, total) = s.progress();
        let due = done == total
            || done == 1
            || self
                .last_print
                .is_none_or(|t| now - t >= Duration::from_secs(1));
        if due {
            self.last_print = Some(now);
            let _ = writeln!(
                self.out,
                "pass {done}/{total}{}  {} samples/s  {} rays/s  elapsed {}  eta {}  largest {} ({}× mean){}{}",
                s.shard.suffix(),
                fmt_rate(s.samples_per_sec()),
                fmt_rate(s.rays_per_sec()),
                fmt_duration(s.elapsed),
                fmt_duration(s.eta()),
                sci(s.census_run.largest as f64),
                sci(s.census_run.ratio()),
                match s.census_run.fireflies {
                    0 => String::new(),
                    1 => "  1 firefly".into(),
                    n => format!("  {n} fireflies"),
                },
                if s.dropped_total > 0 {
                    format!("  dropped {} NaN/Inf", s.dropped_total)
                } else {
                    String::new()
                }
            );
        }
        Control::Continue
    }
}

/// Runs the CLI; returns the process exit code.
pub fn main() -> i32 {
    let cli = match Cli::try_parse() {
        Ok(c) => c,
        Err(e) => {
            let _ = e.print();
            return if e.use_stderr() { 2 } else { 0 };
        }
    };
    match cli.command {
        Command::Run {
            pipeline,
            sets,
            out,
            headless,
            threads,
            allow_plugin_path,
            resume,
            fresh,
            preview,
            display_server,
            shard,
            shard_from_env,
            shards,
        } => {
            let shard = match parse_shard(shard, shard_from_env, shards) {
                Ok(s) => s,
                Err(e) => {
                    esay!("error: {e}");
                    return 2;
                }
            };
            let Some(p) = load_pipeline(&pipeline, &sets) else {
                return 2;
            };
            let opts = RunOptions {
                out,
                allow_plugin_path,
                resume,
                fresh,
                command: command_line(),
                display_server,
                shard,
                aov_previews: false,
            };
            let interactive = std::io::stdout().is_terminal() && !headless;
            install_stop_handler(!interactive);
            let result = set_threads(threads).map(|()| {
                let hint = format!("integrator {} · brdf {}", p.integrator.spec, p.brdf.spec);
                // The dashboard in a terminal; plain lines when piped, with
                // --headless, or if the terminal cannot be set up.
                let dashboard = if interactive {
                    crate::tui::app::run(&p, &opts, &hint, preview).ok()
                } else {
                    None
                };
                dashboard.unwrap_or_else(|| {
                    let mut obs = LogObserver::new(std::io::stdout().lock());
                    run::run(&p, &opts, &mut obs)
                })
            });
            match result {
                Ok(Ok(report)) => {
                    for f in &report.files {
                        say!("wrote {}", f.display());
                    }
                    // With no file written, the earlier results stand (see the warning).
                    let held = if report.files.is_empty() {
                        "nothing of this run was written"
                    } else {
                        "the files above hold those passes"
                    };
                    if report.stopped {
                        esay!(
                            "stopped after pass {} of {}: {held}; continue with `{}`",
                            report.passes,
                            p.passes,
                            command_with("--resume")
                        );
                        return 130;
                    }
                    if let Some(e) = report.failure {
                        esay!("error: {e}");
                        esay!(
                            "{} passes completed before the failure: {held}",
                            report.passes
                        );
                        return 1;
                    }
                    0
                }
                Ok(Err(e)) => {
                    esay!("error: {e}");
                    e.exit_code()
                }
                Err(e) => {
                    esay!("error: {e}");
                    2
                }
            }
        }
        Command::Validate {
            pipeline,
            sets,
            allow_plugin_path,
        } => {
            let Some(p) = load_pipeline(&pipeline, &sets) else {
                return 2;
            };
            let opts = RunOptions {
                allow_plugin_path,
                ..RunOptions::default()
            };
            if let Err(e) = run::check_outputs(&p, &p.output_dir, false) {
                esay!("error: {e}");
                return e.exit_code();
            }
            let mut obs = LogObserver::new(std::io::stdout().lock());
            match run::prepare(&p, &opts, &mut obs) {
                Ok(prep) => {
                    drop(obs);
                    say!(
                        "ok: {} ({} × {}, {} passes; {}); memory {}",
                        pipeline.display(),
                        prep.width,
                        prep.height,
                        p.passes,
                        prep.plugins.join(", "),
                        crate::pipeline::memory::Footprint::of(&prep)
                    );
                    0
                }
                Err(e) => {
                    drop(obs);
                    esay!("error: {e}");
                    e.exit_code()
                }
            }
        }
        Command::Brdf {
            plugin,
            params,
            dirs,
            allow_plugin_path,
            action,
        } => {
            let search = plugin::search_dirs(&dirs);
            let p = match plugin::find(&plugin, plugin::Kind::Brdf, &search, allow_plugin_path) {
                Ok(p) => p,
                Err(e) => {
                    esay!("error: {e}");
                    return 2;
                }
            };
            let (material, options) = match crate::conformance::parse_params(&params) {
                Ok(x) => x,
                Err(e) => {
                    esay!("error: {e}");
                    return 2;
                }
            };
            let m = material.unwrap_or(crate::conformance::default_sets()[1].material);
            let result = match action {
                BrdfAction::Check { samples } => {
                    let sets = match material {
                        Some(m) => vec![crate::conformance::ParamSet {
                            name: "given".into(),
                            material: m,
                            energy_conserving: m.kd.max_channel() == 0.0,
                            gltf: None,
                        }],
                        None => crate::conformance::sets_for(&p),
                    };
                    crate::conformance::check(&p, &sets, &options, samples.max(1000)).map(|rows| {
                        let failed = rows.iter().filter(|r| !r.pass).count();
                        let skipped = rows.iter().filter(|r| r.skipped).count();
                        say!("{}", crate::conformance::table(&rows));
                        say!(
                            "{}: {} passed, {} failed, {} skipped",
                            p.name,
                            rows.len() - failed - skipped,
                            failed,
                            skipped
                        );
                        if failed > 0 { 1 } else { 0 }
                    })
                }
                BrdfAction::Eval { wo, wi } => crate::conformance::eval(&p, &m, &options, &wo, &wi)
                    .map(|j| {
                        say!("{j}");
                        0
                    }),
                BrdfAction::Sample { wo, u } => {
                    crate::conformance::sample(&p, &m, &options, &wo, &u).map(|j| {
                        say!("{j}");
                        0
                    })
                }
            };
            match result {
                Ok(code) => code,
                Err(e) => {
                    esay!("error: {e}");
                    2
                }
            }
        }
        Command::Merge {
            films,
            out,
            pipeline,
        } => match crate::pipeline::merge::merge(&films, &out, pipeline.as_deref()) {
            Ok(files) => {
                for f in files {
                    say!("wrote {}", f.display());
                }
                0
            }
            Err(e) => {
                esay!("error: {e}");
                2
            }
        },
        Command::Watch { dir, preview } => {
            crate::tui::watch::watch(&dir, std::io::stdout().is_terminal(), preview)
        }
        Command::Converge {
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
        } => {
            let time_budget = match time_budget.as_deref().map(parse_seconds).transpose() {
                Ok(t) => t,
                Err(e) => {
                    esay!("error: --time-budget: {e}");
                    return 2;
                }
            };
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
                        return 2;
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
            };
            install_stop_handler(true);
            if let Err(e) = set_threads(threads) {
                esay!("error: {e}");
                return 2;
            }
            match crate::converge::converge(&opts, &mut |line| say!("{line}")) {
                Ok(o) => {
                    for f in &o.files {
                        say!("wrote {}", f.display());
                    }
                    0
                }
                Err(crate::converge::ConvergeError::Stopped) => {
                    esay!("stopped");
                    130
                }
                Err(e) => {
                    esay!("error: {e}");
                    match e {
                        crate::converge::ConvergeError::Export(_) => 1,
                        _ => 2,
                    }
                }
            }
        }
        Command::Bench {
            scenes,
            spp,
            size,
            rays,
            integrator,
            quality,
            json,
            scaling,
            threads,
        } => {
            let size = size
                .split_once(['x', '×'])
                .and_then(|(w, h)| Some((w.parse::<u32>().ok()?, h.parse::<u32>().ok()?)))
                .filter(|&(w, h)| w > 0 && h > 0 && w <= 16384 && h <= 16384);
            let Some(size) = size else {
                esay!("error: --size must be WxH, e.g. 320x240");
                return 2;
            };
            if spp == 0 || rays == 0 {
                esay!("error: --spp and --rays must be at least 1");
                return 2;
            }
            if let Err(e) = set_threads(threads) {
                esay!("error: {e}");
                return 2;
            }
            let mut opts = crate::bench::Options {
                spp,
                size,
                rays,
                integrator,
                quality,
                ..Default::default()
            };
            if !scenes.is_empty() {
                opts.scenes = scenes;
            }
            let header = format!(
                "snell {} · {} threads · {}",
                env!("CARGO_PKG_VERSION"),
                rayon::current_num_threads(),
                cpu_name()
            );
            // With --json, standard output carries the JSON alone.
            if json {
                esay!("{header}");
            } else {
                say!("{header}");
            }
            if let Some(dir) = scaling {
                return match crate::bench::scaling(&dir, &opts, &mut |l| esay!("{l}")) {
                    Ok(csv) => {
                        say!("{csv}wrote {}", dir.join("scaling.png").display());
                        0
                    }
                    Err(e) => {
                        esay!("error: {e}");
                        2
                    }
                };
            }
            let mut figs = Vec::new();
            for s in &opts.scenes {
                match crate::bench::measure(s, &opts, &mut |l| esay!("{l}")) {
                    Ok(f) => figs.push(f),
                    Err(e) => {
                        esay!("error: {s}: {e}");
                        return 2;
                    }
                }
            }
            if json {
                say!(
                    "{}",
                    serde_json::to_string_pretty(&figs).unwrap_or_default()
                );
            } else {
                say!("{}", crate::bench::table(&figs));
            }
            0
        }
        Command::Plugins { dirs } => {
            let dirs = plugin::search_dirs(&dirs);
            let found = plugin::discover(&dirs);
            if found.is_empty() {
                say!("no plugins found");
            }
            let mut failed = false;
            for p in found {
                match p {
                    Ok(p) => say!(
                        "{:<10} {:<20} abi v{}.{}  {}  {}\n           {}",
                        p.kind.to_string(),
                        p.name,
                        p.abi.0,
                        p.abi.1,
                        p.version,
                        p.path.display(),
                        p.description
                    ),
                    Err(e) => {
                        failed = true;
                        say!("{:<10} {e}", "invalid");
                    }
                }
            }
            say!(
                "search path: {}",
                dirs.iter()
                    .map(|d| d.display().to_string())
                    .collect::<Vec<_>>()
                    .join(":")
            );
            if failed { 1 } else { 0 }
        }
    }
}

/// Ctrl-C and SIGTERM ask the render to stop after the current pass (it
/// then checkpoints and exports); a second one exits at once (the last
/// checkpoint stays). SIGHUP is ignored: a render whose terminal or SSH
/// session goes away carries on and finishes.
/// The CPU's model name, where /proc tells.
fn cpu_name() -> String {
    std::fs::read_to_string("/proc/cpuinfo")
        .ok()
        .and_then(|s| {
            s.lines()
                .find(|l| l.starts_with("model name"))
                .and_then(|l| l.split_once(':'))
                .map(|(_, v)| v.trim().to_string())
        })
        .unwrap_or_else(|| "unknown CPU".into())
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

fn install_stop_handler(announce: bool) {
    use signal_hook::consts::{SIGHUP, SIGINT, SIGTERM};
    let stop = run::stop_flag();
    for sig in [SIGINT, SIGTERM] {
        // Registered first, so it sees the flag before this signal sets it:
        // exits only on the second signal.
        let _ = signal_hook::flag::register_conditional_shutdown(sig, 130, stop.clone());
        let _ = signal_hook::flag::register(sig, stop.clone());
    }
    // Said at once, not when the pass ends (a pass can take minutes); the
    // dashboard says it in its own footer instead.
    if announce && let Ok(mut signals) = signal_hook::iterator::Signals::new([SIGINT, SIGTERM]) {
        std::thread::spawn(move || {
            if signals.forever().next().is_some() {
                esay!("stopping after this pass… (press Ctrl-C again to quit at once)");
            }
        });
    }
    // A handler that only sets an unused flag replaces SIGHUP's default
    // action (terminate).
    let _ = signal_hook::flag::register(
        SIGHUP,
        std::sync::Arc::new(std::sync::atomic::AtomicBool::new(false)),
    );
}

/// The command as the user typed it, each argument shell-quoted where it
/// needs to be, for messages that say what to run next.
fn command_line() -> String {
    std::env::args()
        .enumerate()
        .map(|(i, a)| {
            let a = if i == 0 { "snell".to_string() } else { a };
            if !a.is_empty()
                && a.chars()
                    .all(|c| c.is_ascii_alphanumeric() || "-_./=:,+@%".contains(c))
            {
                a
            } else {
                format!("'{}'", a.replace('\'', "'\\''"))
            }
        })
        .collect::<Vec<_>>()
        .join(" ")
}

/// The command as typed, with `flag` (`--resume`) in place of `--resume`
/// or `--fresh`: the exact line to run next.
fn command_with(flag: &str) -> String {
    let line = command_line();
    let kept: Vec<&str> = line
        .split(' ')
        .filter(|a| *a != "--resume" && *a != "--fresh")
        .collect();
    format!("{} {flag}", kept.join(" "))
}

/// The shard from `--shard I/N` or `--shard-from-env VAR --shards N`.
fn parse_shard(
    shard: Option<String>,
    from_env: Option<String>,
    shards: Option<u32>,
) -> Result<crate::render::Shard, String> {
    use crate::render::Shard;
    match (shard, from_env) {
        (Some(s), _) => Shard::parse(&s),
        (None, Some(var)) => {
            let v =
                std::env::var(&var).map_err(|_| format!("--shard-from-env: ${var} is not set"))?;
            Shard::parse(&format!("{}/{}", v.trim(), shards.unwrap_or(0)))
        }
        (None, None) => Ok(Shard::WHOLE),
    }
}

/// Loads a pipeline, printing its error (the caller exits with 2).
fn load_pipeline(file: &std::path::Path, sets: &[String]) -> Option<Pipeline> {
    Pipeline::load(file, sets)
        .map_err(|e| esay!("error: {e}"))
        .ok()
}

/// Sizes the global worker pool (`None`: one thread per core).
fn set_threads(threads: Option<usize>) -> Result<(), String> {
    match threads {
        None => Ok(()),
        Some(0) => Err("--threads must be at least 1".into()),
        Some(n) => rayon::ThreadPoolBuilder::new()
            .num_threads(n)
            .build_global()
            .map_err(|e| format!("cannot start {n} threads: {e}")),
    }
}

//! Command-line interface: one module per command, each with its clap
//! `Args` and a `run(args) -> exit code`; this file parses and dispatches.

use crate::pipeline::Pipeline;
use clap::{Parser, Subcommand};
use std::io::Write;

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

mod bench;
mod brdf;
mod converge;
mod log;
mod merge;
mod plugins;
mod run;
mod validate;
mod watch;

use crate::report::exit;
pub use log::LogObserver;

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
    Run(run::Args),
    /// Sum shard films and tone-map and export the result.
    Merge(merge::Args),
    /// Check a pipeline, its scene and its plugins without rendering.
    Validate(validate::Args),
    /// Check a BRDF plugin, or query it: `check`, `eval`, `sample`.
    ///
    /// Material parameters are `--param kd=R,G,B`, `ks=…`, `kt=…`, `alpha=…`,
    /// `ior=…`; any other key is a plugin option (`--param fresnel=dielectric`).
    Brdf(brdf::Args),
    /// Follow a render running elsewhere through its output directory.
    Watch(watch::Args),
    /// Compare variants of a pipeline by error against time: CSV, plot, heat maps, report.
    ///
    /// Variants come from --integrator, --variant, or the pipeline's
    /// [[converge.variant]] tables; without --reference a reference is
    /// rendered first (its own noise is reported).
    Converge(converge::Args),
    /// Measure load, BVH build, traversal, end-to-end speed and memory on the bench scenes.
    Bench(bench::Args),
    /// List the plugins on the search path.
    Plugins(plugins::Args),
}

/// Runs the CLI; returns the process exit code.
pub fn main() -> i32 {
    let cli = match Cli::try_parse() {
        Ok(c) => c,
        Err(e) => {
            let _ = e.print();
            return if e.use_stderr() {
                exit::input()
            } else {
                exit::DONE
            };
        }
    };
    match cli.command {
        Command::Run(args) => run::run(args),
        Command::Merge(args) => merge::run(args),
        Command::Validate(args) => validate::run(args),
        Command::Brdf(args) => brdf::run(args),
        Command::Watch(args) => watch::run(args),
        Command::Converge(args) => converge::run(args),
        Command::Bench(args) => bench::run(args),
        Command::Plugins(args) => plugins::run(args),
    }
}

/// Ctrl-C and SIGTERM ask the render to stop after the current pass (it
/// then checkpoints and exports); a second one exits at once (the last
/// checkpoint stays). SIGHUP is ignored: a render whose terminal or SSH
/// session goes away carries on and finishes.
fn install_stop_handler(announce: bool, stop: &std::sync::Arc<std::sync::atomic::AtomicBool>) {
    use signal_hook::consts::{SIGHUP, SIGINT, SIGTERM};
    for sig in [SIGINT, SIGTERM] {
        // Registered first, so it sees the flag before this signal sets it:
        // exits only on the second signal.
        let _ = signal_hook::flag::register_conditional_shutdown(sig, exit::STOPPED, stop.clone());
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

/// Loads a pipeline, printing its error (the caller exits with 2).
fn load_pipeline(file: &std::path::Path, sets: &[String]) -> Option<Pipeline> {
    Pipeline::load(file, sets)
        .map_err(|e| esay!("error: {e}"))
        .ok()
}

/// The most worker threads a run starts: past the cores they only take
/// turns, and a mistyped count (100000) would spend minutes and gigabytes
/// starting threads before the first pass, deaf to Ctrl-C meanwhile.
const MAX_THREADS: usize = 1024;

/// Sizes the global worker pool (`None`: one thread per core).
fn set_threads(threads: Option<usize>) -> Result<(), String> {
    match threads {
        None => Ok(()),
        Some(0) => Err("--threads must be at least 1".into()),
        Some(n) if n > MAX_THREADS => Err(format!(
            "--threads {n} is more than snell starts (at most {MAX_THREADS}; this machine has {})",
            crate::report::count(
                std::thread::available_parallelism().map_or(1, |c| c.get()),
                "core",
                "cores"
            )
        )),
        Some(n) => rayon::ThreadPoolBuilder::new()
            .num_threads(n)
            .build_global()
            .map_err(|e| format!("cannot start {n} threads: {e}")),
    }
}

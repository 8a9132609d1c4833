//! `snell run`: run a pipeline: load, build the BVH, render, tone-map, export.

use super::{LogObserver, exit, install_stop_handler, load_pipeline, set_threads};
use crate::pipeline::run::{self, RunOptions};
use crate::report::Failure;
use std::io::{IsTerminal, Write};
use std::path::PathBuf;

/// The arguments of `snell run`.
#[derive(clap::Args, Debug)]
pub struct Args {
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
    /// worker threads, 1 to 1024 (default: all cores)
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
    #[arg(long, value_name = "N", requires = "shard_from_env")]
    shards: Option<u32>,
}

/// Runs `snell run`; returns the exit code.
pub fn run(args: Args) -> i32 {
    let Args {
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
    } = args;

    let shard = match parse_shard(shard, shard_from_env, shards) {
        Ok(s) => s,
        Err(e) => {
            esay!("error: {e}");
            return exit::input();
        }
    };
    let Some(p) = load_pipeline(&pipeline, &sets) else {
        return exit::input();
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
        controls: run::Controls::default(),
    };
    let interactive = std::io::stdout().is_terminal() && !headless;
    install_stop_handler(!interactive, &opts.controls.stop);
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
                    "stopped after pass {} of {}: {held}; continue with `{} --resume`",
                    report.passes,
                    p.passes,
                    opts.command
                );
                return exit::STOPPED;
            }
            if let Some(e) = report.failure {
                esay!("error: {e}");
                esay!(
                    "{} passes completed before the failure: {held}",
                    report.passes
                );
                return exit::of(Failure::Running);
            }
            exit::DONE
        }
        Ok(Err(e)) => {
            esay!("error: {e}");
            exit::of(e.failure())
        }
        Err(e) => {
            esay!("error: {e}");
            exit::input()
        }
    }
}

/// The command as the user typed it, each argument shell-quoted where it
/// needs to be, without `--resume` or `--fresh`: messages that say what to
/// run next add the one they mean.
fn command_line() -> String {
    std::env::args()
        .filter(|a| a != "--resume" && a != "--fresh")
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
            let n = shards.unwrap_or(0);
            if n == 0 {
                return Err("--shards must be at least 1".into());
            }
            match v.trim().parse::<u32>() {
                Ok(i) if i < n => Ok(Shard { index: i, count: n }),
                Ok(i) => Err(format!(
                    "--shard-from-env {var}: ${var} = {i} is not a shard index below --shards {n}"
                )),
                Err(_) => Err(format!(
                    "--shard-from-env {var}: ${var} = `{v}` is not a shard index (a whole number below --shards {n})"
                )),
            }
        }
        (None, None) => Ok(Shard::WHOLE),
    }
}

//! `snell validate`: check a pipeline, its scene and its plugins without rendering.

use super::{LogObserver, exit, load_pipeline};
use crate::pipeline::run::{self, RunOptions};
use std::io::Write;
use std::path::PathBuf;

/// The arguments of `snell validate`.
#[derive(clap::Args, Debug)]
pub struct Args {
    /// the pipeline file
    pipeline: PathBuf,
    /// override a pipeline key
    #[arg(long = "set", value_name = "KEY=VALUE")]
    sets: Vec<String>,
    /// allow plugins given by an explicit path
    #[arg(long)]
    allow_plugin_path: bool,
}

/// Runs `snell validate`; returns the exit code.
pub fn run(args: Args) -> i32 {
    let Args {
        pipeline,
        sets,
        allow_plugin_path,
    } = args;

    let Some(p) = load_pipeline(&pipeline, &sets) else {
        return exit::input();
    };
    let opts = RunOptions {
        allow_plugin_path,
        ..RunOptions::default()
    };
    if let Err(e) = run::check_outputs(&p, &p.output_dir, false) {
        esay!("error: {e}");
        return exit::of(e.failure());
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
            exit::DONE
        }
        Err(e) => {
            drop(obs);
            esay!("error: {e}");
            exit::of(e.failure())
        }
    }
}

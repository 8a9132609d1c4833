//! `snell merge`: sum shard films and tone-map and export the result.

use super::exit;
use std::io::Write;
use std::path::PathBuf;

/// The arguments of `snell merge`.
#[derive(clap::Args, Debug)]
pub struct Args {
    /// film files written by `snell run --shard`
    #[arg(required = true)]
    films: Vec<PathBuf>,
    /// where to write the outputs
    #[arg(long, value_name = "DIR")]
    out: PathBuf,
    /// the pipeline the shards ran: its exports and tone map, and a check that the films belong to it
    #[arg(long, value_name = "PIPELINE")]
    pipeline: Option<PathBuf>,
}

/// Runs `snell merge`; returns the exit code.
pub fn run(args: Args) -> i32 {
    let Args {
        films,
        out,
        pipeline,
    } = args;
    match crate::pipeline::merge::merge(&films, &out, pipeline.as_deref()) {
        Ok(m) => {
            if m.shards.len() as u32 != m.count {
                esay!(
                    "warning: merged {} of {} shards ({:?}); the image holds only their passes",
                    m.shards.len(),
                    m.count,
                    m.shards
                );
            }
            for f in m.files {
                say!("wrote {}", f.display());
            }
            exit::DONE
        }
        Err(e) => {
            esay!("error: {e}");
            exit::of(e.failure())
        }
    }
}

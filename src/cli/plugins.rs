//! `snell plugins`: list the plugins on the search path.

use super::exit;
use crate::plugin;
use crate::report::Failure;
use std::io::Write;
use std::path::PathBuf;

/// The arguments of `snell plugins`.
#[derive(clap::Args, Debug)]
pub struct Args {
    /// also search this directory
    #[arg(long = "dir", value_name = "DIR")]
    dirs: Vec<PathBuf>,
    /// exit 1 if a library on the path is not a valid plugin
    #[arg(long)]
    strict: bool,
}

/// Runs `snell plugins`; returns the exit code.
pub fn run(args: Args) -> i32 {
    let Args { dirs, strict } = args;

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
    // An invalid library is listed with its reason; only --strict fails on it.
    if failed && strict {
        exit::of(Failure::Running)
    } else {
        exit::DONE
    }
}

//! `snell watch`: follow a render running elsewhere through its output directory.

use std::io::IsTerminal;
use std::path::PathBuf;

/// The arguments of `snell watch`.
#[derive(clap::Args, Debug)]
pub struct Args {
    /// the render's output directory (holding status.json)
    dir: PathBuf,
    /// how the image is drawn
    #[arg(long, value_enum, default_value = "auto")]
    preview: crate::tui::preview::PreviewMode,
}

/// Runs `snell watch`; returns the exit code.
pub fn run(args: Args) -> i32 {
    let Args { dir, preview } = args;

    crate::tui::watch::watch(&dir, std::io::stdout().is_terminal(), preview)
}

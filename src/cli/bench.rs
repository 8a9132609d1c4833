//! `snell bench`: measure load, BVH build, traversal, end-to-end speed and memory on the bench scenes.

use super::exit;
use super::set_threads;
use std::io::Write;
use std::path::PathBuf;

/// The arguments of `snell bench`.
#[derive(clap::Args, Debug)]
pub struct Args {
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
    /// worker threads, 1 to 1024 (default: all cores)
    #[arg(long, value_name = "N")]
    threads: Option<usize>,
}

/// Runs `snell bench`; returns the exit code.
pub fn run(args: Args) -> i32 {
    let Args {
        scenes,
        spp,
        size,
        rays,
        integrator,
        quality,
        json,
        scaling,
        threads,
    } = args;

    let size = size
        .split_once(['x', '×'])
        .and_then(|(w, h)| Some((w.parse::<u32>().ok()?, h.parse::<u32>().ok()?)))
        .filter(|&(w, h)| w > 0 && h > 0 && w <= 16384 && h <= 16384);
    let Some(size) = size else {
        esay!("error: --size must be WxH, each from 1 to 16384, e.g. 320x240");
        return exit::input();
    };
    if spp == 0 || rays == 0 {
        esay!("error: --spp and --rays must be at least 1");
        return exit::input();
    }
    if let Err(e) = set_threads(threads) {
        esay!("error: {e}");
        return exit::input();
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
                exit::DONE
            }
            Err(e) => {
                esay!("error: {e}");
                exit::of(e.failure())
            }
        };
    }
    let mut figs = Vec::new();
    for s in &opts.scenes {
        match crate::bench::measure(s, &opts, &mut |l| esay!("{l}")) {
            Ok(f) => figs.push(f),
            Err(e) => {
                esay!("error: {s}: {e}");
                return exit::of(e.failure());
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
    exit::DONE
}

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

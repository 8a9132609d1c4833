//! `status.json` and `preview.png` in the output directory, rewritten
//! atomically every few seconds, so a render started with `--headless`,
//! `nohup` or a job scheduler can be followed by `snell watch` from
//! anywhere that sees the directory.

use crate::files::{WriteError, atomic_write};
use crate::image::export;
use crate::image::tonemap::ToneMap;
use crate::render::film::{Census, Film, downsample};
use crate::render::{PassStats, Shard};
use serde::{Deserialize, Serialize};
use std::path::Path;
use std::time::{SystemTime, UNIX_EPOCH};

/// File name of the status record.
pub const STATUS_FILE: &str = "status.json";
/// File name of the small preview.
pub const PREVIEW_FILE: &str = "preview.png";
/// Largest side of the preview.
pub const PREVIEW_SIDE: u32 = 256;

/// A render's state as `snell watch` reads it.
#[derive(Clone, Debug, Default, Serialize, Deserialize, PartialEq)]
pub struct Status {
    /// the pipeline file
    pub pipeline: String,
    /// `render` while passes run, then `done`, `stopped` or `failed`
    pub stage: String,
    /// passes done (= samples per pixel)
    pub pass: u32,
    /// passes asked for
    pub passes: u32,
    /// samples per second in the last pass
    pub samples_per_sec: f64,
    /// rays per second in the last pass
    pub rays_per_sec: f64,
    /// seconds since the render started
    pub elapsed_s: f64,
    /// estimated seconds left
    pub eta_s: f64,
    /// NaN/Inf samples dropped
    pub dropped: u64,
    /// the brightest samples of this run so far (fireflies)
    #[serde(default)]
    pub census: Census,
    /// image size
    pub width: u32,
    /// image size
    pub height: u32,
    /// Unix time of this update
    pub updated_unix: f64,
    /// `I/N` when the render is one shard of N (`pass`/`passes` count its passes only)
    #[serde(default)]
    pub shard: String,
    /// how `preview.png` is tone-mapped (`aces, exposure +0`)
    #[serde(default)]
    pub tonemap: String,
}

fn now() -> f64 {
    SystemTime::now()
        .duration_since(UNIX_EPOCH)
        .map(|d| d.as_secs_f64())
        .unwrap_or(0.0)
}

impl Status {
    /// Marks the render of `pipeline` ended in `stage` ("done", "stopped",
    /// "failed") after `passes` of its `asked` passes (a shard counts the
    /// ones it owns), with `film` as its image and nothing left to wait for.
    pub fn end(
        &mut self,
        pipeline: &str,
        stage: &str,
        (passes, asked): (u32, u32),
        shard: Shard,
        film: &Film,
    ) {
        self.stage = stage.into();
        self.pipeline = pipeline.into();
        self.pass = shard.owned(passes);
        // A film resumed with fewer passes than it holds keeps them all:
        // it is done at its own count, not past the one asked.
        self.passes = shard.owned(asked.max(passes));
        self.shard = shard.label();
        self.eta_s = 0.0;
        (self.width, self.height) = (film.width, film.height);
    }

    /// The status after a pass.
    pub fn from_pass(pipeline: &str, s: &PassStats, film: &Film) -> Status {
        Status {
            pipeline: pipeline.to_string(),
            stage: "render".into(),
            pass: s.progress().0,
            passes: s.progress().1,
            samples_per_sec: s.samples_per_sec(),
            rays_per_sec: s.rays_per_sec(),
            elapsed_s: s.elapsed.as_secs_f64(),
            eta_s: s.eta().as_secs_f64(),
            dropped: s.dropped_total,
            census: s.census_run,
            width: film.width,
            height: film.height,
            updated_unix: now(),
            shard: s.shard.label(),
            tonemap: String::new(),
        }
    }
}

/// Writes `status.json` and `preview.png` (both atomically).
pub fn write(
    dir: &Path,
    status: &Status,
    film: &Film,
    tonemap: &ToneMap,
) -> Result<(), WriteError> {
    let mut st = status.clone();
    st.updated_unix = now();
    st.tonemap = format!("{}, exposure {:+}", tonemap.operator, tonemap.exposure);
    let json = serde_json::to_string_pretty(&st).unwrap_or_default();
    let p = downsample(film, PREVIEW_SIDE);
    export::write_png(&dir.join(PREVIEW_FILE), p.width, p.height, &p.rgb, tonemap)?;
    atomic_write(&dir.join(STATUS_FILE), |tmp| {
        std::fs::write(tmp, json.as_bytes()).map_err(|e| e.to_string())
    })
}

/// Reads `status.json` from `dir`.
pub fn read(dir: &Path) -> Result<Status, String> {
    let path = dir.join(STATUS_FILE);
    let text = std::fs::read_to_string(&path).map_err(|e| format!("{}: {e}", path.display()))?;
    serde_json::from_str(&text).map_err(|e| format!("{}: {e}", path.display()))
}

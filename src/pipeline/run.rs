//! The stage runner: load → BVH build → render → tone-map → export.
//!
//! This is the one place that wires the stages together. It reports to an
//! [`Observer`] (plain log lines, or later the dashboard) and never waits on it.

use super::{Pipeline, PluginChoice};
use crate::image::export::{self, Format};
use crate::plugin::{self, IntegratorInstance, Kind, OwnedParams, PluginError};
use crate::render::camera::PixelCamera;
use crate::render::film::Film;
use crate::render::world::{self, World, WorldSummary};
use crate::render::{self, Control, Job, PassStats};
use crate::scene::{Scene, SceneError};
use std::path::PathBuf;
use std::time::{Duration, Instant};

/// The stages of a pipeline.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Stage {
    /// reading the scene
    Load,
    /// loading plugins and building the BVH
    Bvh,
    /// progressive passes
    Render,
    /// display transform
    Tonemap,
    /// writing files
    Export,
}

impl std::fmt::Display for Stage {
    fn fmt(&self, f: &mut std::fmt::Formatter) -> std::fmt::Result {
        f.write_str(match self {
            Stage::Load => "load",
            Stage::Bvh => "bvh",
            Stage::Render => "render",
            Stage::Tonemap => "tonemap",
            Stage::Export => "export",
        })
    }
}

/// Listens to a running pipeline.
pub trait Observer {
    /// a stage finished, with a one-line summary
    fn stage_done(&mut self, stage: Stage, time: Duration, detail: &str);
    /// a harmless problem
    fn warning(&mut self, message: &str);
    /// a pass finished; return `Stop` to end the render early
    fn pass_done(&mut self, stats: &PassStats, film: &Film) -> Control;
}

/// Why a pipeline failed.
#[derive(Debug, thiserror::Error)]
pub enum RunError {
    /// the scene is malformed
    #[error(transparent)]
    Scene(#[from] SceneError),
    /// a plugin is missing, incompatible or rejected its options
    #[error("{0}")]
    Plugin(String),
    /// the render stopped because a plugin failed
    #[error(transparent)]
    Render(#[from] render::RenderError),
    /// an output could not be written
    #[error(transparent)]
    Export(#[from] export::ExportError),
    /// other bad input
    #[error("{0}")]
    Input(String),
}

impl RunError {
    /// Exit code: 2 for bad input, 1 for failures while running.
    pub fn exit_code(&self) -> i32 {
        match self {
            RunError::Scene(_) | RunError::Plugin(_) | RunError::Input(_) => 2,
            RunError::Render(_) | RunError::Export(_) => 1,
        }
    }
}

/// Options from the command line.
#[derive(Clone, Debug, Default)]
pub struct RunOptions {
    /// replaces the pipeline's output directory
    pub out: Option<PathBuf>,
    /// allow plugins given by path outside the search path
    pub allow_plugin_path: bool,
}

/// Everything ready to render.
pub struct Prepared {
    /// the scene as loaded
    pub scene: Scene,
    /// the render world
    pub world: World,
    /// the integrator
    pub integrator: IntegratorInstance,
    /// image size
    pub width: u32,
    /// image size
    pub height: u32,
    /// camera for that size
    pub camera: PixelCamera,
    /// what the world holds
    pub summary: WorldSummary,
    /// names of the plugins in use
    pub plugins: Vec<String>,
}

/// What a finished run produced.
#[derive(Debug)]
pub struct RunReport {
    /// passes rendered
    pub passes: u32,
    /// files written
    pub files: Vec<PathBuf>,
    /// samples dropped as NaN/Inf
    pub dropped: u64,
    /// the render failure, if the render stopped early (files hold the passes before it)
    pub failure: Option<render::RenderError>,
}

fn plugin_params(choice: &PluginChoice) -> Result<OwnedParams, RunError> {
    OwnedParams::from_table(&choice.params)
        .map_err(|m| RunError::Plugin(format!("{}: {m}", choice.params_at)))
}

fn plugin_error(choice: &PluginChoice, e: PluginError) -> RunError {
    match e {
        PluginError::Failed { .. } => RunError::Plugin(format!("{}: {e}", choice.params_at)),
        e => RunError::Plugin(e.to_string()),
    }
}

/// Loads the scene and plugins and builds the world (everything but rendering).
pub fn prepare(
    p: &Pipeline,
    opts: &RunOptions,
    obs: &mut dyn Observer,
) -> Result<Prepared, RunError> {
    let t = Instant::now();
    let scene = Scene::load(&p.scene)?;
    for w in &scene.warnings {
        obs.warning(w);
    }
    let (width, height) = match (p.size, scene.size) {
        ((Some(w), Some(h)), _) => (w, h),
        ((Some(w), None), Some((sw, sh))) => {
            (w, ((w as u64 * sh as u64) / sw as u64).max(1) as u32)
        }
        ((None, Some(h)), Some((sw, sh))) => {
            (((h as u64 * sw as u64) / sh as u64).max(1) as u32, h)
        }
        ((Some(w), None), None) => (w, w * 3 / 4),
        ((None, Some(h)), None) => (h * 4 / 3, h),
        ((None, None), Some(s)) => s,
        ((None, None), None) => (640, 480),
    };
    if width == 0 || height == 0 || width as u64 * height as u64 > super::MAX_PIXELS {
        return Err(RunError::Input(format!(
            "image size {width} × {height} is out of range"
        )));
    }
    obs.stage_done(
        Stage::Load,
        t.elapsed(),
        &format!(
            "{}: {} shapes, {} surfaces",
            p.scene.display(),
            scene.shapes.len(),
            scene.surfaces.len()
        ),
    );

    let t = Instant::now();
    let dirs = plugin::search_dirs(&p.plugin_dirs);
    let integrator_plugin = plugin::find(
        &p.integrator.spec,
        Kind::Integrator,
        &dirs,
        opts.allow_plugin_path,
    )
    .map_err(|e| plugin_error(&p.integrator, e))?;
    let integrator = integrator_plugin
        .create_integrator(&plugin_params(&p.integrator)?)
        .map_err(|e| plugin_error(&p.integrator, e))?;
    let mut plugins = vec![format!(
        "integrator {} {}",
        integrator_plugin.name, integrator_plugin.version
    )];
    // Model only what the scene needs: no BRDF plugin for a scene of emitters.
    let brdf = if world::needs_brdf(&scene) {
        let b = plugin::find(&p.brdf.spec, Kind::Brdf, &dirs, opts.allow_plugin_path)
            .map_err(|e| plugin_error(&p.brdf, e))?;
        plugins.push(format!("brdf {} {}", b.name, b.version));
        Some((b, plugin_params(&p.brdf)?))
    } else {
        None
    };
    let world = World::build(&scene, brdf.as_ref().map(|(b, o)| (b, o)), p.bvh)
        .map_err(|e| plugin_error(&p.brdf, e))?;
    let summary = world.summary();
    if world.lights.is_empty() {
        obs.warning("the scene has no lights: the image will be black");
    }
    let s = world.accel.stats;
    obs.stage_done(
        Stage::Bvh,
        t.elapsed(),
        &format!(
            "{} primitives ({} triangles, {} analytic, {} lights), {} nodes, built in {:.1} ms",
            s.primitives,
            summary.triangles,
            summary.analytic,
            summary.lights,
            s.nodes,
            s.time.as_secs_f64() * 1e3
        ),
    );
    let cam = scene
        .camera
        .unwrap_or_else(|| scene.framing_camera(width as f32 / height as f32));
    Ok(Prepared {
        camera: PixelCamera::new(&cam, width, height),
        scene,
        world,
        integrator,
        width,
        height,
        summary,
        plugins,
    })
}

fn write(
    format: Format,
    path: &std::path::Path,
    film: &Film,
    rgb: &[[f32; 3]],
    p: &Pipeline,
) -> Result<(), export::ExportError> {
    match format {
        Format::Exr => export::write_exr(path, film.width, film.height, rgb),
        Format::Png => export::write_png(path, film.width, film.height, rgb, &p.tonemap),
    }
}

/// Runs the whole pipeline.
pub fn run(p: &Pipeline, opts: &RunOptions, obs: &mut dyn Observer) -> Result<RunReport, RunError> {
    let prep = prepare(p, opts, obs)?;
    let out_dir = opts.out.clone().unwrap_or_else(|| p.output_dir.clone());
    let mut film = Film::new(prep.width, prep.height);
    let t = Instant::now();
    let job = Job {
        world: &prep.world,
        camera: prep.camera,
        integrator: &prep.integrator,
        seed: p.seed,
        passes: p.passes,
    };
    let mut dropped = 0;
    let mut files = Vec::new();
    let mut snapshot_error = None;
    let mut on_pass = |s: &PassStats, f: &Film| {
        dropped = s.dropped_total;
        // Snapshots like the seed's figure (1, 8, 64, … passes).
        let due: Vec<_> = p
            .exports
            .iter()
            .filter(|e| e.at_passes.contains(&s.pass))
            .collect();
        if !due.is_empty() {
            let rgb = f.mean_rgb();
            for e in due {
                let path = out_dir.join(e.snapshot_path(s.pass));
                match write(e.format, &path, f, &rgb, p) {
                    Ok(()) => files.push(path),
                    Err(err) => {
                        snapshot_error = Some(err);
                        return Control::Stop;
                    }
                }
            }
        }
        obs.pass_done(s, f)
    };
    let (passes, failure) = match render::render(&job, &mut film, 0, &mut on_pass) {
        Ok(n) => (n, None),
        Err(e) => (e.pass - 1, Some(e)),
    };
    if let Some(e) = snapshot_error {
        return Err(e.into());
    }
    obs.stage_done(
        Stage::Render,
        t.elapsed(),
        &format!(
            "{passes} passes of {} × {} ({} dropped samples)",
            prep.width, prep.height, dropped
        ),
    );

    let t = Instant::now();
    let rgb = film.mean_rgb();
    obs.stage_done(
        Stage::Tonemap,
        t.elapsed(),
        &format!(
            "{:?}, exposure {:+}",
            p.tonemap.operator, p.tonemap.exposure
        ),
    );

    let t = Instant::now();
    for e in p.exports.iter().filter(|e| e.at_passes.is_empty()) {
        let path = out_dir.join(&e.path);
        write(e.format, &path, &film, &rgb, p)?;
        files.push(path);
    }
    obs.stage_done(
        Stage::Export,
        t.elapsed(),
        &format!("{} files", files.len()),
    );
    Ok(RunReport {
        passes,
        files,
        dropped,
        failure,
    })
}

//! The stage runner: load → BVH build → render → tone-map → export.
//!
//! This is the one place that wires the stages together. It reports to an
//! [`Observer`] (plain log lines, or the dashboard) and never waits on it.

use super::status;
use super::watchdog::{self, Watchdog};
use super::{Pipeline, PluginChoice};
use crate::image::export;
use crate::plugin::{self, IntegratorInstance, Kind, OwnedParams, Plugin, PluginError};
use crate::render::camera::PixelCamera;
use crate::render::checkpoint;
use crate::render::film::Film;
use crate::render::world::{World, WorldSummary};
use crate::render::{self, Control, Job, PassStats, Shard};
use crate::report::Failure;
use crate::scene::{Scene, SceneError};
use std::collections::BTreeMap;
use std::path::PathBuf;
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::{Arc, Mutex};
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
    /// AOV images rendered before the beauty passes (`RunOptions::aov_previews`)
    fn aovs(&mut self, _films: &[(&str, Film)]) {}
    /// What gives the terminal back if the process must end from another
    /// thread (the pass time-out): a dashboard's, none for plain output
    fn restore_terminal(&self) -> Option<fn()> {
        None
    }
}

/// An observer that ignores everything (benchmarks, tests, reference renders).
pub struct Quiet;

impl Observer for Quiet {
    fn stage_done(&mut self, _: Stage, _: Duration, _: &str) {}
    fn warning(&mut self, _: &str) {}
    fn pass_done(&mut self, _: &PassStats, _: &Film) -> Control {
        Control::Continue
    }
}

/// Why a pipeline failed.
#[derive(Debug, thiserror::Error)]
pub enum RunError {
    /// the scene is malformed
    #[error(transparent)]
    Scene(#[from] SceneError),
    /// the pipeline names a scene that cannot be read
    #[error("{at}: cannot read scene `{}`: {source}", path.display())]
    SceneUnreadable {
        /// the pipeline's line and key
        at: String,
        /// the scene file
        path: PathBuf,
        /// why
        source: std::io::Error,
    },
    /// a plugin is missing or incompatible, or rejected its options
    #[error("{at}: {source}")]
    Plugin {
        /// where the pipeline chose it (and for which material)
        at: String,
        /// what went wrong (boxed: it is large, and rare)
        source: Box<PluginError>,
    },
    /// plugin options that cannot cross the ABI
    #[error("{at}: {msg}")]
    PluginOptions {
        /// the pipeline's options table
        at: String,
        /// what is wrong with them
        msg: String,
    },
    /// an integrator too old for the pipeline's environment light
    #[error("integrator `{name}` was built for plugin ABI v{}.{}, which has no environment light (v1.3): rebuild it, or remove [environment]", abi.0, abi.1)]
    NoEnvironment {
        /// the integrator
        name: String,
        /// its ABI version
        abi: (u32, u32),
    },
    /// the environment map cannot be used
    #[error("{at}: {source}")]
    Environment {
        /// the pipeline's line and key, or the `--set` argument
        at: String,
        /// why
        source: super::environment::EnvironmentError,
    },
    /// `[camera]` gives no view
    #[error("{at}: {why}")]
    Camera {
        /// the pipeline's `[camera]` line and key, or the `--set` argument
        at: String,
        /// which of the two rules failed, with the numbers
        why: String,
    },
    /// a size of zero or beyond the limit
    #[error(
        "image size {width} × {height} (from {from}) is out of range: {}",
        if *width == 0 || *height == 0 {
            "each side needs at least one pixel; set render.width and render.height".to_string()
        } else {
            format!("at most {} pixels (64 Mpixels) in all; set render.width and render.height lower", super::MAX_PIXELS)
        }
    )]
    ImageSize {
        /// pixels across
        width: u32,
        /// pixels down
        height: u32,
        /// where the size came from
        from: String,
    },
    /// the render does not fit the memory left
    #[error("a {width} × {height} render needs {need}, but the machine has {} available: lower render.width and render.height", crate::report::fmt_bytes(*have))]
    TooBig {
        /// pixels across
        width: u32,
        /// pixels down
        height: u32,
        /// what it needs
        need: super::memory::Footprint,
        /// bytes available
        have: u64,
    },
    /// the outputs cannot be written
    #[error("output directory {}: {what}", dir.display())]
    Outputs {
        /// the output directory
        dir: PathBuf,
        /// what is wrong
        what: String,
    },
    /// the run would replace a checkpoint's passes
    #[error("{} {what}: this run would replace it; {advice}", checkpoint.display())]
    WouldReplace {
        /// the checkpoint
        checkpoint: PathBuf,
        /// what it holds
        what: String,
        /// the commands to resume or start over
        advice: String,
    },
    /// `--resume` found no checkpoint of this render
    #[error(transparent)]
    Checkpoint(#[from] checkpoint::CheckpointError),
    /// `--resume` found no checkpoint it can continue
    #[error("{source}{}", if advice.is_empty() { String::new() } else { format!("; {advice}") })]
    Resume {
        /// why
        source: checkpoint::CheckpointError,
        /// what to do instead
        advice: String,
    },
    /// the render stopped because a plugin failed
    #[error(transparent)]
    Render(#[from] render::RenderError),
    /// an output could not be written
    #[error(transparent)]
    Export(#[from] crate::files::WriteError),
    /// a bug: the render thread panicked
    #[error("the render thread panicked")]
    Panicked,
}

impl RunError {
    /// Bad input (found before rendering), or a failure while running.
    pub fn failure(&self) -> Failure {
        match self {
            RunError::Render(_) | RunError::Export(_) | RunError::Panicked => Failure::Running,
            _ => Failure::Input,
        }
    }
}

/// What a run's controller may ask of it between passes, one set per run
/// (so a second run in the same process starts with nothing asked).
#[derive(Clone, Debug, Default)]
pub struct Controls {
    /// set by Ctrl-C or SIGTERM (or the dashboard's `q`): the render stops
    /// after the current pass, then checkpoints and exports what it has
    pub stop: Arc<AtomicBool>,
    /// set by the dashboard's `s`: after the current pass every export is
    /// also written as a snapshot (`name-pass0042.png`), and the flag clears
    pub snapshot: Arc<AtomicBool>,
}

/// Fastest refresh of a tev display server.
pub const TEV_EVERY: Duration = Duration::from_millis(250);

/// How often `status.json` and `preview.png` are rewritten.
pub const STATUS_EVERY: Duration = Duration::from_secs(2);

/// File name of a shard's film: `film-shard-2-of-8.snellck`.
pub fn shard_film_name(s: Shard) -> String {
    format!("film-shard-{}-of-{}.snellck", s.index, s.count)
}

/// Name of the checkpoint file in the output directory.
pub const CHECKPOINT_FILE: &str = "checkpoint.snellck";

/// Options from the command line.
#[derive(Clone, Debug, Default)]
pub struct RunOptions {
    /// continue from the checkpoint in the output directory
    pub resume: bool,
    /// start over even where the output directory's checkpoint holds
    /// passes this run would lose
    pub fresh: bool,
    /// the command line that started the run, less `--resume` and `--fresh`, for the message that refuses
    /// a forgotten `--resume` (empty: none is quoted)
    pub command: String,
    /// stream the image to a tev viewer at `host:port`
    pub display_server: Option<String>,
    /// render only this share of the passes
    pub shard: Shard,
    /// replaces the pipeline's output directory
    pub out: Option<PathBuf>,
    /// allow plugins given by path outside the search path
    pub allow_plugin_path: bool,
    /// render albedo and normals previews first (the dashboard's `v` channels)
    pub aov_previews: bool,
    /// stop and snapshot requests for this run
    pub controls: Controls,
}

/// AOV passes per preview channel: enough to average the pixel jitter.
const AOV_PASSES: u32 = 4;

/// Albedo and normals images of the prepared scene, a few passes each, with
/// the AOV integrator plugins (skipped with a warning if one is missing).
fn aov_previews(
    p: &Pipeline,
    prep: &Prepared,
    obs: &mut dyn Observer,
) -> Vec<(&'static str, Film)> {
    let dirs = plugin::search_dirs(&p.plugin_dirs);
    let mut out = Vec::new();
    for (name, remap) in [("albedo", false), ("normals", true)] {
        let mut params = BTreeMap::new();
        if remap {
            params.insert("remap".to_string(), toml::Value::Boolean(true));
        }
        let choice = PluginChoice {
            spec: name.into(),
            params,
            params_at: "dashboard".into(),
            spec_at: "dashboard".into(),
        };
        let inst = plugin::find(name, Kind::Integrator, &dirs, false)
            .map_err(|e| e.to_string())
            .and_then(|pl| {
                let params = plugin_params(&choice).map_err(|e| e.to_string())?;
                pl.create_integrator(&params).map_err(|e| e.to_string())
            });
        let inst = match inst {
            Ok(i) => i,
            Err(e) => {
                obs.warning(&format!("no {name} preview: {e}"));
                continue;
            }
        };
        let job = Job {
            integrator: &inst,
            passes: AOV_PASSES,
            ..prep.job(p)
        };
        let mut film = Film::new(prep.width, prep.height);
        match render::render(&job, &mut film, 0, &mut |_, _| Control::Continue) {
            Ok(_) => out.push((name, film)),
            Err(e) => obs.warning(&format!("no {name} preview: {e}")),
        }
    }
    out
}

/// Everything ready to render.
pub struct Prepared {
    /// the scene, moved so the camera is at the origin
    pub scene: Scene,
    /// [`config_hash`] of the scene as loaded and the pipeline
    pub config_hash: u64,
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

impl Prepared {
    /// The render of `p` on this world: all its passes, the whole image.
    /// Callers that render otherwise (fewer passes, another integrator, a
    /// shard) override those fields: `Job { passes: 4, ..prep.job(p) }`.
    pub fn job<'a>(&'a self, p: &Pipeline) -> Job<'a> {
        Job {
            world: &self.world,
            camera: self.camera,
            integrator: &self.integrator,
            seed: p.seed,
            sampler: p.sampler,
            passes: p.passes,
            shard: Shard::WHOLE,
            lanes: snell_plugin::abi::LANES,
        }
    }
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
    /// the brightest samples of this run (none if no pass ran)
    pub census: Option<crate::render::film::Census>,
    /// the render failure, if the render stopped early (files hold the passes before it)
    pub failure: Option<render::RenderError>,
    /// true if a stop was requested before all passes were done
    pub stopped: bool,
}

/// Hash of everything that determines the film: the loaded scene (so mesh
/// files count too), the plugins and their options, the BVH preset. Not
/// the pass count (a finished render can be extended) nor the tone map.
pub fn config_hash(scene: &Scene, p: &Pipeline) -> u64 {
    use crate::scene::{Geometry, Surface};
    let mut h = xxhash_rust::xxh3::Xxh3::new();
    // The numbers' bytes are gathered and hashed 64 KiB at a time: the
    // same stream (so the same hash) as four bytes per update, whose
    // overhead was 263 M of igea's instructions, about 0.1 s per run.
    let mut bytes = Vec::with_capacity(1 << 16);
    let mut f = |v: &[f32]| {
        v.iter()
            .for_each(|x| bytes.extend_from_slice(&x.to_bits().to_le_bytes()));
        if bytes.len() >= 1 << 16 {
            h.update(&bytes);
            bytes.clear();
        }
    };
    for s in &scene.shapes {
        match s.geometry {
            Geometry::Sphere { center, radius } => f(&[0.0, center.x, center.y, center.z, radius]),
            Geometry::Cuboid { min, max } => f(&[1.0, min.x, min.y, min.z, max.x, max.y, max.z]),
            Geometry::Cylinder { base, axis, radius } => {
                f(&[2.0, base.x, base.y, base.z, axis.x, axis.y, axis.z, radius])
            }
            Geometry::Triangle { p, n, uv } => {
                f(&[3.0]);
                for v in p.iter().chain(n.iter().flatten()) {
                    f(&[v.x, v.y, v.z]);
                }
                for t in uv.iter().flatten() {
                    f(&[8.0, t.x, t.y]);
                }
            }
        }
        f(&[s.surface as f32]);
    }
    for s in &scene.surfaces {
        match s {
            Surface::Brdf(m) => f(&[4.0, m.alpha, m.ior]),
            Surface::Light { le, two_sided } => {
                f(&[5.0, le.x, le.y, le.z]);
                if !two_sided {
                    f(&[7.0]);
                }
            }
            Surface::Emissive {
                le,
                material: m,
                two_sided,
            } => {
                f(&[6.0, le.x, le.y, le.z, m.alpha, m.ior]);
                if !two_sided {
                    f(&[7.0]);
                }
            }
        }
        if let Some(m) = s.material() {
            for k in [m.kd, m.ks, m.kt, m.attenuation] {
                f(&[k.r, k.g, k.b]);
            }
        }
    }
    // glTF's own materials, and the texels they read.
    for g in scene.pbr.iter().flatten() {
        // Every field is a number or an enum of numbers: its Debug text
        // names them all, exactly.
        for b in format!("{g:?}").bytes() {
            f(&[b as f32]);
        }
    }
    for t in &scene.textures {
        f(&[t.width as f32, t.height as f32]);
        // One update over all texels: the stream of one per texel.
        let digest = xxhash_rust::xxh3::xxh3_64(t.texels.as_flattened());
        f(&[
            f32::from_bits(digest as u32),
            f32::from_bits((digest >> 32) as u32),
        ]);
    }
    if let Some(c) = scene.camera {
        f(&[
            c.eye.x,
            c.eye.y,
            c.eye.z,
            c.rotation.x,
            c.rotation.y,
            c.rotation.z,
            c.rotation.w,
            c.ry,
        ]);
    }
    h.update(&bytes);
    // Plugin options in a canonical form of their own, not the toml
    // crate's Debug text, which an upgrade may change (and resumes break).
    let mut text = Vec::new();
    for (spec, params) in [
        (&p.integrator.spec, &p.integrator.params),
        (&p.brdf.spec, &p.brdf.params),
    ] {
        canonical(&toml::Value::String(spec.clone()), &mut text);
        canonical_table(params, &mut text);
    }
    text.extend(format!("{:?}|{:?}", p.bvh, p.sampler).bytes());
    h.update(&text);
    // Only when present, so renders without them keep their hashes.
    let m = &p.materials;
    if !m.assign.is_empty() || !m.per_plugin.is_empty() {
        let mut text = Vec::new();
        for a in &m.assign {
            canonical(&toml::Value::String(a.pattern.clone()), &mut text);
            canonical(
                &toml::Value::String(a.brdf.clone().unwrap_or_default()),
                &mut text,
            );
            canonical_table(&a.params, &mut text);
        }
        for (plugin, (params, _)) in &m.per_plugin {
            canonical(&toml::Value::String(plugin.clone()), &mut text);
            canonical_table(params, &mut text);
        }
        for n in &scene.names {
            canonical(&toml::Value::String(n.clone()), &mut text);
        }
        h.update(&text);
    }
    if let Some(c) = &p.camera {
        h.update(format!("|{c:?}").as_bytes());
    }
    if let Some(env) = &p.environment {
        h.update(format!("|{env:?}").as_bytes());
        if let super::EnvironmentSource::Map(path) = &env.source {
            h.update(&std::fs::read(path).unwrap_or_default());
        }
    }
    h.update(&SAMPLES.to_le_bytes());
    // Box lights are sampled over the faces turned towards the shading
    // point since the eighteenth session's build: their scenes' films take
    // other samples than before, which `--resume` and `merge` must not mix
    // with an older film's. Only where a box emits, so other scenes keep
    // their hashes.
    let emitting = |s: &crate::scene::Shape| {
        scene
            .surfaces
            .get(s.surface as usize)
            .is_some_and(|s| s.emission().is_some())
    };
    if scene
        .shapes
        .iter()
        .any(|s| matches!(s.geometry, Geometry::Cuboid { .. }) && emitting(s))
    {
        h.update(b"|box lights by their visible faces");
    }
    // Two or more lights are chosen by a light tree since the nineteenth
    // session's build, by power before: the same rule for their films.
    if scene.shapes.iter().filter(|s| emitting(s)).nth(1).is_some() {
        h.update(b"|lights chosen by a light tree");
    }
    // Emission an emissive texture varies was lost before the
    // twenty-first session's build (paths that met it did not count it):
    // emitters the world leaves out of its lights for that texture.
    if scene
        .surfaces
        .iter()
        .zip(&scene.pbr)
        .any(|(s, m)| s.emission().is_some() && m.as_ref().is_some_and(|m| m.varies_emission()))
    {
        h.update(b"|textured emission found by paths");
    }
    h.digest()
}

/// The generation of how a build draws a pixel's samples (the sampler and
/// the warps it feeds), in [`config_hash`]: bumped when a build would
/// continue a checkpoint with other numbers than the build that wrote it,
/// so that `--resume` and `merge` refuse the older film instead of mixing
/// two sample streams. 2: sampled directions' sines and cosines from
/// `snell_plugin::sampling::sin_cos`; 3: the throughput roulette's
/// default `rr_scale` of 2 (a pipeline that does not name it renders
/// other paths than before).
const SAMPLES: u32 = 3;

/// Appends a TOML value in a form fixed by snell, not by a crate's
/// formatting: a type tag, then the value (lengths before strings and
/// lists, floats by their bits, tables by sorted key).
fn canonical(v: &toml::Value, out: &mut Vec<u8>) {
    use toml::Value;
    match v {
        Value::String(s) => {
            out.push(b's');
            out.extend((s.len() as u64).to_le_bytes());
            out.extend(s.as_bytes());
        }
        Value::Integer(i) => {
            out.push(b'i');
            out.extend(i.to_le_bytes());
        }
        Value::Float(x) => {
            out.push(b'f');
            out.extend(x.to_bits().to_le_bytes());
        }
        Value::Boolean(b) => out.extend([b'b', *b as u8]),
        Value::Datetime(d) => canonical(&Value::String(d.to_string()), out),
        Value::Array(a) => {
            out.push(b'a');
            out.extend((a.len() as u64).to_le_bytes());
            a.iter().for_each(|x| canonical(x, out));
        }
        Value::Table(t) => {
            let sorted: BTreeMap<String, Value> =
                t.iter().map(|(k, v)| (k.clone(), v.clone())).collect();
            canonical_table(&sorted, out);
        }
    }
}

/// [`canonical`] for a table of options, sorted by key.
fn canonical_table(t: &BTreeMap<String, toml::Value>, out: &mut Vec<u8>) {
    out.push(b't');
    out.extend((t.len() as u64).to_le_bytes());
    for (k, v) in t {
        canonical(&toml::Value::String(k.clone()), out);
        canonical(v, out);
    }
}

/// The scene's material names, for messages (at most 12).
fn material_names(scene: &Scene) -> String {
    let names: Vec<&str> = scene
        .surfaces
        .iter()
        .zip(&scene.names)
        .filter(|(s, _)| s.material().is_some())
        .map(|(_, n)| n.as_str())
        .collect();
    let mut out = names
        .iter()
        .take(12)
        .copied()
        .collect::<Vec<_>>()
        .join(", ");
    if names.len() > 12 {
        out += &format!(", … ({} in all)", names.len());
    }
    out
}

/// `; materials: ggx (glass, metal), diffuse (3)` when more than one
/// plugin or option set is in use (nothing for the common single plugin).
fn assigned_plugins(
    scene: &Scene,
    per_surface: &[Option<usize>],
    loaded: &[(PluginChoice, Plugin, OwnedParams)],
) -> String {
    if loaded.is_empty() {
        return String::new();
    }
    let parts: Vec<String> = loaded
        .iter()
        .enumerate()
        .map(|(k, (c, b, _))| {
            let names: Vec<&str> = (0..per_surface.len())
                .filter(|&i| per_surface[i] == Some(k))
                .map(|i| scene.names[i].as_str())
                .collect();
            let opts = if c.params.is_empty() {
                String::new()
            } else {
                let kv: Vec<String> = c.params.iter().map(|(k, v)| format!("{k} = {v}")).collect();
                format!(" {{{}}}", kv.join(", "))
            };
            if names.len() <= 4 {
                format!("{}{opts} ({})", b.name, names.join(", "))
            } else {
                format!("{}{opts} ({} materials)", b.name, names.len())
            }
        })
        .collect();
    format!("; materials: {}", parts.join(", "))
}

/// The camera `[camera]` makes of the scene's `cam`: `from` and `to` (the
/// bounds' centre by default) rebuild its orientation, `fov` its field.
fn override_camera(
    scene: &Scene,
    cam: crate::scene::Camera,
    spec: &super::CameraSpec,
    (at, up_at): (&str, &str),
) -> Result<crate::scene::Camera, RunError> {
    use glam::Vec3;
    let ry = spec.fov.map_or(cam.ry, |f| (0.5 * f).to_radians().tan());
    if spec.from.is_none() && spec.to.is_none() {
        return Ok(crate::scene::Camera { ry, ..cam });
    }
    let from = spec.from.map_or(cam.eye, Vec3::from_array);
    let to = spec.to.map_or_else(
        || {
            let (lo, hi) = scene.bounds();
            (lo + hi) * 0.5
        },
        Vec3::from_array,
    );
    let up = Vec3::from_array(spec.up);
    crate::scene::Camera::look_at(from, to, up, ry).ok_or_else(|| {
        let v = |x: Vec3| format!("[{}, {}, {}]", x.x, x.y, x.z);
        // `look_at`'s two conditions, in its order.
        let same = (to - from).try_normalize().is_none();
        let why = if same {
            format!(
                "the camera is at {} and looks at {}, the same point: move camera.to or camera.from",
                v(from),
                v(to)
            )
        } else {
            format!(
                "camera.up {} points along the view from {} to {}: give an up across it",
                v(up),
                v(from),
                v(to)
            )
        };
        RunError::Camera {
            at: if same { at } else { up_at }.to_string(),
            why,
        }
    })
}

fn plugin_params(choice: &PluginChoice) -> Result<OwnedParams, RunError> {
    OwnedParams::from_table(&choice.params).map_err(|msg| RunError::PluginOptions {
        at: choice.params_at.clone(),
        msg,
    })
}

/// A plugin's error, blamed on its options if it rejected them, else on the line that chose it.
fn plugin_error(choice: &PluginChoice, source: PluginError) -> RunError {
    let at = match source {
        PluginError::Failed { .. } => choice.params_at.clone(),
        _ => choice.spec_at.clone(),
    };
    RunError::Plugin {
        at,
        source: Box::new(source),
    }
}

/// Refuses an `--out` that exists and is no directory, and creates it if
/// `create`: what is wrong, in words for `DIR: …`.
pub fn make_out_dir(out_dir: &std::path::Path, create: bool) -> Result<(), String> {
    if out_dir.exists() && !out_dir.is_dir() {
        return Err("exists and is not a directory (use another --out)".into());
    }
    if create {
        std::fs::create_dir_all(out_dir).map_err(|e| format!("cannot be created: {e}"))?;
    }
    Ok(())
}

/// Checks that the render's files can be written into `out_dir` (created
/// if `create`, else its nearest existing ancestor is checked): a
/// directory, writable, and no export, checkpoint, status or preview in
/// it a directory or read-only.
pub fn check_outputs(
    p: &Pipeline,
    out_dir: &std::path::Path,
    create: bool,
) -> Result<(), RunError> {
    let fail = |what: String| RunError::Outputs {
        dir: out_dir.to_path_buf(),
        what,
    };
    if let Err(what) = make_out_dir(out_dir, create) {
        return Err(fail(what));
    }
    // A relative path's ancestors end in "", which never exists: then ".".
    let existing = out_dir
        .ancestors()
        .find(|a| a.exists())
        .unwrap_or(std::path::Path::new("."));
    if !existing.is_dir() {
        return Err(fail(format!("{} is not a directory", existing.display())));
    }
    // Permissions say little (root ignores them, a read-only mount does
    // not show in them): try to write.
    let probe = existing.join(format!(".snell-write-test-{}", std::process::id()));
    std::fs::write(&probe, b"")
        .and_then(|()| std::fs::remove_file(&probe))
        .map_err(|e| fail(format!("cannot be written ({}): {e}", existing.display())))?;
    let files = p.exports.iter().map(|e| out_dir.join(&e.path)).chain(
        [CHECKPOINT_FILE, status::STATUS_FILE, status::PREVIEW_FILE].map(|f| out_dir.join(f)),
    );
    for f in files {
        if let Ok(m) = std::fs::metadata(&f) {
            if m.is_dir() {
                return Err(fail(format!(
                    "{} is a directory, not a file it can replace",
                    f.display()
                )));
            }
            if m.permissions().readonly() {
                return Err(fail(format!(
                    "{} is read-only: make it writable, or use another --out",
                    f.display()
                )));
            }
            // An immutable file (chattr +i) has no read-only bit but cannot
            // be replaced; opening it for writing fails the same way.
            if let Err(e) = std::fs::OpenOptions::new().append(true).open(&f) {
                return Err(fail(format!(
                    "{} cannot be replaced ({e}): make it writable (chattr -i if immutable), or use another --out",
                    f.display()
                )));
            }
        }
    }
    Ok(())
}

/// `p`'s scene as the pipeline renders it (`[light] two_sided` applied):
/// what [`config_hash`] is taken of, by a run and by `snell merge` alike.
pub fn pipeline_scene(p: &Pipeline) -> Result<Scene, SceneError> {
    let mut scene = Scene::load(&p.scene)?;
    if let Some(both) = p.two_sided_lights {
        for s in &mut scene.surfaces {
            *s = s.with_sides(both);
        }
    }
    Ok(scene)
}

/// `p`'s integrator plugin, found in `dirs`, and its instance made with
/// the pipeline's options; errors blamed on the lines that chose them.
fn make_integrator(
    p: &Pipeline,
    dirs: &[std::path::PathBuf],
    allow_plugin_path: bool,
) -> Result<(Plugin, IntegratorInstance), RunError> {
    let plugin = plugin::find(
        &p.integrator.spec,
        Kind::Integrator,
        dirs,
        allow_plugin_path,
    )
    .map_err(|e| plugin_error(&p.integrator, e))?;
    let instance = plugin
        .create_integrator(&plugin_params(&p.integrator)?)
        .map_err(|e| plugin_error(&p.integrator, e))?;
    Ok((plugin, instance))
}

/// Finds `p`'s integrator plugin and makes it with its options, and finds
/// its default BRDF plugin, as [`prepare`] does, without loading the scene:
/// for a command that renders several pipelines in turn, to refuse a
/// mistyped one before the first renders.
pub fn check_plugins(p: &Pipeline, allow_plugin_path: bool) -> Result<(), RunError> {
    let dirs = plugin::search_dirs(&p.plugin_dirs);
    make_integrator(p, &dirs, allow_plugin_path)?;
    plugin::find(&p.brdf.spec, Kind::Brdf, &dirs, allow_plugin_path)
        .map_err(|e| plugin_error(&p.brdf, e))?;
    plugin_params(&p.brdf)?;
    Ok(())
}

/// Loads the scene and plugins and builds the world (everything but rendering).
pub fn prepare(
    p: &Pipeline,
    opts: &RunOptions,
    obs: &mut dyn Observer,
) -> Result<Prepared, RunError> {
    let t = Instant::now();
    // A scene that is not there is the pipeline's mistake: name its line.
    let unreadable = |source| RunError::SceneUnreadable {
        at: p.scene_at.clone(),
        path: p.scene.clone(),
        source,
    };
    match std::fs::metadata(&p.scene) {
        Err(source) => return Err(unreadable(source)),
        // A directory or a device has no format to tell by its name.
        Ok(m) if !m.is_file() => {
            let what = if m.is_dir() {
                "is a directory, not a scene file"
            } else {
                "is not a regular file"
            };
            return Err(unreadable(std::io::Error::other(what)));
        }
        Ok(_) => {}
    }
    let mut scene = pipeline_scene(p)?;
    // Of the scene as the file has it (before recentering), as `snell merge` sees it.
    let config_hash = config_hash(&scene, p);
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
        let from = match (p.size, scene.size) {
            ((Some(_), Some(_)), _) => "render.width and render.height".to_string(),
            ((None, None), Some(_)) => format!("the `screen` line of {}", p.scene.display()),
            (_, Some(_)) => format!(
                "render.width or render.height with the aspect of the `screen` line of {}",
                p.scene.display()
            ),
            _ => "render.width or render.height".to_string(),
        };
        return Err(RunError::ImageSize {
            width,
            height,
            from,
        });
    }
    // Render in camera-relative coordinates (see `Scene::recenter`).
    let cam = scene
        .camera
        .unwrap_or_else(|| scene.framing_camera(width as f32 / height as f32));
    let cam = match &p.camera {
        None => cam,
        Some(spec) => override_camera(&scene, cam, spec, (&p.camera_at, &p.camera_up_at))?,
    };
    scene.recenter(cam.eye);
    let cam = crate::scene::Camera {
        eye: glam::Vec3::ZERO,
        ..cam
    };
    scene.camera = Some(cam);
    obs.stage_done(
        Stage::Load,
        t.elapsed(),
        &format!(
            "{}: {}, {}",
            p.scene.display(),
            crate::report::count(scene.shapes.len(), "shape", "shapes"),
            crate::report::count(scene.surfaces.len(), "surface", "surfaces")
        ),
    );

    let t = Instant::now();
    for d in p.plugin_dirs.iter().filter(|d| !d.is_dir()) {
        obs.warning(&format!(
            "plugin directory {} is not a directory: no plugins are looked for there",
            d.display()
        ));
    }
    let dirs = plugin::search_dirs(&p.plugin_dirs);
    let (integrator_plugin, mut integrator) = make_integrator(p, &dirs, opts.allow_plugin_path)?;
    if p.kernel == super::KernelChoice::Plugins {
        integrator.kernel = None;
    }
    let mut plugins = vec![format!(
        "integrator {} {}",
        integrator_plugin.name, integrator_plugin.version
    )];
    // Model only what the scene needs: no BRDF plugin for a scene of
    // emitters, and each plugin loaded once however many materials use it.
    let mut loaded: Vec<(PluginChoice, Plugin, OwnedParams)> = Vec::new();
    let mut per_surface: Vec<Option<usize>> = vec![None; scene.surfaces.len()];
    let mut rule_used = vec![false; p.materials.assign.len()];
    for (i, s) in scene.surfaces.iter().enumerate() {
        if s.material().is_none() {
            continue;
        }
        let gltf = scene.pbr.get(i).is_some_and(Option::is_some);
        let (choice, rule) = p.brdf_for(&scene.names[i], gltf);
        if let Some(r) = rule {
            rule_used[r] = true;
        }
        let k = match loaded
            .iter()
            .position(|(c, _, _)| c.spec == choice.spec && c.params == choice.params)
        {
            Some(k) => k,
            None => {
                let b = plugin::find(&choice.spec, Kind::Brdf, &dirs, opts.allow_plugin_path)
                    .map_err(|e| plugin_error(&choice, e))?;
                let params = plugin_params(&choice)?;
                let line = format!("brdf {} {}", b.name, b.version);
                if !plugins.contains(&line) {
                    plugins.push(line);
                }
                loaded.push((choice, b, params));
                loaded.len() - 1
            }
        };
        per_surface[i] = Some(k);
    }
    for (a, used) in p.materials.assign.iter().zip(&rule_used) {
        if !used {
            obs.warning(&format!(
                "{}: `match = \"{}\"` matches no material of the scene (its materials: {})",
                a.at,
                a.pattern,
                material_names(&scene)
            ));
        }
    }
    let mut world = World::build(
        &scene,
        &|i| per_surface[i].map(|k| (&loaded[k].1, &loaded[k].2)),
        p.bvh,
    )
    .map_err(|(i, e)| {
        let choice = &loaded[per_surface[i].expect("only materials have plugins")].0;
        match plugin_error(choice, e) {
            RunError::Plugin { at, source } => RunError::Plugin {
                at: format!("material `{}`: {at}", scene.names[i]),
                source,
            },
            other => other,
        }
    })?;
    let assigned = assigned_plugins(&scene, &per_surface, &loaded);
    let ignoring = world.surfaces_ignoring_textures();
    if !ignoring.is_empty() {
        let names: Vec<&str> = ignoring.iter().map(|&i| scene.names[i].as_str()).collect();
        obs.warning(&format!(
            "material(s) {} have textures that their BRDF plugin does not read (it has no glTF entry); they render with their factors alone: use brdf = \"{}\" for them",
            names.join(", "),
            super::GLTF_BRDF
        ));
    }
    if let Some(spec) = &p.environment {
        // Before v1.3 an integrator cannot see the environment it would
        // be handed light samples of: its MIS weights would be wrong.
        if integrator_plugin.abi < (1, 3) {
            return Err(RunError::NoEnvironment {
                name: integrator_plugin.name.clone(),
                abi: integrator_plugin.abi,
            });
        }
        let env = super::environment::load(spec).map_err(|source| RunError::Environment {
            at: p.environment_at.clone(),
            source,
        })?;
        world.set_environment(env);
    }
    // "auto" keeps the kernel off the scenes it was measured slower on.
    let declined = p.kernel == super::KernelChoice::Auto
        && integrator.kernel.is_some()
        && !crate::render::kernel::pays(&world);
    if declined {
        integrator.kernel = None;
    }
    if p.kernel == super::KernelChoice::Kernel && integrator.kernel.is_none() {
        obs.warning(&format!(
            "render.kernel = \"kernel\": the host's kernel stands in only for the shipped `path` integrator, not for `{}` ({}), which renders through its plugin",
            integrator_plugin.name,
            integrator_plugin.path.display()
        ));
    }
    let summary = world.summary();
    if world.lights.is_empty() {
        obs.warning("the scene has no lights and no [environment]: the image will be black");
    }
    let s = world.accel.stats;
    obs.stage_done(
        Stage::Bvh,
        t.elapsed(),
        &format!(
            "{} ({}, {} analytic, {}), {}, built in {:.1} ms, {} node test; {}{}{}",
            crate::report::count(s.primitives, "primitive", "primitives"),
            crate::report::count(summary.triangles, "triangle", "triangles"),
            summary.analytic,
            crate::report::count(summary.lights, "light", "lights"),
            crate::report::count(s.nodes, "node", "nodes"),
            s.time.as_secs_f64() * 1e3,
            world.accel.simd().name(),
            summary.features(),
            assigned,
            match crate::render::kernel::applies(&integrator) {
                Some(_) => format!("; {}", crate::render::kernel::log_name(&world)),
                None if declined => "; the path plugin, not the host's kernel (render.kernel = \"auto\": opaque plugin BRDFs under an environment light render faster through it)".to_string(),
                None => String::new(),
            }
        ),
    );
    let prep = Prepared {
        config_hash,
        camera: PixelCamera::new(&cam, width, height),
        scene,
        world,
        integrator,
        width,
        height,
        summary,
        plugins,
    };
    // Before the film is allocated: a render that cannot fit is refused now.
    let fp = super::memory::Footprint::of(&prep);
    super::memory::check(&fp, width, height)?;
    if fp.total() >= LARGE_FOOTPRINT {
        obs.warning(&format!("this render needs {fp}"));
    }
    Ok(prep)
}

/// A footprint worth a warning even when it fits.
const LARGE_FOOTPRINT: u64 = 1 << 30;

/// Refuses a run that would throw away an earlier run's passes in
/// `ck_path`: an unfinished render of this very pipeline (a forgotten
/// `--resume`), or a render holding more passes than this run will make.
/// A finished render of the same pipeline is made again (bit for bit), and
/// one of another pipeline with no more passes is replaced.
fn refuse_losing(
    ck_path: &std::path::Path,
    p: &Pipeline,
    hash: u64,
    command: &str,
) -> Result<(), RunError> {
    let Some(h) = checkpoint::header(ck_path) else {
        return Ok(());
    };
    if h.passes_done == 0 {
        return Ok(());
    }
    let same = h.config_hash == hash && h.seed == p.seed;
    // Counted in the passes the film's shard owns: a finished shard stops
    // after its last own pass, which may come before the render's last.
    let (done, asked) = (h.shard.owned(h.passes_done), h.shard.owned(p.passes));
    let what = if same && done < asked {
        format!(
            "holds {done} of this render's {asked} passes{} (stopped or failed before the end)",
            h.shard.suffix()
        )
    } else if done > asked {
        format!(
            "holds {done} passes{}{}, more than this run's {asked}",
            h.shard.suffix(),
            if same {
                ""
            } else {
                " of another configuration"
            },
        )
    } else {
        return Ok(());
    };
    let (resume, fresh) = if command.is_empty() {
        (
            "the same command with --resume".to_string(),
            "--fresh".to_string(),
        )
    } else {
        (
            format!("`{command} --resume`"),
            format!("`{command} --fresh`"),
        )
    };
    let resume = if same && done < asked {
        format!("continue it with {resume}, or ")
    } else {
        String::new()
    };
    Err(RunError::WouldReplace {
        checkpoint: ck_path.to_path_buf(),
        what,
        advice: format!("{resume}start over with {fresh}"),
    })
}

/// Runs the whole pipeline.
pub fn run(p: &Pipeline, opts: &RunOptions, obs: &mut dyn Observer) -> Result<RunReport, RunError> {
    // Before anything is loaded or rendered: a render must not be lost to
    // an output directory that cannot take it.
    check_outputs(p, opts.out.as_deref().unwrap_or(&p.output_dir), true)?;
    let prep = prepare(p, opts, obs)?;
    if opts.aov_previews {
        let films = aov_previews(p, &prep, obs);
        obs.aovs(&films);
    }
    let out_dir = opts.out.clone().unwrap_or_else(|| p.output_dir.clone());
    let shard = opts.shard;
    // A shard's film is its checkpoint; `snell merge` sums the shards' films.
    let ck_path = if shard == Shard::WHOLE {
        out_dir.join(CHECKPOINT_FILE)
    } else {
        out_dir.join(shard_film_name(shard))
    };
    let hash = prep.config_hash;
    let (film, first_pass) = if opts.resume {
        let (film, meta) = checkpoint::load(&ck_path, prep.width, prep.height, p.seed, hash)
            .and_then(|(f, m)| checkpoint::check_shard(&ck_path, &m, shard).map(|()| (f, m)))
            .map_err(|e| {
                let advice = match &e {
                    checkpoint::CheckpointError::Io(_, io)
                        if io.kind() == std::io::ErrorKind::NotFound =>
                    {
                        "there is nothing to resume here: run without --resume"
                    }
                    checkpoint::CheckpointError::Corrupt(..) => {
                        "delete it, or start over with --fresh"
                    }
                    checkpoint::CheckpointError::Mismatch(..) => {
                        "start over with --fresh, or use another --out"
                    }
                    checkpoint::CheckpointError::Io(..) => "",
                };
                RunError::Resume {
                    source: e,
                    advice: advice.to_string(),
                }
            })?;
        obs.warning(&format!(
            "resuming after pass {} from {}{}",
            meta.passes_done,
            ck_path.display(),
            if shard == Shard::WHOLE {
                String::new()
            } else {
                format!(
                    " (shard {} rendered {} of those passes)",
                    shard.label(),
                    shard.owned(meta.passes_done)
                )
            }
        ));
        if meta.passes_done > p.passes {
            // In the shard's own passes, as the run's other lines count them.
            let (held, asked) = (shard.owned(meta.passes_done), shard.owned(p.passes));
            let than = if shard == Shard::WHOLE {
                format!("render.passes = {}", p.passes)
            } else {
                format!("its {asked} of render.passes = {}", p.passes)
            };
            obs.warning(&format!(
                "the checkpoint holds {held} passes{}, more than {than}: none are added, and the outputs keep all {held} (nothing is thrown away)",
                shard.suffix(),
            ));
        }
        (film, meta.passes_done)
    } else {
        (Film::new(prep.width, prep.height), 0)
    };
    if !opts.resume && !opts.fresh {
        refuse_losing(&ck_path, p, hash, &opts.command)?;
    }
    // What an earlier run left here: a run that does not resume it, and then
    // fails or is stopped with fewer passes, must not replace it.
    let earlier = if opts.resume {
        None
    } else {
        checkpoint::passes_in(&ck_path).filter(|&n| n > 0)
    };
    let below_earlier = move |done: u32| earlier.is_some_and(|n| done < n);
    let meta = |passes_done| checkpoint::Meta {
        passes_done,
        shard,
        seed: p.seed,
        config_hash: hash,
    };
    let mut last_checkpoint = Instant::now();
    let mut writer = None;
    // The passes in the newest checkpoint in `ck_path` (a resumed one, or
    // this run's): the background writes (one at a time, in pass order),
    // the watchdog's and the final one take it in turn, so that none lands
    // after a newer one, and the watchdog does not write the same again.
    let written = Arc::new(Mutex::new(if opts.resume { first_pass } else { 0 }));
    // The film, shared with the watchdog, which saves it if a pass hangs.
    let shared = Arc::new(Mutex::new(film));
    let mut last_status: Option<Instant> = None;
    // The viewer is a convenience: failing to reach it never stops a render.
    let mut tev = opts.display_server.as_deref().and_then(|addr| {
        let name = p
            .file
            .file_stem()
            .and_then(|s| s.to_str())
            .unwrap_or("snell");
        crate::image::tev::Tev::connect(addr, name, prep.width, prep.height)
            .map_err(|e| obs.warning(&format!("display server {addr}: {e}; rendering without it")))
            .ok()
    });
    let mut last_tev: Option<Instant> = None;
    let watchdog = (p.pass_timeout > 0.0).then(|| {
        let (ck, written, m) = (ck_path.clone(), written.clone(), meta(0));
        let (out, tonemap, pipeline) = (out_dir.clone(), p.tonemap, p.file.display().to_string());
        let (limit, passes_asked) = (p.pass_timeout, p.passes);
        let what = format!("integrator `{}` with brdf `{}`", p.integrator.spec, p.brdf.spec);
        let save: watchdog::Save = Box::new(move |film: &Film, passes: u32| {
            // A shard counts the passes it owns, and is stuck on its next one.
            let (owned, stuck) = (
                shard.owned(passes),
                (passes..).find(|&q| shard.owns(q)).unwrap_or(passes) + 1,
            );
            let ck_name = ck.display();
            // Held until the process ends: no other write lands after this one.
            let mut newest = std::mem::ManuallyDrop::new(watchdog::lock(&written));
            // A watcher (`snell watch`) learns that the render has ended.
            let mut st = status::read(&out).unwrap_or_default();
            st.end(&pipeline, "failed", (passes, passes_asked), shard, film);
            let _ = status::write(&out, &st, film, &tonemap);
            let resume = "(`--resume` continues them)";
            let saved = match earlier {
                _ if passes == 0 => "no pass completed, so nothing was saved".into(),
                Some(n) if below_earlier(passes) => format!(
                    "kept the earlier results in {ck_name} ({} passes): this run ended after {owned}",
                    shard.owned(n)
                ),
                _ if passes <= **newest => {
                    format!("the {owned} passes before it are in {ck_name} {resume}")
                }
                _ => match checkpoint::save(&ck, film, &checkpoint::Meta { passes_done: passes, ..m }) {
                    Ok(()) => {
                        **newest = passes;
                        format!("the {owned} passes before it are saved in {ck_name} {resume}")
                    }
                    Err(e) if **newest > 0 => format!(
                        "the {owned} passes before it could not be saved ({e}); {ck_name} holds the first {} {resume}",
                        shard.owned(**newest)
                    ),
                    Err(e) => format!("the {owned} passes before it could not be saved: {e}"),
                },
            };
            format!(
                "pass {stuck} has run for more than {limit:.1} s (render.pass_timeout): {what} seems stuck; {saved}"
            )
        });
        Watchdog::start(
            Duration::from_secs_f64(limit),
            shared.clone(),
            first_pass,
            save,
            obs.restore_terminal(),
            crate::report::exit::of(Failure::Running),
        )
    });
    let mut status = status::Status::default();
    let name = p.file.display().to_string();
    let mut stopped = false;
    let stop_requested = opts.controls.stop.clone();
    let snapshot_requested = opts.controls.snapshot.clone();
    let t = Instant::now();
    let job = Job {
        shard,
        ..prep.job(p)
    };
    let mut dropped = 0;
    let mut census = None;
    let mut files = Vec::new();
    let mut snapshot_error = None;
    let mut on_pass = |s: &PassStats, f: &Film| {
        // The loop's own work until the next pass (snapshots, status, a
        // paused dashboard) is not the plugins' time.
        if let Some(w) = &watchdog {
            w.between(s.pass);
        }
        dropped = s.dropped_total;
        census = Some(s.census_run);
        // Snapshots like the seed's figure (1, 8, 64, … passes), and on request.
        let asked = snapshot_requested.swap(false, Ordering::Relaxed);
        let due: Vec<_> = p
            .exports
            .iter()
            .filter(|e| shard == Shard::WHOLE && (asked || e.at_passes.contains(&s.pass)))
            .collect();
        if !due.is_empty() {
            let rgb = f.mean_rgb();
            for e in due {
                let path = out_dir.join(e.snapshot_path(s.pass));
                match export::write(e.format, &path, f.width, f.height, &rgb, &p.tonemap) {
                    Ok(()) => files.push(path),
                    Err(err) => {
                        snapshot_error = Some(err);
                        return Control::Stop;
                    }
                }
            }
        }
        let stop = stop_requested.load(Ordering::Relaxed) && s.pass < s.passes;
        let by_passes = p.checkpoint_every > 0 && s.pass.is_multiple_of(p.checkpoint_every);
        let by_time = p.checkpoint_seconds > 0.0
            && last_checkpoint.elapsed().as_secs_f64() >= p.checkpoint_seconds;
        if (by_passes || by_time || stop) && s.pass < s.passes && !below_earlier(s.pass) {
            // Copy the film (a few ms) and encode and write it on a thread of
            // its own, so the render does not wait for the disk; one write
            // at a time, in pass order.
            if let Some(Err(err)) = writer
                .take()
                .map(|h: std::thread::JoinHandle<_>| h.join().unwrap_or(Ok(())))
            {
                snapshot_error = Some(err);
                return Control::Stop;
            }
            let (film, m, path) = (f.clone(), meta(s.pass), ck_path.clone());
            let written = written.clone();
            writer = Some(std::thread::spawn(move || {
                // Background writes follow one another in pass order; the
                // test is for a watchdog that saved a newer film meanwhile.
                let mut newest = watchdog::lock(&written);
                if m.passes_done <= *newest {
                    return Ok(());
                }
                checkpoint::save(&path, &film, &m)?;
                *newest = m.passes_done;
                Ok(())
            }));
            last_checkpoint = Instant::now();
        }
        status = status::Status::from_pass(&name, s, f);
        if last_status.is_none_or(|t| t.elapsed() >= STATUS_EVERY) {
            // A failed status write loses nothing but the watcher's view.
            if let Err(e) = status::write(&out_dir, &status, f, &p.tonemap) {
                obs.warning(&e.to_string());
            }
            last_status = Some(Instant::now());
        }
        if let Some(t) = tev.as_mut()
            && (s.pass == s.passes || last_tev.is_none_or(|t| t.elapsed() >= TEV_EVERY))
        {
            if let Err(e) = t.update(&f.mean_rgb()) {
                obs.warning(&format!("display server: {e}; no longer streaming"));
                tev = None;
            }
            last_tev = Some(Instant::now());
        }
        let go_on = obs.pass_done(s, f);
        if stop {
            stopped = true;
            return Control::Stop;
        }
        if let Some(w) = &watchdog
            && go_on == Control::Continue
        {
            w.next_pass();
        }
        go_on
    };
    let (passes, failure) = if first_pass >= p.passes {
        (first_pass, None)
    } else {
        match render::render_shared(&job, &shared, first_pass, &mut on_pass) {
            Ok(n) => (n, None),
            Err(e) => (e.pass - 1, Some(e)),
        }
    };
    if let Some(w) = &watchdog {
        w.finish();
    }
    let film = std::mem::replace(&mut *watchdog::lock(&shared), Film::new(0, 0));
    // The last background checkpoint must land before the final one replaces it.
    if let Some(Err(e)) = writer
        .take()
        .map(|h: std::thread::JoinHandle<_>| h.join().unwrap_or(Ok(())))
    {
        snapshot_error.get_or_insert(e);
    }
    if let Some(e) = snapshot_error {
        return Err(e.into());
    }
    // A failed or stopped run keeps better earlier results, and a run with
    // no pass done has nothing to write.
    let unfinished = failure.is_some() || stopped;
    let keep = passes == 0 || (unfinished && below_earlier(passes));
    if keep {
        obs.warning(&match earlier {
            Some(n) if passes < n => format!(
                "kept the earlier results in {} ({n} passes): this run ended after {passes}, so nothing of it is written",
                out_dir.display()
            ),
            _ => format!("no pass completed: nothing written to {}", out_dir.display()),
        });
    } else {
        // The final film too: a finished render can be extended with more
        // passes. Its turn waits out a watchdog that fired as the render
        // ended (it keeps the turn and ends the process), so that an older
        // film never lands after this one.
        let mut turn = watchdog::lock(&written);
        checkpoint::save(&ck_path, &film, &meta(passes))?;
        *turn = passes;
    }
    let stage = if failure.is_some() {
        "failed"
    } else if stopped {
        "stopped"
    } else {
        "done"
    };
    status.end(&name, stage, (passes, p.passes), shard, &film);
    // The status is for watchers: failing to write it must not cost the
    // exports (each pass's write has already warned of it).
    if let Err(e) = status::write(&out_dir, &status, &film, &p.tonemap) {
        obs.warning(&format!("the status was not written: {e}"));
    }
    obs.stage_done(
        Stage::Render,
        t.elapsed(),
        &format!(
            "{}{} of {} × {} ({} dropped samples){}",
            crate::report::count(shard.owned(passes) as usize, "pass", "passes"),
            shard.suffix(),
            prep.width,
            prep.height,
            dropped,
            census.map_or(String::new(), |c| {
                let (v, (x, y)) = film.brightest();
                format!(
                    "; {}; brightest pixel {} at ({x}, {y})",
                    c.summary(),
                    crate::report::sci(v)
                )
            })
        ),
    );

    let t = Instant::now();
    let rgb = film.mean_rgb();
    obs.stage_done(
        Stage::Tonemap,
        t.elapsed(),
        &format!("{}, exposure {:+}", p.tonemap.operator, p.tonemap.exposure),
    );

    let t = Instant::now();
    // A shard's image is only its share of the passes: it writes its film, not exports.
    for e in p
        .exports
        .iter()
        .filter(|e| e.at_passes.is_empty() && shard == Shard::WHOLE && !keep)
    {
        let path = out_dir.join(&e.path);
        export::write(e.format, &path, film.width, film.height, &rgb, &p.tonemap)?;
        files.push(path);
    }
    obs.stage_done(
        Stage::Export,
        t.elapsed(),
        &if shard == Shard::WHOLE {
            crate::report::count(files.len(), "file", "files")
        } else {
            "none: a shard writes its film (`snell merge` makes the images)".to_string()
        },
    );
    if !keep {
        files.push(ck_path);
    }
    Ok(RunReport {
        passes,
        files,
        dropped,
        census,
        failure,
        stopped,
    })
}

#[cfg(test)]
mod canonical_tests {
    use super::{canonical, canonical_table};
    use std::collections::BTreeMap;

    fn bytes(t: &BTreeMap<String, toml::Value>) -> Vec<u8> {
        let mut out = Vec::new();
        canonical_table(t, &mut out);
        out
    }

    #[test]
    fn options_hash_by_value_and_type_not_by_formatting() {
        let parse = |s: &str| -> BTreeMap<String, toml::Value> {
            toml::from_str::<toml::Table>(s)
                .unwrap()
                .into_iter()
                .collect()
        };
        // Order and spelling in the file do not matter; values and types do.
        assert_eq!(
            bytes(&parse("a = 1\nb = { y = 2.5, x = \"s\" }")),
            bytes(&parse("b = {x = 's', y = 2.50}\na = 0x1"))
        );
        for (x, y) in [
            ("a = 1", "a = 1.0"),
            ("a = 1", "a = \"1\""),
            ("a = [1, 2]", "a = [12]"),
        ] {
            assert_ne!(bytes(&parse(x)), bytes(&parse(y)), "{x} vs {y}");
        }
        // A fixed value has fixed bytes: this is the form checkpoints keep.
        let mut out = Vec::new();
        canonical(&toml::Value::Boolean(true), &mut out);
        assert_eq!(out, b"b\x01");
    }
}

#[cfg(test)]
mod hash_tests {
    use super::config_hash;
    use crate::pipeline::Pipeline;
    use crate::scene::Scene;
    use std::path::Path;

    /// The shipped room's hash is pinned: a change to what the hash reads,
    /// or to how it gathers the bytes, refuses every older checkpoint's
    /// `--resume` and `merge`, so it must be made on purpose (as a new
    /// [`super::SAMPLES`] is), with this value. (0x4eaf9abf519257cf until
    /// `SAMPLES` was added; the buffered gathering left it unchanged;
    /// 0xabd75cac3d0e68ee with `SAMPLES` 2.)
    #[test]
    fn the_room_keeps_its_checkpoints_hash() {
        let root = Path::new(env!("CARGO_MANIFEST_DIR"));
        let p = Pipeline::load(&root.join("pipelines/cornell.toml"), &[]).unwrap();
        let scene = Scene::load(&p.scene).unwrap();
        assert_eq!(config_hash(&scene, &p), 0xc390_0b17_49b9_b3b8);
    }

    /// A scene with a box light, and two lights, hashes apart from the
    /// builds before its visible-face sampling (their hash of this very
    /// pipeline was 0x1cbd_d199_670e_a2ac) and before the light tree
    /// (0xb88c_725d_eb61_8bd5), so their films are not mixed with this one's.
    #[test]
    fn a_box_lit_scene_hashes_apart_from_the_older_sampling() {
        let root = Path::new(env!("CARGO_MANIFEST_DIR"));
        let p = Pipeline::load(
            &root.join("pipelines/cornell.toml"),
            &["load.scene=scenes/two-lights.scn".to_string()],
        )
        .unwrap();
        let scene = Scene::load(&p.scene).unwrap();
        assert_eq!(config_hash(&scene, &p), 0xe3a2_d677_3533_6a05);
    }

    /// A texture's texels hashed in one call are the stream of one update
    /// per texel, across xxh3's internal block sizes.
    #[test]
    fn texels_hash_as_one_stream() {
        for n in [0usize, 1, 60, 61, 64, 65, 300, 5000] {
            let texels: Vec<[u8; 4]> = (0..n)
                .map(|i| (i as u32).wrapping_mul(2_654_435_761).to_le_bytes())
                .collect();
            let mut h = xxhash_rust::xxh3::Xxh3::new();
            for px in &texels {
                h.update(px);
            }
            assert_eq!(
                xxhash_rust::xxh3::xxh3_64(texels.as_flattened()),
                h.digest(),
                "{n} texels"
            );
        }
    }
}

//! `snell bench`: what each stage costs on the bench scenes — load, BVH
//! build, traversal (coherent primary rays and incoherent random rays, the
//! way Embree's anchor measures them), end-to-end samples/s, memory.
//!
//! Scenes: `room` (the diffuse Cornell room of the seed's shapes and a torus
//! mesh), `transmission` (the seed-style glass scene), `mesh` (a 100k–300k
//! triangle mesh: `../shared/assets/obj/igea/igea_268k.obj` when present,
//! else a generated 200k-triangle bumpy sphere), `gen:N` (a generated mesh
//! of about N triangles, for scaling tables), or any scene file.

use crate::accel::PACKET;
use crate::geometry::{RayPre, offset_at, sphere};
use crate::pipeline::Pipeline;
use crate::pipeline::builder::Builder;
use crate::pipeline::run::{self, Observer, RunOptions, Stage};
use crate::render::film::Film;
use crate::render::{self, Control, Job};
use crate::scene::{Scene, SceneError};
use glam::Vec3;
use rayon::prelude::*;
use std::fmt::Write as _;
use std::path::{Path, PathBuf};
use std::time::Instant;

/// What to measure.
#[derive(Clone, Debug)]
pub struct Options {
    /// scene names or files
    pub scenes: Vec<String>,
    /// camera samples per pixel for the end-to-end figure
    pub spp: u32,
    /// image size for primary rays and the end-to-end render
    pub size: (u32, u32),
    /// incoherent rays per measurement
    pub rays: usize,
    /// integrator for the end-to-end render
    pub integrator: String,
    /// BVH build preset
    pub quality: crate::accel::Quality,
}

impl Default for Options {
    fn default() -> Self {
        Options {
            scenes: vec!["room".into(), "transmission".into(), "mesh".into()],
            spp: 16,
            size: (320, 240),
            rays: 1 << 21,
            integrator: "path".into(),
            quality: crate::accel::Quality::default(),
        }
    }
}

/// Figures for one scene.
#[derive(Clone, Debug, Default, serde::Serialize)]
pub struct Figures {
    /// scene name
    pub scene: String,
    /// the file rendered
    pub file: String,
    /// triangles
    pub triangles: usize,
    /// analytic shapes
    pub analytic: usize,
    /// scene load, seconds
    pub load_s: f64,
    /// BVH build, seconds
    pub build_s: f64,
    /// primitives per second built, millions
    pub build_mprims_s: f64,
    /// BVH nodes
    pub nodes: usize,
    /// geometry + BVH + shading bytes per primitive
    pub bytes_per_prim: f64,
    /// primary (camera) rays, closest hit, millions per second
    pub primary_mrays_s: f64,
    /// the same rays in packets of eight neighbours along a row, millions per second
    pub primary_packet_mrays_s: f64,
    /// camera rays as Embree's benchmark makes them (its view, at the
    /// bench's image size), one at a time, millions per second
    pub embree_view_mrays_s: f64,
    /// those rays in packets of eight along a row, millions per second
    pub embree_view_packet_mrays_s: f64,
    /// the fraction of those rays that hit (Embree's prints the same, `hit=`)
    pub embree_view_hits: f64,
    /// incoherent rays, closest hit, millions per second
    pub incoherent_mrays_s: f64,
    /// the same rays as shadow (any-hit) rays, millions per second
    pub shadow_mrays_s: f64,
    /// BVH nodes an incoherent closest-hit ray tests, on average (a count:
    /// compares BVH presets where wall time on a shared machine cannot)
    pub incoherent_nodes_per_ray: f64,
    /// primitives an incoherent closest-hit ray tests, on average
    pub incoherent_prims_per_ray: f64,
    /// BVH node test in use (`avx2` or `baseline`; `SNELL_SIMD=baseline` forces the latter)
    pub node_test: String,
    /// end-to-end render time, seconds
    pub render_s: f64,
    /// end-to-end camera samples per second, millions
    pub msamples_s: f64,
    /// end-to-end rays per second (camera, bounce, shadow), millions
    pub render_mrays_s: f64,
    /// rays per camera sample
    pub rays_per_sample: f64,
    /// the render's own rays (camera, bounce and shadow, of one pass)
    /// traced again with nothing else, millions per second
    pub render_traversal_mrays_s: f64,
    /// samples/s if all but traversal were free: the rate above over the
    /// rays per sample, millions (a ceiling for single-ray tracing)
    pub traversal_bound_msamples_s: f64,
    /// the end-to-end render: width, height, spp
    pub render: (u32, u32, u32),
    /// peak resident memory of the process so far, MiB
    pub peak_mib: f64,
}

/// Keeps the load stage's time from the runner's own report (no second load).
struct LoadTime(f64);

impl Observer for LoadTime {
    fn stage_done(&mut self, stage: Stage, time: std::time::Duration, _: &str) {
        if stage == Stage::Load {
            self.0 = time.as_secs_f64();
        }
    }
    fn warning(&mut self, _: &str) {}
    fn pass_done(&mut self, _: &crate::render::PassStats, _: &Film) -> Control {
        Control::Continue
    }
}

/// Peak resident set size (VmHWM) in MiB, where /proc tells.
pub fn peak_mib() -> f64 {
    std::fs::read_to_string("/proc/self/status")
        .ok()
        .and_then(|s| {
            s.lines()
                .find(|l| l.starts_with("VmHWM:"))
                .and_then(|l| l.split_whitespace().nth(1)?.parse::<f64>().ok())
        })
        .map_or(0.0, |kb| kb / 1024.0)
}

/// A bumpy sphere of about `n` triangles as OBJ text: a UV sphere with a
/// smooth radial ripple, so the BVH sees real depth variation.
pub fn bumpy_sphere_obj(n: usize) -> String {
    let rings = ((n as f64 / 4.0).sqrt().round() as usize).max(3);
    let segs = 2 * rings;
    let mut s = String::with_capacity(n * 40);
    let _ = writeln!(
        s,
        "# generated: bumpy sphere, {rings} rings × {segs} segments"
    );
    for i in 0..=rings {
        let t = std::f64::consts::PI * i as f64 / rings as f64;
        for j in 0..segs {
            let p = std::f64::consts::TAU * j as f64 / segs as f64;
            let r = 1.0 + 0.05 * (7.0 * t).sin() * (9.0 * p).cos();
            let _ = writeln!(
                s,
                "v {:.6} {:.6} {:.6}",
                r * t.sin() * p.cos(),
                r * t.cos(),
                r * t.sin() * p.sin()
            );
        }
    }
    let v = |i: usize, j: usize| i * segs + j % segs + 1;
    for i in 0..rings {
        for j in 0..segs {
            let (a, b, c, d) = (v(i, j), v(i, j + 1), v(i + 1, j + 1), v(i + 1, j));
            if i > 0 {
                let _ = writeln!(s, "f {a} {c} {b}");
            }
            if i + 1 < rings {
                let _ = writeln!(s, "f {a} {d} {c}");
            }
        }
    }
    s
}

/// The shared assets folder beside the checkout, if present.
fn shared_mesh() -> Option<PathBuf> {
    let root = Path::new(env!("CARGO_MANIFEST_DIR"));
    let p = root.join("../shared/assets/obj/igea/igea_268k.obj");
    p.is_file().then_some(p)
}

/// Why a bench scene could not be measured.
#[derive(Debug, thiserror::Error)]
pub enum BenchError {
    /// a scene name that is none of the bench scenes and no file
    #[error("{0}")]
    Scene(String),
    /// the mesh or scene cannot be loaded
    #[error(transparent)]
    Load(#[from] SceneError),
    /// the bench pipeline or its temporary files
    #[error("{}: {source}", path.display())]
    Io {
        /// the file or directory
        path: PathBuf,
        /// why
        source: std::io::Error,
    },
    /// the bench pipeline does not load
    #[error(transparent)]
    Pipeline(#[from] crate::pipeline::PipelineError),
    /// preparing the render
    #[error(transparent)]
    Run(#[from] run::RunError),
    /// the render failed
    #[error(transparent)]
    Render(#[from] render::RenderError),
    /// two ways of tracing the same rays disagree (a traversal bug)
    #[error("{0}")]
    Mismatch(String),
    /// the CSV or the plot cannot be written
    #[error(transparent)]
    Write(#[from] crate::files::WriteError),
}

impl BenchError {
    /// A scene or pipeline that does not load is input; the rest fails while running.
    pub fn failure(&self) -> crate::report::Failure {
        match self {
            BenchError::Scene(_) | BenchError::Load(_) | BenchError::Pipeline(_) => {
                crate::report::Failure::Input
            }
            BenchError::Run(e) => e.failure(),
            _ => crate::report::Failure::Running,
        }
    }
}

/// `e` on `path`, as a bench error.
fn io_at(path: &Path) -> impl FnOnce(std::io::Error) -> BenchError + '_ {
    move |source| BenchError::Io {
        path: path.to_path_buf(),
        source,
    }
}

/// A scene file around a mesh: the mesh scaled to unit size on a floor
/// under a sphere light, framed by the camera (written into `dir`).
pub fn mesh_scene(dir: &Path, mesh: &Path, size: (u32, u32)) -> Result<PathBuf, BenchError> {
    let scene = Scene::load(mesh)?;
    let (lo, hi) = scene.bounds();
    let ext = (hi - lo).max_element().max(1e-12);
    let s = 1.6 / ext;
    let c = (lo + hi) * 0.5;
    let t = -c * s;
    let floor = (lo.y - c.y) * s;
    let text = format!(
        "screen {} {}\ncamera 0 0.1 2.6 0.45\nbrdf 0.7 0.7 0.7 0 0 0 0\nmesh {} {} {} {} {}\nbox -4 {} -4 8 0.1 8\nlight 30 30 30\nsphere 1 2 1.5 0.25\n",
        size.0,
        size.1,
        mesh.display(),
        t.x,
        t.y,
        t.z,
        s,
        floor - 0.1
    );
    let p = dir.join("mesh-bench.scn");
    std::fs::write(&p, text).map_err(io_at(&p))?;
    Ok(p)
}

/// The scene file for a bench scene name (writing generated files into `dir`).
fn scene_file(name: &str, dir: &Path, size: (u32, u32)) -> Result<(String, PathBuf), BenchError> {
    let root = Path::new(env!("CARGO_MANIFEST_DIR"));
    let generated = |n: usize| -> Result<PathBuf, BenchError> {
        let obj = dir.join(format!("bumpy-{n}.obj"));
        std::fs::write(&obj, bumpy_sphere_obj(n)).map_err(io_at(&obj))?;
        mesh_scene(dir, &obj, size)
    };
    Ok(match name {
        "room" => (name.into(), root.join("scenes/cornell.scn")),
        "transmission" => (name.into(), root.join("scenes/transmission.scn")),
        "mesh" => match shared_mesh() {
            Some(m) => ("mesh (igea 268k)".into(), mesh_scene(dir, &m, size)?),
            None => ("mesh (generated 200k)".into(), generated(200_000)?),
        },
        g if g.starts_with("gen:") => {
            let n: usize = g[4..].parse().map_err(|_| {
                BenchError::Scene(format!("`{g}`: expected gen:TRIANGLES, e.g. gen:100000"))
            })?;
            (g.into(), generated(n.max(8))?)
        }
        file => {
            let p = PathBuf::from(file);
            if !p.is_file() {
                // A path is a file the user meant; a bare word, a scene name.
                let why = if file.contains(['/', '.']) {
                    match std::fs::metadata(&p) {
                        Err(e) => format!("cannot read scene `{file}`: {e}"),
                        Ok(_) => format!("`{file}` is not a scene file"),
                    }
                } else {
                    format!("unknown bench scene `{file}`")
                };
                return Err(BenchError::Scene(format!(
                    "{why} (room, transmission, mesh, gen:N or a scene file)"
                )));
            }
            // The bench pipeline lives in a temporary directory.
            let p = std::fs::canonicalize(&p).map_err(io_at(&p))?;
            (file.into(), p)
        }
    })
}

/// Rays per second (millions) of `f` over `rays`, in parallel.
fn rate(rays: &[(Vec3, Vec3)], f: impl Fn(&RayPre) -> bool + Sync) -> (f64, usize) {
    let t = Instant::now();
    let hits: usize = rays
        .par_chunks(4096)
        .map(|c| c.iter().filter(|(o, d)| f(&RayPre::new(*o, *d))).count())
        .sum();
    (rays.len() as f64 / t.elapsed().as_secs_f64() / 1e6, hits)
}

/// Camera rays as `../shared/anchors/embree`'s benchmark makes them for
/// a mesh, so the two trace the same rays: looking along (−0.3, −0.4, −1)
/// at the centre of the bounds from where the bounding sphere fills a
/// 40° cone, the field of view just fitting the box's corners, a ray
/// through each pixel centre, rows top down.
fn embree_view(accel: &crate::accel::Accel, w: u32, h: u32) -> Vec<(Vec3, Vec3)> {
    let empty = (Vec3::splat(f32::INFINITY), Vec3::splat(f32::NEG_INFINITY));
    let (lo, hi) = accel.prims().iter().fold(empty, |(a, b), p| {
        let (l, u) = p.bounds(&accel.cylinders);
        (a.min(l), b.max(u))
    });
    let (c, diag) = ((lo + hi) * 0.5, (hi - lo).length());
    let f = Vec3::new(-0.3, -0.4, -1.0).normalize();
    let eye = c - f * (0.5 * diag / 0.35f32.tan());
    let rt = f.cross(Vec3::Y).normalize();
    let up = rt.cross(f);
    let (wf, hf) = (w as f32, h as f32);
    let th = (0..8).fold(0.0f32, |th, k| {
        let corner = Vec3::new(
            if k & 1 != 0 { hi.x } else { lo.x },
            if k & 2 != 0 { hi.y } else { lo.y },
            if k & 4 != 0 { hi.z } else { lo.z },
        );
        let q = corner - eye;
        let z = q.dot(f);
        th.max((q.dot(rt).abs() / z * hf / wf).max(q.dot(up).abs() / z))
    });
    (0..h)
        .flat_map(|y| (0..w).map(move |x| (x, y)))
        .map(|(x, y)| {
            let px = (2.0 * (x as f32 + 0.5) / wf - 1.0) * th * wf / hf;
            let py = (1.0 - 2.0 * (y as f32 + 0.5) / hf) * th;
            (eye, (f + rt * px + up * py).normalize())
        })
        .collect()
}

/// Millions of closest-hit `rays` traced per second in packets of
/// [`crate::accel::PACKET`] consecutive rays, and how many hit.
fn rate_packets(accel: &crate::accel::Accel, rays: &[(Vec3, Vec3)]) -> (f64, usize) {
    let t = Instant::now();
    let hits: usize = rays
        .par_chunks(4096)
        .map(|c| {
            c.chunks(PACKET)
                .map(|p| {
                    let mut pre = [RayPre::new(Vec3::ZERO, Vec3::Z); PACKET];
                    for (r, (o, d)) in pre.iter_mut().zip(p) {
                        *r = RayPre::new(*o, *d);
                    }
                    let tmax = [f32::INFINITY; PACKET];
                    accel
                        .closest_packet(&pre[..p.len()], &tmax[..p.len()])
                        .iter()
                        .filter(|h| h.is_some())
                        .count()
                })
                .sum::<usize>()
        })
        .sum();
    (rays.len() as f64 / t.elapsed().as_secs_f64() / 1e6, hits)
}

/// Millions of `rays` traced per second as the render traced them
/// (closest hit or any hit, with their lengths), repeated for at least
/// 0.3 s so that a small log still times reliably.
fn replay(accel: &crate::accel::Accel, rays: &[render::host::Traced]) -> f64 {
    let once = || {
        rays.par_chunks(4096)
            .map(|c| {
                c.iter()
                    .filter(|r| r.o.is_finite() && r.d.is_finite())
                    .filter(|r| {
                        let pre = RayPre::new(r.o, r.d);
                        if r.shadow {
                            r.tmax > 0.0 && accel.occluded(&pre, r.tmax)
                        } else {
                            accel.closest(&pre, r.tmax).is_some()
                        }
                    })
                    .count()
            })
            .sum::<usize>()
    };
    if rays.is_empty() {
        return 0.0;
    }
    let t = Instant::now();
    let mut traced = 0usize;
    loop {
        std::hint::black_box(once());
        traced += rays.len();
        if t.elapsed().as_secs_f64() >= 0.3 {
            return traced as f64 / t.elapsed().as_secs_f64() / 1e6;
        }
    }
}

/// Measures one scene.
pub fn measure(
    name: &str,
    opts: &Options,
    log: &mut dyn FnMut(&str),
) -> Result<Figures, BenchError> {
    let dir = TempDir::new()?;
    let tmp = dir.0.clone();
    let (label, file) = scene_file(name, &tmp, opts.size)?;
    let brdf = if label == "transmission" {
        "ggx"
    } else {
        "diffuse"
    };
    let pfile = Builder::new(&file)
        .set("bvh.quality", format!("{:?}", opts.quality).to_lowercase())
        .set("render.integrator", opts.integrator.as_str())
        .set("render.passes", opts.spp)
        .size(opts.size.0, opts.size.1)
        .set("materials.brdf", brdf)
        .export("x.exr")
        .write(tmp.join("bench.toml"))
        .map_err(io_at(&tmp))?;
    let p = Pipeline::load(&pfile, &[])?;
    let mut stages = LoadTime(0.0);
    // The pipeline is the bench's own: a plugin it cannot load was named
    // by `--integrator`, not by a line of its file.
    let prep = run::prepare(&p, &RunOptions::default(), &mut stages).map_err(|e| match e {
        run::RunError::Plugin { at, source } if at == p.integrator.spec_at => {
            run::RunError::Plugin {
                at: format!("--integrator {}", opts.integrator),
                source,
            }
        }
        e => e,
    })?;
    let load_s = stages.0;
    let w = &prep.world;
    let stats = w.accel.stats;
    log(&format!(
        "{label}: {} primitives, BVH {:.1} ms (tree {:.1} ms)",
        stats.primitives,
        stats.time.as_secs_f64() * 1e3,
        stats.core_time.as_secs_f64() * 1e3
    ));

    // Coherent camera rays, one per pixel centre.
    let (width, height) = (prep.width, prep.height);
    let primary: Vec<(Vec3, Vec3)> = (0..height)
        .flat_map(|y| (0..width).map(move |x| (x, y)))
        .map(|(x, y)| {
            let r = prep.camera.ray(x as f32 + 0.5, y as f32 + 0.5);
            (
                Vec3::new(r.o.x, r.o.y, r.o.z),
                Vec3::new(r.d.x, r.d.y, r.d.z),
            )
        })
        .collect();
    // Repeat the image until the count is comparable to the incoherent set.
    let reps = (opts.rays / primary.len().max(1)).max(1);
    let primary: Vec<_> = std::iter::repeat_n(primary, reps).flatten().collect();
    let closest = |r: &RayPre| w.accel.closest(r, f32::INFINITY).is_some();
    let (primary_mrays_s, primary_hits) = rate(&primary, closest);
    let (primary_packet_mrays_s, packet_hits) = rate_packets(&w.accel, &primary);
    let view = embree_view(&w.accel, width, height);
    let (embree_view_mrays_s, view_hits) = rate(&view, closest);
    let (embree_view_packet_mrays_s, view_packet_hits) = rate_packets(&w.accel, &view);
    if packet_hits != primary_hits || view_packet_hits != view_hits {
        return Err(BenchError::Mismatch(format!(
            "camera rays in packets hit {packet_hits} and {view_packet_hits} times, \
             one at a time {primary_hits} and {view_hits}"
        )));
    }

    // Incoherent rays: from random surface points in uniform directions.
    let mut rng = snell_plugin::Sampler::for_pixel(1234, 0, 0);
    let prims = w.accel.prims();
    let incoherent: Vec<(Vec3, Vec3)> = (0..opts.rays)
        .map(|_| {
            let i = (rng.next_u32() as usize) % prims.len().max(1);
            let sp = prims[i].sample_area(
                [rng.next_f32(), rng.next_f32(), rng.next_f32()],
                &w.accel.cylinders,
            );
            let d = sphere::uniform_direction(rng.next_f32(), rng.next_f32());
            let side = if d.dot(sp.n) >= 0.0 { 1.0 } else { -1.0 };
            (sp.p + sp.n * (side * offset_at(sp.p, w.extent)), d)
        })
        .collect();
    let (incoherent_mrays_s, _) = rate(&incoherent, closest);
    let (shadow_mrays_s, _) = rate(&incoherent, |r| w.accel.occluded(r, f32::INFINITY));
    let [nodes, prims] = incoherent
        .par_iter()
        .map(|(o, d)| {
            let (_, [n, p]) = w.accel.closest_counted(&RayPre::new(*o, *d), f32::INFINITY);
            [n as u64, p as u64]
        })
        .reduce(|| [0, 0], |a, b| [a[0] + b[0], a[1] + b[1]]);
    let per_ray = |k: u64| k as f64 / incoherent.len().max(1) as f64;

    // End to end, as `snell run` renders: through the diffuse kernel where
    // it applies, else the integrator through the plugin ABI.
    let mut film = Film::new(width, height);
    let job = Job {
        seed: 1,
        passes: opts.spp,
        ..prep.job(&p)
    };
    let (mut secs, mut rays, mut samples) = (0.0, 0u64, 0u64);
    render::render(&job, &mut film, 0, &mut |s, _| {
        secs += s.pass_time.as_secs_f64();
        rays += s.rays;
        samples += s.samples;
        Control::Continue
    })?;
    // The same rays traced again alone: what this BVH allows the render
    // if shading, sampling and bookkeeping cost nothing.
    let traced = render::trace_log(&job, width as usize, height as usize, 0)?;
    let render_traversal_mrays_s = replay(&w.accel, &traced);
    let traced_per_sample = traced.len() as f64 / (width as f64 * height as f64).max(1.0);
    let summary = w.summary();
    Ok(Figures {
        scene: label,
        file: file.display().to_string(),
        triangles: summary.triangles,
        analytic: summary.analytic,
        load_s,
        build_s: stats.time.as_secs_f64(),
        build_mprims_s: stats.primitives as f64 / stats.time.as_secs_f64().max(1e-9) / 1e6,
        nodes: stats.nodes,
        bytes_per_prim: w.bytes() as f64 / stats.primitives.max(1) as f64,
        primary_mrays_s,
        primary_packet_mrays_s,
        embree_view_mrays_s,
        embree_view_packet_mrays_s,
        embree_view_hits: view_hits as f64 / view.len().max(1) as f64,
        incoherent_mrays_s,
        shadow_mrays_s,
        incoherent_nodes_per_ray: per_ray(nodes),
        incoherent_prims_per_ray: per_ray(prims),
        node_test: w.accel.simd().name().into(),
        render_s: secs,
        msamples_s: samples as f64 / secs.max(1e-9) / 1e6,
        render_mrays_s: rays as f64 / secs.max(1e-9) / 1e6,
        rays_per_sample: rays as f64 / samples.max(1) as f64,
        render_traversal_mrays_s,
        traversal_bound_msamples_s: render_traversal_mrays_s / traced_per_sample.max(1e-9),
        render: (width, height, opts.spp),
        peak_mib: peak_mib(),
    })
}

/// A temporary directory for a scene's generated files, removed when it
/// goes out of scope, on errors too.
struct TempDir(PathBuf);

impl TempDir {
    fn new() -> Result<TempDir, BenchError> {
        let d = std::env::temp_dir().join(format!("snell-bench-{}", std::process::id()));
        std::fs::create_dir_all(&d).map_err(io_at(&d))?;
        Ok(TempDir(d))
    }
}

impl Drop for TempDir {
    fn drop(&mut self) {
        let _ = std::fs::remove_dir_all(&self.0);
    }
}

/// One table row: its label and how to print it for a scene.
type Row = (&'static str, Box<dyn Fn(&Figures) -> String>);

/// The figures as an aligned text table.
pub fn table(figs: &[Figures]) -> String {
    let mut s = String::new();
    let rows: [Row; 22] = [
        (
            "primitives (tri + analytic)",
            Box::new(|f| format!("{} + {}", f.triangles, f.analytic)),
        ),
        ("load (ms)", Box::new(|f| format!("{:.1}", f.load_s * 1e3))),
        (
            "BVH build (ms)",
            Box::new(|f| format!("{:.1}", f.build_s * 1e3)),
        ),
        (
            "BVH build (Mprims/s)",
            Box::new(|f| format!("{:.2}", f.build_mprims_s)),
        ),
        ("BVH nodes", Box::new(|f| f.nodes.to_string())),
        (
            "bytes / primitive",
            Box::new(|f| format!("{:.1}", f.bytes_per_prim)),
        ),
        ("BVH node test", Box::new(|f| f.node_test.clone())),
        (
            "primary rays (Mrays/s)",
            Box::new(|f| format!("{:.2}", f.primary_mrays_s)),
        ),
        (
            "primary rays, packets of 8 (Mrays/s)",
            Box::new(|f| format!("{:.2}", f.primary_packet_mrays_s)),
        ),
        (
            "Embree's view: rays (Mrays/s)",
            Box::new(|f| format!("{:.2}", f.embree_view_mrays_s)),
        ),
        (
            "Embree's view: packets of 8 (Mrays/s)",
            Box::new(|f| format!("{:.2}", f.embree_view_packet_mrays_s)),
        ),
        (
            "Embree's view: rays that hit",
            Box::new(|f| format!("{:.4}", f.embree_view_hits)),
        ),
        (
            "incoherent closest (Mrays/s)",
            Box::new(|f| format!("{:.2}", f.incoherent_mrays_s)),
        ),
        (
            "incoherent shadow (Mrays/s)",
            Box::new(|f| format!("{:.2}", f.shadow_mrays_s)),
        ),
        (
            "incoherent nodes + prims / ray",
            Box::new(|f| {
                format!(
                    "{:.2} + {:.2}",
                    f.incoherent_nodes_per_ray, f.incoherent_prims_per_ray
                )
            }),
        ),
        (
            "render (Msamples/s)",
            Box::new(|f| format!("{:.3}", f.msamples_s)),
        ),
        (
            "render (Mrays/s)",
            Box::new(|f| format!("{:.2}", f.render_mrays_s)),
        ),
        (
            "rays / sample",
            Box::new(|f| format!("{:.2}", f.rays_per_sample)),
        ),
        (
            "render rays, traversal alone (Mrays/s)",
            Box::new(|f| format!("{:.2}", f.render_traversal_mrays_s)),
        ),
        (
            "traversal-only bound (Msamples/s)",
            Box::new(|f| format!("{:.3}", f.traversal_bound_msamples_s)),
        ),
        (
            "render size",
            Box::new(|f| format!("{}×{}×{}spp", f.render.0, f.render.1, f.render.2)),
        ),
        (
            "peak memory (MiB)",
            Box::new(|f| format!("{:.0}", f.peak_mib)),
        ),
    ];
    let w0 = rows.iter().map(|r| r.0.len()).max().unwrap_or(0);
    let cols: Vec<Vec<String>> = figs
        .iter()
        .map(|f| {
            std::iter::once(f.scene.clone())
                .chain(rows.iter().map(|r| (r.1)(f)))
                .collect()
        })
        .collect();
    let widths: Vec<usize> = cols
        .iter()
        .map(|c| c.iter().map(|x| x.chars().count()).max().unwrap_or(0))
        .collect();
    for i in 0..=rows.len() {
        let head = if i == 0 { "" } else { rows[i - 1].0 };
        let _ = write!(s, "{head:<w0$}");
        for (c, w) in cols.iter().zip(&widths) {
            let _ = write!(s, "  {:>w$}", c[i]);
        }
        s.push('\n');
    }
    s
}

/// How cost grows: render time against pixels, spp and triangles, and
/// BVH build time against triangles. Writes `scaling.csv` and
/// `scaling.png` into `dir` and returns the CSV text.
pub fn scaling(
    dir: &Path,
    base: &Options,
    log: &mut dyn FnMut(&str),
) -> Result<String, BenchError> {
    let mut csv = String::from("sweep,x,render_s,build_s,incoherent_mrays_s\n");
    let mut panels: Vec<crate::converge::plot::Panel> = Vec::new();
    let mut run = |scene: &str, size: (u32, u32), spp: u32| -> Result<Figures, BenchError> {
        let opts = Options {
            scenes: vec![scene.into()],
            size,
            spp,
            rays: base.rays.min(1 << 19),
            ..base.clone()
        };
        measure(scene, &opts, log)
    };
    let mut pixels = Vec::new();
    for (w, h) in [(80, 60), (160, 120), (320, 240), (640, 480)] {
        let f = run("room", (w, h), 8)?;
        let _ = writeln!(
            csv,
            "pixels,{},{:.6},{:.6},{:.4}",
            w * h,
            f.render_s,
            f.build_s,
            f.incoherent_mrays_s
        );
        pixels.push(((w * h) as f64, f.render_s));
    }
    panels.push((
        "pixels (room, 8 spp)".into(),
        "render time (s)".into(),
        vec![("render".into(), pixels)],
    ));
    let mut spps = Vec::new();
    for spp in [4, 16, 64] {
        let f = run("room", (160, 120), spp)?;
        let _ = writeln!(
            csv,
            "spp,{spp},{:.6},{:.6},{:.4}",
            f.render_s, f.build_s, f.incoherent_mrays_s
        );
        spps.push((spp as f64, f.render_s));
    }
    panels.push((
        "samples per pixel (room, 160×120)".into(),
        "render time (s)".into(),
        vec![("render".into(), spps)],
    ));
    let (mut render, mut build) = (Vec::new(), Vec::new());
    for n in [1_000, 10_000, 100_000, 1_000_000] {
        let f = run(&format!("gen:{n}"), (160, 120), 8)?;
        let _ = writeln!(
            csv,
            "triangles,{},{:.6},{:.6},{:.4}",
            f.triangles, f.render_s, f.build_s, f.incoherent_mrays_s
        );
        render.push((f.triangles as f64, f.render_s));
        build.push((f.triangles as f64, f.build_s));
    }
    panels.push((
        "triangles (generated mesh, 160×120, 8 spp)".into(),
        "time (s)".into(),
        vec![("render".into(), render), ("BVH build".into(), build)],
    ));
    std::fs::create_dir_all(dir).map_err(io_at(dir))?;
    let csv_path = dir.join("scaling.csv");
    crate::files::atomic_write(&csv_path, |tmp| {
        std::fs::write(tmp, &csv).map_err(|e| e.to_string())
    })?;
    crate::converge::plot::panels(&dir.join("scaling.png"), "snell bench --scaling", &panels)?;
    Ok(csv)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn generated_meshes_have_the_asked_size() {
        for n in [1000, 20_000] {
            let obj = bumpy_sphere_obj(n);
            let faces = obj.lines().filter(|l| l.starts_with("f ")).count();
            assert!((faces as f64 / n as f64 - 1.0).abs() < 0.1, "{n}: {faces}");
        }
    }
}

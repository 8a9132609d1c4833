//! Render throughput on the default scene: camera samples per second for one
//! pass (the path integrator and the diffuse BRDF, through the host's
//! diffuse kernel and through the plugin ABI).
//! Run with `cargo bench --bench render`; rays/s are printed alongside.

use criterion::{Criterion, Throughput, criterion_group, criterion_main};
use snell::pipeline::Pipeline;
use snell::pipeline::run::{self, Prepared, Quiet, RunOptions};
use snell::render::film::Film;
use snell::render::{self, Control, Job};
use std::path::Path;

/// The default pipeline at 160 × 120 with `extra` overrides, prepared.
fn prepared(extra: &[String]) -> (Pipeline, Prepared) {
    let file = Path::new(env!("CARGO_MANIFEST_DIR")).join("pipelines/cornell.toml");
    let mut sets = vec![
        "render.width=160".to_string(),
        "render.height=120".to_string(),
    ];
    sets.extend_from_slice(extra);
    let p = Pipeline::load(&file, &sets).expect("pipeline");
    let prep = run::prepare(&p, &RunOptions::default(), &mut Quiet).expect("prepare");
    (p, prep)
}

/// One pass of `prep`.
fn job<'a>(p: &Pipeline, prep: &'a Prepared) -> Job<'a> {
    Job {
        seed: 1,
        passes: 1,
        ..prep.job(p)
    }
}

fn cornell(c: &mut Criterion) {
    let (p, prep) = prepared(&[]);
    let job = job(&p, &prep);
    let mut group = c.benchmark_group("cornell");
    group.throughput(Throughput::Elements((prep.width * prep.height) as u64));
    group.sample_size(20);
    let mut rays = (0u64, 0u64);
    group.bench_function("pass_160x120", |b| {
        b.iter(|| {
            let mut film = Film::new(prep.width, prep.height);
            render::render(&job, &mut film, 0, &mut |s, _| {
                rays.0 += s.rays;
                rays.1 += s.samples;
                Control::Continue
            })
            .expect("render")
        })
    });
    // The same pass through the plugins (`render.kernel = "plugins"`).
    let (p, plugins) = prepared(&["render.kernel=\"plugins\"".to_string()]);
    let job = self::job(&p, &plugins);
    group.bench_function("pass_160x120_plugins", |b| {
        b.iter(|| {
            let mut film = Film::new(plugins.width, plugins.height);
            render::render(&job, &mut film, 0, &mut |_, _| Control::Continue).expect("render")
        })
    });
    group.finish();
    eprintln!(
        "rays per camera sample: {:.2}",
        rays.0 as f64 / rays.1.max(1) as f64
    );
}

/// Model only what a scene needs: the diffuse room through the full seed
/// material (`ggx`, whose glossy and transmission lobes the room's Ks = Kt
/// = 0 switch off) must cost what the plain `diffuse` plugin costs (both
/// through the plugins: the path kernel would shade `diffuse` itself).
fn diffuse_scene_with_transmission_plugins(c: &mut Criterion) {
    let mut group = c.benchmark_group("diffuse_room_by_brdf");
    group.sample_size(20);
    for brdf in ["diffuse", "ggx"] {
        let (p, prep) = prepared(&[
            format!("materials.brdf=\"{brdf}\""),
            "render.kernel=\"plugins\"".into(),
        ]);
        let job = job(&p, &prep);
        group.throughput(Throughput::Elements((prep.width * prep.height) as u64));
        group.bench_function(brdf, |b| {
            b.iter(|| {
                let mut film = Film::new(prep.width, prep.height);
                render::render(&job, &mut film, 0, &mut |_, _| Control::Continue).expect("render")
            })
        });
    }
    group.finish();
}

/// One integrator call per camera sample against one per 16 (ABI v1.6
/// `li_n`; the `path` integrator's is still the default, `li` lane by lane):
/// what the crossing costs a pass (through the plugins, which the lanes
/// are for).
fn samples_per_integrator_call(c: &mut Criterion) {
    let (p, prep) = prepared(&["render.kernel=\"plugins\"".to_string()]);
    let mut group = c.benchmark_group("cornell_lanes");
    group.throughput(Throughput::Elements((prep.width * prep.height) as u64));
    group.sample_size(20);
    for lanes in [1, 16] {
        let job = Job {
            lanes,
            ..job(&p, &prep)
        };
        group.bench_function(format!("lanes_{lanes}"), |b| {
            b.iter(|| {
                let mut film = Film::new(prep.width, prep.height);
                render::render(&job, &mut film, 0, &mut |_, _| Control::Continue).expect("render")
            })
        });
    }
    group.finish();
}

criterion_group!(
    benches,
    cornell,
    diffuse_scene_with_transmission_plugins,
    samples_per_integrator_call
);
criterion_main!(benches);

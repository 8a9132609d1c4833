//! Kernel benchmarks: ray–primitive intersection, BVH build and traversal
//! (closest and shadow, incoherent rays), and film accumulation.
//! Run with `cargo bench --bench kernels`; BRDF calls through the dylib
//! boundary are in `--bench plugin_boundary`.

use criterion::{BatchSize, Criterion, Throughput, criterion_group, criterion_main};
use glam::Vec3;
use rayon::prelude::*;
use snell::accel::{Accel, Quality, Simd};
use snell::geometry::{Cylinder, Prim, RayPre, sphere};
use snell::render::film::Film;
use snell::scene::{Geometry, Scene};
use snell_plugin::{Rgb, Sampler};
use std::hint::black_box;

const N: usize = 4096;

/// Rays from points in the unit cube towards random directions.
fn rays(seed: u64, spread: f32) -> Vec<RayPre> {
    let mut s = Sampler::for_pixel(seed, 0, 0);
    (0..N)
        .map(|_| {
            let o = (Vec3::new(s.next_f32(), s.next_f32(), s.next_f32()) - 0.5) * spread;
            let d = sphere::uniform_direction(s.next_f32(), s.next_f32());
            RayPre::new(o, d)
        })
        .collect()
}

fn primitives(c: &mut Criterion) {
    let cyl = vec![Cylinder::new(
        Vec3::new(0.0, -0.5, 0.0),
        Vec3::new(0.0, 1.0, 0.0),
        0.4,
    )];
    let shapes = [
        (
            "triangle",
            Prim::Triangle([
                Vec3::new(-0.5, -0.5, 0.0),
                Vec3::new(0.5, -0.5, 0.0),
                Vec3::new(0.0, 0.5, 0.0),
            ]),
        ),
        (
            "sphere",
            Prim::Sphere {
                center: Vec3::ZERO,
                radius: 0.4,
            },
        ),
        (
            "box",
            Prim::Cuboid {
                min: Vec3::splat(-0.3),
                max: Vec3::splat(0.3),
            },
        ),
        ("cylinder", Prim::Cylinder(0)),
    ];
    let rays = rays(1, 3.0);
    let mut g = c.benchmark_group("intersect");
    g.throughput(Throughput::Elements(N as u64));
    for (name, prim) in shapes {
        g.bench_function(name, |b| {
            b.iter(|| {
                rays.iter()
                    .filter(|r| black_box(prim).intersect(r, f32::INFINITY, &cyl).is_some())
                    .count()
            })
        });
    }
    g.finish();
}

/// The bench's generated mesh (about `n` triangles) as primitives.
fn mesh(n: usize) -> Vec<Prim> {
    let dir = std::env::temp_dir().join(format!("snell-kernels-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let path = dir.join("mesh.obj");
    std::fs::write(&path, snell::bench::bumpy_sphere_obj(n)).unwrap();
    let scene = Scene::load(&path).unwrap();
    let _ = std::fs::remove_dir_all(&dir);
    scene
        .shapes
        .iter()
        .filter_map(|s| match s.geometry {
            Geometry::Triangle { p, .. } => Some(Prim::Triangle(p)),
            _ => None,
        })
        .collect()
}

fn bvh(c: &mut Criterion) {
    let prims = mesh(100_000);
    let mut g = c.benchmark_group("bvh_100k");
    g.sample_size(10);
    g.throughput(Throughput::Elements(prims.len() as u64));
    for q in [Quality::Fast, Quality::Medium, Quality::High] {
        g.bench_function(format!("build_{q:?}").to_lowercase(), |b| {
            b.iter_batched(
                || prims.clone(),
                |p| Accel::build(p, vec![], q),
                BatchSize::LargeInput,
            )
        });
    }
    let built = Accel::build(prims, vec![], Quality::High);
    // From inside the bumpy sphere every ray hits: incoherent closest hits.
    let rays = rays(2, 1.0);
    g.throughput(Throughput::Elements(N as u64));
    g.sample_size(30);
    // The node test the CPU runs best, then obvhs's portable one.
    let best = built.simd();
    let tests = if best == Simd::Baseline {
        vec![best]
    } else {
        vec![best, Simd::Baseline]
    };
    let mut accel = built;
    for simd in tests {
        accel = accel.with_simd(simd);
        let name = |what: &str| format!("{what}_incoherent_{}", simd.name());
        g.bench_function(name("closest"), |b| {
            b.iter(|| {
                rays.iter()
                    .filter(|r| accel.closest(r, f32::INFINITY).is_some())
                    .count()
            })
        });
        g.bench_function(name("shadow"), |b| {
            b.iter(|| {
                rays.iter()
                    .filter(|r| accel.occluded(r, f32::INFINITY))
                    .count()
            })
        });
    }
    g.finish();
}

fn film(c: &mut Criterion) {
    let (w, h) = (320u32, 240u32);
    let samples: Vec<Rgb> = (0..w * h).map(|i| Rgb::splat(i as f32 * 1e-5)).collect();
    let mut film = Film::new(w, h);
    let mut g = c.benchmark_group("film");
    g.throughput(Throughput::Elements((w * h) as u64));
    g.bench_function("accumulate_320x240", |b| {
        b.iter(|| {
            for (p, l) in film.pixels.iter_mut().zip(&samples) {
                p.add(*l);
            }
        })
    });
    // A pass's accumulation as the render did it before the firefly
    // census (parallel, NaN/Inf skipped), against `Film::add_pass`, which
    // also takes the census: the difference is the census's cost per pass.
    g.bench_function("pass_without_census_320x240", |b| {
        b.iter(|| {
            film.pixels
                .par_iter_mut()
                .zip(samples.par_iter())
                .for_each(|(p, l)| {
                    if l.is_finite() {
                        p.add(*l);
                    }
                })
        })
    });
    let mut totals = film.totals();
    let mut pass = 0;
    g.bench_function("pass_with_census_320x240", |b| {
        b.iter(|| {
            pass += 1;
            film.add_pass(&samples, pass, &mut totals)
        })
    });
    g.finish();
}

/// The next light-sample and BRDF-sample requests of eight Sobol samples
/// (distinct pixels, one pass), one sample at a time and eight at once
/// (`next_u3_lanes` and `next_u3_and_1d_lanes`, as the diffuse kernel
/// draws them); every number drawn is kept, so none can be optimised away.
fn sampler(c: &mut Criterion) {
    use snell_plugin::sampler::{REQUEST_LANES as LANES, next_u3_and_1d_lanes, next_u3_lanes};
    use snell_plugin::{Sampler, SamplerKind};
    use std::hint::black_box;
    let fresh = || -> [Sampler; LANES] {
        std::array::from_fn(|k| Sampler::new(SamplerKind::Sobol, 1, 1000 + k as u64 * 7, 37))
    };
    let mut g = c.benchmark_group("sampler");
    g.throughput(Throughput::Elements(2 * LANES as u64));
    g.bench_function("two_requests_of_8_samples_one_by_one", |b| {
        b.iter_batched_ref(
            fresh,
            |s| {
                for s in s.iter_mut() {
                    black_box(s.next_u3());
                    black_box(s.next_u3_and_1d());
                }
            },
            BatchSize::SmallInput,
        )
    });
    g.bench_function("two_requests_of_8_samples_in_lanes", |b| {
        b.iter_batched_ref(
            fresh,
            |s| {
                black_box(next_u3_lanes(s.each_mut().map(Some)));
                black_box(next_u3_and_1d_lanes(s.each_mut().map(Some)));
            },
            BatchSize::SmallInput,
        )
    });
    g.finish();
}

criterion_group!(benches, primitives, bvh, film, sampler);
criterion_main!(benches);

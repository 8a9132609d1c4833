//! The cost of the plugin boundary: the `ggx` BRDF's eval and sample called
//! through its dylib's C table versus the same model code called directly;
//! and the batch entries (ABI v1.6), the plugin's own and the host's
//! adapter for older plugins, against one scalar call per lane; and the
//! host's queries (ABI v1.7): 1024 camera rays of the default scene traced
//! and shadow-tested one call per ray against one call per 16.
//! Run with `cargo bench --bench plugin_boundary`.

use criterion::{Criterion, criterion_group, criterion_main};
use snell::plugin::{self, Kind, OwnedParams};
use snell_microfacet::{Ggx, Microfacet, Sampling};
use snell_plugin::abi::{
    ALL_LANES, BrdfLanes, BrdfSampleLanes, F32Lanes, LANES, MaterialParams, RgbLanes, U3, U3Lanes,
    V3Lanes,
};
use snell_plugin::brdf::{self, BrdfBatchHandle, BrdfHandle};
use snell_plugin::{Params, Rgb, Sampler, V3};
use std::hint::black_box;

fn boundary(c: &mut Criterion) {
    let m = MaterialParams {
        kd: Rgb::splat(0.2),
        ks: Rgb::splat(0.3),
        alpha: 50.0,
        kt: Rgb::splat(0.5),
        ior: 1.5,
        attenuation: Rgb::splat(0.5),
    };
    let p = plugin::find("ggx", Kind::Brdf, &plugin::search_dirs(&[]), false).expect("ggx plugin");
    let inst = p.create_brdf(&m, &OwnedParams::empty()).expect("create");
    let h = BrdfHandle {
        table: inst.table,
        inst: inst.inst,
    };
    // What the ggx plugin's `create` builds, without the dylib around it.
    let direct = Microfacet::create(&m, &mut Params::none(), Sampling::Vndf, |a, _| Ggx { a })
        .expect("the ggx model");
    let mut rng = Sampler::for_pixel(1, 2, 3);
    let dirs: Vec<(V3, V3, U3)> = (0..1024)
        .map(|_| {
            let a = snell_plugin::sampling::cosine_hemisphere(rng.next_f32(), rng.next_f32());
            let b = snell_plugin::sampling::cosine_hemisphere(rng.next_f32(), rng.next_f32());
            (
                a,
                V3::new(b.x, b.y, if rng.next_f32() < 0.5 { -b.z } else { b.z }),
                rng.next_u3(),
            )
        })
        .collect();
    let mut g = c.benchmark_group("ggx_1024_calls");
    g.bench_function("eval_dylib", |bn| {
        bn.iter(|| {
            dirs.iter()
                .map(|(wo, wi, _)| h.eval(*wo, *wi).unwrap().r)
                .sum::<f32>()
        })
    });
    g.bench_function("eval_direct", |bn| {
        bn.iter(|| {
            dirs.iter()
                .map(|(wo, wi, _)| black_box(&direct).eval(*wo, *wi).r)
                .sum::<f32>()
        })
    });
    g.bench_function("sample_dylib", |bn| {
        bn.iter(|| {
            dirs.iter()
                .filter_map(|(wo, _, u)| h.sample(*wo, *u).unwrap())
                .map(|s| s.pdf)
                .sum::<f32>()
        })
    });
    g.bench_function("sample_direct", |bn| {
        bn.iter(|| {
            dirs.iter()
                .filter_map(|(wo, _, u)| black_box(&direct).sample(*wo, [u.u1, u.u2, u.u3]))
                .map(|s| s.pdf)
                .sum::<f32>()
        })
    });
    g.finish();
}

/// 1024 lanes of `wo`, `wi` and uniforms, as 64 batches of [`LANES`].
fn lanes() -> Vec<(V3Lanes, V3Lanes, U3Lanes)> {
    let mut rng = Sampler::for_pixel(4, 5, 6);
    (0..1024 / LANES)
        .map(|_| {
            let (mut wo, mut wi, mut u) =
                (V3Lanes::default(), V3Lanes::default(), U3Lanes::default());
            for i in 0..LANES {
                let a = snell_plugin::sampling::cosine_hemisphere(rng.next_f32(), rng.next_f32());
                let b = snell_plugin::sampling::cosine_hemisphere(rng.next_f32(), rng.next_f32());
                wo.set(i, a);
                wi.set(
                    i,
                    V3::new(b.x, b.y, if rng.next_f32() < 0.5 { -b.z } else { b.z }),
                );
                u.set(i, rng.next_u3());
            }
            (wo, wi, u)
        })
        .collect()
}

/// Batch calls against scalar ones, 1024 lanes each, for `diffuse` (whose
/// `eval_n` and `pdf_n` are its own vector loops) and `ggx` (the trait's
/// default batch entries, lane by lane inside the plugin).
fn batch(c: &mut Criterion) {
    let m = MaterialParams {
        kd: Rgb::splat(0.5),
        ks: Rgb::splat(0.3),
        alpha: 50.0,
        kt: Rgb::splat(0.0),
        ior: 1.5,
        attenuation: Rgb::splat(1.0),
    };
    let batches = lanes();
    for name in ["diffuse", "ggx"] {
        let p = plugin::find(name, Kind::Brdf, &plugin::search_dirs(&[]), false).expect("plugin");
        let inst = p.create_brdf(&m, &OwnedParams::empty()).expect("create");
        let h = BrdfHandle {
            table: inst.table,
            inst: inst.inst,
        };
        let own = p.brdf_batch();
        let adapter = BrdfBatchHandle {
            batch: &brdf::ADAPTER,
            ..own
        };
        let l = BrdfLanes {
            active: ALL_LANES,
            inst: [inst.inst as *const _; LANES],
        };
        let mut g = c.benchmark_group(format!("{name}_1024_lanes"));
        g.bench_function("eval_pdf_scalar", |bn| {
            bn.iter(|| {
                let mut sum = 0.0f32;
                for (wo, wi, _) in &batches {
                    for i in 0..LANES {
                        sum += h.eval(wo.get(i), wi.get(i)).unwrap().r
                            + h.pdf(wo.get(i), wi.get(i)).unwrap();
                    }
                }
                sum
            })
        });
        for (label, b) in [("own", own), ("adapter", adapter)] {
            g.bench_function(format!("eval_pdf_batch_{label}"), |bn| {
                let (mut f, mut pdf) = (RgbLanes::default(), F32Lanes::default());
                bn.iter(|| {
                    let mut sum = 0.0f32;
                    for (wo, wi, _) in &batches {
                        // SAFETY: every lane holds `inst`, a live instance of the plugin.
                        unsafe {
                            b.eval_n(&l, wo, wi, &mut f).unwrap();
                            b.pdf_n(&l, wo, wi, &mut pdf).unwrap();
                        }
                        sum += f.r.0.iter().sum::<f32>() + pdf.0.iter().sum::<f32>();
                    }
                    sum
                })
            });
        }
        g.bench_function("sample_scalar", |bn| {
            bn.iter(|| {
                let mut sum = 0.0f32;
                for (wo, _, u) in &batches {
                    for i in 0..LANES {
                        let [u1, u2, u3] = u.get(i);
                        if let Some(s) = h.sample(wo.get(i), U3 { u1, u2, u3 }).unwrap() {
                            sum += s.pdf;
                        }
                    }
                }
                sum
            })
        });
        for (label, b) in [("own", own), ("adapter", adapter)] {
            g.bench_function(format!("sample_batch_{label}"), |bn| {
                let mut s = BrdfSampleLanes::default();
                bn.iter(|| {
                    let mut sum = 0.0f32;
                    for (wo, _, u) in &batches {
                        // SAFETY: as above.
                        unsafe { b.sample_n(&l, wo, u, &mut s).unwrap() };
                        sum += black_box(&s).pdf.0[0];
                    }
                    sum
                })
            });
        }
        g.finish();
    }
}

/// The host's closest-hit and any-hit queries through the callback table,
/// one call per ray (`trace`, `occluded`) against one per [`LANES`] rays
/// (`trace_n`, which traces rays from one point in packets, and
/// `occluded_n`), on 1024 camera rays of `pipelines/cornell.toml`: rows
/// of 32 pixels, as a band hands an integrator's `li_n` its lanes.
fn host_queries(c: &mut Criterion) {
    use snell::pipeline::Pipeline;
    use snell::pipeline::run::{self, Quiet, RunOptions};
    use snell_plugin::abi::HitC;
    let file = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("pipelines/cornell.toml");
    let sets = [
        "render.width=320".to_string(),
        "render.height=240".to_string(),
    ];
    let pl = Pipeline::load(&file, &sets).expect("pipeline");
    let prep = run::prepare(&pl, &RunOptions::default(), &mut Quiet).expect("prepare");
    let api = snell::render::host::host_api(&prep.world);
    let rays: Vec<snell_plugin::Ray> = (0..1024)
        .map(|i| {
            let (x, y) = (144 + i % 32, 88 + i / 32 * 2);
            prep.camera.ray(x as f32 + 0.5, y as f32 + 0.5)
        })
        .collect();
    let mut hits = vec![std::mem::MaybeUninit::<HitC>::uninit(); LANES];
    let mut g = c.benchmark_group("host_1024_camera_rays");
    g.bench_function("trace_one_call_per_ray", |bn| {
        bn.iter(|| {
            rays.iter()
                .map(|r| (api.trace)(api.ctx, r, hits[0].as_mut_ptr()))
                .sum::<u32>()
        })
    });
    g.bench_function("trace_n_one_call_per_16", |bn| {
        bn.iter(|| {
            rays.chunks(LANES)
                .map(|r| {
                    let out = hits.as_mut_ptr() as *mut HitC;
                    (api.trace_n)(api.ctx, r.len() as u32, r.as_ptr(), out).count_ones()
                })
                .sum::<u32>()
        })
    });
    g.bench_function("occluded_one_call_per_ray", |bn| {
        bn.iter(|| {
            rays.iter()
                .map(|r| (api.occluded)(api.ctx, r.o, r.d, 2.0))
                .sum::<u32>()
        })
    });
    let short: Vec<_> = rays
        .iter()
        .map(|r| snell_plugin::Ray { tmax: 2.0, ..*r })
        .collect();
    g.bench_function("occluded_n_one_call_per_16", |bn| {
        bn.iter(|| {
            short
                .chunks(LANES)
                .map(|r| (api.occluded_n)(api.ctx, r.len() as u32, r.as_ptr()).count_ones())
                .sum::<u32>()
        })
    });
    g.finish();
}

criterion_group!(benches, boundary, batch, host_queries);
criterion_main!(benches);

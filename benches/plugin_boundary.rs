//! The cost of the plugin boundary: the `ggx` BRDF's eval and sample called
//! through its dylib's C table versus the same model code called directly.
//! Run with `cargo bench --bench plugin_boundary`.

use criterion::{Criterion, criterion_group, criterion_main};
use snell::plugin::{self, Kind, OwnedParams};
use snell_microfacet::{Ggx, Microfacet, Sampling};
use snell_plugin::abi::{MaterialParams, U3};
use snell_plugin::brdf::BrdfHandle;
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

criterion_group!(benches, boundary);
criterion_main!(benches);

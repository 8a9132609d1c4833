//! The stability sweep: every shipped BRDF plugin, both Fresnel modes, a
//! grid of Kd, Ks, Kt (glTF's base colours with its 4% specular among them),
//! roughness from 0 to 1 and ior 1, 1.5 and 2.4, each on a unit sphere inside
//! a closed emitting sphere of radiance Le = 1. No sample may be NaN or
//! infinite, and none may exceed the bound derived below from the material's
//! own largest sample weight.
//!
//! The bound. Let W be the material's largest sample weight `f |cos| / pdf`
//! in flux form (transmitted weights times `(η_i/η_o)²`), as probed by
//! `conformance::weight_profile`. A path's flux throughput after its first
//! vertex is b_1 ≤ W, and after the k-th, b_k ≤ W max(R b_(k−1), 1):
//! throughput Russian roulette (from the second vertex on) divides by 0.95,
//! R = 1/0.95, or, where it continues with probability
//! `rr_scale` · max(β) η² < 0.95 (`rr_scale` ≥ 1: the default 2 here), by
//! that, which leaves at most the vertex's own weight. At each vertex the power
//! heuristic weighs the light sample by p_l² / (p_l² + p_b²), so its term
//! `f cos Le w / p_l = Le (f cos / p_b) p_l p_b / (p_l² + p_b²)` is at most
//! b_k W Le / 2; the emission the BRDF sample then finds is at most
//! b_(k+1) Le. The sphere is convex, so an opaque material's path has one
//! vertex and S ≤ (3/2) W Le; a transmissive one's has at most V = 5 (the
//! sweep sets `max_depth = 6` segments), and
//! S ≤ Le Σ_(k<V) (b_k W / 2 + b_(k+1)), with b_0 = 1; and S = Le where the
//! camera sees the emitter.
//! Because the bound follows W, W itself is held to the material's largest
//! albedo A: W ≤ 1e4 A. A lobe picked with a rounding residue as its
//! probability (5.2e-8 for Kd 0.3, Ks 0.04, Kt 0 before exact lobe
//! probabilities) has W ≈ 1.8e7 at A ≈ 0.7, and fails there.

mod common;
use common::*;
use snell_plugin::{MaterialParams, Rgb};

/// Segments a path may have in the sweep (bounds the vertices in the sum).
const MAX_DEPTH: u32 = 6;

/// The largest weight a sample may have against the material's largest
/// albedo. Shipped materials reach ~210 (Beckmann's seed sampling of rough
/// glass near grazing); a lobe whose probability is a rounding residue gives
/// ~1e7, and the bound on samples would follow it there.
const HEFT: f64 = 1e4;

/// (Kd, Ks, Kt): the seed's materials and glTF-derived triples
/// (Kd = b (1 − m)(1 − t), Ks = mix(0.04, b, m), Kt = b t (1 − m)).
const TRIPLES: &[(f32, f32, f32)] = &[
    (0.8, 0.0, 0.0),
    (0.3, 0.04, 0.0),
    (0.5, 0.04, 0.0),
    (0.7, 0.04, 0.0),
    (0.8, 0.04, 0.0),
    (1.0, 0.04, 0.0),
    (0.4, 0.3, 0.0),
    (0.0, 1.0, 0.0),
    (0.0, 0.9, 0.0),
    (0.0, 0.04, 0.96),
    (0.0, 0.0, 1.0),
    (0.0, 0.04, 1.0),
    (0.175, 0.37, 0.175),
    (0.3, 0.04, 0.5),
];
const ROUGHNESS: &[f64] = &[0.0, 0.02, 0.1, 0.3, 0.6, 1.0];
const IOR: &[f32] = &[1.0, 1.5, 2.4];

fn sweep(brdf: &str, fresnels: &[&str], roughnesses: &[f64]) {
    let dir = tempdir();
    let mut worst = (0.0f64, String::new());
    let mut heaviest = (0.0f64, String::new());
    let mut runs = 0;
    for &(kd, ks, kt) in TRIPLES {
        for &ior in IOR {
            for &fresnel in fresnels {
                for &roughness in roughnesses {
                    let mut options = toml::Table::new();
                    if !fresnel.is_empty() {
                        options.insert("fresnel".into(), fresnel.into());
                        options.insert("roughness".into(), roughness.into());
                    }
                    let m = MaterialParams {
                        kd: Rgb::splat(kd),
                        ks: Rgb::splat(ks),
                        alpha: 0.0,
                        kt: Rgb::splat(kt),
                        ior,
                        attenuation: Rgb::WHITE,
                    };
                    let what = format!(
                        "{brdf} fresnel {fresnel:?} roughness {roughness} kd {kd} ks {ks} kt {kt} ior {ior}"
                    );
                    let profile = brdf_profile(brdf, &m, &options);
                    let scene = format!(
                        "screen 8 8\ncamera 0 0 3 0.4\nlight 1 1 1\nsphere 0 0 0 10\nbrdf {kd} {kd} {kd} {ks} {ks} {ks} 0 {kt} {kt} {kt} {ior}\nsphere 0 0 0 1\n"
                    );
                    write(dir.path(), "s.scn", &scene);
                    let mut b = Builder::new("s.scn")
                        .set("render.passes", 8u32)
                        .set("render.seed", 5u32)
                        .set("render.params.max_depth", MAX_DEPTH)
                        .set("materials.brdf", brdf)
                        .export("image.exr");
                    for (k, v) in &options {
                        b = b.set(&format!("materials.params.{k}"), v.clone());
                    }
                    let p = b.write(dir.path().join("p.toml")).unwrap();
                    let (_, dropped, census) = render_census(&p, &[]);
                    let heft =
                        profile.largest_weight as f64 / (profile.largest_albedo as f64).max(1e-3);
                    assert!(
                        heft <= HEFT,
                        "{what}: a sample weighs {} against the largest albedo {}",
                        profile.largest_weight,
                        profile.largest_albedo
                    );
                    if heft > heaviest.0 {
                        heaviest = (heft, what.clone());
                    }
                    let vertices = if kt > 0.0 { MAX_DEPTH - 1 } else { 1 };
                    let sum = sample_bound(profile.largest_weight as f64, vertices);
                    // A camera ray that misses the sphere sees Le itself.
                    let bound = sum.max(1.0);
                    assert_eq!(dropped, 0, "{what}: NaN/Inf samples");
                    assert!(
                        (census.largest as f64) <= bound,
                        "{what}: largest sample {} at {:?} above the bound {bound} (largest weight {})",
                        census.largest,
                        census.at,
                        profile.largest_weight
                    );
                    let r = census.largest as f64 / sum;
                    if census.largest > 1.0 && r > worst.0 {
                        worst = (r, what);
                    }
                    runs += 1;
                }
            }
        }
    }
    eprintln!(
        "{brdf}: {runs} materials; closest to its bound: {:.3} of it, {}; largest weight / albedo {:.3e}, {}",
        worst.0, worst.1, heaviest.0, heaviest.1
    );
}

#[test]
fn diffuse_samples_stay_within_their_bound() {
    sweep("diffuse", &[""], &[0.0]);
}

#[test]
fn ggx_samples_stay_within_their_bound() {
    sweep("ggx", &["schlick", "dielectric"], ROUGHNESS);
}

#[test]
fn phong_samples_stay_within_their_bound() {
    sweep("phong", &["schlick", "dielectric"], ROUGHNESS);
}

#[test]
fn beckmann_samples_stay_within_their_bound() {
    sweep("beckmann", &["schlick", "dielectric"], ROUGHNESS);
}

//! The numerical-stability suite: the scenes of `scenes/hard/`, rendered
//! small, held against closed forms (within 4 standard errors estimated from
//! the render itself, or exactly where the estimator has no variance), and
//! every NaN/Inf sample counted and required to be zero.

mod common;
use common::*;
use snell::render::film::{Census, Film};
use std::path::{Path, PathBuf};

/// A finished render: the film, the samples dropped as NaN/Inf and the firefly census.
struct Rendered {
    film: Film,
    dropped: u64,
    census: Census,
}

impl Rendered {
    /// Mean and standard error of channel `c` over a pixel rectangle.
    fn region(&self, x0: u32, y0: u32, x1: u32, y1: u32, c: usize) -> (f64, f64) {
        self.film.region_mean(x0, y0, x1, y1, c)
    }
    /// The same over the whole image.
    fn all(&self, c: usize) -> (f64, f64) {
        self.region(0, 0, self.film.width, self.film.height, c)
    }
    /// Pixels that received any light at all.
    fn lit_pixels(&self) -> usize {
        self.film
            .pixels
            .iter()
            .filter(|p| p.mean().iter().any(|&v| v != 0.0))
            .count()
    }
    /// Sum of the per-pixel sample variances of channel `c`.
    fn total_variance(&self, c: usize) -> f64 {
        self.film.pixels.iter().map(|p| p.variance()[c]).sum()
    }
}

/// `scenes/hard/NAME`.
fn hard(name: &str) -> PathBuf {
    root().join("scenes/hard").join(name)
}

/// Writes a variant of `scenes/hard/NAME` with text replaced, next to copies
/// of the meshes it names, and returns its path.
fn variant(dir: &Path, name: &str, edits: &[(&str, &str)]) -> PathBuf {
    let mut text = std::fs::read_to_string(hard(name)).unwrap();
    for (a, b) in edits {
        assert!(text.contains(a), "{name} has no `{a}`");
        text = text.replace(a, b);
    }
    for mesh in ["cube.obj", "coarse-sphere.obj"] {
        std::fs::copy(hard(mesh), dir.join(mesh)).unwrap();
    }
    write(dir, name, &text)
}

/// Renders `scene` with `integrator` and `brdf` for `passes` passes at the
/// scene's own size, `sets` applied over the pipeline.
fn render_scene(
    scene: &Path,
    integrator: &str,
    brdf: &str,
    passes: u32,
    sets: &[&str],
) -> Rendered {
    let dir = tempdir();
    let p = Builder::new(scene)
        .set("render.integrator", integrator)
        .set("render.passes", passes)
        .set("render.seed", 3u32)
        .set("materials.brdf", brdf)
        .export("image.exr")
        .write(dir.path().join("p.toml"))
        .unwrap();
    let (film, dropped, census) = render_census(&p, sets);
    Rendered {
        film,
        dropped,
        census,
    }
}

/// Asserts `mean ± se` is within 4 standard errors of `want` (and the error
/// bar itself is tight enough to mean something).
#[track_caller]
fn assert_near(what: &str, (mean, se): (f64, f64), want: f64) {
    assert!(
        (mean - want).abs() <= 4.0 * se + 1e-6 * want.abs() && se <= 0.02 * want.abs().max(1e-3),
        "{what}: {mean} ± {se}, expected {want}"
    );
}

/// Asserts two estimates agree within 4 combined standard errors.
#[track_caller]
fn assert_agree(what: &str, (a, sa): (f64, f64), (b, sb): (f64, f64)) {
    let z = (a - b).abs() / (sa * sa + sb * sb).sqrt().max(1e-12);
    assert!(z < 4.0, "{what}: {a} ± {sa} vs {b} ± {sb} (z = {z:.2})");
}

/// The glTF furnace has no image size of its own.
const SMALL: [&str; 2] = ["render.width=16", "render.height=16"];

#[test]
fn closed_furnace_sums_the_neumann_series() {
    // Every wall emits Le = 1 and reflects with albedo 0.5. With D bounces
    // L = Le (1 − ρ^(D+1)) / (1 − ρ); unbounded, Le / (1 − ρ) = 2.
    let scene = hard("furnace.gltf");
    let rho: f64 = 0.5;
    let series = |d: i32| (1.0 - rho.powi(d + 1)) / (1.0 - rho);
    // BRDF sampling with a fixed depth and no Russian roulette has no
    // variance at all: every path sees Le at every vertex.
    for d in [0, 1, 3] {
        let depth = format!("render.params.max_depth={}", d + 1);
        let r = render_scene(
            &scene,
            "bsdf",
            "diffuse",
            4,
            &[&depth, "render.params.rr=1", SMALL[0], SMALL[1]],
        );
        let (mean, _) = r.all(1);
        assert!(
            (mean - series(d)).abs() < 1e-5 && r.total_variance(1) < 1e-8,
            "bsdf, {d} bounces: {mean}, expected {}",
            series(d)
        );
        assert_eq!(r.dropped, 0);
    }
    for (integrator, sets, want) in [
        (
            "path",
            vec!["render.params.max_depth=4", "render.params.rr=1"],
            series(3),
        ),
        ("path", vec!["render.params.mis=\"half\""], series(1000)),
        ("path", vec![], series(1000)),
        ("path", vec!["render.params.rr=0.8"], series(1000)),
        ("bsdf", vec![], series(1000)),
        ("direct", vec![], series(1)),
    ] {
        let sets: Vec<&str> = sets.into_iter().chain(SMALL).collect();
        let r = render_scene(&scene, integrator, "diffuse", 32, &sets);
        assert_near(&format!("{integrator} {sets:?}"), r.all(1), want);
        assert_eq!(r.dropped, 0);
    }
}

#[test]
fn plane_inside_an_emitting_sphere_is_rho_le() {
    // Light sampling from inside a sphere light (area sampling, half the
    // points occluded by the plane) against BRDF sampling.
    let scene = hard("emitter-sphere-plane.scn");
    for integrator in ["path", "bsdf", "direct"] {
        let r = render_scene(&scene, integrator, "diffuse", 64, &[]);
        assert_near(integrator, r.all(1), 0.5);
        assert_eq!(r.dropped, 0);
    }
}

#[test]
fn tiny_sphere_lights_keep_their_irradiance() {
    // L = ρ Le r²/D² with Le = (D/r)², for r/D from 1e-1 down to 1e-4.
    let dir = tempdir();
    for k in 1..=4 {
        let r = 10f64.powi(-k);
        let le = format!("light {0:e} {0:e} {0:e}", 1.0 / (r * r));
        let sphere = format!("sphere 0 1 0 {r:e}");
        let scene = variant(
            dir.path(),
            "tiny-light.scn",
            &[("light 1e8 1e8 1e8", &le), ("sphere 0 1 0 1e-4", &sphere)],
        );
        let out = render_scene(&scene, "path", "diffuse", 32, &[]);
        assert_near(&format!("r/D = {r:e}"), out.all(1), 0.5);
        assert_eq!(out.dropped, 0);
    }
}

/// A floor under a sphere light subtending 60° (L = ρ Le r²/D² = 0.5 · 8 ·
/// 0.25 = 1 straight below it) is unbiased with either sampler — it caught
/// cone samples near the silhouette being taken for hidden (−0.3%) — and
/// Owen-scrambled Sobol points leave far less error per pixel at 64 passes
/// than independent numbers do on this smooth integrand.
#[test]
fn a_wide_sphere_light_is_unbiased_and_sobol_beats_independent_numbers() {
    let dir = tempdir();
    let scene = variant(
        dir.path(),
        "tiny-light.scn",
        &[
            ("camera 0 0.5 0", "camera 0 0.25 0"),
            ("light 1e8 1e8 1e8", "light 8 8 8"),
            ("sphere 0 1 0 1e-4", "sphere 0 1 0 0.5"),
        ],
    );
    let render = |sampler: &str| {
        let set = format!("render.sampler={sampler}");
        let out = render_scene(&scene, "path", "diffuse", 64, &[&set]);
        assert_eq!(out.dropped, 0);
        let px = &out.film.pixels;
        let mse = px.iter().map(|p| (p.mean()[1] - 1.0).powi(2)).sum::<f64>() / px.len() as f64;
        (out.all(1), mse.sqrt())
    };
    let (sobol_mean, sobol) = render("sobol");
    let (independent_mean, independent) = render("independent");
    assert_near("sobol", sobol_mean, 1.0);
    assert_near("independent", independent_mean, 1.0);
    assert!(
        sobol < 0.5 * independent,
        "per-pixel RMSE: sobol {sobol}, independent {independent}"
    );
}

#[test]
fn lights_and_perfect_mirrors_are_exact() {
    // Left half: Le = 2 seen directly; right half: the same in a delta mirror.
    let r = render_scene(&hard("mirror.scn"), "path", "ggx", 16, &[]);
    for (x0, x1) in [(0, 15), (17, 32)] {
        for y in 0..16 {
            for x in x0..x1 {
                let p = &r.film.pixels[(y * 32 + x) as usize];
                assert_eq!(
                    (p.mean(), p.variance()),
                    ([2.0; 3], [0.0; 3]),
                    "pixel ({x}, {y})"
                );
            }
        }
    }
    assert_eq!(r.dropped, 0);
}

#[test]
fn glass_in_a_uniform_emitter() {
    let r = render_scene(
        &hard("glass-in-emitter.scn"),
        "path",
        "ggx",
        64,
        &["materials.params.fresnel=\"dielectric\""],
    );
    // Smooth glass: invisible. Index-matched rough glass: invisible.
    assert_near("smooth glass", r.region(0, 0, 16, 16, 1), 1.0);
    assert_near("index-matched rough glass", r.region(32, 0, 48, 16, 1), 1.0);
    // Rough glass loses energy to single scattering; it may never gain it.
    let (mean, se) = r.region(16, 0, 32, 16, 1);
    assert!(
        mean <= 1.0 + 4.0 * se && mean > 0.5,
        "rough glass: {mean} ± {se}"
    );
    assert_eq!(r.dropped, 0);
}

/// Transmittance of the Beer's-law slab for `kt` per unit distance over d = 0.5.
fn slab_transmittance(kt: f64, ior: f64) -> f64 {
    let t = kt.powf(0.5);
    if ior == 1.0 {
        return t;
    }
    let r0 = ((ior - 1.0) / (ior + 1.0)).powi(2);
    (1.0 - r0).powi(2) * t / (1.0 - r0 * r0 * t * t)
}

#[test]
fn beer_lambert_slab_matches_the_closed_form() {
    let dir = tempdir();
    for ior in ["1", "1.5"] {
        let line = format!("brdf 0 0 0 0 0 0 1e9 0 0.5 0.8 {ior}");
        let scene = variant(
            dir.path(),
            "beer-slab.scn",
            &[("brdf 0 0 0 0 0 0 1e9 0 0.5 0.8 1.5", &line)],
        );
        let r = render_scene(
            &scene,
            "path",
            "ggx",
            256,
            &["materials.params.fresnel=\"dielectric\""],
        );
        let n: f64 = ior.parse().unwrap();
        assert_eq!(
            r.all(0).0,
            0.0,
            "ior {ior}: a zero Kt channel is exactly black"
        );
        for (c, kt) in [(1, 0.5), (2, 0.8)] {
            assert_near(
                &format!("ior {ior}, channel {c}"),
                r.all(c),
                slab_transmittance(kt, n),
            );
        }
        assert_eq!(r.dropped, 0);
    }
}

#[test]
fn inside_glass_the_camera_sees_n_squared_le() {
    // Basic radiance L/n² is conserved: 2.25 Le inside glass of index 1.5,
    // whether the way out is direct or through total internal reflection.
    for scene in ["glass-camera.scn", "tir-slab.scn"] {
        let r = render_scene(
            &hard(scene),
            "path",
            "ggx",
            64,
            &["materials.params.fresnel=\"dielectric\""],
        );
        assert_near(scene, r.all(1), 2.25);
        assert_eq!(r.dropped, 0);
    }
}

#[test]
fn nested_and_touching_glass_leaks_nothing() {
    let r = render_scene(
        &hard("nested-glass.scn"),
        "path",
        "ggx",
        64,
        &["materials.params.fresnel=\"dielectric\""],
    );
    assert_near("nested spheres, gap 4e-5", r.region(0, 0, 16, 16, 1), 1.0);
    assert_near("touching spheres", r.region(16, 0, 32, 16, 1), 1.0);
    assert_eq!(r.dropped, 0);
}

#[test]
fn a_light_inside_glass_is_found_by_every_strategy() {
    // Light sampling cannot see through glass, so only BRDF-sampled paths
    // (floor → glass → light) carry the caustic; MIS must not count them twice.
    let dir = tempdir();
    let scene = write(
        dir.path(),
        "s.scn",
        "screen 24 16\ncamera 0 1.5 4 0.5 x -15\nbrdf 0.6 0.6 0.6 0 0 0 0\nbox -10 -1 -10 20 1 20\n\
         light 20 20 20\nsphere 0 1 0 0.2\nbrdf 0 0 0 0 0 0 1e9 1 1 1 1.5\nsphere 0 1 0 0.6\n",
    );
    let sets = ["materials.params.fresnel=\"dielectric\""];
    let path = render_scene(&scene, "path", "ggx", 64, &sets);
    let bsdf = render_scene(&scene, "bsdf", "ggx", 64, &sets);
    for (x0, x1) in [(0, 8), (8, 16), (16, 24)] {
        assert_agree(
            &format!("columns {x0}..{x1}"),
            path.region(x0, 0, x1, 16, 1),
            bsdf.region(x0, 0, x1, 16, 1),
        );
    }
    assert_eq!(path.dropped + bsdf.dropped, 0);
}

#[test]
fn veach_mis_agrees_in_the_mean_and_wins_in_variance() {
    let scene = hard("veach-mis.scn");
    let run = |mis: &str| {
        let set = format!("render.params.mis=\"{mis}\"");
        render_scene(
            &scene,
            "path",
            "ggx",
            64,
            &[&set, "render.params.max_depth=2"],
        )
    };
    let (mis, light, bsdf) = (run("power"), run("light"), run("bsdf"));
    for (name, other) in [("light", &light), ("bsdf", &bsdf)] {
        for (x0, x1) in [(0, 16), (16, 32)] {
            assert_agree(
                &format!("MIS vs {name}, columns {x0}..{x1}"),
                mis.region(x0, 0, x1, 16, 1),
                other.region(x0, 0, x1, 16, 1),
            );
        }
    }
    let v = |r: &Rendered| r.total_variance(1);
    eprintln!(
        "total variance: MIS {:.3}, light {:.3}, BRDF {:.3}",
        v(&mis),
        v(&light),
        v(&bsdf)
    );
    assert!(v(&mis) < v(&light) && v(&mis) < v(&bsdf));
    // Emission is never counted twice: a BRDF-sampling-only render is the reference.
    assert_eq!(mis.dropped + light.dropped + bsdf.dropped, 0);
}

#[test]
fn a_light_inside_a_closed_mesh_leaks_nothing() {
    let r = render_scene(&hard("light-in-box.scn"), "path", "diffuse", 16, &[]);
    let lit = r.lit_pixels();
    assert_eq!(lit, 0, "{lit} pixels received leaked light");
    assert_eq!(r.dropped, 0);
}

#[test]
fn shading_normals_leave_no_black_silhouette() {
    // A convex diffuse object in a uniform emitter: L = ρ Le = 0.5, and
    // shading normals may bend that only a little near the silhouette.
    let scene = hard("coarse-sphere.scn");
    let r = render_scene(&scene, "path", "diffuse", 64, &[]);
    let depth = render_scene(&scene, "depth", "diffuse", 1, &[]);
    let mut worst = f64::INFINITY;
    let mut on_sphere = 0;
    for (p, d) in r.film.pixels.iter().zip(&depth.film.pixels) {
        if d.mean()[0] < 5.0 {
            on_sphere += 1;
            worst = worst.min(p.mean()[1]);
        }
    }
    eprintln!("{on_sphere} sphere pixels, darkest {worst:.3}");
    assert!(on_sphere > 100);
    assert!(
        worst > 0.35,
        "darkest sphere pixel {worst}, expected about 0.5"
    );
    assert_eq!(r.dropped, 0);
}

#[test]
fn one_hundred_thousand_passes_keep_the_mean() {
    // f64 sums: a constant image accumulated 1e5 times stays exact to 1e-9.
    let dir = tempdir();
    let scene = write(
        dir.path(),
        "s.scn",
        "screen 1 1\ncamera 0 0 0 0.1\nlight 0.1 0.3 0.7\nsphere 0 0 0 5\n",
    );
    let r = render_scene(&scene, "path", "diffuse", 100_000, &[]);
    let p = &r.film.pixels[0];
    assert_eq!(p.n, 100_000);
    for (c, want) in [0.1f32, 0.3, 0.7].into_iter().enumerate() {
        let want = want as f64;
        assert!(
            ((p.mean()[c] - want) / want).abs() < 1e-9,
            "{} vs {want}",
            p.mean()[c]
        );
    }
}

#[test]
fn rays_at_mesh_vertices_and_edges_never_escape() {
    use snell::accel::{Accel, Quality};
    use snell::geometry::{Prim, RayPre};
    // The coarse sphere: rays from inside aimed exactly at every vertex and
    // at every edge's midpoint (where watertight tests matter) must hit.
    let text = std::fs::read_to_string(hard("coarse-sphere.obj")).unwrap();
    let v: Vec<glam::Vec3> = text
        .lines()
        .filter_map(|l| l.strip_prefix("v "))
        .map(|l| {
            let x: Vec<f32> = l.split_whitespace().map(|t| t.parse().unwrap()).collect();
            glam::Vec3::new(x[0], x[1], x[2])
        })
        .collect();
    let faces: Vec<[usize; 3]> = text
        .lines()
        .filter_map(|l| l.strip_prefix("f "))
        .map(|l| {
            let i: Vec<usize> = l
                .split_whitespace()
                .map(|t| t.split('/').next().unwrap().parse::<usize>().unwrap() - 1)
                .collect();
            [i[0], i[1], i[2]]
        })
        .collect();
    let prims = faces
        .iter()
        .map(|f| Prim::Triangle([v[f[0]], v[f[1]], v[f[2]]]))
        .collect();
    let accel = Accel::build(prims, vec![], Quality::High);
    let mut targets = v.clone();
    for f in &faces {
        for k in 0..3 {
            targets.push((v[f[k]] + v[f[(k + 1) % 3]]) * 0.5);
        }
    }
    let mut rng = snell_plugin::Sampler::for_pixel(11, 0, 0);
    let mut origins = vec![glam::Vec3::ZERO, glam::Vec3::new(0.1, -0.2, 0.3)];
    for _ in 0..62 {
        let u = glam::Vec3::new(rng.next_f32(), rng.next_f32(), rng.next_f32());
        origins.push((u - 0.5) * 0.9);
    }
    let mut escaped = 0;
    for &o in &origins {
        for t in &targets {
            let d = (*t - o).normalize();
            if accel.closest(&RayPre::new(o, d), f32::INFINITY).is_none() {
                escaped += 1;
            }
        }
    }
    assert_eq!(
        escaped,
        0,
        "{escaped} of {} rays escaped",
        origins.len() * targets.len()
    );
}

/// The largest sample weight and albedo of `brdf` for glTF's opaque plastic
/// (Kd 0.7, Ks 0.04, Kt 0, alpha as given) with `fresnel`.
fn plastic_profile(brdf: &str, fresnel: &str, alpha: f32) -> snell::conformance::WeightProfile {
    use snell_plugin::{MaterialParams, Rgb};
    let mut options = toml::Table::new();
    options.insert("fresnel".into(), fresnel.into());
    let m = MaterialParams {
        kd: Rgb::splat(0.7),
        ks: Rgb::splat(0.04),
        alpha,
        kt: Rgb::BLACK,
        ior: 1.5,
        attenuation: Rgb::WHITE,
    };
    brdf_profile(brdf, &m, &options)
}

/// No sample above (3/2) W Le (one vertex on a convex opaque object; see
/// tests/stability.rs), no firefly, and no pixel above max(1, the largest
/// albedo) × Le.
#[track_caller]
fn assert_no_sample_outshines(what: &str, r: &Rendered, p: snell::conformance::WeightProfile) {
    assert_eq!(r.dropped, 0, "{what}: NaN/Inf samples");
    let bound = sample_bound(p.largest_weight as f64, 1).max(1.0);
    assert!(
        (r.census.largest as f64) <= bound,
        "{what}: {} above the bound {bound}",
        r.census.summary()
    );
    assert_eq!(r.census.fireflies, 0, "{what}: {}", r.census.summary());
    for (i, px) in r.film.pixels.iter().enumerate() {
        for c in 0..3 {
            let se = (px.variance()[c] / px.n as f64).sqrt();
            // (pixels that see the emitter itself are Le = 1)
            let most = (p.largest_albedo as f64).max(1.0);
            assert!(
                px.mean()[c] <= most + 4.0 * se + 1e-3,
                "{what}: pixel {i} is {:?} ± {se}, above max(Le, the largest albedo {})",
                px.mean(),
                p.largest_albedo
            );
        }
    }
}

#[test]
fn opaque_plastic_in_an_emitter_outshines_nothing() {
    for brdf in ["ggx", "phong", "beckmann"] {
        for fresnel in ["schlick", "dielectric"] {
            let set = format!("materials.params.fresnel=\"{fresnel}\"");
            let r = render_scene(&hard("plastic-in-emitter.scn"), "path", brdf, 64, &[&set]);
            let what = format!("{brdf} {fresnel}");
            assert_no_sample_outshines(&what, &r, plastic_profile(brdf, fresnel, 8.0));
        }
    }
}

#[test]
fn gltf_plastic_in_an_emitter_outshines_nothing() {
    // roughness 0.67: a = r² = 0.4489, alpha = 2/a² − 2
    let alpha = 2.0 / (0.67f32 * 0.67).powi(2) - 2.0;
    for fresnel in ["schlick", "dielectric"] {
        let set = format!("materials.params.fresnel=\"{fresnel}\"");
        let r = render_scene(
            &hard("plastic-in-emitter.gltf"),
            "path",
            "ggx",
            64,
            &[&set, "render.width=24", "render.height=24"],
        );
        assert_no_sample_outshines(fresnel, &r, plastic_profile("ggx", fresnel, alpha));
    }
}

#[test]
fn a_light_inside_a_smooth_plastic_mesh_leaks_nothing() {
    for fresnel in ["schlick", "dielectric"] {
        let set = format!("materials.params.fresnel=\"{fresnel}\"");
        let r = render_scene(
            &hard("light-in-smooth-mesh.scn"),
            "path",
            "ggx",
            16,
            &[&set],
        );
        let lit = r.lit_pixels();
        assert_eq!(lit, 0, "{fresnel}: {lit} pixels received leaked light");
        assert_eq!(r.dropped, 0);
    }
}

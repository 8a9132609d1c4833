//! The environment light against closed forms: a convex sphere sees the
//! environment and nothing else, so each of its pixels is the integral of
//! the environment against its BRDF at that point — ρL for a diffuse sphere
//! under a uniform sky, ρ(L₀ + (2/3) a·n) under a linear sky L₀ + a·ω, the
//! BRDF's directional albedo times L for a metal. Expected pixel values are
//! box-filtered over 4 × 4 rays per pixel (the film's filter); pixels where
//! any of the rays misses the sphere are left out.

mod common;

use common::*;
use glam::Vec3;
use snell::pipeline::run::Prepared;
use snell::render::film::Film;
use snell::scene::Geometry;
use std::path::Path;

/// A unit sphere of `brdf_line` seen from +Z, 40 × 40 pixels.
const SPHERE: &str = "screen 40 40\ncamera 0 0 4 0.32\n";

/// A pipeline for `scene` with an `[environment]` body and extra sections.
fn env_pipeline(dir: &Path, scene: &str, passes: u32, brdf: &str, env: &str) -> std::path::PathBuf {
    write(dir, "s.scn", scene);
    let mut text = pipeline_text("s.scn", passes, 40, 40, brdf);
    text += &format!("[environment]\n{env}\n");
    write(dir, "p.toml", &text)
}

/// For each pixel whose 4 × 4 rays all hit the sphere: (x, y, the mean of
/// `expected(n, wo)` over those rays), n the outward normal, wo towards the eye.
fn sphere_pixels(prep: &Prepared, expected: impl Fn(Vec3, Vec3) -> Vec3) -> Vec<(u32, u32, Vec3)> {
    let Geometry::Sphere { center, radius } = prep.scene.shapes[0].geometry else {
        panic!("the first shape is not a sphere");
    };
    let mut out = Vec::new();
    for y in 0..prep.height {
        'px: for x in 0..prep.width {
            let mut sum = Vec3::ZERO;
            for k in 0..16 {
                let (sx, sy) = ((k % 4) as f32 + 0.5, (k / 4) as f32 + 0.5);
                let r = prep.camera.ray(x as f32 + sx / 4.0, y as f32 + sy / 4.0);
                let (o, d) = (
                    Vec3::new(r.o.x, r.o.y, r.o.z),
                    Vec3::new(r.d.x, r.d.y, r.d.z),
                );
                let oc = o - center;
                let b = oc.dot(d);
                let disc = b * b - (oc.length_squared() - radius * radius);
                if disc <= 0.0 {
                    continue 'px;
                }
                let t = -b - disc.sqrt();
                let n = (oc + d * t) / radius;
                sum += expected(n, -d);
            }
            out.push((x, y, sum / 16.0));
        }
    }
    out
}

/// Holds every listed pixel to its expected value: the mean deviation over
/// all of them within 4 standard errors (plus `bias` relative, the map's
/// discretization), and each pixel within 6 of its own.
fn assert_pixels(film: &Film, pixels: &[(u32, u32, Vec3)], bias: f64, what: &str) {
    assert!(
        pixels.len() > 300,
        "{what}: only {} sphere pixels",
        pixels.len()
    );
    for c in 0..3 {
        let (mut dev, mut var, mut sum) = (0.0f64, 0.0f64, 0.0f64);
        for &(x, y, e) in pixels {
            let (m, se) = film.region_mean(x, y, x + 1, y + 1, c);
            let e = e[c] as f64;
            assert!(
                (m - e).abs() <= 6.0 * se + bias * e + 1e-4,
                "{what}: pixel ({x}, {y}) channel {c}: {m:.5} ± {se:.5}, expected {e:.5}"
            );
            dev += m - e;
            var += se * se;
            sum += e;
        }
        let k = pixels.len() as f64;
        let (mean_dev, se) = (dev / k, var.sqrt() / k);
        assert!(
            mean_dev.abs() <= 4.0 * se + bias * sum / k,
            "{what}: channel {c}: mean deviation {mean_dev:.2e} ± {se:.2e} (mean expected {:.4})",
            sum / k
        );
    }
}

#[test]
fn a_diffuse_sphere_under_a_uniform_sky_is_rho_times_l() {
    let dir = tempdir();
    let scene = format!("{SPHERE}brdf 0.6 0.4 0.2  0 0 0  0\nsphere 0 0 0 1\n");
    let p = env_pipeline(dir.path(), &scene, 64, "diffuse", "color = [1.5, 1.0, 0.5]");
    let (prep, film, ..) = render_prepared(&p, &[]);
    let l = Vec3::new(1.5, 1.0, 0.5);
    let px = sphere_pixels(&prep, |_, _| l * Vec3::new(0.6, 0.4, 0.2));
    assert_pixels(&film, &px, 0.0, "uniform sky");
    // The background is the sky itself, noiselessly.
    assert_eq!(film.region_mean(0, 0, 1, 1, 0), (1.5, 0.0));
}

/// Writes an equirectangular map of `f(direction)` (64 × 32 texels).
fn write_map(path: &Path, f: impl Fn(Vec3) -> Vec3) {
    use std::f32::consts::PI;
    let (w, h) = (64u32, 32u32);
    let mut px = Vec::new();
    for j in 0..h {
        for i in 0..w {
            let theta = PI * (j as f32 + 0.5) / h as f32;
            let phi = 2.0 * PI * (i as f32 + 0.5) / w as f32;
            let d = Vec3::new(
                theta.sin() * phi.sin(),
                theta.cos(),
                -theta.sin() * phi.cos(),
            );
            px.push(f(d).to_array());
        }
    }
    snell::image::export::write_exr(path, w, h, &px).unwrap();
}

#[test]
fn a_diffuse_sphere_under_linear_skies_matches_the_closed_form() {
    // L = 1 + 0.8 y, and L = 1 + 0.8 x turned by 90° about +Y (map +X to
    // world −Z): irradiance π L₀ + (2π/3) a·n, radiance ρ (L₀ + (2/3) a·n).
    let dir = tempdir();
    write_map(&dir.path().join("y.exr"), |d| Vec3::splat(1.0 + 0.8 * d.y));
    write_map(&dir.path().join("x.exr"), |d| Vec3::splat(1.0 + 0.8 * d.x));
    let scene = format!("{SPHERE}brdf 0.5 0.5 0.5  0 0 0  0\nsphere 0 0 0 1\n");
    for (map, rot, a) in [
        ("y.exr", 0.0, Vec3::Y * 0.8),
        ("x.exr", 90.0, -Vec3::Z * 0.8),
    ] {
        let env = format!("map = \"{map}\"\nrotation = {rot}\nscale = 2");
        let p = env_pipeline(dir.path(), &scene, 64, "diffuse", &env);
        let (prep, film, ..) = render_prepared(&p, &[]);
        let px = sphere_pixels(&prep, |n, _| {
            Vec3::splat(2.0 * 0.5 * (1.0 + 2.0 / 3.0 * a.dot(n)))
        });
        // Bilinear texels of a linear function of direction: ~(π/32)²/8.
        assert_pixels(&film, &px, 2e-3, map);
    }
}

/// A GGX metal with F = 1 (Ks = 1, Schlick), a = 0.3 (alpha = 2/a² − 2).
const METAL: &str = "brdf 0 0 0  1 1 1  20.2\nsphere 0 0 0 1\n";

#[test]
fn a_rough_metal_sphere_under_a_uniform_sky_returns_its_albedo() {
    use snell::plugin::{self, Kind, OwnedParams};
    let dir = tempdir();
    let p = env_pipeline(
        dir.path(),
        &format!("{SPHERE}{METAL}"),
        128,
        "ggx",
        "color = [1, 1, 1]",
    );
    let p = write(
        dir.path(),
        "p.toml",
        &(std::fs::read_to_string(&p).unwrap() + "[materials.params]\nfresnel = \"schlick\"\n"),
    );
    let (prep, film, ..) = render_prepared(&p, &[]);
    // E(μ) tabulated from the plugin's own samples, interpolated.
    let ggx = plugin::find("ggx", Kind::Brdf, &plugin::search_dirs(&[]), false).unwrap();
    let mut opts = toml::Table::new();
    opts.insert("fresnel".into(), "schlick".into());
    let opts = OwnedParams::from_table(&opts).unwrap();
    let m = snell_plugin::MaterialParams {
        kd: snell_plugin::Rgb::BLACK,
        ks: snell_plugin::Rgb::WHITE,
        alpha: 20.2,
        kt: snell_plugin::Rgb::BLACK,
        ior: 1.0,
        attenuation: snell_plugin::Rgb::WHITE,
    };
    let table: Vec<f64> = (0..=32)
        .map(|i| {
            let mu = (i as f32 / 32.0).max(1e-3);
            snell::conformance::directional_albedo(&ggx, &m, &opts, mu, 24).unwrap()[0]
        })
        .collect();
    let e = |mu: f32| {
        let x = mu.clamp(0.0, 1.0) * 32.0;
        let i = (x as usize).min(31);
        let f = (x - i as f32) as f64;
        (table[i] * (1.0 - f) + table[i + 1] * f) as f32
    };
    assert!(
        table.iter().all(|&a| a > 0.5 && a < 1.0),
        "albedo table {table:?}"
    );
    let px = sphere_pixels(&prep, |n, wo| Vec3::splat(e(n.dot(wo))));
    // The table's own error: 24³ stratified samples and linear interpolation.
    assert_pixels(&film, &px, 3e-3, "metal, uniform sky");
}

#[test]
fn light_sampling_and_bsdf_sampling_agree_under_a_sun() {
    // A sky with a bright, small sun: MIS with the map's importance sampling
    // and BRDF sampling alone must see the same integral.
    let dir = tempdir();
    let sun = Vec3::new(0.4, 0.6, 0.7).normalize();
    write_map(&dir.path().join("sun.exr"), |d| {
        Vec3::new(0.3, 0.5, 1.0) * (0.5 + 0.5 * d.y.max(0.0))
            + Vec3::splat(if d.dot(sun) > 0.985 { 40.0 } else { 0.0 })
    });
    for (scene, brdf, extra) in [
        (
            "brdf 0.7 0.7 0.7  0 0 0  0\nsphere 0 0 0 1\n",
            "diffuse",
            "",
        ),
        (METAL, "ggx", "[materials.params]\nfresnel = \"schlick\"\n"),
    ] {
        let p = env_pipeline(
            dir.path(),
            &format!("{SPHERE}{scene}"),
            256,
            brdf,
            "map = \"sun.exr\"",
        );
        let p = write(
            dir.path(),
            "p.toml",
            &(std::fs::read_to_string(&p).unwrap() + extra),
        );
        let (_, mis, ..) = render_prepared(&p, &[]);
        let (_, bsdf, ..) = render_prepared(&p, &["render.integrator=\"bsdf\""]);
        // 5 × 5-pixel cells: differences within 5 combined standard errors.
        let worst = assert_films_agree(&mis, &bsdf, 5, 5.0, brdf);
        // MIS must also be the less noisy of the two where the sun is seen.
        let (_, sa) = mis.region_mean(0, 0, 40, 40, 0);
        let (_, sb) = bsdf.region_mean(0, 0, 40, 40, 0);
        assert!(
            sa < sb,
            "{brdf}: MIS ± {sa:.5} is not below BSDF ± {sb:.5} (worst z {worst:.2})"
        );
    }
}

#[test]
fn bad_environments_name_the_key_or_the_file() {
    let dir = tempdir();
    let scene = format!("{SPHERE}brdf 0.5 0.5 0.5  0 0 0  0\nsphere 0 0 0 1\n");
    let run = |env: &str| {
        let p = env_pipeline(dir.path(), &scene, 1, "diffuse", env);
        let o = run_headless(&p, &dir.path().join("out"), &[]);
        assert!(!o.status.success(), "{env}: succeeded");
        String::from_utf8_lossy(&o.stderr).into_owned()
    };
    let e = run("color = [1, 1, 1]\nmap = \"sky.exr\"");
    assert!(e.contains("p.toml:") && e.contains("not both"), "{e}");
    let e = run("scale = 2");
    assert!(e.contains("needs `color"), "{e}");
    let e = run("color = [1, -1, 1]");
    assert!(e.contains("environment.color"), "{e}");
    let e = run("map = \"missing.exr\"");
    assert!(e.contains("missing.exr"), "{e}");
    snell::image::export::write_exr(&dir.path().join("square.exr"), 8, 8, &[[1.0; 3]; 64]).unwrap();
    let e = run("map = \"square.exr\"");
    assert!(
        e.contains("square.exr is 8 × 8") && e.contains("twice as wide"),
        "{e}"
    );
    write(dir.path(), "sky.png", "not an image");
    let e = run("map = \"sky.png\"");
    assert!(e.contains(".exr or .hdr"), "{e}");
    write(dir.path(), "sky.hdr", "not an image");
    let e = run("map = \"sky.hdr\"");
    assert!(e.contains("sky.hdr") && e.contains("HDR"), "{e}");
    let mut px = vec![[1.0f32; 3]; 32];
    px[5] = [f32::NAN, 0.0, 0.0];
    snell::image::export::write_exr(&dir.path().join("nan.exr"), 8, 4, &px).unwrap();
    let e = run("map = \"nan.exr\"");
    assert!(e.contains("pixel (5, 0) is not finite"), "{e}");
}

#[test]
fn a_glass_sphere_in_a_white_furnace_returns_the_sky() {
    // Uniform sky L = 1 and nothing else: a closed glass sphere neither
    // makes nor absorbs light, so every pixel is 1 — exactly for smooth
    // glass, less the micro-facet single-scattering loss for rough glass
    // (each crossing or reflection at GGX a = 0.2 drops the light that
    // would scatter again between facets: 1% near the normal to 19% for
    // total internal reflection at cos −0.2; 16% over the whole sphere,
    // stated in docs/pipeline.md).
    let dir = tempdir();
    for (alpha, smooth) in [("1e9", true), ("48", false)] {
        let scene = format!("{SPHERE}brdf 0 0 0  0 0 0  {alpha}  1 1 1  1.5\nsphere 0 0 0 1\n");
        for fresnel in ["schlick", "dielectric"] {
            let p = env_pipeline(dir.path(), &scene, 128, "ggx", "color = [1, 1, 1]");
            let p = write(
                dir.path(),
                "p.toml",
                &(std::fs::read_to_string(&p).unwrap()
                    + &format!("[materials.params]\nfresnel = \"{fresnel}\"\n")),
            );
            let (prep, film, ..) = render_prepared(&p, &[]);
            let px = sphere_pixels(&prep, |_, _| Vec3::ONE);
            let what = format!("glass alpha {alpha}, {fresnel}");
            // Paths through glass are heavy-tailed (samples up to ~4): a
            // pixel's own error estimate is not to be trusted,
            // so pixels are held loosely and their mean tightly (128 passes).
            let (mut sum, mut var) = (0.0, 0.0);
            for &(x, y, _) in &px {
                let (m, se) = film.region_mean(x, y, x + 1, y + 1, 1);
                // Rough glass at the silhouette loses more: grazing
                // interactions lose the most to single scattering.
                let low = if smooth { 0.85 } else { 0.5 };
                assert!(m < 1.15 && m > low, "{what}: pixel ({x}, {y}): {m} ± {se}");
                sum += m;
                var += se * se;
            }
            let k = px.len() as f64;
            let (mean, se) = (sum / k, var.sqrt() / k);
            eprintln!("{what}: the sphere returns {mean:.4} ± {se:.4} of the sky");
            if smooth {
                assert!(
                    (mean - 1.0).abs() <= 4.0 * se + 1e-4,
                    "{what}: {mean} ± {se}"
                );
            } else {
                assert!(mean <= 1.0 + 4.0 * se, "{what}: {mean} ± {se} makes light");
                // Measured: 0.839 (Schlick, F0 = 0) and 0.84 (exact Fresnel),
                // two or more interactions that each keep 0.81–0.99 (the
                // flux albedos of `snell brdf ggx check` for this glass).
                assert!(
                    mean > 0.8,
                    "{what}: {mean} ± {se} loses more than single scattering"
                );
            }
        }
    }
}

//! `snell brdf`: the conformance battery through the ABI on every shipped
//! BRDF plugin, a deliberately broken plugin that must fail it, the JSON
//! queries, and an end-to-end Beer's-law render with a closed form.

mod common;
use common::*;

fn brdf(args: &[&str]) -> (i32, String, String) {
    let o = snell()
        .arg("brdf")
        .args(args)
        .env("SNELL_PLUGIN_PATH", test_plugin_dir())
        .output()
        .unwrap();
    (
        o.status.code().unwrap_or(-1),
        String::from_utf8_lossy(&o.stdout).into(),
        String::from_utf8_lossy(&o.stderr).into(),
    )
}

fn failures(out: &str) -> Vec<&str> {
    out.lines().filter(|l| l.contains("  FAIL  ")).collect()
}

#[test]
fn every_shipped_brdf_passes_the_battery() {
    let mut runs: Vec<Vec<&str>> = vec![
        vec!["diffuse"],
        vec!["ggx", "--param", "sampling=seed"],
        vec!["gltf-pbr"],
    ];
    for plugin in ["ggx", "phong", "beckmann"] {
        for fresnel in ["fresnel=schlick", "fresnel=dielectric"] {
            runs.push(vec![plugin, "--param", fresnel]);
        }
    }
    for mut args in runs {
        args.extend(["check", "--samples", "100000"]);
        let (code, out, err) = brdf(&args);
        assert_eq!(code, 0, "{args:?}\n{}{err}", failures(&out).join("\n"));
        assert!(out.contains(" 0 failed"), "{out}");
        // Every default set has a non-delta lobe the grid resolves: the
        // chi-square test must have run everywhere, not been skipped.
        assert!(out.contains(", 0 skipped"), "{args:?}: chi2 skipped\n{out}");
    }
}

#[test]
fn a_test_that_cannot_run_is_reported_skipped_not_passed() {
    // Smooth glass is two delta lobes: no density for chi-square to test.
    let (code, out, _) = brdf(&[
        "ggx",
        "--param",
        "roughness=0",
        "--param",
        "kt=1",
        "--param",
        "ks=0",
        "--param",
        "kd=0",
        "check",
        "--samples",
        "2000",
    ]);
    assert_eq!(code, 0, "{out}");
    let chi2: Vec<&str> = out.lines().filter(|l| l.starts_with("chi2")).collect();
    assert!(!chi2.is_empty());
    assert!(chi2.iter().all(|l| l.contains("  skip  ")), "{out}");
    assert!(out.contains(&format!(", {} skipped", chi2.len())), "{out}");
}

#[test]
fn a_plugin_with_a_wrong_pdf_fails_the_chi2_test() {
    let (code, out, _) = brdf(&["test-wrong-pdf", "check", "--samples", "100000"]);
    assert_eq!(code, 1);
    assert!(
        failures(&out).iter().any(|l| l.starts_with("chi2")),
        "{out}"
    );
}

#[test]
fn eval_and_sample_print_json() {
    let (code, out, err) = brdf(&[
        "diffuse",
        "--param",
        "kd=0.5",
        "eval",
        "--wo",
        "0,0,1",
        "--wi",
        "0,0.6,0.8",
    ]);
    assert_eq!(code, 0, "{err}");
    let want = format!(
        "{{\"f\":[{0},{0},{0}],\"pdf\":{1}}}",
        0.5f32 * std::f32::consts::FRAC_1_PI,
        0.8f32 * std::f32::consts::FRAC_1_PI
    );
    assert_eq!(out.trim(), want);
    let (code, out, _) = brdf(&[
        "ggx",
        "--param",
        "kt=1",
        "--param",
        "ior=1.5",
        "--param",
        "ks=0",
        "--param",
        "kd=0",
        "sample",
        "--wo",
        "0,0,1",
        "--u",
        "0.5,0.5,0.5",
    ]);
    assert_eq!(code, 0);
    assert!(
        out.starts_with("{\"wi\":[") && out.contains("\"lobe\":\"glossy transmission\""),
        "{out}"
    );
    let (code, _, err) = brdf(&["ggx", "eval", "--wo", "0,0", "--wi", "0,0,1"]);
    assert_eq!(code, 2);
    assert!(err.contains("expected"), "{err}");
    let (code, _, err) = brdf(&[
        "ggx",
        "--param",
        "fresnel=maybe",
        "eval",
        "--wo",
        "0,0,1",
        "--wi",
        "0,0,1",
    ]);
    assert_eq!(code, 2);
    assert!(err.contains("fresnel"), "{err}");
}

/// An index-matched, absorbing slab of thickness 0.5 in front of an emitter
/// of radiance 1: with exact Fresnel (F = 0 at ior 1) the camera sees
/// Kt^0.5 through it — Beer's law, with no noise at all. (The lens is
/// narrow so every ray is within 1e-3 rad of normal incidence; the ray
/// offsets change the path inside by about 1e-4 of its length.)
#[test]
fn beers_law_through_an_index_matched_slab() {
    let dir = tempdir();
    let p = scene_pipeline(
        dir.path(),
        "slab.scn",
        "screen 8 8\ncamera 0 0 0 0.001\nlight 1 1 1\nbox -10 -10 -10 20 20 20\nbrdf 0 0 0  0 0 0  50  0.5 0.25 0  1\nbox -3 -3 -1.5  6 6 0.5\n",
        4,
        8,
        8,
        "ggx",
    );
    let film = render_film(
        &p,
        &[
            "materials.params.fresnel=\"dielectric\"",
            "render.params.rr_depth=16",
        ],
    );
    let m = film.pixels[4 * 8 + 4].mean();
    let want = [0.5f64.sqrt(), 0.5, 0.0];
    for c in 0..3 {
        assert!(
            (m[c] - want[c]).abs() < 2e-4,
            "channel {c}: {} vs {}",
            m[c],
            want[c]
        );
    }
}

/// The out-of-tree template builds on its own, passes the battery, and
/// renders by being named in a pipeline — no host rebuild involved.
#[test]
fn out_of_tree_plugin_builds_checks_and_renders() {
    let target = tempdir();
    // `cargo build` or `cargo test` of the template, on its own, into `target`.
    let cargo = |command: &str| {
        std::process::Command::new(std::env::var("CARGO").unwrap_or_else(|_| "cargo".into()))
            .args([command, "--release", "--locked", "--manifest-path"])
            .arg(root().join("plugins/examples/tinted/Cargo.toml"))
            .arg("--target-dir")
            .arg(target.path())
            .env_remove("RUSTC_WORKSPACE_WRAPPER")
            .output()
            .unwrap()
    };
    let o = cargo("build");
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    // Its own unit test runs the battery on the Rust type (snell-brdf-test).
    let t = cargo("test");
    let out = String::from_utf8_lossy(&t.stdout);
    assert!(
        t.status.success() && out.contains("1 passed"),
        "{out}{}",
        String::from_utf8_lossy(&t.stderr)
    );
    let lib_dir = target.path().join("release");
    let lib = lib_dir.join(snell::plugin::file_name("tinted"));
    assert!(lib.is_file());

    let o = snell()
        .args(["brdf", "tinted", "--param", "tint=0.5", "--dir"])
        .arg(&lib_dir)
        .args(["check", "--samples", "50000"])
        .output()
        .unwrap();
    let out = String::from_utf8_lossy(&o.stdout);
    assert!(
        o.status.success() && out.contains(" 0 failed"),
        "{out}{}",
        String::from_utf8_lossy(&o.stderr)
    );

    // In a furnace of radiance 1 a sphere of albedo 0.5 · tint 0.5 shows 0.25.
    let dir = tempdir();
    write(
        dir.path(),
        "f.scn",
        "screen 16 16\ncamera 0 0 0 0.5\nlight 1 1 1\nbox -5 -5 -5 10 10 10\nbrdf 0.5 0.5 0.5 0 0 0 0\nsphere 0 0 -3 1\n",
    );
    let dirs =
        [lib_dir.as_path(), test_plugin_dir().as_path()].map(|d| d.to_string_lossy().into_owned());
    let text = pipeline("f.scn", 128, 16, 16, "tinted")
        .set("pipeline.plugin_dirs", dirs.to_vec())
        .set("materials.params.tint", 0.5)
        .text();
    let p = write(dir.path(), "p.toml", &text);
    let film = render_film(&p, &[]);
    let (mean, se) = film.region_mean(6, 6, 10, 10, 0);
    assert!((mean - 0.25).abs() < 4.0 * se && se < 0.01, "{mean} ± {se}");
}

//! `snell converge`: variants, references, budgets, outputs and errors.

mod common;
use common::*;

fn room_pipeline(dir: &std::path::Path) -> std::path::PathBuf {
    scene_pipeline(dir, "room.scn", &room_scene(24, 24), 8, 24, 24, "diffuse")
}

/// Final RMSE of `variant` in a convergence CSV.
fn final_rmse(csv: &str, variant: &str) -> f64 {
    let row = csv
        .lines()
        .rfind(|l| l.starts_with(&format!("\"{variant}\",")))
        .unwrap_or_else(|| panic!("no rows for {variant} in\n{csv}"));
    row.split(',').nth(3).unwrap().parse().unwrap()
}

#[test]
fn integrators_are_compared_against_a_rendered_reference() {
    let dir = tempdir();
    let p = room_pipeline(dir.path());
    let out = dir.path().join("conv");
    let o = snell()
        .args(["converge", p.to_str().unwrap(), "--integrator", "path,bsdf"])
        .args(["--reference-passes", "64", "--out", out.to_str().unwrap()])
        .output()
        .unwrap();
    let stdout = ok_stdout(&o);
    assert!(stdout.contains("reference noise: RMSE"), "{stdout}");
    for f in [
        "reference.exr",
        "path.exr",
        "bsdf.exr",
        "error-path.png",
        "error-bsdf.png",
        "convergence.png",
        "report.md",
    ] {
        assert!(out.join(f).is_file(), "missing {f}");
    }
    let csv = std::fs::read_to_string(out.join("convergence.csv")).unwrap();
    assert_eq!(csv.lines().count(), 1 + 2 * 8, "{csv}");
    // Light sampling beats BRDF sampling under a small light, and error falls.
    assert!(final_rmse(&csv, "path") < final_rmse(&csv, "bsdf"), "{csv}");
    let first: f64 = csv
        .lines()
        .nth(1)
        .unwrap()
        .split(',')
        .nth(3)
        .unwrap()
        .parse()
        .unwrap();
    assert!(final_rmse(&csv, "path") < first);
    // FLIP at powers of two and the last pass only.
    let flips: Vec<&str> = csv
        .lines()
        .skip(1)
        .take(8)
        .map(|l| l.rsplit(',').next().unwrap())
        .collect();
    assert!(
        !flips[0].is_empty() && flips[2].is_empty() && !flips[3].is_empty() && !flips[7].is_empty(),
        "{flips:?}"
    );
    let report = std::fs::read_to_string(out.join("report.md")).unwrap();
    assert!(
        report.contains("| path | 8 |") && report.contains("| bsdf | 8 |"),
        "{report}"
    );
    // The reference's halves measure its noise, and the report takes it out.
    assert!(
        report.contains("2 × 32 passes") && report.contains("efficiency, noise out"),
        "{report}"
    );
}

#[test]
fn pipeline_variants_time_budgets_and_a_given_reference() {
    let dir = tempdir();
    let p = room_pipeline(dir.path());
    let mut text = std::fs::read_to_string(&p).unwrap();
    text.push_str(
        "[converge]\npasses = 4\nreference_passes = 16\n\
         [[converge.variant]]\nname = \"half\"\nset = ['render.params.mis=\"half\"']\n\
         [[converge.variant]]\nname = \"power\"\nset = ['render.params.mis=\"power\"']\n",
    );
    std::fs::write(&p, text).unwrap();
    let out = dir.path().join("a");
    ok_stdout(
        &snell()
            .args([
                "converge",
                p.to_str().unwrap(),
                "--out",
                out.to_str().unwrap(),
            ])
            .output()
            .unwrap(),
    );
    let csv = std::fs::read_to_string(out.join("convergence.csv")).unwrap();
    assert_eq!(csv.lines().count(), 1 + 2 * 4);
    // The same reference again, and a time budget instead of passes.
    let reference = out.join("reference.exr");
    let out2 = dir.path().join("b");
    ok_stdout(
        &snell()
            .args(["converge", p.to_str().unwrap(), "--time-budget", "0.3s"])
            .args([
                "--reference",
                reference.to_str().unwrap(),
                "--out",
                out2.to_str().unwrap(),
            ])
            .output()
            .unwrap(),
    );
    let csv = std::fs::read_to_string(out2.join("convergence.csv")).unwrap();
    let last: f64 = csv
        .lines()
        .last()
        .unwrap()
        .split(',')
        .nth(2)
        .unwrap()
        .parse()
        .unwrap();
    assert!(last >= 0.3, "{csv}");
    assert!(!out2.join("reference.exr").exists());
    // A given reference's noise is not known: no columns for it.
    let report = std::fs::read_to_string(out2.join("report.md")).unwrap();
    assert!(!report.contains("noise out"), "{report}");
}

#[test]
fn bad_variants_and_mismatched_references_are_clear_errors() {
    let dir = tempdir();
    let p = room_pipeline(dir.path());
    let o = snell()
        .args([
            "converge",
            p.to_str().unwrap(),
            "--variant",
            "odd:render.params.mis=\"sideways\"",
        ])
        .args(["--reference-passes", "1"])
        .output()
        .unwrap();
    let e = String::from_utf8_lossy(&o.stderr);
    assert_eq!(o.status.code(), Some(2), "{e}");
    assert!(e.contains("variant `odd`") && e.contains("sideways"), "{e}");
    // Every variant is checked before anything renders, the reference too:
    // an unknown integrator last in the list, a mistyped key.
    for args in [
        &["--integrator", "path,nope"][..],
        &[
            "--variant",
            "ok:render.seed=2",
            "--variant",
            "typo:render.pases=2",
        ],
    ] {
        let o = snell()
            .args(["converge", p.to_str().unwrap()])
            .args(args)
            .output()
            .unwrap();
        let (so, e) = (
            String::from_utf8_lossy(&o.stdout),
            String::from_utf8_lossy(&o.stderr),
        );
        assert_eq!(o.status.code(), Some(2), "{so}{e}");
        assert!(e.contains("nope") || e.contains("pases"), "{e}");
        assert!(
            !so.contains("reference:"),
            "rendered before the error:\n{so}"
        );
    }
    // A reference of another size.
    let small = dir.path().join("small.exr");
    snell::image::export::write_exr(&small, 4, 4, &[[0.5; 3]; 16]).unwrap();
    let o = snell()
        .args([
            "converge",
            p.to_str().unwrap(),
            "--reference",
            small.to_str().unwrap(),
        ])
        .args(["--out", dir.path().join("c").to_str().unwrap()])
        .output()
        .unwrap();
    let e = String::from_utf8_lossy(&o.stderr);
    assert_eq!(o.status.code(), Some(2), "{e}");
    assert!(e.contains("the reference is 4 × 4 but variant"), "{e}");
    let so = String::from_utf8_lossy(&o.stdout);
    assert!(
        !so.contains("variant `") && !so.contains("passes in"),
        "{so}"
    );
    let o = snell()
        .args(["converge", p.to_str().unwrap(), "--time-budget", "soon"])
        .output()
        .unwrap();
    assert!(String::from_utf8_lossy(&o.stderr).contains("not a duration"));
}

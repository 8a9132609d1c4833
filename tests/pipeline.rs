//! Pipeline files: schema errors name file, line and key; `--set` works and
//! its errors name the override; the CLI exits with 2 on bad input.

mod common;
use common::*;
use snell::pipeline::Pipeline;
use std::path::Path;

const GOOD: &str = r#"[pipeline]
output_dir = "out"
[load]
scene = "s.scn"
[render]
passes = 4
[[export]]
path = "a.png"
"#;

#[test]
fn good_pipeline_resolves_paths_relative_to_the_file() {
    let p = Pipeline::parse(GOOD, Path::new("dir/p.toml"), &[]).unwrap();
    assert_eq!(p.scene, Path::new("dir/s.scn"));
    assert_eq!(p.output_dir, Path::new("dir/out"));
    assert_eq!(p.passes, 4);
    assert_eq!(p.integrator.spec, "path");
    assert_eq!(p.brdf.spec, "diffuse");
}

#[test]
fn unknown_key_names_file_line_and_key() {
    let e = parse_error(&GOOD.replace("passes = 4", "passes = 4\npases = 5"), &[]);
    assert!(e.starts_with("dir/p.toml:7:"), "{e}");
    assert!(e.contains("unknown field `pases`"), "{e}");
    let e = parse_error(&format!("{GOOD}[colour]\nx = 1\n"), &[]);
    assert!(e.contains("dir/p.toml:9") && e.contains("`colour`"), "{e}");
}

#[test]
fn sampler_defaults_to_sobol_and_names_a_wrong_one() {
    use snell_plugin::SamplerKind;
    let p = Pipeline::parse(GOOD, Path::new("dir/p.toml"), &[]).unwrap();
    assert_eq!(p.sampler, SamplerKind::Sobol);
    let p = Pipeline::parse(
        GOOD,
        Path::new("dir/p.toml"),
        &["render.sampler=independent".into()],
    )
    .unwrap();
    assert_eq!(p.sampler, SamplerKind::Independent);
    let e = parse_error(
        &GOOD.replace("passes = 4", "passes = 4\nsampler = \"halton\""),
        &[],
    );
    assert!(
        e.starts_with("dir/p.toml:7:") && e.contains("`halton`") && e.contains("`sobol`"),
        "{e}"
    );
}

#[test]
fn wrong_type_and_missing_key() {
    let e = parse_error(&GOOD.replace("passes = 4", "passes = \"many\""), &[]);
    assert!(
        e.starts_with("dir/p.toml:6:") && e.contains("invalid type"),
        "{e}"
    );
    let e = parse_error(&GOOD.replace("passes = 4\n", ""), &[]);
    assert!(e.contains("missing field `passes`"), "{e}");
    let e = parse_error(&GOOD.replace("passes = 4", "passes = 0"), &[]);
    assert!(
        e.starts_with("dir/p.toml:6:") && e.contains("render.passes must be"),
        "{e}"
    );
    let e = parse_error(&GOOD.replace("a.png", "a.tiff"), &[]);
    assert!(
        e.starts_with("dir/p.toml:8:") && e.contains("unknown format"),
        "{e}"
    );
    let e = parse_error("[load\nscene = 1", &[]);
    assert!(e.starts_with("dir/p.toml:1:"), "{e}");
}

#[test]
fn resource_limits_fail_early() {
    let e = parse_error(&GOOD.replace("passes = 4", "passes = 1000000000"), &[]);
    assert!(e.contains("render.passes must be 1..="), "{e}");
    let e = parse_error(
        &GOOD.replace("passes = 4", "passes = 4\nwidth = 100000\nheight = 100000"),
        &[],
    );
    assert!(e.contains("render.width must be 1..="), "{e}");
}

#[test]
fn overrides_replace_and_add_keys() {
    let sets = [
        "render.passes=16",
        "render.width=64",
        "load.scene=other/x.scn",
        "render.params.mis=\"balance\"",
    ];
    let sets: Vec<String> = sets.iter().map(|s| s.to_string()).collect();
    let p = Pipeline::parse(GOOD, Path::new("dir/p.toml"), &sets).unwrap();
    assert_eq!(p.passes, 16);
    assert_eq!(p.size.0, Some(64));
    // paths from the command line are relative to where it was typed
    assert_eq!(p.scene, Path::new("other/x.scn"));
    assert_eq!(p.integrator.params["mis"].as_str(), Some("balance"));
}

#[test]
fn override_errors_name_the_override() {
    let e = parse_error(GOOD, &["render.passes=\"x\""]);
    assert!(
        e.contains("--set render.passes=\"x\"") && e.contains("invalid type"),
        "{e}"
    );
    let e = parse_error(GOOD, &["render.pases=3"]);
    assert!(
        e.contains("--set render.pases=3") && e.contains("unknown field"),
        "{e}"
    );
    let e = parse_error(GOOD, &["render.passes=0"]);
    assert!(e.contains("--set render.passes=0"), "{e}");
    let e = parse_error(GOOD, &["render.passes"]);
    assert!(e.contains("expected KEY=VALUE"), "{e}");
    let e = parse_error(GOOD, &["render.passes.x=1"]);
    assert!(e.contains("is not a table"), "{e}");
}

#[test]
fn cli_exits_2_on_bad_input_and_names_the_problem() {
    let dir = tempdir();
    let p = write(
        dir.path(),
        "p.toml",
        &GOOD.replace("passes = 4", "passes = -1"),
    );
    let o = snell()
        .args(["run"])
        .arg(&p)
        .arg("--headless")
        .output()
        .unwrap();
    assert_eq!(o.status.code(), Some(2));
    let stderr = String::from_utf8_lossy(&o.stderr);
    assert!(stderr.contains("p.toml:6"), "{stderr}");
    // missing scene file: exit 2 and the scene's name
    let p = write(dir.path(), "q.toml", GOOD);
    let o = snell().args(["validate"]).arg(&p).output().unwrap();
    assert_eq!(o.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&o.stderr).contains("s.scn"));
    // a malformed scene names its line
    write(dir.path(), "s.scn", "screen 8 8\nbrdf 1 1 1 0 0 0\n");
    let o = snell().args(["validate"]).arg(&p).output().unwrap();
    assert_eq!(o.status.code(), Some(2));
    let stderr = String::from_utf8_lossy(&o.stderr);
    assert!(
        stderr.contains("s.scn:2") && stderr.contains("expects 7 or 11 values"),
        "{stderr}"
    );
}

#[test]
fn validate_accepts_the_shipped_pipeline() {
    let o = snell()
        .args(["validate", "pipelines/cornell.toml"])
        .current_dir(root())
        .output()
        .unwrap();
    let stdout = ok_stdout(&o);
    assert!(
        stdout.contains("ok:")
            && stdout.contains("integrator path")
            && stdout.contains("brdf diffuse"),
        "{stdout}"
    );
}

#[test]
fn paths_are_cleaned_for_display() {
    let p = Pipeline::parse(
        &GOOD.replace("\"s.scn\"", "\"../scenes/./s.scn\""),
        Path::new("pipelines/p.toml"),
        &[],
    )
    .unwrap();
    assert_eq!(p.scene, Path::new("scenes/s.scn"));
    assert_eq!(
        snell::pipeline::clean(Path::new("../a/../b")),
        Path::new("../b")
    );
}

#[test]
fn exports_can_snapshot_chosen_passes() {
    let dir = tempdir();
    write(
        dir.path(),
        "s.scn",
        "screen 8 8\ncamera 0 0 0 0.5\nlight 1 1 1\nbox -5 -5 -5 10 10 10\nbrdf 0.5 0.5 0.5 0 0 0 0\nsphere 0 0 -3 1\n",
    );
    let text = GOOD.replace("passes = 4", "passes = 3").replace(
        "path = \"a.png\"",
        "path = \"a.png\"\nat_passes = [1, 3]\n[[export]]\npath = \"final.exr\"",
    );
    let p = write(dir.path(), "p.toml", &text);
    let o = snell()
        .arg("run")
        .arg(&p)
        .arg("--headless")
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    for f in ["out/a-pass0001.png", "out/a-pass0003.png", "out/final.exr"] {
        assert!(dir.path().join(f).is_file(), "{f} missing");
    }
    assert!(!dir.path().join("out/a.png").exists());
    let e = parse_error(
        &GOOD.replace("path = \"a.png\"", "path = \"a.png\"\nat_passes = [2, 9]"),
        &[],
    );
    assert!(
        e.contains("dir/p.toml:9") && e.contains("at_passes must list passes in 1..=4"),
        "{e}"
    );
}

//! Every error says what to fix: pipeline values from `--set` are blamed on
//! the argument, schema words are the user's, typos get a suggestion, files
//! that are not there are named with the line that names them, and bad
//! arguments exit with 2 instead of printing nonsense.

mod common;
use common::*;
use std::path::Path;

const GOOD: &str = r#"[pipeline]
output_dir = "out"
[load]
scene = "s.scn"
[render]
passes = 2
width = 8
height = 8
[tonemap]
exposure = 0.0
[[export]]
path = "a.png"
"#;

/// `snell ARGS…`: (exit code, stdout, stderr).
fn run(args: &[&str], dir: &Path) -> (Option<i32>, String, String) {
    let o = snell().args(args).current_dir(dir).output().unwrap();
    (
        o.status.code(),
        String::from_utf8_lossy(&o.stdout).into_owned(),
        String::from_utf8_lossy(&o.stderr).into_owned(),
    )
}

#[test]
fn a_value_from_set_is_blamed_on_the_argument_not_the_file() {
    for (set, says) in [
        ("tonemap.exposure=inf", "tonemap.exposure must be a finite"),
        ("render.pass_timeout=-1", "render.pass_timeout must be"),
        (
            "pipeline.checkpoint_seconds=nan",
            "pipeline.checkpoint_seconds",
        ),
        ("render.passes=0", "render.passes must be"),
    ] {
        let e = parse_error(GOOD, &[set]);
        assert!(e.starts_with(&format!("--set {set}: ")), "{e}");
        assert!(e.contains(says) && !e.contains("p.toml"), "{e}");
    }
    // The same value written in the file names the file and its line.
    let e = parse_error(&GOOD.replace("exposure = 0.0", "exposure = inf"), &[]);
    assert!(e.starts_with("dir/p.toml:10: tonemap.exposure"), "{e}");
}

#[test]
fn schema_errors_use_the_users_words() {
    let e = parse_error(GOOD, &["render=3"]);
    assert!(
        e.starts_with("--set render=3:") && e.contains("expected a table of keys"),
        "{e}"
    );
    assert!(!e.contains("RenderSection"), "{e}");
    // Numbers and lists in words, not Rust's type names.
    for (file, sets, says) in [
        (
            GOOD.replace("passes = 2", "passes = \"two\""),
            &[][..],
            "expected a whole number from 0 to 4294967295",
        ),
        (
            GOOD.to_string(),
            &["render.seed=-1"][..],
            "expected a whole number, 0 or more",
        ),
        (
            GOOD.to_string(),
            &["render.width=1e3"][..],
            "expected a whole number",
        ),
        (
            GOOD.replace("exposure = 0.0", "exposure = \"bright\""),
            &[][..],
            "expected a number",
        ),
        (
            GOOD.replace("[[export]]", "[export]"),
            &[][..],
            "expected a list",
        ),
    ] {
        let e = parse_error(&file, sets);
        assert!(e.contains(says), "{e}");
        for rust in ["u32", "u64", "f32", "sequence"] {
            assert!(!e.contains(&format!("expected {rust}")), "{e}");
        }
    }
}

#[test]
fn typos_get_the_nearest_name() {
    let e = parse_error(&GOOD.replace("passes = 2", "pases = 2"), &[]);
    assert!(e.contains("did you mean `passes`?"), "{e}");
    let e = parse_error(GOOD, &["tonemap.operator=acse"]);
    assert!(e.contains("did you mean `aces`?"), "{e}");
    let e = parse_error(GOOD, &["render.integrater=path"]);
    assert!(e.contains("did you mean `integrator`?"), "{e}");
    // Nothing near: no suggestion, just the list.
    let e = parse_error(GOOD, &["tonemap.operator=filmic"]);
    assert!(
        e.contains("expected one of") && !e.contains("did you mean"),
        "{e}"
    );
}

#[test]
fn a_plugin_name_typo_is_named_where_it_is_written_with_a_suggestion() {
    let dir = tempdir();
    write(dir.path(), "s.scn", &room_scene(8, 8));
    write(
        dir.path(),
        "p.toml",
        &GOOD.replace("[tonemap]", "[materials]\nbrdf = \"difuse\"\n[tonemap]"),
    );
    let (code, _, e) = run(&["validate", "p.toml"], dir.path());
    assert_eq!(code, Some(2), "{e}");
    assert!(
        e.contains("p.toml:10 [materials.brdf]") && e.contains("did you mean `diffuse`?"),
        "{e}"
    );
    let (code, _, e) = run(
        &["validate", "p.toml", "--set", "render.integrator=pth"],
        dir.path(),
    );
    assert_eq!(code, Some(2), "{e}");
    assert!(
        e.contains("--set render.integrator=pth") && e.contains("did you mean `path`?"),
        "{e}"
    );
}

#[test]
fn a_missing_scene_names_the_pipeline_line_and_key() {
    let dir = tempdir();
    write(dir.path(), "p.toml", GOOD);
    let (code, _, e) = run(&["validate", "p.toml"], dir.path());
    assert_eq!(code, Some(2), "{e}");
    assert!(
        e.contains("p.toml:4 [load.scene]") && e.contains("cannot read scene `s.scn`"),
        "{e}"
    );
    // A number where only a file fits is a file's name, as a bare word is.
    let (code, _, e) = run(
        &["validate", "p.toml", "--set", "load.scene=123"],
        dir.path(),
    );
    assert_eq!(code, Some(2), "{e}");
    assert!(
        e.contains("--set load.scene=123: cannot read scene `123`"),
        "{e}"
    );
    // A directory, or a device, named from `--set`: blamed on the argument.
    for (scene, says) in [
        (".", "is a directory, not a scene file"),
        ("/dev/null", "is not a regular file"),
    ] {
        let set = format!("load.scene={scene}");
        let (code, _, e) = run(&["validate", "p.toml", "--set", &set], dir.path());
        assert_eq!(code, Some(2), "{e}");
        assert!(
            e.contains(&format!("--set {set}")) && e.contains(says),
            "{e}"
        );
    }
}

/// A map that cannot light the render is blamed on the line and key that
/// name it, or on the `--set` argument.
#[test]
fn an_environment_map_error_names_where_the_map_is_named() {
    let dir = tempdir();
    write(dir.path(), "s.scn", &room_scene(8, 8));
    write(dir.path(), "bad.exr", "not an image");
    let file = format!("{GOOD}[environment]\nmap = \"bad.exr\"\n");
    write(dir.path(), "p.toml", &file);
    let (code, _, e) = run(&["validate", "p.toml"], dir.path());
    assert_eq!(code, Some(2), "{e}");
    assert!(
        e.contains("p.toml:14 [environment.map]: environment map"),
        "{e}"
    );
    let (code, _, e) = run(
        &["validate", "p.toml", "--set", "environment.map=nothere.exr"],
        dir.path(),
    );
    assert_eq!(code, Some(2), "{e}");
    assert!(
        e.contains("--set environment.map=nothere.exr: environment map"),
        "{e}"
    );
}

/// A plugin directory that is not there is said, not silently skipped.
#[test]
fn a_plugin_directory_that_is_not_there_is_a_warning() {
    let dir = tempdir();
    write(dir.path(), "s.scn", &room_scene(8, 8));
    let file = GOOD.replace("[pipeline]\n", "[pipeline]\nplugin_dirs = [\"nothere\"]\n");
    write(dir.path(), "p.toml", &file);
    let (code, out, e) = run(&["validate", "p.toml"], dir.path());
    assert_eq!(code, Some(0), "{out}{e}");
    assert!(
        (out.clone() + &e).contains("nothere is not a directory: no plugins are looked for there"),
        "{out}{e}"
    );
}

/// A `screen` within its per-side range but past the image limit names
/// the scene's line as the size's source and the limit.
#[test]
fn an_image_too_large_says_where_its_size_comes_from() {
    let dir = tempdir();
    write(
        dir.path(),
        "s.scn",
        &room_scene(8, 8).replacen("screen 8 8", "screen 16384 16384", 1),
    );
    let file = GOOD.replace("width = 8\nheight = 8\n", "");
    write(dir.path(), "p.toml", &file);
    let (code, _, e) = run(&["validate", "p.toml"], dir.path());
    assert_eq!(code, Some(2), "{e}");
    assert!(
        e.contains("16384 × 16384 (from the `screen` line of")
            && e.contains("at most 67108864 pixels"),
        "{e}"
    );
}

#[test]
fn scene_errors_print_colours_as_written_and_empty_meshes_fail() {
    let dir = tempdir();
    write(dir.path(), "p.toml", GOOD);
    write(
        dir.path(),
        "s.scn",
        "screen 8 8\nbrdf -0.8 0.5 0.5  0 0 0  0\nsphere 0 0 0 1\n",
    );
    let (code, _, e) = run(&["validate", "p.toml"], dir.path());
    assert_eq!(code, Some(2), "{e}");
    assert!(
        e.contains("got (-0.8, 0.5, 0.5)") && !e.contains("Rgb {"),
        "{e}"
    );
    // An OBJ with vertices but no faces, placed by a `mesh` line.
    write(dir.path(), "empty.obj", "v 0 0 0\nv 1 0 0\n");
    write(
        dir.path(),
        "s.scn",
        "screen 8 8\nlight 1 1 1\nsphere 0 2 0 0.2\nbrdf 0.5 0.5 0.5 0 0 0 0\nmesh empty.obj 0 0 0 1\n",
    );
    let (code, _, e) = run(&["validate", "p.toml"], dir.path());
    assert_eq!(code, Some(2), "{e}");
    assert!(
        e.contains("s.scn:5") && e.contains("has no triangles"),
        "{e}"
    );
}

#[test]
fn a_gltf_with_a_missing_buffer_names_the_buffer_file() {
    let dir = tempdir();
    write(
        dir.path(),
        "m.gltf",
        r#"{"asset":{"version":"2.0"},"scenes":[{"nodes":[]}],"scene":0,
            "buffers":[{"uri":"geometry.bin","byteLength":36}]}"#,
    );
    write(dir.path(), "p.toml", &GOOD.replace("s.scn", "m.gltf"));
    let (code, _, e) = run(&["validate", "p.toml"], dir.path());
    assert_eq!(code, Some(2), "{e}");
    assert!(
        e.contains("m.gltf") && e.contains("buffer 0 `geometry.bin`"),
        "{e}"
    );
}

/// A glTF whose numbers cannot be used is refused naming the part: an
/// accessor that reads past its buffer (it was skipped, leaving "no
/// shapes"), an emission past f32 (the emitter vanished), a missing image.
#[test]
fn a_broken_gltf_names_the_accessor_material_or_image() {
    // One triangle: (0, 0, 0), (1, 0, 0), (0, 1, 0) as 36 bytes.
    let tri = "AAAAAAAAAAAAAAAAAACAPwAAAAAAAAAAAAAAAAAAgD8AAAAA";
    let gltf = |count: u32, material: &str| {
        format!(
            r#"{{"asset":{{"version":"2.0"}},"scene":0,"scenes":[{{"nodes":[0]}}],
            "nodes":[{{"mesh":0}}],
            "meshes":[{{"primitives":[{{"attributes":{{"POSITION":0}},"material":0}}]}}],
            "materials":[{material}],
            "buffers":[{{"uri":"data:application/octet-stream;base64,{tri}","byteLength":36}}],
            "bufferViews":[{{"buffer":0,"byteLength":36}}],
            "accessors":[{{"bufferView":0,"componentType":5126,"count":{count},"type":"VEC3",
                "min":[0,0,0],"max":[1,1,0]}}],
            "textures":[{{"source":0}}],"images":[{{"uri":"nothere.png"}}]}}"#
        )
    };
    for (file, says) in [
        (
            gltf(100, "{}"),
            "mesh 0 primitive 0: POSITION accessor 0 (100 items) reads past the end",
        ),
        (
            gltf(3, r#"{"emissiveFactor":[1e40,1,1]}"#),
            "material `material0`: emissiveFactor [inf, 1.0, 1.0]",
        ),
        (
            gltf(
                3,
                r#"{"pbrMetallicRoughness":{"baseColorTexture":{"index":0}}}"#,
            ),
            "image 0: `nothere.png`: no file",
        ),
    ] {
        let dir = tempdir();
        write(dir.path(), "m.gltf", &file);
        write(dir.path(), "p.toml", &GOOD.replace("s.scn", "m.gltf"));
        let (code, _, e) = run(&["validate", "p.toml"], dir.path());
        assert_eq!(code, Some(2), "{e}");
        assert!(e.contains("m.gltf") && e.contains(says), "{e}");
    }
    // A percent-escaped image name is the crate's to decode: it loads.
    let dir = tempdir();
    let file = gltf(
        3,
        r#"{"pbrMetallicRoughness":{"baseColorTexture":{"index":0}}}"#,
    )
    .replace("nothere.png", "t%C3%A9x%20a.png");
    write(dir.path(), "m.gltf", &file);
    let tonemap = snell::image::tonemap::ToneMap {
        operator: snell::image::tonemap::Operator::Linear,
        exposure: 0.0,
    };
    snell::image::export::write_png(
        &dir.path().join("téx a.png"),
        2,
        2,
        &[[0.5; 3]; 4],
        &tonemap,
    )
    .unwrap();
    write(dir.path(), "p.toml", &GOOD.replace("s.scn", "m.gltf"));
    let (code, out, e) = run(&["validate", "p.toml"], dir.path());
    assert_eq!(code, Some(0), "{out}{e}");
}

#[test]
fn a_display_server_that_cannot_be_an_address_is_an_argument_error() {
    let dir = tempdir();
    write(dir.path(), "s.scn", &room_scene(8, 8));
    write(dir.path(), "p.toml", GOOD);
    let (code, _, e) = run(
        &[
            "run",
            "p.toml",
            "--headless",
            "--display-server",
            "nonsense",
        ],
        dir.path(),
    );
    assert_eq!(code, Some(2), "{e}");
    assert!(e.contains("HOST:PORT"), "{e}");
    assert!(!dir.path().join("out").exists(), "nothing rendered");
}

/// A mistyped thread count is refused at once (100000 threads took
/// minutes and gigabytes to start, deaf to signals, before a pass ran).
#[test]
fn a_thread_count_past_the_limit_is_an_argument_error() {
    let dir = tempdir();
    write(dir.path(), "s.scn", &room_scene(8, 8));
    write(dir.path(), "p.toml", GOOD);
    for cmd in [
        &["run", "p.toml", "--headless"][..],
        &["converge", "p.toml"],
    ] {
        let args = [cmd, &["--threads", "100000"]].concat();
        let (code, _, e) = run(&args, dir.path());
        assert_eq!(code, Some(2), "{e}");
        assert!(
            e.contains("--threads 100000 is more than snell starts (at most 1024"),
            "{e}"
        );
    }
    assert!(!dir.path().join("out").exists(), "nothing rendered");
}

#[test]
fn brdf_queries_refuse_bad_parameters_and_zero_directions() {
    let dir = tempdir();
    for plugin in ["diffuse", "ggx", "phong", "beckmann", "gltf-pbr"] {
        for bad in ["kd=nan", "kd=-1", "ks=-0.5", "kt=inf", "alpha=-1", "ior=0"] {
            let (code, out, e) = run(
                &[
                    "brdf",
                    plugin,
                    "--param",
                    bad,
                    "eval",
                    "--wo",
                    "0,0,1",
                    "--wi",
                    "0,0.6,0.8",
                ],
                dir.path(),
            );
            assert_eq!(code, Some(2), "{plugin} {bad}: {out}{e}");
            assert!(e.contains(&format!("--param {bad}")), "{plugin} {bad}: {e}");
        }
        let (code, _, e) = run(
            &["brdf", plugin, "eval", "--wo", "0,0,0", "--wi", "0,0,1"],
            dir.path(),
        );
        assert_eq!(code, Some(2), "{e}");
        assert!(e.contains("a direction cannot be zero"), "{e}");
    }
}

#[test]
fn the_seed_materials_refuse_negative_or_nan_parameters_themselves() {
    // Another host may not check: the plugin's own create does.
    use snell::plugin::{self, Kind, OwnedParams};
    use snell_plugin::{MaterialParams, Rgb};
    let dirs = plugin::search_dirs(&[]);
    let none = OwnedParams::from_table(&toml::Table::new()).unwrap();
    let good = MaterialParams {
        kd: Rgb::splat(0.5),
        ks: Rgb::splat(0.04),
        alpha: 100.0,
        kt: Rgb::BLACK,
        ior: 1.5,
        attenuation: Rgb::BLACK,
    };
    for name in ["ggx", "phong", "beckmann", "diffuse"] {
        let p = plugin::find(name, Kind::Brdf, &dirs, false).unwrap();
        assert!(p.create_brdf(&good, &none).is_ok());
        for bad in [
            MaterialParams {
                kd: Rgb::new(-1.0, 0.5, 0.5),
                ..good
            },
            MaterialParams {
                kd: Rgb::splat(f32::NAN),
                ..good
            },
        ] {
            let e = p
                .create_brdf(&bad, &none)
                .err()
                .unwrap_or_else(|| panic!("{name} took {bad:?}"))
                .to_string();
            assert!(e.contains("Kd must be finite and >= 0"), "{name}: {e}");
        }
    }
}

#[test]
fn a_render_too_big_for_the_memory_left_is_refused_with_the_figures() {
    let dir = tempdir();
    write(dir.path(), "s.scn", &room_scene(8, 8));
    write(dir.path(), "p.toml", GOOD);
    let (code, out, e) = run(&["validate", "p.toml"], dir.path());
    assert_eq!(code, Some(0), "{e}");
    assert!(
        out.contains("memory ") && out.contains("checkpoint file"),
        "{out}"
    );
    // SNELL_MEMORY_LIMIT stands in for a machine with 1 MB left.
    for cmd in [
        &["validate", "p.toml"][..],
        &["run", "p.toml", "--headless"][..],
    ] {
        let o = snell()
            .args(cmd)
            .args(["--set", "render.width=1024", "--set", "render.height=1024"])
            .env("SNELL_MEMORY_LIMIT", "1000000")
            .current_dir(dir.path())
            .output()
            .unwrap();
        let e = String::from_utf8_lossy(&o.stderr);
        assert_eq!(o.status.code(), Some(2), "{e}");
        assert!(
            e.contains("a 1024 × 1024 render needs") && e.contains("977 KiB available"),
            "{e}"
        );
    }
    assert!(!dir.path().join("out/a.png").exists());
}

#[test]
fn help_says_what_each_exit_code_means() {
    for args in [&["--help"][..], &["run", "--help"][..]] {
        let o = snell().args(args).output().unwrap();
        let text = ok_stdout(&o);
        for code in [
            "0    done",
            "1    a failure",
            "2    bad input",
            "130  stopped by `q`",
        ] {
            assert!(text.contains(code), "{args:?}: no {code:?} in\n{text}");
        }
    }
}

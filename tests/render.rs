//! End-to-end renders that assert numbers: the default pipeline, the
//! furnace test, plugin swapping, determinism and scale invariance.

mod common;
use common::*;

#[test]
fn default_pipeline_renders_tiny_without_nan() {
    let dir = tempdir();
    let out = dir.path().join("out");
    let status = snell()
        .args([
            "run",
            "pipelines/cornell.toml",
            "--set",
            "render.passes=2",
            "--set",
            "render.width=40",
        ])
        .args(["--set", "render.height=30", "--headless", "--out"])
        .arg(&out)
        .current_dir(root())
        .output()
        .unwrap();
    let stdout = String::from_utf8_lossy(&status.stdout);
    assert!(
        status.status.success(),
        "{stdout}\n{}",
        String::from_utf8_lossy(&status.stderr)
    );
    assert!(stdout.contains("pass 2/2"), "{stdout}");
    assert!(
        stdout.contains("wrote") && stdout.contains("cornell.png"),
        "{stdout}"
    );
    let (w, h, px) = snell::image::read::read_exr(&out.join("cornell.exr")).unwrap();
    assert_eq!((w, h), (40, 30));
    assert!(
        px.iter()
            .all(|p| p.iter().all(|c| c.is_finite() && *c >= 0.0))
    );
    let mean: f32 = px.iter().map(|p| p[0] + p[1] + p[2]).sum::<f32>() / (3 * px.len()) as f32;
    assert!(
        mean > 0.05,
        "the default scene is nearly black: mean {mean}"
    );
    let png = image::open(out.join("cornell.png")).unwrap();
    assert_eq!((png.width(), png.height()), (40, 30));
}

/// A closed emitter of radiance 1 around the camera and a diffuse sphere of
/// albedo 0.5: the sphere must converge to exactly 0.5, the walls are 1.
const FURNACE: &str = "
screen 32 32
camera 0 0 0 0.5
light 1 1 1
box -5 -5 -5  10 10 10
brdf 0.5 0.5 0.5  0 0 0  0
sphere 0 0 -3 1
";

fn check_furnace(brdf: &str, expected: f64) {
    let dir = tempdir();
    let p = scene_pipeline(dir.path(), "furnace.scn", FURNACE, 256, 32, 32, brdf);
    let film = render_film(&p, &[]);
    // The central 8 x 8 pixels all see the sphere.
    for c in 0..3 {
        let (mean, se) = film.region_mean(12, 12, 20, 20, c);
        assert!(
            (mean - expected).abs() < 4.0 * se && se < 0.01,
            "{brdf}: channel {c}: {mean} ± {se}, expected {expected}"
        );
    }
    // The corners see the emitter directly: exactly 1.
    for (x, y) in [(0, 0), (31, 0), (0, 31), (31, 31)] {
        let m = film.pixels[y * 32 + x].mean();
        assert_eq!(m, [1.0; 3]);
    }
}

#[test]
fn furnace_converges_to_albedo() {
    check_furnace("diffuse", 0.5);
}

#[test]
fn swapping_the_brdf_plugin_is_one_line() {
    // Same scene, same host binary, another plugin by name: half the albedo.
    check_furnace("test-half-lambert", 0.25);
}

#[test]
fn identical_bytes_for_one_and_two_threads() {
    let dir = tempdir();
    let mut outputs = Vec::new();
    for threads in ["1", "2"] {
        let out = dir.path().join(format!("t{threads}"));
        let o = snell()
            .args([
                "run",
                "pipelines/cornell.toml",
                "--set",
                "render.passes=3",
                "--set",
                "render.width=48",
            ])
            .args([
                "--set",
                "render.height=36",
                "--headless",
                "--threads",
                threads,
                "--out",
            ])
            .arg(&out)
            .current_dir(root())
            .output()
            .unwrap();
        assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
        outputs.push((
            std::fs::read(out.join("cornell.exr")).unwrap(),
            std::fs::read(out.join("cornell.png")).unwrap(),
        ));
    }
    assert!(
        outputs[0].0 == outputs[1].0,
        "EXR differs between 1 and 2 threads"
    );
    assert!(
        outputs[0].1 == outputs[1].1,
        "PNG differs between 1 and 2 threads"
    );
}

/// A small room with every shape kind, scaled by `s` about the origin,
/// then moved by `t` along every axis (dimensions are multiples of 1/128,
/// so the room moved by 1e5 is exactly representable in f32).
fn scaled_room(s: f32, t: f32) -> String {
    let v = |x: f32| x * s + t;
    let d = |x: f32| x * s;
    format!(
        "screen 24 24
camera {t} {c1} {c3} 0.5
brdf 0.7 0.7 0.7 0 0 0 0
box {m} {z} {m}  {two} {two} {two}
light 8 8 8
sphere {t} {l} {t} {lr}
brdf 0.3 0.6 0.3 0 0 0 0
cylinder {cx} {z} {t}  0 {h} 0  {r}
sphere {sx} {ry} {t} {r}
",
        c1 = v(1.0),
        c3 = v(0.9921875),
        m = v(-1.0),
        z = v(0.0),
        two = d(2.0),
        l = v(1.703125),
        lr = d(0.1484375),
        cx = v(-0.3984375),
        h = d(0.796875),
        r = d(0.296875),
        ry = v(0.296875),
        sx = v(0.453125),
    )
}

#[test]
fn scaled_scenes_render_the_same() {
    let dir = tempdir();
    // Scaled by 1e-4 .. 1e4 (ray offsets must follow; self-hits would show
    // as lost energy), and moved 1e5 away from the origin, where an f32 ulp
    // is 8e-3, 0.4% of the room (camera-relative rendering keeps it exact).
    let films: Vec<_> = [(1.0, 0.0), (1e-4, 0.0), (1e-3, 0.0), (1e4, 0.0), (1.0, 1e5)]
        .iter()
        .enumerate()
        .map(|(i, (s, t))| {
            let name = format!("room{i}.scn");
            write(dir.path(), &name, &scaled_room(*s, *t));
            let p = write(
                dir.path(),
                &format!("p{i}.toml"),
                &pipeline_text(&name, 64, 24, 24, "diffuse"),
            );
            render_film(&p, &[])
        })
        .collect();
    // Compare 6 x 6 blocks of the image within 4 combined standard errors.
    let mut worst: f64 = 0.0;
    for (k, film) in films.iter().enumerate().skip(1) {
        for by in 0..4 {
            for bx in 0..4 {
                let (x0, y0) = (bx * 6, by * 6);
                for c in 0..3 {
                    let (a, sa) = films[0].region_mean(x0, y0, x0 + 6, y0 + 6, c);
                    let (b, sb) = film.region_mean(x0, y0, x0 + 6, y0 + 6, c);
                    let z = (a - b).abs() / (sa * sa + sb * sb).sqrt().max(1e-9);
                    worst = worst.max(z);
                    assert!(
                        z < 4.0 || (a - b).abs() < 1e-6,
                        "variant {k}, block ({bx},{by}) channel {c}: {a} vs {b} (z = {z})"
                    );
                }
            }
        }
    }
    eprintln!("largest z-score across scales: {worst:.2}");
}

#[test]
fn nan_free_sphere_light_seen_from_inside() {
    // Shading points inside a sphere light use area sampling (no cone exists).
    let dir = tempdir();
    let p = scene_pipeline(
        dir.path(),
        "inside.scn",
        "screen 16 16\ncamera 0 0 0 0.5\nlight 1 1 1\nsphere 0 0 0 10\nbrdf 0.5 0.5 0.5 0 0 0 0\nsphere 0 0 -3 1\n",
        128,
        16,
        16,
        "diffuse",
    );
    let film = render_film(&p, &[]);
    let (mean, se) = film.region_mean(6, 6, 10, 10, 1);
    assert!((mean - 0.5).abs() < 4.0 * se, "{mean} ± {se}");
}

#[test]
fn nan_samples_are_dropped_counted_and_reported() {
    let dir = tempdir();
    let p = scene_pipeline(
        dir.path(),
        "s.scn",
        "screen 8 8\ncamera 0 0 0 0.5\nlight 1 1 1\nbox -5 -5 -5 10 10 10\nbrdf 0.5 0.5 0.5 0 0 0 0\nsphere 0 0 -3 1\n",
        2,
        8,
        8,
        "test-half-lambert",
    );
    let o = snell()
        .arg("run")
        .arg(&p)
        .args(["--headless", "--set", "materials.params.poison=true"])
        .output()
        .unwrap();
    let stdout = ok_stdout(&o);
    assert!(
        stdout.contains("dropped") && stdout.contains("NaN/Inf"),
        "{stdout}"
    );
    let (_, _, px) = snell::image::read::read_exr(&dir.path().join("out/image.exr")).unwrap();
    assert!(px.iter().flatten().all(|c| c.is_finite()));
    // Pixels that see the sphere lost every sample; the walls kept theirs (exactly 1).
    assert_eq!(px[0], [1.0; 3]);
    // No temporary files are left behind by the atomic writes.
    let leftovers: Vec<_> = std::fs::read_dir(dir.path().join("out"))
        .unwrap()
        .filter_map(|e| e.ok())
        .filter(|e| e.file_name().to_string_lossy().starts_with('.'))
        .collect();
    assert!(leftovers.is_empty());
}

/// Records the AOV films the runner renders for the dashboard.
struct AovRecorder(Vec<(String, snell::render::film::Film)>, u32);

impl snell::pipeline::run::Observer for AovRecorder {
    fn stage_done(&mut self, _: snell::pipeline::run::Stage, _: std::time::Duration, _: &str) {}
    fn warning(&mut self, w: &str) {
        panic!("unexpected warning: {w}");
    }
    fn pass_done(
        &mut self,
        _: &snell::render::PassStats,
        _: &snell::render::film::Film,
    ) -> snell::render::Control {
        assert_eq!(self.0.len(), 2, "AOVs arrive before the first pass");
        self.1 += 1;
        snell::render::Control::Continue
    }
    fn aovs(&mut self, films: &[(&str, snell::render::film::Film)]) {
        self.0 = films
            .iter()
            .map(|(n, f)| (n.to_string(), f.clone()))
            .collect();
    }
}

#[test]
fn dashboard_aov_previews_show_albedo_and_normals() {
    // A diffuse wall (Kd 0.25, 0.5, 0.75) filling the view, facing the camera.
    let dir = tempdir();
    let p = scene_pipeline(
        dir.path(),
        "s.scn",
        "screen 8 8\ncamera 0 0 2 0.2\nbrdf 0.25 0.5 0.75 0 0 0 0\nbox -5 -5 -1 10 10 0.5\nlight 1 1 1\nsphere 0 0 5 0.5\n",
        2,
        8,
        8,
        "diffuse",
    );
    let pipeline = snell::pipeline::Pipeline::load(&p, &[]).unwrap();
    let opts = snell::pipeline::run::RunOptions {
        aov_previews: true,
        out: Some(dir.path().join("out")),
        ..Default::default()
    };
    let mut rec = AovRecorder(Vec::new(), 0);
    snell::pipeline::run::run(&pipeline, &opts, &mut rec).unwrap();
    assert_eq!(rec.1, 2);
    let names: Vec<&str> = rec.0.iter().map(|(n, _)| n.as_str()).collect();
    assert_eq!(names, ["albedo", "normals"]);
    // Lambert albedo is exact per sample; the remapped normal of +Z is (0.5, 0.5, 1).
    for px in &rec.0[0].1.pixels {
        let m = px.mean();
        assert!(
            (m[0] - 0.25).abs() < 1e-6 && (m[2] - 0.75).abs() < 1e-6,
            "{m:?}"
        );
    }
    for px in &rec.0[1].1.pixels {
        let m = px.mean();
        assert!(
            (m[0] - 0.5).abs() < 1e-5 && (m[2] - 1.0).abs() < 1e-5,
            "{m:?}"
        );
    }
}

/// The AVX2 node test and obvhs's find the same hits: the shipped pipelines
/// render to the same bits with either. (On a CPU without AVX2 both runs take
/// the baseline test; `src/accel/wide.rs` compares the tests node by node.)
#[test]
fn wide_and_baseline_node_tests_render_the_same_bits() {
    for (pipeline, exr) in [
        ("pipelines/cornell.toml", "cornell.exr"),
        ("pipelines/seed-ggx.toml", "seed-ggx.exr"),
    ] {
        let render = |simd: &str| {
            let dir = tempdir();
            let out = dir.path().join("out");
            let o = snell()
                .args(["run", pipeline, "--headless", "--out"])
                .arg(&out)
                .args(["--set", "render.passes=3", "--set", "render.width=40"])
                .args(["--set", "render.height=30"])
                .env("SNELL_SIMD", simd)
                .current_dir(root())
                .output()
                .unwrap();
            ok_stdout(&o);
            snell::image::read::read_exr(&out.join(exr)).unwrap().2
        };
        let (base, wide) = (render("baseline"), render("auto"));
        assert!(base.iter().any(|p| p[0] > 0.0), "{pipeline}: black image");
        assert!(base == wide, "{pipeline}: the node tests disagree");
    }
}

#[test]
fn unwritable_outputs_are_refused_before_rendering() {
    use std::os::unix::fs::PermissionsExt;
    let dir = tempdir();
    let p = scene_pipeline(dir.path(), "s.scn", &room_scene(8, 8), 2, 8, 8, "diffuse");
    let refused = |out: &std::path::Path, want: &str| {
        let o = run_headless(&p, out, &[]);
        let (so, se) = (
            String::from_utf8_lossy(&o.stdout),
            String::from_utf8_lossy(&o.stderr),
        );
        assert_eq!(o.status.code(), Some(2), "{so}{se}");
        assert!(se.contains(want) && !so.contains("pass 1/"), "{so}{se}");
    };
    // `--out` naming a file, or a directory below one.
    let file = write(dir.path(), "a-file", "x");
    refused(&file, "exists and is not a directory");
    refused(&file.join("sub"), "cannot be created");
    // A read-only export (root may write it, but the user said not to).
    let out = dir.path().join("out");
    std::fs::create_dir_all(&out).unwrap();
    let image = write(&out, "image.exr", "old");
    std::fs::set_permissions(&image, std::fs::Permissions::from_mode(0o444)).unwrap();
    refused(&out, "image.exr is read-only");
    assert_eq!(std::fs::read_to_string(&image).unwrap(), "old");
    // The files a run writes besides its exports: the preview and status.
    for f in ["preview.png", "status.json"] {
        let out = dir.path().join(format!("out-{f}"));
        std::fs::create_dir_all(out.join(f)).unwrap();
        refused(
            &out,
            &format!("{f} is a directory, not a file it can replace"),
        );
    }
    // `snell validate` says the same, without creating anything.
    let p2 = write(
        dir.path(),
        "v.toml",
        &std::fs::read_to_string(&p)
            .unwrap()
            .replace("output_dir = \"out\"", "output_dir = \"a-file/sub\""),
    );
    let o = snell().arg("validate").arg(&p2).output().unwrap();
    assert_eq!(
        o.status.code(),
        Some(2),
        "{}",
        String::from_utf8_lossy(&o.stdout)
    );
    assert!(String::from_utf8_lossy(&o.stderr).contains("not a directory"));
    // The same export twice is an error naming the line.
    let p3 = write(
        dir.path(),
        "d.toml",
        &(std::fs::read_to_string(&p).unwrap() + "[[export]]\npath = \"image.exr\"\n"),
    );
    let o = snell().arg("validate").arg(&p3).output().unwrap();
    let e = String::from_utf8_lossy(&o.stderr);
    assert!(
        o.status.code() == Some(2) && e.contains("exported twice") && e.contains("d.toml:"),
        "{e}"
    );
}

#[test]
fn an_immutable_output_is_refused_before_rendering() {
    let dir = tempdir();
    let p = scene_pipeline(dir.path(), "s.scn", &room_scene(8, 8), 2, 8, 8, "diffuse");
    let out = dir.path().join("out");
    std::fs::create_dir_all(&out).unwrap();
    let image = write(&out, "image.exr", "old");
    let chattr = |flag: &str| {
        std::process::Command::new("chattr")
            .arg(flag)
            .arg(&image)
            .output()
            .is_ok_and(|o| o.status.success())
    };
    if !chattr("+i") {
        eprintln!(
            "skipped: chattr +i does not work here (not root, or the file system has no such flag)"
        );
        return;
    }
    let o = run_headless(&p, &out, &[]);
    chattr("-i");
    let e = String::from_utf8_lossy(&o.stderr);
    assert_eq!(o.status.code(), Some(2), "{e}");
    assert!(e.contains("image.exr cannot be replaced"), "{e}");
    assert_eq!(std::fs::read_to_string(&image).unwrap(), "old");
}

#[test]
fn a_stop_asked_of_one_run_does_not_stop_the_next() {
    use snell::pipeline::Pipeline;
    use snell::pipeline::run::{self, RunOptions};
    use std::sync::atomic::Ordering;
    let dir = tempdir();
    let file = scene_pipeline(dir.path(), "s.scn", &room_scene(8, 8), 3, 8, 8, "diffuse");
    let p = Pipeline::load(&file, &[]).unwrap();
    // Each run has its own controls: a stop asked of one is not left over.
    let stopped = RunOptions::default();
    stopped.controls.stop.store(true, Ordering::Relaxed);
    let r = run::run(&p, &stopped, &mut Quiet).unwrap();
    assert!(r.stopped && r.passes == 1, "{r:?}");
    let next = RunOptions {
        fresh: true,
        ..RunOptions::default()
    };
    let r = run::run(&p, &next, &mut Quiet).unwrap();
    assert!(!r.stopped && r.passes == 3, "{r:?}");
}

/// The image does not depend on how many camera samples one integrator
/// call carries (ABI v1.6 `li_n`): one at a time (`li`), five (so a band's
/// last call is short) and sixteen render the same film (every pixel's
/// sums equal) for the shipped integrators whose `li_n` hands its lanes'
/// camera rays to the host's `trace_n` (ABI v1.7), which traces them in
/// packets (rays from one point) and reads the records after the traces:
/// a smooth-shaded mesh in the room gives the records a mesh's attributes.
#[test]
fn any_batch_width_renders_the_same_image() {
    use snell::pipeline::Pipeline;
    use snell::pipeline::run::{self, RunOptions};
    use snell::render::film::Film;
    use snell::render::{self, Control, Job};
    let dir = tempdir();
    // The bench's bumpy sphere (smooth normals: the OBJ has none) in the room.
    write(
        dir.path(),
        "bumpy.obj",
        &snell::bench::bumpy_sphere_obj(800),
    );
    let scene = room_scene(22, 6) + "brdf 0.9 0.5 0.2 0 0 0 0\nmesh bumpy.obj -0.4 0.5 -0.3 0.3\n";
    let p = scene_pipeline(dir.path(), "room.scn", &scene, 3, 22, 6, "diffuse");
    for integrator in ["path", "direct", "bsdf", "depth", "normals", "albedo"] {
        let sets = [format!("render.integrator=\"{integrator}\"")];
        let pl = Pipeline::load(&p, &sets).unwrap();
        let mut prep = run::prepare(&pl, &RunOptions::default(), &mut Quiet).unwrap();
        assert!(prep.integrator.li_n.is_some(), "{integrator} has li_n");
        assert!(!prep.world.vertex_normals.is_empty(), "the mesh is flat");
        // The batch entry is the plugins' path: the path kernel would skip it.
        prep.integrator.kernel = None;
        let films = [1, 5, 16].map(|lanes| {
            let job = Job {
                lanes,
                ..prep.job(&pl)
            };
            let mut film = Film::new(prep.width, prep.height);
            render::render(&job, &mut film, 0, &mut |_, _| Control::Continue).unwrap();
            film
        });
        assert!(films[0].pixels.iter().any(|p| p.n > 0));
        assert!(films[0] == films[1], "{integrator}: 5 lanes differ from 1");
        assert!(films[0] == films[2], "{integrator}: 16 lanes differ from 1");
    }
}

/// The host's diffuse kernel stands in for the shipped `path` and `diffuse`
/// plugins only because it renders their film bit for bit: on scenes that
/// reach each of its branches (one sphere light, several lights of mixed
/// shapes, shading normals, emitters inside and behind surfaces, a tiny
/// light, environments) and under every option `path` reads, the film with the kernel
/// equals the film through the plugins, sample counts and all.
#[test]
fn the_diffuse_kernel_renders_the_plugins_bits() {
    let room = root().join("pipelines/cornell.toml");
    let scene = |s: &str| format!("load.scene={}", root().join(s).display());
    let size = ["render.width=24", "render.height=18", "render.passes=3"];
    let mut cases: Vec<Vec<String>> = [
        "scenes/cornell.scn",
        "scenes/two-lights.scn",
        "scenes/hard/coarse-sphere.scn",
        "scenes/hard/light-in-smooth-mesh.scn",
        "scenes/hard/emitter-sphere-plane.scn",
        "scenes/hard/light-in-box.scn",
        "scenes/hard/tiny-light.scn",
        "scenes/hard/veach-mis.scn",
        "scenes/many-lights.scn",
    ]
    .iter()
    .map(|s| vec![scene(s)])
    .collect();
    // Many one-sided lights: the light tree leaves out those turned away.
    cases.push(vec![
        scene("scenes/many-lights.scn"),
        "light.two_sided=false".into(),
    ]);
    // An environment: a uniform one around the room, a map alone.
    cases.push(vec!["environment.color=[0.3, 0.4, 0.5]".into()]);
    cases.push(vec![
        scene("scenes/sky.scn"),
        format!(
            "environment.map={:?}",
            root().join("scenes/sky.exr").display().to_string()
        ),
    ]);
    for opts in PATH_OPTIONS {
        cases.push(vec![format!("render.params.{opts}")]);
    }
    cases.push(vec!["render.sampler=\"independent\"".into()]);
    assert_cases_render_the_plugins_bits(
        &room,
        &size,
        cases,
        snell::render::world::Shading::Lambert,
    );
}

/// With other BRDFs than Lambert's the kernel calls their plugins' batch
/// entries, and follows `li` through media, delta lobes and refraction: on
/// glossy rooms, glass with Beer's law (nested, total internal reflection,
/// a camera inside it, in an emitter), a mirror, glTF's own model, Lambert
/// beside plugins, an environment, and under every option `path` reads,
/// its film is the plugins' film bit for bit.
#[test]
fn the_path_kernel_renders_the_plugins_bits_with_any_brdf() {
    let room = root().join("pipelines/cornell.toml");
    let scene = |s: &str| format!("load.scene={:?}", root().join(s).display().to_string());
    let brdf = |b: &str| format!("materials.brdf={b:?}");
    let size = ["render.width=24", "render.height=18", "render.passes=3"];
    let mut cases: Vec<Vec<String>> = ["ggx", "phong", "beckmann"]
        .iter()
        .map(|b| vec![brdf(b)])
        .collect();
    for s in [
        "scenes/transmission.scn",
        "scenes/hard/beer-slab.scn",
        "scenes/hard/nested-glass.scn",
        "scenes/hard/tir-slab.scn",
        "scenes/hard/glass-camera.scn",
        "scenes/hard/glass-in-emitter.scn",
        "scenes/hard/mirror.scn",
        "scenes/hard/plastic-in-emitter.scn",
    ] {
        cases.push(vec![scene(s), brdf("ggx")]);
    }
    cases.push(vec![scene("scenes/transmission.scn"), brdf("phong")]);
    cases.push(vec![scene("scenes/many-lights.scn"), brdf("ggx")]);
    cases.push(vec![scene("scenes/hard/furnace.gltf"), brdf("gltf-pbr")]);
    cases.push(vec![
        scene("scenes/hard/plastic-in-emitter.gltf"),
        brdf("gltf-pbr"),
    ]);
    // Lambert in the kernel beside two plugins (the room's cylinder and sphere).
    cases.push(vec![
        r#"materials.assign=[{match = "5", brdf = "ggx"}, {match = "6", brdf = "phong"}]"#.into(),
    ]);
    let glass = || vec![scene("scenes/transmission.scn"), brdf("ggx")];
    cases.push([glass(), vec!["environment.color=[0.3, 0.4, 0.5]".into()]].concat());
    cases.push([glass(), vec!["render.sampler=\"independent\"".into()]].concat());
    for opts in PATH_OPTIONS {
        cases.push([glass(), vec![format!("render.params.{opts}")]].concat());
    }
    assert_cases_render_the_plugins_bits(
        &room,
        &size,
        cases,
        snell::render::world::Shading::Plugins,
    );
}

/// Each option of the shipped `path` integrator at a value not its default.
const PATH_OPTIONS: [&str; 10] = [
    "mis=\"balance\"",
    "mis=\"half\"",
    "mis=\"light\"",
    "mis=\"bsdf\"",
    "rr=0.8",
    "rr_depth=0",
    "rr_scale=1",
    "rr_scale=1.3",
    "rr_in_mis=true",
    "max_depth=3",
];

/// [`assert_kernel_renders_the_plugins_bits`] for each of `cases` (with
/// the sets of `size` before its own), which `shading` must render.
fn assert_cases_render_the_plugins_bits(
    room: &std::path::Path,
    size: &[&str],
    cases: Vec<Vec<String>>,
    shading: snell::render::world::Shading,
) {
    for case in cases {
        let sets: Vec<String> = size.iter().map(|s| s.to_string()).chain(case).collect();
        assert_kernel_renders_the_plugins_bits(room, &sets, |prep| {
            assert_eq!(prep.world.shading, shading, "{sets:?}: not that kernel")
        });
    }
}

/// On a mesh too large for the cache the kernel traces its lanes' rays
/// before it reads their hit records (and asks for the records' memory in
/// between); its film is still the plugins' film bit for bit.
#[test]
fn the_diffuse_kernel_reads_large_meshes_records_after_tracing() {
    let dir = tempdir();
    let obj = dir.path().join("bumpy.obj");
    std::fs::write(&obj, snell::bench::bumpy_sphere_obj(40_000)).unwrap();
    // The bench's mesh on a floor under a sphere light, as igea on a floor
    // (smooth normals: the OBJ has none).
    let scene = snell::bench::mesh_scene(dir.path(), &obj, (24, 18)).unwrap();
    let sets = [
        format!("load.scene={}", scene.display()),
        "render.width=24".into(),
        "render.height=18".into(),
        "render.passes=3".into(),
    ];
    let room = root().join("pipelines/cornell.toml");
    assert_kernel_renders_the_plugins_bits(&room, &sets, |prep| {
        assert!(
            prep.world.accel.prefetches() && !prep.world.vertex_normals.is_empty(),
            "the mesh is cached or flat: the test misses the path it is for"
        )
    });
}

/// The kernel runs only where it is the plugins' equal: not for a user's
/// `path`, not when the pipeline asks for the plugins. Lambert is the kernel's own
/// only for the shipped `diffuse`: other BRDFs, a user's `diffuse` among
/// them, and glTF's own model go through their plugins' batch entries.
/// Under an environment light `"auto"` leaves opaque plugin BRDFs to the
/// plugins (where the kernel is slower) but not glass, and `"kernel"` runs
/// it there all the same (though never for a user's `path`).
#[test]
fn the_path_kernel_stays_out_of_scenes_it_does_not_model() {
    use snell::pipeline::Pipeline;
    use snell::pipeline::run::{self, RunOptions};
    use snell::render::kernel;
    let room = root().join("pipelines/cornell.toml");
    // A user's `path` or `diffuse` found before the shipped one: the same
    // code, but not the code the kernel is held to.
    let own = |plugin: &str| {
        let dir = tempdir();
        let name = snell::plugin::file_name(plugin);
        std::fs::copy(
            std::path::Path::new(env!("SNELL_BUILTIN_PLUGIN_DIR")).join(&name),
            dir.path().join(&name),
        )
        .unwrap();
        let set = format!(
            "pipeline.plugin_dirs=[{:?}]",
            dir.path().display().to_string()
        );
        (dir, set)
    };
    let (_path_dir, own_path) = own("path");
    let (_diffuse_dir, own_diffuse) = own("diffuse");
    let gltf = format!(
        "load.scene={:?}",
        root()
            .join("scenes/hard/furnace.gltf")
            .display()
            .to_string()
    );
    use snell::render::world::Shading;
    let sky = "environment.color=[1, 1, 1]".to_string();
    let ggx = "materials.brdf=\"ggx\"".to_string();
    let glass = format!(
        "load.scene={:?}",
        root().join("scenes/transmission.scn").display().to_string()
    );
    let ggx_dielectric = "materials.params.fresnel=\"dielectric\"".to_string();
    for (sets, runs) in [
        (vec!["render.kernel=\"plugins\"".to_string()], None),
        (vec![own_path.clone()], None),
        (vec![own_path, "render.kernel=\"kernel\"".into()], None),
        (vec![], Some(Shading::Lambert)),
        (
            vec!["materials.brdf=\"ggx\"".into()],
            Some(Shading::Plugins),
        ),
        (
            vec![gltf, "materials.brdf=\"gltf-pbr\"".into()],
            Some(Shading::Plugins),
        ),
        (vec![own_diffuse], Some(Shading::Plugins)),
        (vec![sky.clone(), ggx.clone()], None),
        (
            vec![sky.clone(), ggx.clone(), "render.kernel=\"kernel\"".into()],
            Some(Shading::Plugins),
        ),
        (vec![sky.clone()], Some(Shading::Lambert)),
        // Glass keeps paths going under a sky: there the kernel runs.
        (
            vec![sky, glass, ggx, ggx_dielectric],
            Some(Shading::Plugins),
        ),
    ] {
        let p = Pipeline::load(&room, &sets).unwrap_or_else(|e| panic!("{e}"));
        let prep = run::prepare(&p, &RunOptions::default(), &mut Quiet).unwrap();
        let shading = kernel::for_job(&prep.job(&p)).map(|_| prep.world.shading);
        assert_eq!(shading, runs, "{sets:?}");
    }
}

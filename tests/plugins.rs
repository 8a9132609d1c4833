//! Plugin loading: discovery, ABI checks, explicit paths, option errors and
//! a panicking plugin stopping the render cleanly.

mod common;
use common::*;
use snell::plugin::{self, Kind};

fn dirs() -> Vec<std::path::PathBuf> {
    plugin::search_dirs(&[test_plugin_dir()])
}

#[test]
fn shipped_plugins_are_found_and_listed() {
    let d = plugin::find("diffuse", Kind::Brdf, &dirs(), false).unwrap();
    let abi = (snell_plugin::ABI_MAJOR, snell_plugin::ABI_MINOR);
    assert_eq!((d.name.as_str(), d.abi), ("diffuse", abi));
    let p = plugin::find("path", Kind::Integrator, &dirs(), false).unwrap();
    assert_eq!(p.kind, Kind::Integrator);
    let o = snell().arg("plugins").output().unwrap();
    let s = String::from_utf8_lossy(&o.stdout);
    assert!(
        s.contains("brdf")
            && s.contains("diffuse")
            && s.contains("integrator")
            && s.contains("path"),
        "{s}"
    );
    let abi = format!(
        "abi v{}.{}",
        snell_plugin::ABI_MAJOR,
        snell_plugin::ABI_MINOR
    );
    assert!(s.contains(&abi), "{s}");
}

#[test]
fn wrong_kind_missing_and_wrong_abi_are_clear_errors() {
    let e = plugin::find("path", Kind::Brdf, &dirs(), false)
        .unwrap_err()
        .to_string();
    assert!(
        e.contains("is a integrator plugin, not a brdf plugin"),
        "{e}"
    );
    let e = plugin::find("nope", Kind::Brdf, &dirs(), false)
        .unwrap_err()
        .to_string();
    assert!(
        e.contains("no brdf plugin named `nope`") && e.contains("libsnell_nope"),
        "{e}"
    );
    let e = plugin::find("test-wrong-abi", Kind::Brdf, &dirs(), false)
        .unwrap_err()
        .to_string();
    let ours = format!(
        "ABI v{}.{}",
        snell_plugin::ABI_MAJOR,
        snell_plugin::ABI_MINOR
    );
    assert!(e.contains("ABI v99.3") && e.contains(&ours), "{e}");
    // Same layout, but other random numbers or ray origins: refused too.
    let e = plugin::find("test-wrong-contract", Kind::Brdf, &dirs(), false)
        .unwrap_err()
        .to_string();
    let ours = format!("this snell's is {}", snell_plugin::abi::CONTRACT);
    assert!(
        e.contains("contract 99") && e.contains(&ours) && e.contains("rebuild"),
        "{e}"
    );
}

#[test]
fn explicit_paths_need_permission_outside_the_search_path() {
    let tmp = tempdir();
    let src = test_plugin_dir().join(plugin::file_name("test-half-lambert"));
    let copy = tmp.path().join(plugin::file_name("test-half-lambert"));
    std::fs::copy(&src, &copy).unwrap();
    let spec = copy.to_str().unwrap();
    let e = plugin::find(spec, Kind::Brdf, &dirs(), false)
        .unwrap_err()
        .to_string();
    assert!(e.contains("--allow-plugin-path"), "{e}");
    assert!(plugin::find(spec, Kind::Brdf, &dirs(), true).is_ok());
    // a path inside a search directory is fine without the flag
    assert!(plugin::find(src.to_str().unwrap(), Kind::Brdf, &dirs(), false).is_ok());
}

fn scene_and_pipeline(dir: &std::path::Path, extra: &str, brdf: &str) -> std::path::PathBuf {
    write(
        dir,
        "s.scn",
        "screen 8 8\ncamera 0 0 0 0.5\nlight 1 1 1\nbox -5 -5 -5 10 10 10\nbrdf 0.5 0.5 0.5 0 0 0 0\nsphere 0 0 -3 1\n",
    );
    write(
        dir,
        "p.toml",
        &format!("{}{extra}", pipeline_text("s.scn", 4, 8, 8, brdf)),
    )
}

#[test]
fn unknown_plugin_options_are_errors_naming_the_table() {
    let dir = tempdir();
    let p = scene_and_pipeline(dir.path(), "[render.params]\nmiss = \"power\"\n", "diffuse");
    let o = snell().arg("validate").arg(&p).output().unwrap();
    assert_eq!(o.status.code(), Some(2));
    let e = String::from_utf8_lossy(&o.stderr);
    let line = 1 + std::fs::read_to_string(&p)
        .unwrap()
        .lines()
        .position(|l| l == "[render.params]")
        .unwrap();
    assert!(
        e.contains("unknown option `miss`")
            && e.contains("[render.params]")
            && e.contains(&format!("p.toml:{line}")),
        "{e}"
    );
    let p = scene_and_pipeline(
        dir.path(),
        "[materials.params]\nscale = \"big\"\n",
        "test-half-lambert",
    );
    let o = snell().arg("validate").arg(&p).output().unwrap();
    let e = String::from_utf8_lossy(&o.stderr);
    assert!(
        e.contains("option `scale` must be a number") && e.contains("[materials.params]"),
        "{e}"
    );
    // The roulette's factor must be a positive number, for `path` and `bsdf`.
    for integrator in ["path", "bsdf"] {
        for k in ["0", "-1", "nan"] {
            let p = scene_and_pipeline(
                dir.path(),
                &format!("[render.params]\nrr_scale = {k}\n"),
                "diffuse",
            );
            let o = snell()
                .arg("validate")
                .arg(&p)
                .args(["--set", &format!("render.integrator=\"{integrator}\"")])
                .output()
                .unwrap();
            let e = String::from_utf8_lossy(&o.stderr);
            assert!(
                o.status.code() == Some(2) && e.contains("option `rr_scale` must be a number > 0"),
                "{integrator}, {k}: {e}"
            );
        }
    }
}

#[test]
fn a_panicking_plugin_stops_the_render_cleanly() {
    let dir = tempdir();
    let p = scene_and_pipeline(dir.path(), "", "test-panicky");
    let o = snell()
        .arg("run")
        .arg(&p)
        .arg("--headless")
        .output()
        .unwrap();
    assert_eq!(
        o.status.code(),
        Some(1),
        "{}",
        String::from_utf8_lossy(&o.stderr)
    );
    let e = String::from_utf8_lossy(&o.stderr);
    assert!(
        e.contains("integrator `path` failed") && e.contains("BRDF plugin panicked in `eval`"),
        "{e}"
    );
    assert!(e.contains("0 passes completed"), "{e}");
    // Nothing was rendered, so nothing is written (no black image).
    assert!(!dir.path().join("out/image.exr").exists());
    assert!(!dir.path().join("out/checkpoint.snellck").exists());
}

#[test]
fn a_failed_run_does_not_replace_earlier_results() {
    let dir = tempdir();
    let good = scene_and_pipeline(dir.path(), "", "diffuse");
    let out = dir.path().join("out");
    assert!(
        snell()
            .arg("run")
            .arg(&good)
            .arg("--headless")
            .status()
            .unwrap()
            .success()
    );
    let read = |f: &str| std::fs::read(out.join(f)).unwrap();
    let (image, ck) = (read("image.exr"), read("checkpoint.snellck"));
    // The same output directory, a BRDF that panics in the first pass.
    let bad = scene_and_pipeline(dir.path(), "", "test-panicky");
    let o = snell()
        .arg("run")
        .arg(&bad)
        .arg("--headless")
        .output()
        .unwrap();
    assert_eq!(o.status.code(), Some(1));
    let e = String::from_utf8_lossy(&o.stdout) + String::from_utf8_lossy(&o.stderr);
    assert!(
        e.contains("kept the earlier results") && e.contains("(4 passes)"),
        "{e}"
    );
    assert!(e.contains("nothing of this run was written"), "{e}");
    assert_eq!(read("image.exr"), image);
    assert_eq!(read("checkpoint.snellck"), ck);
    // So the earlier render can still be extended (its pipeline written back).
    let good = scene_and_pipeline(dir.path(), "", "diffuse");
    let o = snell()
        .arg("run")
        .arg(&good)
        .args(["--headless", "--resume", "--set", "render.passes=6"])
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
}

#[test]
fn a_hanging_plugin_is_stopped_by_the_pass_timeout() {
    let dir = tempdir();
    let p = scene_and_pipeline(
        dir.path(),
        "[materials.params]\nhang = true\n",
        "test-panicky",
    );
    let t = std::time::Instant::now();
    let o = snell()
        .arg("run")
        .arg(&p)
        .args(["--headless", "--set", "render.pass_timeout=1"])
        .output()
        .unwrap();
    assert_eq!(o.status.code(), Some(1));
    let e = String::from_utf8_lossy(&o.stderr);
    assert!(
        e.contains("pass 1 has run for more than 1.0 s") && e.contains("brdf `test-panicky`"),
        "{e}"
    );
    assert!(t.elapsed() < std::time::Duration::from_secs(10));
}

#[test]
fn a_pass_timeout_saves_the_passes_before_the_hang() {
    let dir = tempdir();
    // Its first 640 evaluations answer (a few passes of 8 × 8), then it hangs.
    let p = scene_and_pipeline(
        dir.path(),
        "[materials.params]\nhang = true\nafter = 640\n",
        "test-panicky",
    );
    let timeout = [
        "--set",
        "render.pass_timeout=1",
        "--set",
        "render.passes=100000",
    ];
    let o = snell()
        .arg("run")
        .arg(&p)
        .arg("--headless")
        .args(timeout)
        .output()
        .unwrap();
    assert_eq!(o.status.code(), Some(1));
    let e = String::from_utf8_lossy(&o.stderr);
    // "pass N+1 has run for more than …; the N passes before it are saved in …"
    let hung: u32 = e
        .split("error: pass ")
        .nth(1)
        .and_then(|r| r.split(' ').next())
        .and_then(|n| n.parse().ok())
        .unwrap_or_else(|| panic!("{e}"));
    let done = hung - 1;
    assert!(
        done >= 2 && e.contains(&format!("the {done} passes before it are saved in")),
        "{e}"
    );
    // The checkpoint holds exactly those passes: the film of a render of
    // `done` passes that never hangs.
    let (saved, meta) =
        snell::render::checkpoint::read(&dir.path().join("out/checkpoint.snellck")).unwrap();
    assert_eq!(meta.passes_done, done);
    let whole = dir.path().join("whole");
    std::fs::create_dir_all(&whole).unwrap();
    let fresh = scene_and_pipeline(&whole, "[materials.params]\nafter = 1e12\n", "test-panicky");
    let want = render_film(&fresh, &[&format!("render.passes={done}")]);
    assert!(
        saved.pixels == want.pixels,
        "the saved film is not {done} passes'"
    );
    // A watcher is told the render has ended.
    let status = std::fs::read_to_string(dir.path().join("out/status.json")).unwrap();
    assert!(
        status.contains("\"stage\": \"failed\"") && status.contains(&format!("\"pass\": {done},")),
        "{status}"
    );
    // The checkpoint holds them all (the default checkpoint interval, a
    // minute, has not come): a resumed run continues from there.
    let o = snell()
        .arg("run")
        .arg(&p)
        .args(["--headless", "--resume"])
        .args(["--set", &format!("render.passes={done}")])
        .output()
        .unwrap();
    let e = String::from_utf8_lossy(&o.stdout) + String::from_utf8_lossy(&o.stderr);
    assert!(o.status.success(), "{e}");
    assert!(e.contains(&format!("resuming after pass {done}")), "{e}");
}

#[test]
fn an_installed_snell_carries_its_plugins_and_finds_them_without_the_build_tree() {
    // What `cargo install` leaves: the binary alone, elsewhere, its build
    // tree gone (SNELL_IGNORE_BUILD_DIR makes it act so).
    let dir = tempdir();
    let bin = dir.path().join("bin");
    std::fs::create_dir_all(&bin).unwrap();
    let exe = bin.join("snell");
    std::fs::copy(env!("CARGO_BIN_EXE_snell"), &exe).unwrap();
    let cache = dir.path().join("cache");
    let run = |args: &[&str]| {
        std::process::Command::new(&exe)
            .args(args)
            .env_remove("SNELL_PLUGIN_PATH")
            .env("SNELL_IGNORE_BUILD_DIR", "1")
            .env("SNELL_CACHE_DIR", &cache)
            .current_dir(dir.path())
            .output()
            .unwrap()
    };
    let o = run(&["plugins"]);
    let out = String::from_utf8_lossy(&o.stdout);
    assert!(
        o.status.success(),
        "{out}{}",
        String::from_utf8_lossy(&o.stderr)
    );
    for name in ["path", "diffuse", "ggx", "gltf-pbr"] {
        assert!(
            out.lines()
                .any(|l| l.contains(&format!(" {name} ")) && l.contains(&*cache.to_string_lossy())),
            "{name}: {out}"
        );
    }
    let pipeline = root().join("pipelines/cornell.toml");
    let o = run(&[
        "run",
        pipeline.to_str().unwrap(),
        "--headless",
        "--set",
        "render.passes=1",
        "--set",
        "render.width=16",
        "--set",
        "render.height=12",
        "--out",
        dir.path().join("out").to_str().unwrap(),
    ]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    assert!(dir.path().join("out/cornell.png").is_file());
    // A second start reuses the written plugins.
    assert!(run(&["plugins"]).status.success());
}

#[test]
fn plugins_lists_no_fixtures_and_an_invalid_library_with_its_reason() {
    let dir = tempdir();
    write(dir.path(), "libsnell_junk.so", "not a library");
    let list = |strict: bool| {
        let mut c = snell();
        c.arg("plugins").env("SNELL_PLUGIN_PATH", dir.path());
        if strict {
            c.arg("--strict");
        }
        c.output().unwrap()
    };
    let o = list(false);
    let text = String::from_utf8_lossy(&o.stdout);
    assert_eq!(o.status.code(), Some(0), "{text}");
    assert!(!text.contains("test-"), "a test fixture is listed:\n{text}");
    let junk = text
        .lines()
        .find(|l| l.contains("libsnell_junk.so"))
        .expect(&text);
    assert!(
        junk.starts_with("invalid") && junk.contains("cannot load library"),
        "{junk}"
    );
    // With the loader's reason after libloading's "dlopen failed".
    let why = junk.split("dlopen failed").nth(1).unwrap_or("");
    assert!(why.len() > 3, "no reason given: {junk}");
    assert_eq!(list(true).status.code(), Some(1));
}

/// A BRDF plugin built to ABI v1.5, before batch calls: it loads, its batch
/// calls go through the host's adapter (which `snell brdf check` holds to
/// its scalar entries, bit for bit), and it renders the room exactly as
/// `diffuse`, whose arithmetic it shares, does.
#[test]
fn a_v1_5_plugin_loads_and_is_batched_through_the_adapter() {
    let old = plugin::find("test-abi-v1-5", Kind::Brdf, &dirs(), false).unwrap();
    assert_eq!(old.abi, (1, 5));
    assert!(!old.has_own_batch());
    assert!(std::ptr::eq(
        old.brdf_batch().batch,
        &snell_plugin::brdf::ADAPTER
    ));
    let new = plugin::find("diffuse", Kind::Brdf, &dirs(), false).unwrap();
    assert!(new.has_own_batch());

    let o = snell()
        .args(["brdf", "test-abi-v1-5", "--dir"])
        .arg(test_plugin_dir())
        .args(["check", "--samples", "2000"])
        .output()
        .unwrap();
    let s = String::from_utf8_lossy(&o.stdout);
    let adapter_rows = s.lines().filter(|l| l.starts_with("batch (host adapter)"));
    assert_eq!(adapter_rows.clone().count(), 6, "{s}");
    assert!(
        adapter_rows.clone().all(|l| l.contains("difference 0.0e0")),
        "{s}"
    );
    assert!(!s.contains("batch (plugin's own)"), "{s}");

    let dir = tempdir();
    let p = scene_pipeline(
        dir.path(),
        "room.scn",
        &room_scene(16, 12),
        4,
        16,
        12,
        "diffuse",
    );
    let a = render_film(&p, &[]);
    let b = render_film(&p, &["materials.brdf=\"test-abi-v1-5\""]);
    assert!(a == b, "the v1.5 plugin rendered another image");
}

/// The host's `brdf_batch` callback finds each surface's batch entries
/// from the table on its hit records: the plugin's own for a v1.6 plugin,
/// and nothing for a pointer that is no loaded BRDF's table.
#[test]
fn the_host_finds_batch_entries_from_a_hit_table() {
    let dir = tempdir();
    let p = scene_pipeline(
        dir.path(),
        "room.scn",
        &room_scene(8, 8),
        1,
        8,
        8,
        "diffuse",
    );
    let (prep, _, _, _) = render_prepared(&p, &[]);
    let api = snell::render::host::host_api(&prep.world);
    let diffuse = plugin::find("diffuse", Kind::Brdf, &dirs(), false).unwrap();
    let mut seen = 0;
    for s in &prep.world.surfaces {
        if s.bsdf.table.is_null() {
            continue;
        }
        seen += 1;
        let found = (api.brdf_batch)(api.ctx, s.bsdf.table);
        assert!(std::ptr::eq(found, diffuse.brdf_batch().batch));
    }
    assert!(seen >= 2, "{seen} surfaces with a BRDF");
    let stranger = 0x1000 as *const snell_plugin::abi::BrdfTable;
    assert!((api.brdf_batch)(api.ctx, stranger).is_null());
}

/// A plugin that panics in `eval` fails the whole batch call with an error
/// (through its own batch entries and through the adapter alike), and the
/// host goes on: the next batch call, of `pdf`, still answers.
#[test]
fn a_panic_inside_a_batch_fails_that_batch_only() {
    use snell_plugin::abi::{BrdfLanes, F32Lanes, LANES, MaterialParams, RgbLanes, V3Lanes};
    use snell_plugin::{Rgb, V3};
    let p = plugin::find("test-panicky", Kind::Brdf, &dirs(), false).unwrap();
    let m = MaterialParams {
        kd: Rgb::splat(0.5),
        ks: Rgb::BLACK,
        alpha: 0.0,
        kt: Rgb::BLACK,
        ior: 1.5,
        attenuation: Rgb::WHITE,
    };
    let inst = p.create_brdf(&m, &plugin::OwnedParams::empty()).unwrap();
    let lanes = BrdfLanes {
        active: 0b1011,
        inst: [inst.inst as *const _; LANES],
    };
    let (mut wo, mut wi) = (V3Lanes::default(), V3Lanes::default());
    for i in 0..LANES {
        wo.set(i, V3::new(0.0, 0.0, 1.0));
        wi.set(i, V3::new(0.0, 0.6, 0.8));
    }
    let own = p.brdf_batch();
    let adapter = snell_plugin::brdf::BrdfBatchHandle {
        batch: &snell_plugin::brdf::ADAPTER,
        ..own
    };
    for b in [own, adapter] {
        let mut pdf = F32Lanes::default();
        // SAFETY: the active lanes hold `inst`, a live instance of the plugin.
        unsafe {
            assert!(
                b.eval_n(&lanes, &wo, &wi, &mut RgbLanes::default())
                    .is_err()
            );
            b.pdf_n(&lanes, &wo, &wi, &mut pdf).unwrap();
        }
        assert!(
            pdf.0[0] > 0.0 && pdf.0[1] > 0.0 && pdf.0[3] > 0.0,
            "{pdf:?}"
        );
    }
}

//! Renders that outgrow one machine: shards render disjoint passes with the
//! same random streams, `snell merge` sums their films to the single-process
//! film (within 1e-12 relative) and refuses films that do not belong together.

mod common;
use common::*;
use std::path::Path;

fn scene() -> String {
    room_scene(24, 18)
}

#[test]
fn shards_merge_to_the_single_render() {
    let dir = tempdir();
    let p = scene_pipeline(dir.path(), "s.scn", &scene(), 7, 24, 18, "diffuse");
    let single = dir.path().join("single");
    ok_stdout(&run_headless(&p, &single, &[]));
    let shards = dir.path().join("shards");
    ok_stdout(&run_headless(&p, &shards, &["--shard", "0/3"]));
    ok_stdout(&run_headless(&p, &shards, &["--shard", "1/3"]));
    // the index can come from a job scheduler's environment
    let o = snell()
        .arg("run")
        .arg(&p)
        .args([
            "--headless",
            "--shard-from-env",
            "SNELL_TEST_TASK",
            "--shards",
            "3",
            "--out",
        ])
        .arg(&shards)
        .env("SNELL_TEST_TASK", "2")
        .output()
        .unwrap();
    ok_stdout(&o);
    assert!(
        !shards.join("image.exr").exists(),
        "a shard writes its film, not exports"
    );
    let films: Vec<_> = (0..3)
        .map(|i| shards.join(format!("film-shard-{i}-of-3.snellck")))
        .collect();
    let merged = dir.path().join("merged");
    let o = snell()
        .arg("merge")
        .args(&films)
        .arg("--out")
        .arg(&merged)
        .arg("--pipeline")
        .arg(&p)
        .output()
        .unwrap();
    let out = ok_stdout(&o);
    assert!(
        out.contains("image.exr") && out.contains("checkpoint.snellck"),
        "{out}"
    );
    let (a, ma) = snell::render::checkpoint::read(&single.join("checkpoint.snellck")).unwrap();
    let (b, mb) = snell::render::checkpoint::read(&merged.join("checkpoint.snellck")).unwrap();
    assert_eq!(
        (ma.passes_done, ma.config_hash),
        (mb.passes_done, mb.config_hash)
    );
    let mut worst = 0.0f64;
    for (x, y) in a.pixels.iter().zip(&b.pixels) {
        assert_eq!(x.n, y.n);
        for c in 0..3 {
            worst = worst.max((x.sum[c] - y.sum[c]).abs() / x.sum[c].abs().max(1e-300));
        }
    }
    assert!(worst <= 1e-12, "merged film differs by {worst:e} relative");
    let (_, _, pa) = snell::image::read::read_exr(&single.join("image.exr")).unwrap();
    let (_, _, pb) = snell::image::read::read_exr(&merged.join("image.exr")).unwrap();
    for (x, y) in pa.iter().flatten().zip(pb.iter().flatten()) {
        assert!((x - y).abs() <= 1e-6 * x.abs().max(1e-30), "{x} vs {y}");
    }
}

#[test]
fn merge_refuses_films_that_do_not_belong_together() {
    let dir = tempdir();
    let p = scene_pipeline(dir.path(), "s.scn", &scene(), 4, 24, 18, "diffuse");
    let a = dir.path().join("a");
    ok_stdout(&run_headless(&p, &a, &["--shard", "0/2"]));
    ok_stdout(&run_headless(
        &p,
        &a,
        &["--shard", "1/2", "--set", "render.seed=9"],
    ));
    let f0 = a.join("film-shard-0-of-2.snellck");
    let f1 = a.join("film-shard-1-of-2.snellck");
    let merge = |films: &[&Path]| {
        snell()
            .arg("merge")
            .args(films)
            .arg("--out")
            .arg(dir.path().join("m"))
            .output()
            .unwrap()
    };
    let o = merge(&[&f0, &f1]);
    assert_eq!(o.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&o.stderr).contains("different seed"));
    let o = merge(&[&f0, &f0]);
    let e = String::from_utf8_lossy(&o.stderr);
    assert!(
        e.contains("are the same shard (their passes overlap)"),
        "{e}"
    );
    // merging one of two shards works, with a warning
    let o = merge(&[&f0]);
    assert!(
        o.status.success() && String::from_utf8_lossy(&o.stderr).contains("merged 1 of 2 shards")
    );
    // An --out that is a file can be no directory: found before any film
    // is read, it is bad input (2), as `snell run` says of its --out.
    let blocked = dir.path().join("blocked");
    std::fs::write(&blocked, "a file where the output directory should be").unwrap();
    let o = snell()
        .arg("merge")
        .arg(&f0)
        .arg("--out")
        .arg(&blocked)
        .output()
        .unwrap();
    let e = String::from_utf8_lossy(&o.stderr);
    assert_eq!(o.status.code(), Some(2), "{e}");
    assert!(e.contains("blocked: exists and is not a directory"), "{e}");
    let o = snell()
        .arg("run")
        .arg(&p)
        .args(["--headless", "--shard", "3/2"])
        .output()
        .unwrap();
    assert_eq!(o.status.code(), Some(2));
}

#[test]
fn a_shard_counts_its_own_passes_in_lines_and_status() {
    let dir = tempdir();
    let p = scene_pipeline(dir.path(), "s.scn", &scene(), 32, 24, 18, "diffuse");
    let out = dir.path().join("out");
    let text = ok_stdout(&run_headless(&p, &out, &["--shard", "1/2"]));
    assert!(
        text.contains("pass 16/16 (shard 1/2)") && text.contains("[render] 16 passes (shard 1/2)"),
        "{text}"
    );
    assert!(
        !text.contains("31 passes") && !text.contains("/32"),
        "{text}"
    );
    let s = snell::pipeline::status::read(&out).unwrap();
    assert_eq!((s.pass, s.passes, s.shard.as_str()), (16, 16, "1/2"));
    // An odd count: shard 0 of 3 owns passes 0, 3, 6 of 7.
    assert_eq!(snell::render::Shard { index: 0, count: 3 }.owned(7), 3);
    assert_eq!(snell::render::Shard { index: 2, count: 3 }.owned(7), 2);
}

/// A finished shard whose last own pass comes before the render's last
/// (shard 0 of 2 over 8 passes ends after pass 6) is made again by the
/// same command, bit for bit, as a finished render is; resumed, it adds
/// nothing.
#[test]
fn a_finished_shard_runs_again() {
    let dir = tempdir();
    let p = scene_pipeline(dir.path(), "s.scn", &scene(), 8, 24, 18, "diffuse");
    let out = dir.path().join("out");
    let film = out.join("film-shard-0-of-2.snellck");
    ok_stdout(&run_headless(&p, &out, &["--shard", "0/2"]));
    let first = std::fs::read(&film).unwrap();
    ok_stdout(&run_headless(&p, &out, &["--shard", "0/2"]));
    assert_eq!(std::fs::read(&film).unwrap(), first);
    let o = run_headless(&p, &out, &["--shard", "0/2", "--resume"]);
    let text = String::from_utf8_lossy(&o.stderr).to_string() + &ok_stdout(&o);
    assert!(
        text.contains("shard 0/2 rendered 4 of those passes"),
        "{text}"
    );
    assert_eq!(std::fs::read(&film).unwrap(), first);
}

/// A shard index from the environment that is no index says which
/// variable held what; `--shards` alone is an argument error.
#[test]
fn shard_arguments_say_what_is_wrong() {
    let dir = tempdir();
    let p = scene_pipeline(dir.path(), "s.scn", &scene(), 2, 24, 18, "diffuse");
    for (task, says) in [
        ("/root", "$SNELL_TEST_TASK = `/root` is not a shard index"),
        (
            "3",
            "$SNELL_TEST_TASK = 3 is not a shard index below --shards 2",
        ),
    ] {
        let o = snell()
            .arg("run")
            .arg(&p)
            .args([
                "--headless",
                "--shard-from-env",
                "SNELL_TEST_TASK",
                "--shards",
                "2",
            ])
            .env("SNELL_TEST_TASK", task)
            .output()
            .unwrap();
        let e = String::from_utf8_lossy(&o.stderr);
        assert_eq!(o.status.code(), Some(2), "{e}");
        assert!(e.contains(says), "{e}");
    }
    let o = snell()
        .arg("run")
        .arg(&p)
        .args(["--headless", "--shards", "2"])
        .output()
        .unwrap();
    let e = String::from_utf8_lossy(&o.stderr);
    assert_eq!(o.status.code(), Some(2), "{e}");
    assert!(e.contains("--shard-from-env"), "{e}");
}

/// `merge --pipeline` hashes the scene as the run did, `[light] two_sided = false`
/// applied: shards of such a pipeline merge against it.
#[test]
fn shards_of_a_two_sided_lights_pipeline_merge_against_it() {
    let dir = tempdir();
    let p = scene_pipeline(dir.path(), "s.scn", &scene(), 2, 24, 18, "diffuse");
    let text = std::fs::read_to_string(&p).unwrap() + "\n[light]\ntwo_sided = false\n";
    let p = write(dir.path(), "two.toml", &text);
    let out = dir.path().join("shards");
    ok_stdout(&run_headless(&p, &out, &["--shard", "0/2"]));
    ok_stdout(&run_headless(&p, &out, &["--shard", "1/2"]));
    let o = snell()
        .arg("merge")
        .arg(out.join("film-shard-0-of-2.snellck"))
        .arg(out.join("film-shard-1-of-2.snellck"))
        .arg("--out")
        .arg(dir.path().join("merged"))
        .arg("--pipeline")
        .arg(&p)
        .output()
        .unwrap();
    ok_stdout(&o);
}

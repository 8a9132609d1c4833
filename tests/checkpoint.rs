//! Long renders lose nothing: checkpoints every N passes, Ctrl-C / SIGTERM
//! stop cleanly with outputs and a checkpoint, `--resume` continues to the
//! bit-identical image, and foreign or damaged checkpoints are refused.

mod common;
use common::*;
use std::path::Path;
use std::process::{Command, Stdio};

fn scene() -> String {
    room_scene(32, 24)
}

fn setup(dir: &Path) -> std::path::PathBuf {
    write(dir, "s.scn", &scene());
    write(
        dir,
        "p.toml",
        &pipeline("s.scn", 6, 32, 24, "diffuse")
            .set("pipeline.checkpoint_every", 2u32)
            .text(),
    )
}

#[test]
fn resumed_render_is_bit_identical() {
    let dir = tempdir();
    let p = setup(dir.path());
    let whole = dir.path().join("whole");
    assert!(run_headless(&p, &whole, &[]).status.success());
    // Three passes, then three more from the checkpoint.
    let parts = dir.path().join("parts");
    assert!(
        run_headless(&p, &parts, &["--set", "render.passes=3"])
            .status
            .success()
    );
    let o = run_headless(&p, &parts, &["--resume"]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    assert!(String::from_utf8_lossy(&o.stdout).contains("resuming after pass 3"));
    let a = std::fs::read(whole.join("image.exr")).unwrap();
    let b = std::fs::read(parts.join("image.exr")).unwrap();
    assert!(a == b, "resumed image differs from the uninterrupted one");
}

#[test]
fn ctrl_c_stops_cleanly_and_resume_finishes() {
    let dir = tempdir();
    let p = setup(dir.path());
    let out = dir.path().join("out");
    let mut child = snell()
        .arg("run")
        .arg(&p)
        .args([
            "--headless",
            "--set",
            "render.passes=1000000",
            "--set",
            "pipeline.checkpoint_every=0",
            "--out",
        ])
        .arg(&out)
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap();
    // Interrupt once the first pass is reported (a slow machine may take
    // longer than any fixed wait), then drain the rest of the output.
    let mut lines = std::io::BufRead::lines(std::io::BufReader::new(child.stdout.take().unwrap()));
    let first = lines
        .by_ref()
        .map_while(Result::ok)
        .find(|l| l.starts_with("pass 1/"));
    assert!(
        first.is_some(),
        "the render ended before its first pass line"
    );
    let drain = std::thread::spawn(move || lines.map_while(Result::ok).count());
    assert!(
        Command::new("kill")
            .arg("-INT")
            .arg(child.id().to_string())
            .status()
            .unwrap()
            .success()
    );
    let o = child.wait_with_output().unwrap();
    drain.join().unwrap();
    let err = String::from_utf8_lossy(&o.stderr);
    assert_eq!(o.status.code(), Some(130), "{err}");
    // Said when the signal arrives, before the pass ends; and the exact command to go on.
    let said = err.find("stopping after this pass").expect(&err);
    let stopped = err.find("stopped after pass").expect(&err);
    assert!(said < stopped, "{err}");
    assert!(
        err.contains("continue with `snell run ") && err.contains(" --resume`"),
        "{err}"
    );
    let done: u32 = err
        .split("stopped after pass ")
        .nth(1)
        .and_then(|s| s.split_whitespace().next())
        .and_then(|n| n.parse().ok())
        .unwrap_or_else(|| panic!("no pass count in: {err}"));
    assert!(
        done >= 1 && out.join("image.exr").is_file() && out.join("checkpoint.snellck").is_file()
    );
    // Finish two more passes from the checkpoint; compare with a fresh render.
    let total = format!("render.passes={}", done + 2);
    let o = run_headless(&p, &out, &["--resume", "--set", &total]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let fresh = dir.path().join("fresh");
    assert!(
        run_headless(&p, &fresh, &["--set", &total])
            .status
            .success()
    );
    assert!(
        std::fs::read(out.join("image.exr")).unwrap()
            == std::fs::read(fresh.join("image.exr")).unwrap()
    );
}

#[test]
fn foreign_damaged_or_missing_checkpoints_are_refused() {
    let dir = tempdir();
    let p = setup(dir.path());
    let out = dir.path().join("out");
    assert!(
        run_headless(&p, &out, &["--set", "render.passes=2"])
            .status
            .success()
    );
    let o = run_headless(&p, &out, &["--resume", "--set", "render.seed=7"]);
    assert_eq!(o.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&o.stderr).contains("different seed"));
    let o = run_headless(
        &p,
        &out,
        &["--resume", "--set", "render.params.mis=\"balance\""],
    );
    assert_eq!(o.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&o.stderr).contains("different pipeline or scene"));
    write(
        dir.path(),
        "s.scn",
        &scene().replace("0.2 0.5 0.8", "0.2 0.5 0.9"),
    );
    let o = run_headless(&p, &out, &["--resume"]);
    assert!(String::from_utf8_lossy(&o.stderr).contains("different pipeline or scene"));
    write(dir.path(), "s.scn", &scene());
    let ck = out.join("checkpoint.snellck");
    let bytes = std::fs::read(&ck).unwrap();
    std::fs::write(&ck, &bytes[..bytes.len() / 2]).unwrap();
    let o = run_headless(&p, &out, &["--resume"]);
    assert_eq!(o.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&o.stderr).contains("corrupt checkpoint"));
    let o = run_headless(&p, &dir.path().join("empty"), &["--resume"]);
    assert_eq!(o.status.code(), Some(2));
    let e = String::from_utf8_lossy(&o.stderr);
    assert!(
        e.contains("cannot read checkpoint")
            && e.contains("nothing to resume here: run without --resume"),
        "{e}"
    );
}

#[test]
fn a_forgotten_resume_is_refused_with_the_commands_to_resume_or_start_over() {
    let dir = tempdir();
    let p = setup(dir.path());
    let out = dir.path().join("out");
    let ck = out.join("checkpoint.snellck");
    // Three of the pipeline's six passes, as a stopped render leaves them.
    assert!(
        run_headless(&p, &out, &["--set", "render.passes=3"])
            .status
            .success()
    );
    let held = std::fs::read(&ck).unwrap();
    let o = run_headless(&p, &out, &[]);
    let err = String::from_utf8_lossy(&o.stderr);
    assert_eq!(o.status.code(), Some(2), "{err}");
    assert!(err.contains("holds 3 of this render's 6 passes"), "{err}");
    assert!(
        err.contains(" --resume`") && err.contains(" --fresh`"),
        "{err}"
    );
    assert!(
        err.contains(&p.display().to_string()),
        "the exact command: {err}"
    );
    assert_eq!(
        std::fs::read(&ck).unwrap(),
        held,
        "the refused run touched the checkpoint"
    );
    // --fresh starts over; a finished render may then be made again.
    assert!(run_headless(&p, &out, &["--fresh"]).status.success());
    let o = run_headless(&p, &out, &[]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    // A shorter run would replace six passes with two: refused, no --resume offered.
    let o = run_headless(&p, &out, &["--set", "render.passes=2"]);
    let err = String::from_utf8_lossy(&o.stderr);
    assert_eq!(o.status.code(), Some(2), "{err}");
    assert!(
        err.contains("holds 6 passes, more than this run's 2") && !err.contains("--resume"),
        "{err}"
    );
    assert!(
        snell()
            .args(["run", "--resume", "--fresh"])
            .arg(&p)
            .output()
            .unwrap()
            .status
            .code()
            == Some(2)
    );
}

#[test]
fn resuming_with_fewer_passes_than_the_checkpoint_warns_and_keeps_them() {
    let dir = tempdir();
    let p = setup(dir.path());
    let out = dir.path().join("out");
    ok_stdout(&run_headless(&p, &out, &[]));
    let before = std::fs::read(out.join("image.exr")).unwrap();
    let o = run_headless(&p, &out, &["--resume", "--set", "render.passes=2"]);
    let text = ok_stdout(&o);
    assert!(
        text.contains("the checkpoint holds 6 passes, more than render.passes = 2"),
        "{text}"
    );
    assert_eq!(std::fs::read(out.join("image.exr")).unwrap(), before);
    // Watchers see a render done at its 6 passes, not at pass 6 of 2.
    let s = snell::pipeline::status::read(&out).unwrap();
    assert_eq!((s.pass, s.passes, s.stage.as_str()), (6, 6, "done"));
}

/// A checkpoint whose header is damaged (a shard count of 0, which only
/// the full read's checks would catch) is no panic for the run that
/// finds it: it is refused or replaced, never divided by.
#[test]
fn a_damaged_header_is_no_panic() {
    let dir = tempdir();
    let p = setup(dir.path());
    let out = dir.path().join("out");
    ok_stdout(&run_headless(&p, &out, &[]));
    let ck = out.join("checkpoint.snellck");
    let mut bytes = std::fs::read(&ck).unwrap();
    bytes[28..32].copy_from_slice(&0u32.to_le_bytes());
    std::fs::write(&ck, &bytes).unwrap();
    for args in [&[][..], &["--resume"][..]] {
        let o = run_headless(&p, &out, args);
        let e = String::from_utf8_lossy(&o.stderr);
        assert!(
            matches!(o.status.code(), Some(0) | Some(2)),
            "{args:?}: {e}"
        );
        assert!(!e.contains("panicked"), "{args:?}: {e}");
    }
}

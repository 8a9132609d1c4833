//! The dashboard driven as a person would, in tmux: it shows progress, `p`
//! pauses, `q` stops with every output written, and the terminal comes back.
//! Where tmux is not installed it is skipped with a message, except under
//! CI (`CI` set), where a missing tmux fails: `.ci/run` installs it.

mod common;
use common::*;
use std::process::Command;
use std::time::{Duration, Instant};

fn tmux(args: &[&str]) -> String {
    let o = Command::new("tmux").args(args).output().unwrap();
    String::from_utf8_lossy(&o.stdout).into_owned()
}

fn wait_for(session: &str, what: &str, secs: u64) -> String {
    let t = Instant::now();
    loop {
        let screen = tmux(&["capture-pane", "-p", "-t", session]);
        if screen.contains(what) || t.elapsed() > Duration::from_secs(secs) {
            return screen;
        }
        std::thread::sleep(Duration::from_millis(100));
    }
}

/// True if tmux is here; false (skip) outside CI, a failure under it.
fn have_tmux() -> bool {
    if Command::new("tmux").arg("-V").output().is_err() {
        assert!(
            std::env::var_os("CI").is_none(),
            "tmux is not installed: the dashboard cannot be tested"
        );
        eprintln!("skipped: tmux is not installed");
        return false;
    }
    true
}

/// Starts `cmd` in a detached tmux session of `w × h` in the project root.
fn start(session: &str, w: u16, h: u16, cmd: &str) {
    let started = Command::new("tmux")
        .args(["new-session", "-d", "-s", session, "-x"])
        .arg(w.to_string())
        .arg("-y")
        .arg(h.to_string())
        .arg("-c")
        .arg(root())
        .arg(cmd)
        .status()
        .unwrap();
    assert!(started.success());
}

#[test]
fn watch_says_what_it_waits_for_and_q_leaves() {
    if !have_tmux() {
        return;
    }
    let dir = tempdir();
    let session = format!("snell-watch-{}", std::process::id());
    let cmd = format!(
        "{} watch {}; echo EXIT=$?; sleep 20",
        env!("CARGO_BIN_EXE_snell"),
        dir.path().display()
    );
    start(&session, 100, 20, &cmd);
    wait_for(&session, "no render has written it yet", 10);
    // A capture can land while the frame is half drawn: wait for its last line too.
    let screen = wait_for(&session, "q quit", 10);
    assert!(
        screen.contains("status.json")
            && screen.contains("no render has written it yet")
            && screen.contains("q quit"),
        "{screen}"
    );
    // A corrupt record is named as such, and q still leaves.
    std::fs::write(dir.path().join("status.json"), "{ not json").unwrap();
    let screen = wait_for(&session, "not a status record", 10);
    assert!(screen.contains("not a status record"), "{screen}");
    tmux(&["send-keys", "-t", &session, "q"]);
    let screen = wait_for(&session, "EXIT=", 10);
    tmux(&["kill-session", "-t", &session]);
    assert!(screen.contains("EXIT=0"), "{screen}");
    // A file is never a render's output: exit 2 at once.
    let file = write(dir.path(), "f.txt", "x");
    let o = snell().arg("watch").arg(&file).output().unwrap();
    assert_eq!(o.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&o.stderr).contains("is not a directory"));
}

#[test]
fn a_small_terminal_keeps_progress_eta_and_keys() {
    if !have_tmux() {
        return;
    }
    let dir = tempdir();
    let session = format!("snell-small-{}", std::process::id());
    let cmd = format!(
        "{} run pipelines/cornell.toml --set render.passes=100000 --set render.width=32 --set render.height=24 --out {}; echo EXIT=$?; sleep 20",
        env!("CARGO_BIN_EXE_snell"),
        dir.path().join("out").display()
    );
    start(&session, 40, 12, &cmd);
    let screen = wait_for(&session, "samples/s", 20);
    let shown = ["pass ", "eta", "q stop"].map(|w| screen.contains(w));
    tmux(&["send-keys", "-t", &session, "q"]);
    let end = wait_for(&session, "EXIT=", 30);
    tmux(&["kill-session", "-t", &session]);
    assert_eq!(shown, [true; 3], "{screen}");
    assert!(end.contains("EXIT=130"), "{end}");
}

#[test]
fn dashboard_pauses_stops_and_restores_the_terminal() {
    if !have_tmux() {
        return;
    }
    let dir = tempdir();
    let out = dir.path().join("out");
    let session = format!("snell-test-{}", std::process::id());
    let cmd = format!(
        "{} run pipelines/cornell.toml --set render.passes=100000 --set render.width=64 --set render.height=48 --set render.pass_timeout=2 --out {}; echo EXIT=$?; sleep 20",
        env!("CARGO_BIN_EXE_snell"),
        out.display()
    );
    start(&session, 120, 36, &cmd);
    let screen = wait_for(&session, "samples/s", 20);
    assert!(
        screen.contains("pass ") && screen.contains("snell — pipelines/cornell.toml"),
        "{screen}"
    );
    tmux(&["send-keys", "-t", &session, "s"]);
    let screen = wait_for(&session, "snapshot after this pass", 10);
    assert!(screen.contains("snapshot after this pass"), "{screen}");
    tmux(&["send-keys", "-t", &session, "p"]);
    let screen = wait_for(&session, "(paused)", 10);
    assert!(screen.contains("(paused)"), "{screen}");
    // Paused longer than the pass time-out: a pause is not a stuck plugin.
    std::thread::sleep(Duration::from_millis(2500));
    // Esc closes the help and does not stop the render.
    tmux(&["send-keys", "-t", &session, "?"]);
    let screen = wait_for(&session, "Esc closes it", 10);
    assert!(screen.contains("Esc closes it"), "{screen}");
    tmux(&["send-keys", "-t", &session, "Escape"]);
    std::thread::sleep(Duration::from_millis(800));
    let screen = tmux(&["capture-pane", "-p", "-t", &session]);
    assert!(
        !screen.contains("Esc closes it")
            && !screen.contains("EXIT=")
            && !screen.contains("stopping"),
        "{screen}"
    );
    tmux(&["send-keys", "-t", &session, "q"]);
    let screen = wait_for(&session, "EXIT=", 30);
    tmux(&["kill-session", "-t", &session]);
    assert!(
        screen.contains("EXIT=130") && screen.contains("stopped after pass"),
        "{screen}"
    );
    assert!(
        !screen.contains("q stop & save"),
        "the dashboard is still on screen:\n{screen}"
    );
    for f in ["cornell.exr", "cornell.png", "checkpoint.snellck"] {
        assert!(out.join(f).is_file(), "{f} missing");
    }
    let snapshots = std::fs::read_dir(&out)
        .unwrap()
        .filter_map(|e| e.ok())
        .filter(|e| e.file_name().to_string_lossy().starts_with("cornell-pass"))
        .count();
    assert_eq!(snapshots, 2, "the `s` key writes both exports as snapshots");
}

#[test]
fn status_files_and_watch_follow_a_headless_render() {
    let dir = tempdir();
    let out = dir.path().join("out");
    let mut render = snell()
        .args([
            "run",
            "pipelines/cornell.toml",
            "--headless",
            "--set",
            "render.passes=2000",
            "--set",
            "render.width=48",
        ])
        .args(["--set", "render.height=36", "--out"])
        .arg(&out)
        .current_dir(root())
        .stdout(std::process::Stdio::null())
        .spawn()
        .unwrap();
    let watch = snell().arg("watch").arg(&out).output().unwrap();
    assert!(render.wait().unwrap().success());
    let text = ok_stdout(&watch);
    assert!(
        text.lines().last().unwrap_or("").contains("pass 2000/2000") && text.contains("[done]"),
        "{text}"
    );
    let s = snell::pipeline::status::read(&out).unwrap();
    assert_eq!(
        (s.stage.as_str(), s.pass, s.passes, s.width, s.height),
        ("done", 2000, 2000, 48, 36)
    );
    let preview = image::open(out.join("preview.png")).unwrap();
    assert_eq!((preview.width(), preview.height()), (48, 36));
    let e = snell()
        .arg("watch")
        .arg(dir.path().join("nothing"))
        .output()
        .unwrap();
    assert_eq!(e.status.code(), Some(2));
}

/// A stand-in for tev on loopback: the render sends `CreateImage` and then
/// `UpdateImageV3` packets whose last one is the final image, bit for bit.
#[test]
fn streams_the_image_to_a_tev_display_server() {
    use std::io::Read;
    let listener = std::net::TcpListener::bind("127.0.0.1:0").unwrap();
    let addr = listener.local_addr().unwrap().to_string();
    let server = std::thread::spawn(move || {
        let (mut s, _) = listener.accept().unwrap();
        let mut packets = Vec::new();
        loop {
            let mut len = [0u8; 4];
            if s.read_exact(&mut len).is_err() {
                break;
            }
            let mut body = vec![0u8; u32::from_le_bytes(len) as usize - 4];
            s.read_exact(&mut body).unwrap();
            packets.push(body);
        }
        packets
    });
    let dir = tempdir();
    let out = dir.path().join("out");
    let o = snell()
        .args([
            "run",
            "pipelines/cornell.toml",
            "--headless",
            "--set",
            "render.passes=3",
            "--set",
            "render.width=16",
        ])
        .args([
            "--set",
            "render.height=12",
            "--display-server",
            &addr,
            "--out",
        ])
        .arg(&out)
        .current_dir(root())
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let packets = server.join().unwrap();
    assert_eq!(packets[0][0], 4, "first packet must create the image");
    // type, grab focus, "cornell\0", width, height, 3 channels
    assert_eq!(&packets[0][2..10], b"cornell\0");
    assert_eq!(
        i32::from_le_bytes(packets[0][10..14].try_into().unwrap()),
        16
    );
    let last = packets.last().unwrap();
    assert_eq!(last[0], 6);
    let floats: Vec<f32> = last[last.len() - 16 * 12 * 12..]
        .chunks_exact(4)
        .map(|b| f32::from_le_bytes(b.try_into().unwrap()))
        .collect();
    let (_, _, px) = snell::image::read::read_exr(&out.join("cornell.exr")).unwrap();
    let exr: Vec<f32> = px.iter().flatten().copied().collect();
    assert_eq!(floats, exr);
    // An unreachable viewer is a warning, not a failure.
    let o = snell()
        .args([
            "run",
            "pipelines/cornell.toml",
            "--headless",
            "--set",
            "render.passes=1",
            "--set",
            "render.width=8",
        ])
        .args([
            "--set",
            "render.height=6",
            "--display-server",
            "127.0.0.1:1",
            "--out",
        ])
        .arg(dir.path().join("b"))
        .current_dir(root())
        .output()
        .unwrap();
    assert!(o.status.success());
    assert!(String::from_utf8_lossy(&o.stdout).contains("display server 127.0.0.1:1"));
}

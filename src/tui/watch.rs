//! `snell watch OUTPUT_DIR`: the dashboard for a render running in another
//! process (or on another machine sharing the directory), following its
//! `status.json` and `preview.png` until it ends. `q` leaves the watcher;
//! the render goes on.

use super::{Dashboard, PreviewImage, StageState};
use crate::image::tonemap::{Operator, ToneMap};
use crate::pipeline::run::Stage;
use crate::pipeline::status::{self, Status};
use ratatui::crossterm::event::{self, Event, KeyCode, KeyEventKind};
use std::path::Path;
use std::time::{Duration, Instant};

/// sRGB-encoded 8-bit to linear.
fn srgb_decode(v: u8) -> f32 {
    let x = v as f32 / 255.0;
    if x <= 0.04045 {
        x / 12.92
    } else {
        ((x + 0.055) / 1.055).powf(2.4)
    }
}

/// The preview PNG as linear RGB (shown with a linear display transform,
/// it reproduces the tone-mapped picture the render wrote).
pub fn load_preview(dir: &Path) -> Option<PreviewImage> {
    let img = image::open(dir.join(status::PREVIEW_FILE)).ok()?.to_rgb8();
    let (width, height) = img.dimensions();
    let rgb = img
        .pixels()
        .map(|p| [srgb_decode(p[0]), srgb_decode(p[1]), srgb_decode(p[2])])
        .collect();
    Some(PreviewImage { width, height, rgb })
}

fn apply(d: &mut Dashboard, s: &Status) {
    d.title = format!("{} (watching)", s.pipeline);
    d.pass = (s.pass, s.passes);
    d.samples_per_sec = (s.samples_per_sec, s.samples_per_sec);
    d.rays_per_sec = (s.rays_per_sec, s.rays_per_sec);
    d.elapsed = Duration::from_secs_f64(s.elapsed_s.max(0.0));
    d.eta = Duration::from_secs_f64(s.eta_s.max(0.0));
    d.dropped = s.dropped;
    d.census = s.census;
    for (stage, st) in &mut d.stages {
        *st = match (*stage, s.stage.as_str()) {
            (Stage::Load | Stage::Bvh, _) => StageState::Done(Duration::ZERO, String::new()),
            (Stage::Render, "render") => StageState::Running,
            (Stage::Render, other) => StageState::Done(d.elapsed, other.to_string()),
            (_, "done") => StageState::Done(Duration::ZERO, String::new()),
            _ => StageState::Waiting,
        };
    }
}

/// Follows the render in `dir`; returns the exit code.
pub fn watch(dir: &Path, interactive: bool, mode: super::preview::PreviewMode) -> i32 {
    let started = Instant::now();
    // Wait a little for a render that is just starting.
    let first = loop {
        match status::read(dir) {
            Ok(s) => break s,
            Err(e) if started.elapsed() > Duration::from_secs(10) => {
                eprintln!("error: {e} (is a render writing to {}?)", dir.display());
                return 2;
            }
            Err(_) => std::thread::sleep(Duration::from_millis(200)),
        }
    };
    if !interactive {
        let mut last = None;
        loop {
            let s = status::read(dir).unwrap_or_else(|_| first.clone());
            if last.as_ref() != Some(&(s.pass, s.stage.clone())) {
                println!(
                    "pass {}/{}  {:.0} samples/s  eta {:.0}s  [{}]",
                    s.pass, s.passes, s.samples_per_sec, s.eta_s, s.stage
                );
                last = Some((s.pass, s.stage.clone()));
            }
            if s.stage != "render" {
                return 0;
            }
            std::thread::sleep(Duration::from_millis(500));
        }
    }
    let Ok(mut terminal) = ratatui::try_init() else {
        return watch(dir, false, mode);
    };
    let mut d = Dashboard::new(
        "",
        ToneMap {
            operator: Operator::Linear,
            exposure: 0.0,
        },
        first.passes,
    );
    d.preview_mode = mode.resolve();
    d.graphics = super::graphics_for(mode);
    let mut s = first;
    let code = loop {
        if let Ok(new) = status::read(dir) {
            s = new;
        }
        apply(&mut d, &s);
        if let Some(p) = load_preview(dir)
            && p != d.beauty
        {
            d.set_previews(p, None);
        }
        d.finished = s.stage != "render";
        let _ = terminal.draw(|f| super::draw(f, &mut d));
        if d.finished {
            break 0;
        }
        if event::poll(Duration::from_millis(500)).unwrap_or(false)
            && let Ok(Event::Key(k)) = event::read()
            && k.kind == KeyEventKind::Press
        {
            match k.code {
                KeyCode::Char('q') | KeyCode::Esc => break 0,
                KeyCode::Char('+') | KeyCode::Char('=') => d.adjust_exposure(0.5),
                KeyCode::Char('-') => d.adjust_exposure(-0.5),
                KeyCode::Char('?') => d.help = !d.help,
                _ => {}
            }
        }
    };
    ratatui::restore();
    println!("{}: pass {}/{} [{}]", s.pipeline, s.pass, s.passes, s.stage);
    code
}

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
    // The PNG is already tone-mapped: shown linearly it is the picture as written.
    d.written_as = Some(if s.tonemap.is_empty() {
        "as written".to_string()
    } else {
        format!("as written: {}", s.tonemap)
    });
    if !s.shard.is_empty() {
        d.title = format!("{} (watching shard {})", s.pipeline, s.shard);
    }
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

/// How long a directory that does not exist may take to appear (a render
/// started just before the watcher creates it).
const NO_DIR_WAIT: Duration = Duration::from_secs(10);

/// Why there is no status to show yet, in words that say what to do.
fn waiting_for(dir: &Path, error: &str) -> String {
    if !dir.exists() {
        return format!(
            "{} does not exist: waiting {}s for a render to create it (give a render's --out, or its pipeline's output_dir)",
            dir.display(),
            NO_DIR_WAIT.as_secs()
        );
    }
    let path = dir.join(status::STATUS_FILE);
    if !path.exists() {
        format!(
            "waiting for {}: no render has written it yet (a `snell run` with this output directory writes it every few seconds)",
            path.display()
        )
    } else {
        format!(
            "waiting for {} to be rewritten: it is not a status record ({error})",
            path.display()
        )
    }
}

/// Follows the render in `dir`; returns the exit code.
pub fn watch(dir: &Path, interactive: bool, mode: super::preview::PreviewMode) -> i32 {
    if dir.exists() && !dir.is_dir() {
        eprintln!(
            "error: {} is not a directory: give the output directory of a render (its --out, or the pipeline's output_dir)",
            dir.display()
        );
        return 2;
    }
    if interactive && let Ok(mut terminal) = ratatui::try_init() {
        return match wait_interactive(dir, &mut terminal) {
            Ok(first) => follow(dir, first, terminal, mode),
            Err(code) => {
                ratatui::restore();
                if code != 0 {
                    eprintln!(
                        "error: {} did not appear in {}s",
                        dir.display(),
                        NO_DIR_WAIT.as_secs()
                    );
                }
                code
            }
        };
    }
    let Some(first) = wait_plain(dir) else {
        return 2;
    };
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

/// Waits up to 10 s for a status, saying once what it waits for.
fn wait_plain(dir: &Path) -> Option<Status> {
    let started = Instant::now();
    let mut said = false;
    loop {
        let error = match status::read(dir) {
            Ok(s) => return Some(s),
            Err(e) => e,
        };
        if !said {
            eprintln!("{}", waiting_for(dir, &error));
            said = true;
        }
        if started.elapsed() > NO_DIR_WAIT {
            eprintln!(
                "error: no status in {} after {}s (is a render writing to it?)",
                dir.display(),
                NO_DIR_WAIT.as_secs()
            );
            return None;
        }
        std::thread::sleep(Duration::from_millis(200));
    }
}

/// Waits for a status on screen: in an existing directory as long as it
/// takes, for one that does not exist [`NO_DIR_WAIT`]. `Err(code)` when
/// `q` was pressed (0) or the directory never appeared (2).
fn wait_interactive(dir: &Path, terminal: &mut ratatui::DefaultTerminal) -> Result<Status, i32> {
    use ratatui::widgets::{Block, Borders, Paragraph, Wrap};
    let started = Instant::now();
    loop {
        let error = match status::read(dir) {
            Ok(s) => return Ok(s),
            Err(e) => e,
        };
        if !dir.exists() && started.elapsed() > NO_DIR_WAIT {
            return Err(2);
        }
        let why = waiting_for(dir, &error);
        let _ = terminal.draw(|f| {
            let area = f.area();
            let body = ratatui::layout::Rect::new(
                area.x,
                area.y,
                area.width,
                area.height.saturating_sub(1),
            );
            f.render_widget(
                Paragraph::new(why.as_str())
                    .wrap(Wrap { trim: true })
                    .block(
                        Block::default()
                            .borders(Borders::ALL)
                            .title(" snell watch "),
                    ),
                body,
            );
            f.render_widget(
                Paragraph::new(" q quit ").style(
                    ratatui::style::Style::default()
                        .add_modifier(ratatui::style::Modifier::REVERSED),
                ),
                ratatui::layout::Rect::new(area.x, area.bottom().saturating_sub(1), area.width, 1),
            );
        });
        if event::poll(Duration::from_millis(300)).unwrap_or(false)
            && let Ok(Event::Key(k)) = event::read()
            && k.kind == KeyEventKind::Press
            && k.code == KeyCode::Char('q')
        {
            return Err(0);
        }
    }
}

/// The dashboard over a render that has written its first status.
fn follow(
    dir: &Path,
    first: Status,
    mut terminal: ratatui::DefaultTerminal,
    mode: super::preview::PreviewMode,
) -> i32 {
    let mut d = Dashboard::new(
        "",
        ToneMap {
            operator: Operator::Linear,
            exposure: 0.0,
        },
        first.passes,
    );
    d.watching = true;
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
                KeyCode::Char('q') => break 0,
                KeyCode::Esc => d.help = false,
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

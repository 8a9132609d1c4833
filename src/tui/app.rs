//! The dashboard's event loop: the render on its own thread, reporting
//! through a channel; the UI thread draws at most 4 times a second and reads
//! keys. Quitting, pausing and the display transform never block the render
//! longer than the pause the user asked for.

use super::{Dashboard, PreviewImage};
use crate::pipeline::Pipeline;
use crate::pipeline::run::{self, Observer, RunError, RunOptions, RunReport, Stage};
use crate::render::film::Film;
use crate::render::film::{downsample, downsample_std_error};
use crate::render::{Control, PassStats};
use ratatui::crossterm::event::{self, Event as TermEvent, KeyCode, KeyEventKind, KeyModifiers};
use std::sync::Arc;
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::mpsc::{Receiver, Sender, channel};
use std::time::{Duration, Instant};

/// What the render thread tells the UI.
pub enum Event {
    /// a stage finished
    Stage(Stage, Duration, String),
    /// a warning
    Warning(String),
    /// a pass finished, with new previews (beauty, standard error) if due
    Pass(PassStats, Option<(PreviewImage, PreviewImage)>),
    /// AOV previews (albedo, normals)
    Aovs(Vec<(String, PreviewImage)>),
}

/// Largest preview sent to the UI (the terminal shows far fewer pixels).
const PREVIEW_MAX: u32 = 320;
/// Fastest preview refresh.
const PREVIEW_EVERY: Duration = Duration::from_millis(250);

/// Sends the run's progress to the UI thread.
struct ChannelObserver {
    tx: Sender<Event>,
    paused: Arc<AtomicBool>,
    stop: Arc<AtomicBool>,
    last_preview: Option<Instant>,
}

impl Observer for ChannelObserver {
    fn stage_done(&mut self, stage: Stage, time: Duration, detail: &str) {
        let _ = self.tx.send(Event::Stage(stage, time, detail.to_string()));
    }
    fn warning(&mut self, message: &str) {
        let _ = self.tx.send(Event::Warning(message.to_string()));
    }
    fn aovs(&mut self, films: &[(&str, Film)]) {
        let images = films
            .iter()
            .map(|(name, f)| (name.to_string(), downsample(f, PREVIEW_MAX)))
            .collect();
        let _ = self.tx.send(Event::Aovs(images));
    }
    fn pass_done(&mut self, stats: &PassStats, film: &Film) -> Control {
        let (done, total) = stats.progress();
        let due = done == total
            || self
                .last_preview
                .is_none_or(|t| t.elapsed() >= PREVIEW_EVERY);
        let preview = due.then(|| {
            self.last_preview = Some(Instant::now());
            (
                downsample(film, PREVIEW_MAX),
                downsample_std_error(film, PREVIEW_MAX),
            )
        });
        let _ = self.tx.send(Event::Pass(*stats, preview));
        // Paused: wait here, between passes, until resumed or stopped.
        while self.paused.load(Ordering::Relaxed) && !self.stop.load(Ordering::Relaxed) {
            std::thread::sleep(Duration::from_millis(50));
        }
        Control::Continue
    }
    fn restore_terminal(&self) -> Option<fn()> {
        Some(ratatui::restore)
    }
}

/// Resident memory of this process, from /proc (Linux).
fn resident_bytes() -> Option<u64> {
    let s = std::fs::read_to_string("/proc/self/statm").ok()?;
    let pages: u64 = s.split_whitespace().nth(1)?.parse().ok()?;
    Some(pages * 4096)
}

fn apply(d: &mut Dashboard, e: Event, samples: &mut u64, rays: &mut u64) {
    match e {
        Event::Stage(s, t, detail) => d.stage_done(s, t, &detail),
        Event::Warning(w) => d.log.push(format!("warning: {w}")),
        Event::Pass(s, preview) => {
            *samples += s.samples;
            *rays += s.rays;
            let secs = s.elapsed.as_secs_f64().max(1e-9);
            d.pass = s.progress();
            d.samples_per_sec = (s.samples_per_sec(), *samples as f64 / secs);
            d.rays_per_sec = (s.rays_per_sec(), *rays as f64 / secs);
            d.elapsed = s.elapsed;
            d.eta = s.eta();
            if s.dropped > 0 {
                d.log.push(format!(
                    "pass {}: dropped {} NaN/Inf samples",
                    s.pass, s.dropped
                ));
            }
            d.dropped = s.dropped_total;
            d.census = s.census_run;
            if let Some((beauty, error)) = preview {
                d.set_previews(beauty, Some(error));
            }
        }
        Event::Aovs(images) => d.set_aovs(images),
    }
}

/// Runs the pipeline under the dashboard. `Err` from the terminal means it
/// could not be set up (the caller falls back to plain lines).
pub fn run(
    p: &Pipeline,
    opts: &RunOptions,
    plugins_hint: &str,
    mode: super::preview::PreviewMode,
) -> std::io::Result<Result<RunReport, RunError>> {
    let mut terminal = ratatui::try_init()?;
    let mut d = Dashboard::new(&p.file.display().to_string(), p.tonemap, p.passes);
    d.preview_mode = mode.resolve();
    d.graphics = super::graphics_for(mode);
    d.plugins = plugins_hint.to_string();
    let (tx, rx): (Sender<Event>, Receiver<Event>) = channel();
    let paused = Arc::new(AtomicBool::new(false));
    let stop = opts.controls.stop.clone();
    let result = std::thread::scope(|scope| {
        let paused_r = paused.clone();
        let worker = scope.spawn(move || {
            let mut obs = ChannelObserver {
                tx,
                paused: paused_r,
                stop: opts.controls.stop.clone(),
                last_preview: None,
            };
            // The dashboard also offers albedo and normals as channels.
            let opts = RunOptions {
                aov_previews: true,
                ..opts.clone()
            };
            run::run(p, &opts, &mut obs)
        });
        let (mut samples, mut rays) = (0u64, 0u64);
        let mut last_draw = Instant::now() - Duration::from_secs(1);
        let mut dirty = true;
        loop {
            while let Ok(e) = rx.try_recv() {
                apply(&mut d, e, &mut samples, &mut rays);
                dirty = true;
            }
            if worker.is_finished() {
                d.finished = true;
                let _ = terminal.draw(|f| super::draw(f, &mut d));
                break;
            }
            if dirty && last_draw.elapsed() >= Duration::from_millis(250) {
                d.memory = resident_bytes();
                let _ = terminal.draw(|f| super::draw(f, &mut d));
                last_draw = Instant::now();
                dirty = false;
            }
            if event::poll(Duration::from_millis(100)).unwrap_or(false) {
                match event::read() {
                    Ok(TermEvent::Key(k)) if k.kind == KeyEventKind::Press => {
                        let ctrl_c = k.code == KeyCode::Char('c')
                            && k.modifiers.contains(KeyModifiers::CONTROL);
                        match k.code {
                            _ if ctrl_c && d.stopping => {
                                std::process::exit(crate::report::exit::STOPPED)
                            }
                            // Esc only closes the help: a reflex key must not end a render.
                            KeyCode::Esc => d.help = false,
                            _ if ctrl_c || k.code == KeyCode::Char('q') => {
                                stop.store(true, Ordering::Relaxed);
                                paused.store(false, Ordering::Relaxed);
                                d.stopping = true;
                                d.paused = false;
                            }
                            KeyCode::Char('p') => {
                                d.paused = !d.paused;
                                paused.store(d.paused, Ordering::Relaxed);
                            }
                            KeyCode::Char('+') | KeyCode::Char('=') => d.adjust_exposure(0.5),
                            KeyCode::Char('-') => d.adjust_exposure(-0.5),
                            KeyCode::Char('t') => d.next_operator(),
                            KeyCode::Char('v') => d.next_channel(),
                            KeyCode::Char('s') => {
                                opts.controls.snapshot.store(true, Ordering::Relaxed);
                                d.log.push("snapshot after this pass".into());
                            }
                            KeyCode::Char('?') => d.help = !d.help,
                            _ => {}
                        }
                        dirty = true;
                    }
                    Ok(TermEvent::Resize(..)) => dirty = true,
                    _ => {}
                }
            }
        }
        worker.join().unwrap_or(Err(RunError::Panicked))
    });
    ratatui::restore();
    Ok(result)
}

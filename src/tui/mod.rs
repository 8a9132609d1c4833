//! The terminal dashboard: the pipeline's stages, pass progress and rates,
//! a live half-block preview of the image, and a log — drawn with ratatui,
//! fit for SSH (no mouse, at most 4 redraws a second).
//!
//! The dashboard only listens: the render runs on its own thread and sends
//! [`Event`]s (see `app.rs`); nothing renders through the UI.

pub mod app;
pub mod preview;
pub mod watch;

use crate::image::tonemap::{Operator, ToneMap};
use crate::pipeline::run::Stage;
use crate::render::film::Census;
use crate::report::{fmt_duration, fmt_rate, sci};
use ratatui::Frame;
use ratatui::layout::{Constraint, Direction, Layout, Rect};
use ratatui::style::{Color, Modifier, Style};
use ratatui::text::{Line, Span};
use ratatui::widgets::{Block, Borders, Gauge, Paragraph, Wrap};
use std::time::Duration;

/// A stage's place in the timeline.
#[derive(Clone, Debug, PartialEq)]
pub enum StageState {
    /// not started
    Waiting,
    /// running
    Running,
    /// finished in this time, with a summary
    Done(Duration, String),
}

pub use crate::render::film::PreviewImage;

/// Everything the dashboard shows.
#[derive(Debug)]
pub struct Dashboard {
    /// pipeline file, for the title
    pub title: String,
    /// integrator and BRDF in use
    pub plugins: String,
    /// the five stages
    pub stages: Vec<(Stage, StageState)>,
    /// passes done and total
    pub pass: (u32, u32),
    /// samples/s in the last pass and on average
    pub samples_per_sec: (f64, f64),
    /// rays/s in the last pass and on average
    pub rays_per_sec: (f64, f64),
    /// elapsed render time
    pub elapsed: Duration,
    /// estimated time left
    pub eta: Duration,
    /// NaN/Inf samples dropped so far
    pub dropped: u64,
    /// the brightest samples so far (fireflies)
    pub census: Census,
    /// resident memory in bytes, if known
    pub memory: Option<u64>,
    /// the preview
    pub preview: PreviewImage,
    /// display transform of the preview (keys `+`, `-`, `t`)
    pub tonemap: ToneMap,
    /// warnings and messages
    pub log: Vec<String>,
    /// paused between passes (`p`)
    pub paused: bool,
    /// a stop was requested (`q`)
    pub stopping: bool,
    /// the help overlay (`?`)
    pub help: bool,
    /// the run ended
    pub finished: bool,
    /// how the preview is drawn
    pub preview_mode: preview::PreviewMode,
    /// sixel/kitty/iTerm2 preview, when the terminal has one
    pub graphics: Option<preview::Graphics>,
    /// the channel the preview shows (`v`)
    pub channel: Channel,
    /// the latest beauty image
    pub beauty: PreviewImage,
    /// the latest standard-error image, if the source has one
    pub std_error: Option<PreviewImage>,
    /// AOV images (albedo, normals), rendered before the beauty passes
    pub aovs: Vec<(String, PreviewImage)>,
    /// following another process's render (`snell watch`): its keys only
    pub watching: bool,
    /// how the preview was tone-mapped by whoever wrote it (`snell watch`)
    pub written_as: Option<String>,
}

/// What the preview shows.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Channel {
    /// the image
    Beauty,
    /// per-pixel standard error of the mean (where it is still noisy)
    StdError,
    /// the AOV image with this index in [`Dashboard::aovs`]
    Aov(usize),
}

impl Dashboard {
    /// A dashboard before anything happened.
    pub fn new(title: &str, tonemap: ToneMap, passes: u32) -> Dashboard {
        Dashboard {
            title: title.to_string(),
            plugins: String::new(),
            stages: [
                Stage::Load,
                Stage::Bvh,
                Stage::Render,
                Stage::Tonemap,
                Stage::Export,
            ]
            .into_iter()
            .map(|s| {
                (
                    s,
                    if s == Stage::Load {
                        StageState::Running
                    } else {
                        StageState::Waiting
                    },
                )
            })
            .collect(),
            pass: (0, passes),
            samples_per_sec: (0.0, 0.0),
            rays_per_sec: (0.0, 0.0),
            elapsed: Duration::ZERO,
            eta: Duration::ZERO,
            dropped: 0,
            census: Census::default(),
            memory: None,
            preview: PreviewImage::default(),
            tonemap,
            log: Vec::new(),
            paused: false,
            stopping: false,
            help: false,
            finished: false,
            preview_mode: preview::PreviewMode::Truecolor,
            graphics: None,
            channel: Channel::Beauty,
            beauty: PreviewImage::default(),
            std_error: None,
            aovs: Vec::new(),
            watching: false,
            written_as: None,
        }
    }

    /// Marks `stage` done and the next one running.
    pub fn stage_done(&mut self, stage: Stage, time: Duration, detail: &str) {
        let mut next = false;
        for (s, st) in &mut self.stages {
            if next && *st == StageState::Waiting {
                *st = StageState::Running;
                next = false;
            }
            if *s == stage {
                *st = StageState::Done(time, detail.to_string());
                next = true;
            }
        }
    }

    /// New preview images from the render.
    pub fn set_previews(&mut self, beauty: PreviewImage, std_error: Option<PreviewImage>) {
        self.beauty = beauty;
        self.std_error = std_error;
        self.show_channel();
    }

    /// AOV images to offer as channels.
    pub fn set_aovs(&mut self, aovs: Vec<(String, PreviewImage)>) {
        self.aovs = aovs;
    }

    /// Cycles the preview channel: beauty, standard error, then the AOVs,
    /// skipping what the source does not have.
    pub fn next_channel(&mut self) {
        let first_aov = || {
            if self.aovs.is_empty() {
                Channel::Beauty
            } else {
                Channel::Aov(0)
            }
        };
        self.channel = match self.channel {
            Channel::Beauty if self.std_error.is_some() => Channel::StdError,
            Channel::Beauty | Channel::StdError => first_aov(),
            Channel::Aov(i) if i + 1 < self.aovs.len() => Channel::Aov(i + 1),
            Channel::Aov(_) => Channel::Beauty,
        };
        self.show_channel();
    }

    fn show_channel(&mut self) {
        self.preview = match (self.channel, &self.std_error) {
            (Channel::StdError, Some(e)) => e.clone(),
            (Channel::Aov(i), _) if i < self.aovs.len() => self.aovs[i].1.clone(),
            _ => self.beauty.clone(),
        };
        self.invalidate_graphics();
    }

    /// The name of the channel on screen.
    pub fn channel_name(&self) -> &str {
        match self.channel {
            Channel::Beauty => "beauty",
            Channel::StdError => "standard error",
            Channel::Aov(i) => self.aovs.get(i).map_or("beauty", |a| a.0.as_str()),
        }
    }

    /// Changes the preview's exposure by `stops`.
    pub fn adjust_exposure(&mut self, stops: f32) {
        self.tonemap.exposure += stops;
        self.invalidate_graphics();
    }

    /// The graphics preview must be re-encoded.
    fn invalidate_graphics(&mut self) {
        if let Some(g) = self.graphics.as_mut() {
            g.dirty = true;
        }
    }

    /// Cycles the preview's tone-mapping operator.
    pub fn next_operator(&mut self) {
        self.invalidate_graphics();
        self.tonemap.operator = match self.tonemap.operator {
            Operator::Linear => Operator::Reinhard,
            Operator::Reinhard => Operator::Aces,
            Operator::Aces => Operator::Linear,
        };
    }
}

/// The graphics preview for `mode`, if any: forced protocols use the
/// terminal's font size when it answers the query; `Auto` takes a graphics
/// protocol only when the terminal reports one. Call after entering the
/// alternate screen (the query reads the terminal's answer from stdin).
pub fn graphics_for(mode: preview::PreviewMode) -> Option<preview::Graphics> {
    use ratatui_image::picker::{Picker, ProtocolType};
    let forced = mode.graphics();
    if forced.is_none() && mode != preview::PreviewMode::Auto {
        return None;
    }
    let mut picker = Picker::from_query_stdio().unwrap_or_else(|_| Picker::halfblocks());
    match forced {
        Some(p) => picker.set_protocol_type(p),
        None if picker.protocol_type() == ProtocolType::Halfblocks => return None,
        None => {}
    }
    Some(preview::Graphics {
        picker,
        state: None,
        dirty: true,
    })
}

/// Rows the stages panel needs: five stages and its border.
const STAGES_ROWS: u16 = 7;
/// Rows the log needs: four messages and its border.
const LOG_ROWS: u16 = 6;
/// The preview's least width beside the progress panel.
const PREVIEW_MIN_WIDTH: u16 = 16;
/// The progress panel's width beside the preview.
const PROGRESS_WIDTH: u16 = 44;

/// Where each panel goes on a screen of `area`: the footer's keys and the
/// progress (pass, ETA) always, then the stages, then the log, and the rest
/// to the preview, or, with no preview, to the log.
struct Panels {
    stages: Option<Rect>,
    progress: Rect,
    preview: Option<Rect>,
    log: Option<Rect>,
    footer: Rect,
}

fn panels(area: Rect, d: &Dashboard) -> Panels {
    let footer = Rect::new(
        area.x,
        area.bottom().saturating_sub(1),
        area.width,
        1.min(area.height),
    );
    let body = area.height.saturating_sub(1);
    let show_preview = d.preview_mode != preview::PreviewMode::None
        && area.width >= PROGRESS_WIDTH + PREVIEW_MIN_WIDTH;
    let progress = progress_rows(d).min(body);
    let mut left = body - progress;
    let take = |left: &mut u16, want: u16| {
        let h = if *left >= want {
            want
        } else if *left >= 3 {
            *left
        } else {
            0
        };
        *left -= h;
        h
    };
    let stages = take(&mut left, STAGES_ROWS);
    let log = take(&mut left, LOG_ROWS);
    let (mid, log) = if show_preview {
        (progress + left, log)
    } else if log > 0 {
        (progress, log + left)
    } else {
        (progress + left, 0)
    };
    let mut y = area.y;
    let mut row = |h: u16| {
        let r = Rect::new(area.x, y, area.width, h);
        y += h;
        (h > 0).then_some(r)
    };
    let stages = row(stages);
    let mid = row(mid).unwrap_or(Rect::new(area.x, area.y, area.width, 0));
    let log = row(log);
    let (progress, preview) = if show_preview {
        let cols = Layout::default()
            .direction(Direction::Horizontal)
            .constraints([
                Constraint::Length(PROGRESS_WIDTH),
                Constraint::Min(PREVIEW_MIN_WIDTH),
            ])
            .split(mid);
        (cols[0], Some(cols[1]))
    } else {
        (mid, None)
    };
    Panels {
        stages,
        progress,
        preview,
        log,
        footer,
    }
}

/// Draws the whole dashboard into `frame`.
pub fn draw(frame: &mut Frame, d: &mut Dashboard) {
    let area = frame.area();
    let at = panels(area, d);
    if let Some(r) = at.stages {
        draw_stages(frame, r, d);
    }
    draw_progress(frame, at.progress, d);
    if let Some(r) = at.preview {
        draw_preview(frame, r, d);
    }
    if let Some(r) = at.log {
        let log: Vec<Line> = d
            .log
            .iter()
            .rev()
            .take(r.height.saturating_sub(2) as usize)
            .rev()
            .map(|l| Line::from(l.as_str()))
            .collect();
        frame.render_widget(
            Paragraph::new(log)
                .wrap(Wrap { trim: true })
                .block(Block::default().borders(Borders::ALL).title(" log ")),
            r,
        );
    }
    frame.render_widget(
        Paragraph::new(footer(d, area.width))
            .style(Style::default().add_modifier(Modifier::REVERSED)),
        at.footer,
    );
    if d.help {
        let lines = help_lines(d);
        let r = centered(area, 66, lines.len() as u16 + 2);
        frame.render_widget(ratatui::widgets::Clear, r);
        frame.render_widget(
            Paragraph::new(lines)
                .wrap(Wrap { trim: false })
                .block(Block::default().borders(Borders::ALL).title(" keys ")),
            r,
        );
    }
}

/// The keys that work here, in full or, on a narrow screen, short.
fn footer(d: &Dashboard, width: u16) -> &'static str {
    match (d.watching, width >= 84) {
        (true, true) => " q stop watching (the render goes on)   +/- exposure   ? help ",
        (true, false) => " q quit  +/- exposure  ? help ",
        (false, true) => {
            " q stop & save   p pause   s snapshot   +/- exposure   t tone map   v channel   ? help "
        }
        (false, false) => " q stop  p pause  s snap  ? help ",
    }
}

fn help_lines(d: &Dashboard) -> Vec<Line<'static>> {
    let lines: &[&str] = if d.watching {
        &[
            "q   stop watching; the render goes on",
            "+/- preview exposure by 1/2 stop",
            "?   this help (Esc closes it)",
            "The preview is the render's preview.png, tone-mapped as written.",
        ]
    } else {
        &[
            "q   stop after this pass, write checkpoint and outputs",
            "p   pause / resume between passes",
            "+/- preview exposure by 1/2 stop",
            "t   cycle preview operator (linear, reinhard, aces)",
            "s   write every export now, as name-passNNNN",
            "v   preview channel: beauty / standard error / albedo / normals",
            "?   this help (Esc closes it)",
            "Ctrl-C works as q; a second one quits at once.",
        ]
    };
    lines.iter().map(|l| Line::from(*l)).collect()
}

fn draw_preview(frame: &mut Frame, area: Rect, d: &mut Dashboard) {
    let transform = match &d.written_as {
        Some(w) => format!("{w}; {:+.1} stops", d.tonemap.exposure),
        None => format!("{}, {:+.1} stops", d.tonemap.operator, d.tonemap.exposure),
    };
    let block = Block::default()
        .borders(Borders::ALL)
        .title(format!(" preview: {} ({transform}) ", d.channel_name()));
    let inner = block.inner(area);
    frame.render_widget(block, area);
    if let Some(g) = d.graphics.as_mut() {
        if g.dirty || g.state.is_none() {
            g.state = Some(
                g.picker
                    .new_resize_protocol(preview::to_dynamic(&d.preview, &d.tonemap)),
            );
            g.dirty = false;
        }
        if let Some(state) = g.state.as_mut() {
            frame.render_stateful_widget(ratatui_image::StatefulImage::default(), inner, state);
        }
    } else {
        frame.render_widget(
            preview::HalfBlocks {
                image: &d.preview,
                tonemap: d.tonemap,
                mode: d.preview_mode,
            },
            inner,
        );
    }
}

fn centered(area: Rect, w: u16, h: u16) -> Rect {
    let w = w.min(area.width);
    let h = h.min(area.height);
    Rect::new(
        area.x + (area.width - w) / 2,
        area.y + (area.height - h) / 2,
        w,
        h,
    )
}

/// `text` cut to `width` characters, ending in `…` when cut.
fn fit(text: &str, width: usize) -> String {
    if text.chars().count() <= width {
        text.to_string()
    } else if width == 0 {
        String::new()
    } else {
        text.chars().take(width - 1).chain(['…']).collect()
    }
}

fn draw_stages(frame: &mut Frame, area: Rect, d: &Dashboard) {
    // " ✓ " and the padded name come before the detail.
    let detail_width = (area.width as usize).saturating_sub(2 + 3 + 8);
    let rows = area.height.saturating_sub(2) as usize;
    // Cut short, the panel keeps the stage under way and those before it.
    let current = d
        .stages
        .iter()
        .position(|(_, st)| !matches!(st, StageState::Done(..)))
        .unwrap_or(d.stages.len() - 1);
    let first = (current + 1).saturating_sub(rows);
    let lines: Vec<Line> = d
        .stages
        .iter()
        .skip(first)
        .map(|(s, st)| {
            let (mark, color, rest) = match st {
                StageState::Waiting => ("·", Color::DarkGray, String::new()),
                StageState::Running => ("▶", Color::Yellow, "running".to_string()),
                StageState::Done(t, detail) => {
                    ("✓", Color::Green, format!("{}  {detail}", fmt_duration(*t)))
                }
            };
            Line::from(vec![
                Span::styled(format!(" {mark} "), Style::default().fg(color)),
                Span::styled(
                    format!("{:<8}", s.to_string()),
                    Style::default().add_modifier(Modifier::BOLD),
                ),
                Span::raw(fit(&rest, detail_width)),
            ])
        })
        .collect();
    frame.render_widget(
        Paragraph::new(lines).block(
            Block::default()
                .borders(Borders::ALL)
                .title(format!(" snell — {} ", d.title)),
        ),
        area,
    );
}

/// Rows the progress panel needs in full: border, gauge and its lines.
fn progress_rows(d: &Dashboard) -> u16 {
    2 + 1 + 6 + d.memory.is_some() as u16 + !d.plugins.is_empty() as u16
}

fn draw_progress(frame: &mut Frame, area: Rect, d: &Dashboard) {
    let block = Block::default().borders(Borders::ALL).title(" render ");
    let inner = block.inner(area);
    frame.render_widget(block, area);
    let parts = Layout::default()
        .direction(Direction::Vertical)
        .constraints([Constraint::Length(1), Constraint::Min(1)])
        .split(inner);
    let (done, total) = d.pass;
    let ratio = if total > 0 {
        done as f64 / total as f64
    } else {
        0.0
    };
    frame.render_widget(
        Gauge::default()
            .gauge_style(Style::default().fg(if d.paused { Color::Yellow } else { Color::Cyan }))
            .ratio(ratio.clamp(0.0, 1.0))
            .label(format!(
                "pass {done}/{total}{}",
                if d.paused {
                    " (paused)"
                } else if d.stopping {
                    " (stopping)"
                } else {
                    ""
                }
            )),
        parts[0],
    );
    let mut lines = vec![
        Line::from(format!(
            "samples/s {} (avg {})",
            fmt_rate(d.samples_per_sec.0),
            fmt_rate(d.samples_per_sec.1)
        )),
        Line::from(format!(
            "rays/s    {} (avg {})",
            fmt_rate(d.rays_per_sec.0),
            fmt_rate(d.rays_per_sec.1)
        )),
        Line::from(format!(
            "elapsed   {}   eta {}",
            fmt_duration(d.elapsed),
            fmt_duration(d.eta)
        )),
        Line::from(format!("NaN/Inf   {} dropped", d.dropped)),
        Line::from(format!(
            "largest   {} ({}× mean)",
            sci(d.census.largest as f64),
            sci(d.census.ratio()),
        )),
        Line::from(format!("fireflies {}", d.census.fireflies)),
    ];
    if let Some(m) = d.memory {
        lines.push(Line::from(format!(
            "memory    {:.1} MiB",
            m as f64 / (1024.0 * 1024.0)
        )));
    }
    lines.push(Line::from(d.plugins.clone()));
    frame.render_widget(Paragraph::new(lines).wrap(Wrap { trim: true }), parts[1]);
}

#[cfg(test)]
mod tests {
    use super::*;
    use ratatui::Terminal;
    use ratatui::backend::TestBackend;

    fn text(t: &Terminal<TestBackend>) -> String {
        let b = t.backend().buffer();
        (0..b.area.height)
            .map(|y| {
                (0..b.area.width)
                    .map(|x| b[(x, y)].symbol().to_string())
                    .collect::<String>()
            })
            .collect::<Vec<_>>()
            .join("\n")
    }

    fn dashboard() -> Dashboard {
        let mut d = Dashboard::new(
            "cornell.toml",
            ToneMap {
                operator: Operator::Linear,
                exposure: 0.0,
            },
            64,
        );
        d.stage_done(
            Stage::Load,
            Duration::from_millis(12),
            "scenes/cornell.scn: 9 shapes",
        );
        d.stage_done(
            Stage::Bvh,
            Duration::from_millis(3),
            "9 primitives, 2 nodes",
        );
        d.pass = (16, 64);
        d.samples_per_sec = (1.25e6, 1.2e6);
        d.rays_per_sec = (7.5e6, 7.0e6);
        d.dropped = 3;
        d.census = Census {
            largest: 1.3e8,
            at: (3, 4),
            pass: 9,
            fireflies: 191,
            image_mean: 0.5,
        };
        d.log.push("warning: something harmless".into());
        // left half pure red, right half black
        d.preview = PreviewImage {
            width: 4,
            height: 4,
            rgb: (0..16)
                .map(|i| if i % 4 < 2 { [1.0, 0.0, 0.0] } else { [0.0; 3] })
                .collect(),
        };
        d
    }

    #[test]
    fn layout_shows_progress_stats_and_stages() {
        let mut t = Terminal::new(TestBackend::new(100, 30)).unwrap();
        let mut d = dashboard();
        t.draw(|f| draw(f, &mut d)).unwrap();
        let s = text(&t);
        for want in [
            "pass 16/64",
            "samples/s 1.25M",
            "rays/s    7.50M",
            "3 dropped",
            "largest   1.30e8 (2.60e8× mean)",
            "fireflies 191",
            "load",
            "bvh",
            "render",
            "running",
            "something harmless",
            "q stop & save",
        ] {
            assert!(s.contains(want), "missing {want:?} in\n{s}");
        }
    }

    #[test]
    fn preview_cells_carry_the_image_colours() {
        let mut t = Terminal::new(TestBackend::new(100, 30)).unwrap();
        let mut d = dashboard();
        t.draw(|f| draw(f, &mut d)).unwrap();
        let b = t.backend().buffer();
        // the preview panel: find a half-block cell with red on both halves and one with black
        let (mut red, mut black) = (0, 0);
        for y in 0..b.area.height {
            for x in 45..b.area.width {
                let c = &b[(x, y)];
                if c.symbol() == "▀" {
                    match (c.fg, c.bg) {
                        (Color::Rgb(255, 0, 0), Color::Rgb(255, 0, 0)) => red += 1,
                        (Color::Rgb(0, 0, 0), Color::Rgb(0, 0, 0)) => black += 1,
                        _ => {}
                    }
                }
            }
        }
        assert!(red > 10 && black > 10, "red {red}, black {black}");
    }

    #[test]
    fn fallbacks_for_256_colour_and_plain_terminals() {
        assert_eq!(preview::ansi256(255, 0, 0), 196);
        assert_eq!(preview::ansi256(0, 0, 0), 16);
        assert_eq!(preview::ansi256(128, 128, 128), 244);
        let mut d = dashboard();
        d.preview_mode = preview::PreviewMode::Ansi256;
        let mut t = Terminal::new(TestBackend::new(100, 30)).unwrap();
        t.draw(|f| draw(f, &mut d)).unwrap();
        let b = t.backend().buffer();
        let reds = (0..30u16)
            .flat_map(|y| (45..100u16).map(move |x| (x, y)))
            .filter(|&(x, y)| b[(x, y)].fg == Color::Indexed(196))
            .count();
        assert!(reds > 10);
        d.preview_mode = preview::PreviewMode::Ascii;
        t.draw(|f| draw(f, &mut d)).unwrap();
        let s = text(&t);
        // pure red has luminance 0.21: the ramp's third step
        assert!(s.contains("::::::"), "{s}");
        assert!(!s.contains('▀'));
    }

    #[test]
    fn sixel_preview_is_encoded_into_the_preview_area() {
        let mut d = dashboard();
        let mut picker = ratatui_image::picker::Picker::halfblocks();
        picker.set_protocol_type(ratatui_image::picker::ProtocolType::Sixel);
        d.graphics = Some(preview::Graphics {
            picker,
            state: None,
            dirty: true,
        });
        let mut t = Terminal::new(TestBackend::new(100, 30)).unwrap();
        t.draw(|f| draw(f, &mut d)).unwrap();
        let b = t.backend().buffer();
        let sixel = (0..30u16)
            .flat_map(|y| (0..100u16).map(move |x| (x, y)))
            .any(|(x, y)| b[(x, y)].symbol().contains("\x1bP"));
        assert!(sixel, "no sixel sequence in the buffer");
        assert!(!d.graphics.as_ref().unwrap().dirty);
        d.adjust_exposure(0.5);
        assert!(
            d.graphics.as_ref().unwrap().dirty,
            "a new exposure must re-encode"
        );
    }

    #[test]
    fn v_switches_to_the_standard_error_channel() {
        let mut d = dashboard();
        let beauty = d.preview.clone();
        let error = PreviewImage {
            width: 1,
            height: 1,
            rgb: vec![[0.5; 3]],
        };
        d.set_previews(beauty.clone(), Some(error.clone()));
        d.next_channel();
        assert_eq!((d.channel, &d.preview), (Channel::StdError, &error));
        let mut t = Terminal::new(TestBackend::new(100, 30)).unwrap();
        t.draw(|f| draw(f, &mut d)).unwrap();
        assert!(text(&t).contains("preview: standard error"));
        d.next_channel();
        assert_eq!(d.preview, beauty);
        // without a standard-error image, `v` stays on beauty
        d.set_previews(beauty, None);
        d.next_channel();
        assert_eq!(d.channel, Channel::Beauty);
    }

    #[test]
    fn v_cycles_through_the_aov_channels() {
        let mut d = dashboard();
        let img = |v: f32| PreviewImage {
            width: 1,
            height: 1,
            rgb: vec![[v; 3]],
        };
        d.set_previews(img(0.1), Some(img(0.2)));
        d.set_aovs(vec![
            ("albedo".into(), img(0.3)),
            ("normals".into(), img(0.4)),
        ]);
        let mut seen = Vec::new();
        for _ in 0..4 {
            d.next_channel();
            seen.push((d.channel_name().to_string(), d.preview.rgb[0][0]));
        }
        assert_eq!(
            seen,
            [
                ("standard error".to_string(), 0.2),
                ("albedo".to_string(), 0.3),
                ("normals".to_string(), 0.4),
                ("beauty".to_string(), 0.1)
            ]
        );
        let mut t = Terminal::new(TestBackend::new(100, 30)).unwrap();
        d.next_channel();
        d.next_channel();
        t.draw(|f| draw(f, &mut d)).unwrap();
        assert!(text(&t).contains("preview: albedo"));
    }

    #[test]
    fn a_small_screen_keeps_progress_and_keys_first() {
        let mut d = dashboard();
        d.eta = Duration::from_secs(125);
        let mut t = Terminal::new(TestBackend::new(40, 12)).unwrap();
        t.draw(|f| draw(f, &mut d)).unwrap();
        let s = text(&t);
        for want in ["pass 16/64", "eta 2m05s", "q stop", "? help"] {
            assert!(s.contains(want), "missing {want:?} in\n{s}");
        }
        // Room to spare goes to the stages, then the log.
        let mut t = Terminal::new(TestBackend::new(40, 24)).unwrap();
        t.draw(|f| draw(f, &mut d)).unwrap();
        let s = text(&t);
        assert!(
            s.contains("pass 16/64") && s.contains("bvh") && s.contains("log"),
            "{s}"
        );
    }

    #[test]
    fn no_preview_gives_its_space_to_the_other_panels() {
        let mut d = dashboard();
        d.preview_mode = preview::PreviewMode::None;
        for i in 0..12 {
            d.log.push(format!("message {i}"));
        }
        let mut t = Terminal::new(TestBackend::new(100, 30)).unwrap();
        t.draw(|f| draw(f, &mut d)).unwrap();
        let s = text(&t);
        assert!(!s.contains("preview:"), "{s}");
        // The log grows past its usual four lines.
        assert!(s.contains("message 11") && s.contains("message 4"), "{s}");
    }

    #[test]
    fn a_cut_stage_line_ends_with_an_ellipsis() {
        let mut d = dashboard();
        d.stage_done(
            Stage::Bvh,
            Duration::from_millis(3),
            &format!("2313 primitives, {} and the end", "long ".repeat(30)),
        );
        let mut t = Terminal::new(TestBackend::new(60, 30)).unwrap();
        t.draw(|f| draw(f, &mut d)).unwrap();
        let s = text(&t);
        let line = s.lines().find(|l| l.contains("2313 primitives")).unwrap();
        assert!(line.contains("…") && !s.contains("and the end"), "{s}");
    }

    #[test]
    fn the_watcher_offers_only_the_keys_that_work_there() {
        let mut d = dashboard();
        d.watching = true;
        d.written_as = Some("as written: aces, exposure +0".into());
        let mut t = Terminal::new(TestBackend::new(100, 30)).unwrap();
        t.draw(|f| draw(f, &mut d)).unwrap();
        let s = text(&t);
        assert!(
            s.contains("q stop watching") && s.contains("as written: aces"),
            "{s}"
        );
        for gone in ["p pause", "s snapshot", "t tone map", "v channel", "Linear"] {
            assert!(!s.contains(gone), "{gone:?} in\n{s}");
        }
    }

    #[test]
    fn the_help_names_every_preview_channel() {
        let mut d = dashboard();
        d.help = true;
        let mut t = Terminal::new(TestBackend::new(100, 30)).unwrap();
        t.draw(|f| draw(f, &mut d)).unwrap();
        let s = text(&t);
        assert!(
            s.contains("v   preview channel: beauty / standard error / albedo / normals"),
            "{s}"
        );
    }

    #[test]
    fn keys_change_the_display_transform_and_resizing_relayouts() {
        let mut d = dashboard();
        d.next_operator();
        assert_eq!(d.tonemap.operator, Operator::Reinhard);
        d.help = true;
        for (w, h) in [(100, 30), (60, 20), (30, 12)] {
            let mut t = Terminal::new(TestBackend::new(w, h)).unwrap();
            t.draw(|f| draw(f, &mut d)).unwrap();
        }
    }
}

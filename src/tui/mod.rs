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

/// Draws the whole dashboard into `frame`.
pub fn draw(frame: &mut Frame, d: &mut Dashboard) {
    let area = frame.area();
    let rows = Layout::default()
        .direction(Direction::Vertical)
        .constraints([
            Constraint::Length(7),
            Constraint::Min(6),
            Constraint::Length(6),
            Constraint::Length(1),
        ])
        .split(area);
    draw_stages(frame, rows[0], d);
    let mid = Layout::default()
        .direction(Direction::Horizontal)
        .constraints([Constraint::Length(44), Constraint::Min(10)])
        .split(rows[1]);
    draw_progress(frame, mid[0], d);
    let block = Block::default().borders(Borders::ALL).title(format!(
        " preview: {} ({}, {:+.1} stops) ",
        d.channel_name(),
        d.tonemap.operator,
        d.tonemap.exposure
    ));
    let inner = block.inner(mid[1]);
    frame.render_widget(block, mid[1]);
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
    let log: Vec<Line> = d
        .log
        .iter()
        .rev()
        .take(4)
        .rev()
        .map(|l| Line::from(l.as_str()))
        .collect();
    frame.render_widget(
        Paragraph::new(log)
            .wrap(Wrap { trim: true })
            .block(Block::default().borders(Borders::ALL).title(" log ")),
        rows[2],
    );
    let footer =
        " q stop & save   p pause   s snapshot   +/- exposure   t tone map   v channel   ? help ";
    frame.render_widget(
        Paragraph::new(footer).style(Style::default().add_modifier(Modifier::REVERSED)),
        rows[3],
    );
    if d.help {
        let r = centered(area, 56, 11);
        frame.render_widget(ratatui::widgets::Clear, r);
        frame.render_widget(
            Paragraph::new(vec![
                Line::from("q   stop after this pass, write checkpoint and outputs"),
                Line::from("p   pause / resume between passes"),
                Line::from("+/- preview exposure by 1/2 stop"),
                Line::from("t   cycle preview operator (linear, reinhard, aces)"),
                Line::from("s   write every export now, as name-passNNNN"),
                Line::from("v   preview channel: beauty / standard error / albedo / normals"),
                Line::from("?   this help (Esc closes it)"),
                Line::from("Ctrl-C works as q; a second one quits at once."),
            ])
            .block(Block::default().borders(Borders::ALL).title(" keys ")),
            r,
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

fn draw_stages(frame: &mut Frame, area: Rect, d: &Dashboard) {
    let lines: Vec<Line> = d
        .stages
        .iter()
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
                Span::raw(rest),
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

//! Plain-line progress for pipes, logs and `--headless`.

use crate::pipeline::run::{Observer, Stage};
use crate::render::film::Film;
use crate::render::{Control, PassStats};
use crate::report::{fmt_duration, fmt_rate, sci};
use std::io::Write;
use std::time::Duration;

/// Plain-line progress for pipes, logs and `--headless`.
pub struct LogObserver<W: Write> {
    out: W,
    last_print: Option<std::time::Instant>,
}

impl<W: Write> LogObserver<W> {
    /// Logs to `out`.
    pub fn new(out: W) -> Self {
        LogObserver {
            out,
            last_print: None,
        }
    }
}

impl<W: Write> Observer for LogObserver<W> {
    fn stage_done(&mut self, stage: Stage, time: Duration, detail: &str) {
        let _ = writeln!(self.out, "[{stage}] {detail} ({})", fmt_duration(time));
    }
    fn warning(&mut self, message: &str) {
        let _ = writeln!(self.out, "warning: {message}");
    }
    fn pass_done(&mut self, s: &PassStats, _film: &Film) -> Control {
        let now = std::time::Instant::now();
        let (done, total) = s.progress();
        let due = done == total
            || done == 1
            || self
                .last_print
                .is_none_or(|t| now - t >= Duration::from_secs(1));
        if due {
            self.last_print = Some(now);
            let _ = writeln!(
                self.out,
                "pass {done}/{total}{}  {} samples/s  {} rays/s  elapsed {}  eta {}  largest {} ({}× mean){}{}",
                s.shard.suffix(),
                fmt_rate(s.samples_per_sec()),
                fmt_rate(s.rays_per_sec()),
                fmt_duration(s.elapsed),
                fmt_duration(s.eta()),
                sci(s.census_run.largest as f64),
                sci(s.census_run.ratio()),
                match s.census_run.fireflies {
                    0 => String::new(),
                    1 => "  1 firefly".into(),
                    n => format!("  {n} fireflies"),
                },
                if s.dropped_total > 0 {
                    format!("  dropped {} NaN/Inf", s.dropped_total)
                } else {
                    String::new()
                }
            );
        }
        Control::Continue
    }
}

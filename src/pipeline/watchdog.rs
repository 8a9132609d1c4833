//! The pass time-out (`render.pass_timeout`). A plugin call cannot be
//! interrupted safely, so a pass that runs past the limit (a plugin that
//! hangs) ends the process, with a message naming the plugins, once the
//! passes completed before it are saved as the checkpoint: the film is
//! shared with the render loop, which holds it only between passes.
//!
//! Only the passes' own time counts: the clock stops once a finished pass
//! is added, while the loop writes snapshots and status and waits in a
//! paused dashboard, and starts again when the next pass begins.

use crate::render::film::Film;
use std::io::Write;
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::{Arc, Mutex, MutexGuard};
use std::time::{Duration, Instant};

/// Locks `m`, taking its value even if a thread panicked holding it: the
/// render loop does not catch its own panics (the process ends with it),
/// so the watchdog never outlives a film left half added to.
pub fn lock<T>(m: &Mutex<T>) -> MutexGuard<'_, T> {
    m.lock().unwrap_or_else(|e| e.into_inner())
}

/// What the watchdog reads of the render loop.
#[derive(Clone, Copy, Debug)]
struct Watch {
    /// when the pass being timed began
    since: Instant,
    /// the passes in the film (the pass being timed is the next)
    passes: u32,
    /// whether a pass is running (false between passes)
    timing: bool,
}

impl Watch {
    /// A pass after `passes` starting now.
    fn start(passes: u32) -> Watch {
        Watch {
            since: Instant::now(),
            passes,
            timing: true,
        }
    }

    /// Whether the running pass has taken longer than `limit`.
    fn overdue(&self, limit: Duration) -> bool {
        self.timing && self.since.elapsed() > limit
    }
}

/// Saves the film, holding `passes` passes, as the checkpoint and returns
/// the message that ends the process: which pass is stuck, and what was
/// saved, or why nothing was.
pub type Save = Box<dyn FnOnce(&Film, u32) -> String + Send>;

/// The watching thread's handle.
pub struct Watchdog {
    watch: Arc<Mutex<Watch>>,
    done: Arc<AtomicBool>,
}

impl Watchdog {
    /// Starts watching a render whose film (holding `first_pass` passes) is
    /// `film`; when a pass runs past `limit` it calls `save` with the film as
    /// the loop left it, calls `restore` (the terminal, from a dashboard),
    /// prints the message `save` returned and ends the process with `exit`.
    pub fn start(
        limit: Duration,
        film: Arc<Mutex<Film>>,
        first_pass: u32,
        save: Save,
        restore: Option<fn()>,
        exit: i32,
    ) -> Watchdog {
        let watch = Arc::new(Mutex::new(Watch::start(first_pass)));
        let done = Arc::new(AtomicBool::new(false));
        let (w, d) = (watch.clone(), done.clone());
        std::thread::spawn(move || {
            while !d.load(Ordering::Relaxed) {
                std::thread::sleep(Duration::from_millis(100));
                if !lock(&w).overdue(limit) || d.load(Ordering::Relaxed) {
                    continue;
                }
                // The loop updates the watch while it holds the film, so with
                // the film held the two agree on the passes it holds.
                let f = lock(&film);
                let watch = *lock(&w);
                if !watch.overdue(limit) || d.load(Ordering::Relaxed) {
                    // The pass ended, or the render, while the film was held.
                    continue;
                }
                let message = save(&f, watch.passes);
                if let Some(restore) = restore {
                    restore();
                }
                let _ = writeln!(std::io::stderr(), "error: {message}");
                // A stuck plugin thread cannot be cancelled: only the process can end.
                std::process::exit(exit);
            }
        });
        Watchdog { watch, done }
    }

    /// A pass has ended with `passes` in the film: its time is up, and the
    /// loop's work between passes is not timed.
    pub fn between(&self, passes: u32) {
        let mut w = lock(&self.watch);
        w.passes = passes;
        w.timing = false;
    }

    /// The next pass begins.
    pub fn next_pass(&self) {
        let mut w = lock(&self.watch);
        *w = Watch::start(w.passes);
    }

    /// The render has ended: nothing is timed any more.
    pub fn finish(&self) {
        lock(&self.watch).timing = false;
        self.done.store(true, Ordering::Relaxed);
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A pass is overdue only while it runs: time spent between passes
    /// (a paused dashboard, a slow snapshot) never counts.
    #[test]
    fn only_a_running_pass_is_timed() {
        let limit = Duration::from_millis(20);
        let mut w = Watch::start(3);
        assert!(!w.overdue(limit));
        w.since -= Duration::from_millis(50);
        assert!(w.overdue(limit));
        w.timing = false;
        assert!(!w.overdue(limit), "between passes");
        let w = Watch::start(w.passes);
        assert!(!w.overdue(limit) && w.passes == 3);
    }

    /// The render loop's calls set what the watching thread reads: a pass
    /// ended stops the clock and counts the film's passes, the next pass
    /// starts it again, and the end of the render stops it for good.
    #[test]
    fn the_loop_stops_and_starts_the_clock() {
        let film = Arc::new(Mutex::new(Film::new(1, 1)));
        // A limit no test reaches: the thread never fires here.
        let save: Save = Box::new(|_, _| String::new());
        let dog = Watchdog::start(Duration::from_secs(3600), film, 2, save, None, 1);
        let read = || *lock(&dog.watch);
        assert!(read().timing && read().passes == 2);
        dog.between(5);
        assert!(!read().timing && read().passes == 5);
        lock(&dog.watch).since -= Duration::from_secs(7200);
        assert!(
            !read().overdue(Duration::from_secs(3600)),
            "a pause is not timed"
        );
        dog.next_pass();
        assert!(read().timing && read().passes == 5);
        assert!(read().since.elapsed() < Duration::from_secs(60));
        dog.finish();
        assert!(!read().timing && dog.done.load(Ordering::Relaxed));
    }
}

//! Test fixture BRDF `test-panicky`: panics in `eval` on purpose.
//!
//! The host's tests use it to check that a panicking plugin is caught at the
//! ABI boundary and reported, and that the render stops cleanly. With
//! `hang = true` it never returns from `eval` instead (the pass time-out
//! test). With `after = N` its first N evaluations in a process answer
//! as Lambert's white does, so that passes complete before it fails.

use snell_plugin::{Brdf, BrdfSample, Lobes, MaterialParams, Params, Rgb, V3, export_brdf};
use std::sync::atomic::{AtomicU64, Ordering};

/// A BRDF that panics (or hangs) when evaluated.
pub struct Panicky {
    hang: bool,
    after: u64,
}

/// Evaluations so far in this process, over all instances and threads.
static EVALS: AtomicU64 = AtomicU64::new(0);

impl Brdf for Panicky {
    const NAME: &'static str = "test-panicky";
    const DESCRIPTION: &'static str = "test fixture: panics (or hangs) in eval";
    const OPTIONS: &'static [&'static str] = &["hang", "after"];

    fn create(_material: &MaterialParams, options: &mut Params) -> Result<Self, String> {
        Ok(Panicky {
            hang: options.bool("hang")?.unwrap_or(false),
            after: options.number("after")?.map_or(0, |n| n.max(0.0) as u64),
        })
    }
    fn lobes(&self) -> Lobes {
        Lobes(Lobes::DIFFUSE | Lobes::REFLECTION)
    }
    fn eval(&self, _wo: V3, wi: V3) -> Rgb {
        if EVALS.fetch_add(1, Ordering::Relaxed) < self.after {
            return if wi.z > 0.0 {
                Rgb::splat(std::f32::consts::FRAC_1_PI)
            } else {
                Rgb::BLACK
            };
        }
        if self.hang {
            loop {
                std::thread::sleep(std::time::Duration::from_secs(1));
            }
        }
        panic!("test-panicky: eval called")
    }
    fn pdf(&self, _wo: V3, _wi: V3) -> f32 {
        1.0
    }
    fn sample(&self, _wo: V3, _u: [f32; 3]) -> Option<BrdfSample> {
        None
    }
}

export_brdf!(Panicky);

//! Test fixture BRDF `test-panicky`: panics in `eval` on purpose.
//!
//! The host's tests use it to check that a panicking plugin is caught at the
//! ABI boundary and reported, and that the render stops cleanly. With
//! `hang = true` it never returns from `eval` instead (the pass time-out test).

use snell_plugin::{Brdf, BrdfSample, Lobes, MaterialParams, Params, Rgb, V3, export_brdf};

/// A BRDF that panics (or hangs) when evaluated.
pub struct Panicky {
    hang: bool,
}

impl Brdf for Panicky {
    const NAME: &'static str = "test-panicky";
    const DESCRIPTION: &'static str = "test fixture: panics (or hangs) in eval";
    const OPTIONS: &'static [&'static str] = &["hang"];

    fn create(_material: &MaterialParams, options: &mut Params) -> Result<Self, String> {
        Ok(Panicky {
            hang: options.bool("hang")?.unwrap_or(false),
        })
    }
    fn lobes(&self) -> Lobes {
        Lobes(Lobes::DIFFUSE | Lobes::REFLECTION)
    }
    fn eval(&self, _wo: V3, _wi: V3) -> Rgb {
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

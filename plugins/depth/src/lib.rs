//! AOV integrator `depth`: distance from the camera to the first hit along
//! the (unit) camera ray; 0 where the ray escapes, so the film stays finite.

use snell_plugin::{Host, Integrator, Params, Ray, Rgb, Sampler, export_integrator};

/// The `depth` integrator.
pub struct Depth;

impl Integrator for Depth {
    const NAME: &'static str = "depth";
    const DESCRIPTION: &'static str = "AOV: distance to the first hit (0 on a miss)";

    fn create(_options: &mut Params) -> Result<Self, String> {
        Ok(Depth)
    }

    fn li(&self, host: &Host, ray: Ray, _s: &mut Sampler) -> Rgb {
        match host.trace(&ray) {
            Some(hit) => {
                let t = hit.c.t * ray.d.length();
                Rgb::new(t, t, t)
            }
            None => Rgb::BLACK,
        }
    }
}

export_integrator!(Depth);

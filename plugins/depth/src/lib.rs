//! AOV integrator `depth`: distance from the camera to the first hit along
//! the (unit) camera ray; 0 where the ray escapes, so the film stays finite.

use snell_plugin::integrator::li_n_from_first_hits;
use snell_plugin::{Hit, Host, Integrator, Params, Ray, Rgb, Sampler, export_integrator};

/// The `depth` integrator.
pub struct Depth;

impl Integrator for Depth {
    const NAME: &'static str = "depth";
    const DESCRIPTION: &'static str = "AOV: distance to the first hit (0 on a miss)";

    fn create(_options: &mut Params) -> Result<Self, String> {
        Ok(Depth)
    }

    fn li(&self, host: &Host, ray: Ray, s: &mut Sampler) -> Rgb {
        self.at(&ray, host.trace(&ray), s)
    }

    fn li_n(&self, host: &Host, rays: &[Ray], samplers: &mut [Sampler], out: &mut [Rgb]) {
        li_n_from_first_hits(host, rays, samplers, out, |ray, hit, s| {
            self.at(ray, hit.map(|c| Hit::of(*c)), s)
        });
    }
}

impl Depth {
    /// The estimate for `ray`, whose first hit is `hit`.
    fn at(&self, ray: &Ray, hit: Option<Hit>, _s: &mut Sampler) -> Rgb {
        match hit {
            Some(hit) => {
                let t = hit.c.t * ray.d.length();
                Rgb::new(t, t, t)
            }
            None => Rgb::BLACK,
        }
    }
}

export_integrator!(Depth);

//! AOV integrator `normals`: the world-space shading normal at the first hit,
//! turned towards the camera (what a denoiser or a debugging eye expects);
//! black where the ray escapes.
//!
//! Options: `remap = false` — if true, writes `0.5 n + 0.5` so a PNG (with
//! `tonemap = "linear"`) shows every direction as a colour.

use snell_plugin::integrator::li_n_from_first_hits;
use snell_plugin::{Hit, Host, Integrator, Params, Ray, Rgb, Sampler, export_integrator};

/// The `normals` integrator.
pub struct Normals {
    remap: bool,
}

impl Integrator for Normals {
    const NAME: &'static str = "normals";
    const DESCRIPTION: &'static str = "AOV: world-space shading normal at the first hit";
    const OPTIONS: &'static [&'static str] = &["remap"];

    fn create(options: &mut Params) -> Result<Self, String> {
        Ok(Normals {
            remap: options.bool("remap")?.unwrap_or(false),
        })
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

impl Normals {
    /// The estimate for `ray`, whose first hit is `hit`.
    fn at(&self, ray: &Ray, hit: Option<Hit>, _s: &mut Sampler) -> Rgb {
        let Some(hit) = hit else {
            return Rgb::BLACK;
        };
        let n = hit.facing(-ray.d).c.ns;
        let n = if n.dot(ray.d) > 0.0 { -n } else { n };
        if self.remap {
            Rgb::new(0.5 * n.x + 0.5, 0.5 * n.y + 0.5, 0.5 * n.z + 0.5)
        } else {
            Rgb::new(n.x, n.y, n.z)
        }
    }
}

export_integrator!(Normals);

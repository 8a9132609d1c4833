//! AOV integrator `heatmap`: how hard the BVH worked for each camera ray —
//! the nodes (or primitives) its closest-hit query tested, as a false-colour
//! ramp from black through blue, green and yellow to red at `max`, or as the
//! raw count in every channel (`raw = true`, for EXR and statistics).
//!
//! Options: `count = "nodes" | "prims" | "both"` (default `"nodes"`),
//! `max = 64` (the count shown as full red), `raw = false`.

use snell_plugin::{Host, Integrator, Params, Ray, Rgb, Sampler, export_integrator};

/// What the heat map counts.
#[derive(Clone, Copy, Debug, PartialEq)]
enum Count {
    Nodes,
    Prims,
    Both,
}

/// The `heatmap` integrator.
pub struct Heatmap {
    count: Count,
    max: f32,
    raw: bool,
}

impl Integrator for Heatmap {
    const NAME: &'static str = "heatmap";
    const DESCRIPTION: &'static str =
        "AOV: BVH traversal cost per camera ray (false colour or raw)";
    const OPTIONS: &'static [&'static str] = &["count", "max", "raw"];

    fn create(options: &mut Params) -> Result<Self, String> {
        let count = match options.string("count")?.unwrap_or("nodes") {
            "nodes" => Count::Nodes,
            "prims" => Count::Prims,
            "both" => Count::Both,
            other => {
                return Err(format!(
                    "option `count` must be \"nodes\", \"prims\" or \"both\", got \"{other}\""
                ));
            }
        };
        let max = options.number("max")?.unwrap_or(64.0);
        if !(max > 0.0 && max.is_finite()) {
            return Err(format!("option `max` must be a positive number, got {max}"));
        }
        Ok(Heatmap {
            count,
            max: max as f32,
            raw: options.bool("raw")?.unwrap_or(false),
        })
    }

    fn li(&self, host: &Host, ray: Ray, _s: &mut Sampler) -> Rgb {
        let (cost, _) = host.trace_cost(&ray);
        let n = match self.count {
            Count::Nodes => cost.nodes,
            Count::Prims => cost.prims,
            Count::Both => cost.nodes + cost.prims,
        } as f32;
        if self.raw {
            Rgb::new(n, n, n)
        } else {
            snell_colormap::heat(n / self.max)
        }
    }
}

export_integrator!(Heatmap);

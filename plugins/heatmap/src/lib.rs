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

/// The false-colour ramp at `x` in [0, 1]: black, blue, green, yellow, red.
fn ramp(x: f32) -> Rgb {
    const STOPS: [(f32, f32, f32); 5] = [
        (0.0, 0.0, 0.0),
        (0.0, 0.1, 0.9),
        (0.0, 0.8, 0.2),
        (0.95, 0.9, 0.0),
        (1.0, 0.0, 0.0),
    ];
    let x = x.clamp(0.0, 1.0) * (STOPS.len() - 1) as f32;
    let i = (x as usize).min(STOPS.len() - 2);
    let f = x - i as f32;
    let (a, b) = (STOPS[i], STOPS[i + 1]);
    Rgb::new(
        a.0 + (b.0 - a.0) * f,
        a.1 + (b.1 - a.1) * f,
        a.2 + (b.2 - a.2) * f,
    )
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
            ramp(n / self.max)
        }
    }
}

export_integrator!(Heatmap);

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn ramp_runs_black_to_red() {
        assert_eq!(ramp(0.0), Rgb::BLACK);
        assert_eq!(ramp(1.0), Rgb::new(1.0, 0.0, 0.0));
        assert_eq!(ramp(7.0), ramp(1.0));
        assert!(ramp(0.5).g > 0.5);
    }
}

//! The lanes' calls into BRDF plugins: a surface that is not the shipped
//! `diffuse` is shaded by its plugin's batch entries (ABI v1.6), one call
//! per plugin among the lanes of a stage, each lane with its own material.

use super::LANES;
use crate::render::world::World;
use snell_plugin::abi::{
    self, BrdfLanes, BrdfSampleLanes, F32Lanes, RgbLanes, U3, U3Lanes, V3Lanes,
};
use snell_plugin::brdf::{BrdfBatchHandle, PluginPanicked};
use snell_plugin::{BrdfSample, Lobes, Rgb, V3};
use std::ffi::c_void;

/// A lane's BRDF plugin: its batch entries (an index into
/// `World::batches`) and the material's instance.
#[derive(Clone, Copy, Debug)]
pub struct Brdf {
    /// index into `World::batches`
    pub batch: u32,
    /// the material's instance, made by that plugin
    pub inst: *const c_void,
}

/// What a failed batch call tells the render: the same words as a BRDF
/// panic inside the `path` plugin.
fn panicked(what: &str) -> String {
    format!("the BRDF plugin panicked in `{what}`")
}

/// Calls `call` once for each BRDF plugin among the lanes of `mask`, with
/// that plugin's lanes active in `lanes` (lane `k` of the call is the
/// kernel's lane `k`; `batch` holds each lane's plugin). Where the scene has
/// one plugin, all of `mask` is one call.
fn per_plugin(
    world: &World,
    lanes: &mut BrdfLanes,
    batch: &[u32; LANES],
    mask: u32,
    what: &str,
    mut call: impl FnMut(&BrdfBatchHandle, &BrdfLanes) -> Result<(), PluginPanicked>,
) -> Result<(), String> {
    let mut left = mask;
    while left != 0 {
        let first = batch[left.trailing_zeros() as usize];
        lanes.active = if world.batches.len() == 1 {
            left
        } else {
            let mut same = 0;
            let mut bits = left;
            while bits != 0 {
                let k = bits.trailing_zeros();
                bits &= bits - 1;
                same |= ((batch[k as usize] == first) as u32) << k;
            }
            same
        };
        left &= !lanes.active;
        call(&world.batches[first as usize], lanes).map_err(|_| panicked(what))?;
    }
    Ok(())
}

/// Puts `v` in lane `k` of `lanes`.
#[inline]
pub fn set(lanes: &mut V3Lanes, k: usize, v: V3) {
    lanes.x.0[k] = v.x;
    lanes.y.0[k] = v.y;
    lanes.z.0[k] = v.z;
}

/// The lanes' plugin BRDFs and the arrays of one field their batch calls
/// take and give, kept across a band's steps (made once, not per call).
pub struct Calls {
    /// each lane's material instance, where its vertex has a plugin BRDF
    /// (`active` is set per call)
    lanes: BrdfLanes,
    /// each such lane's plugin: an index into `World::batches`
    batch: [u32; LANES],
    /// the lanes with one
    mask: u32,
    /// each lane's `wo`
    wo: V3Lanes,
    /// each lane's `wi`, where a light sample is evaluated
    pub wi: V3Lanes,
    u: U3Lanes,
    f: RgbLanes,
    pdf: F32Lanes,
    sampled: BrdfSampleLanes,
}

impl Calls {
    /// No lane with a plugin BRDF.
    pub fn new() -> Calls {
        Calls {
            lanes: BrdfLanes {
                active: 0,
                inst: [std::ptr::null(); abi::LANES],
            },
            batch: [0; LANES],
            mask: 0,
            wo: V3Lanes::default(),
            wi: V3Lanes::default(),
            u: U3Lanes::default(),
            f: RgbLanes::default(),
            pdf: F32Lanes::default(),
            sampled: BrdfSampleLanes::default(),
        }
    }

    /// Lane `k`'s vertex: its plugin BRDF (`None` where the kernel shades
    /// it or there is no vertex) and `wo`.
    #[inline]
    pub fn set(&mut self, k: usize, brdf: Option<Brdf>, wo: V3) {
        self.mask &= !(1 << k);
        if let Some(b) = brdf {
            self.mask |= 1 << k;
            self.lanes.inst[k] = b.inst;
            self.batch[k] = b.batch;
            set(&mut self.wo, k, wo);
        }
    }

    /// The lanes whose vertex has a plugin BRDF.
    #[inline]
    pub fn mask(&self) -> u32 {
        self.mask
    }

    /// `f(wo, wi)` of the lanes of `mask` into `f`.
    pub fn eval(&mut self, world: &World, mask: u32, f: &mut [Rgb; LANES]) -> Result<(), String> {
        if mask == 0 {
            return Ok(());
        }
        let (wo, wi, out) = (&self.wo, &self.wi, &mut self.f);
        per_plugin(
            world,
            &mut self.lanes,
            &self.batch,
            mask,
            "eval",
            |b, lanes| {
                // SAFETY: each active lane's instance was made by the plugin
                // whose batch entries `b` holds (`per_plugin` groups lanes by
                // them), and the world that owns the instances outlives the call.
                unsafe { b.eval_n(lanes, wo, wi, out) }?;
                for_lanes(lanes.active, |k| {
                    f[k] = Rgb::new(out.r.0[k], out.g.0[k], out.b.0[k]);
                });
                Ok(())
            },
        )
    }

    /// The solid-angle pdf of the lanes of `mask` into `pdf`.
    pub fn pdf(&mut self, world: &World, mask: u32, pdf: &mut [f32; LANES]) -> Result<(), String> {
        if mask == 0 {
            return Ok(());
        }
        let (wo, wi, out) = (&self.wo, &self.wi, &mut self.pdf);
        per_plugin(
            world,
            &mut self.lanes,
            &self.batch,
            mask,
            "pdf",
            |b, lanes| {
                // SAFETY: as in `eval`.
                unsafe { b.pdf_n(lanes, wo, wi, out) }?;
                for_lanes(lanes.active, |k| pdf[k] = out.0[k]);
                Ok(())
            },
        )
    }

    /// The BRDF samples of the lanes of `mask` with the numbers `u` into
    /// `samples` (`None` where a lane's plugin produced no direction).
    pub fn sample(
        &mut self,
        world: &World,
        mask: u32,
        u: &[(U3, f32); LANES],
        samples: &mut [Option<BrdfSample>; LANES],
    ) -> Result<(), String> {
        if mask == 0 {
            return Ok(());
        }
        for_lanes(mask, |k| {
            self.u.u1.0[k] = u[k].0.u1;
            self.u.u2.0[k] = u[k].0.u2;
            self.u.u3.0[k] = u[k].0.u3;
        });
        let (wo, us, out) = (&self.wo, &self.u, &mut self.sampled);
        per_plugin(
            world,
            &mut self.lanes,
            &self.batch,
            mask,
            "sample",
            |b, lanes| {
                // SAFETY: as in `eval`.
                unsafe { b.sample_n(lanes, wo, us, out) }?;
                for_lanes(lanes.active, |k| {
                    samples[k] = (out.valid & (1 << k) != 0).then(|| BrdfSample {
                        wi: V3::new(out.wi.x.0[k], out.wi.y.0[k], out.wi.z.0[k]),
                        weight: Rgb::new(out.weight.r.0[k], out.weight.g.0[k], out.weight.b.0[k]),
                        pdf: out.pdf.0[k],
                        lobe: Lobes(out.lobe[k]),
                        eta: out.eta.0[k],
                    });
                });
                Ok(())
            },
        )
    }
}

/// Runs `f` for each lane of `mask`.
#[inline]
fn for_lanes(mut mask: u32, mut f: impl FnMut(usize)) {
    while mask != 0 {
        f(mask.trailing_zeros() as usize);
        mask &= mask - 1;
    }
}

//! One BVH over every primitive: an 8-wide compressed-wide BVH (`obvhs::CwBvh`)
//! built over primitive bounds, with primitives stored in the BVH's leaf order
//! so traversal needs no index indirection.

use crate::geometry::{Cylinder, Prim, PrimHit, RayPre};
use glam::Vec3A;
use obvhs::{BvhBuildParams, aabb::Aabb, cwbvh::CwBvh, ray::Ray, ray::RayHit};
use std::time::{Duration, Instant};

/// BVH build presets, from quick previews to final renders.
#[derive(Clone, Copy, Debug, PartialEq, Eq, serde::Deserialize, Default)]
#[serde(rename_all = "lowercase")]
pub enum Quality {
    /// obvhs `fast_build`: quickest build, slower traversal
    Fast,
    /// obvhs `medium_build`: about Embree's build time
    Medium,
    /// obvhs `slow_build`: best traversal for final renders
    #[default]
    High,
}

impl Quality {
    fn params(self) -> BvhBuildParams {
        match self {
            Quality::Fast => BvhBuildParams::fast_build(),
            Quality::Medium => BvhBuildParams::medium_build(),
            Quality::High => BvhBuildParams::slow_build(),
        }
    }
}

/// Numbers about a build, for logs and the dashboard.
#[derive(Clone, Copy, Debug)]
pub struct BuildStats {
    /// primitives in the BVH
    pub primitives: usize,
    /// BVH nodes
    pub nodes: usize,
    /// wall time of the build
    pub time: Duration,
}

/// The acceleration structure with its primitives in leaf order.
pub struct Accel {
    bvh: CwBvh,
    /// primitives, reordered so BVH leaf index = position here
    pub prims: Vec<Prim>,
    /// cylinder data referenced by `Prim::Cylinder`
    pub cylinders: Vec<Cylinder>,
    /// `order[i]` is the input index of `prims[i]`
    pub order: Vec<u32>,
    /// build statistics
    pub stats: BuildStats,
}

impl Accel {
    /// Builds the BVH; `prims` come back reordered (see [`Accel::order`]).
    pub fn build(prims: Vec<Prim>, cylinders: Vec<Cylinder>, quality: Quality) -> Accel {
        let start = Instant::now();
        let aabbs: Vec<Aabb> = prims
            .iter()
            .map(|p| {
                let (lo, hi) = p.bounds(&cylinders);
                Aabb::new(Vec3A::from(lo), Vec3A::from(hi))
            })
            .collect();
        let mut core = Duration::ZERO;
        let bvh = obvhs::cwbvh::builder::build_cwbvh(&aabbs, quality.params(), &mut core);
        let order = bvh.primitive_indices.clone();
        let prims: Vec<Prim> = order.iter().map(|&i| prims[i as usize]).collect();
        let stats = BuildStats {
            primitives: prims.len(),
            nodes: bvh.nodes.len(),
            time: start.elapsed(),
        };
        Accel {
            bvh,
            prims,
            cylinders,
            order,
            stats,
        }
    }

    /// Closest primitive along `(o, d)` closer than `tmax`: its index and hit.
    #[inline]
    pub fn closest(&self, pre: &RayPre, tmax: f32) -> Option<(u32, PrimHit)> {
        let ray = Ray::new(pre.o.into(), pre.d.into(), 0.0, tmax);
        let mut hit = RayHit::none();
        let mut best = PrimHit::default();
        let found = self.bvh.ray_traverse(ray, &mut hit, |r, id| {
            match self.prims[id].intersect(pre, r.tmax, &self.cylinders) {
                Some(h) => {
                    best = h;
                    h.t
                }
                None => f32::INFINITY,
            }
        });
        // `best` is the last accepted hit, which is the closest one: each
        // accepted hit shortens `tmax`, so later candidates must be nearer.
        found.then_some((hit.primitive_id, best))
    }

    /// True if any primitive lies on `(o, o + d tmax)`.
    #[inline]
    pub fn occluded(&self, pre: &RayPre, tmax: f32) -> bool {
        let ray = Ray::new(pre.o.into(), pre.d.into(), 0.0, tmax);
        !self.bvh.ray_traverse_miss(ray, |r, id| {
            match self.prims[id].intersect(pre, r.tmax, &self.cylinders) {
                Some(h) => h.t,
                None => f32::INFINITY,
            }
        })
    }
}

//! One BVH over every primitive: an 8-wide compressed-wide BVH (`obvhs::CwBvh`)
//! built over primitive bounds, with primitives stored in the BVH's leaf order
//! so traversal needs no index indirection.
//!
//! obvhs culls BVH nodes nearer than an absolute 1e-4 along a ray, which
//! would lose hits in a scene a few millimetres across. So the BVH lives in a
//! space scaled by a power of two that brings the scene to about 1024 units:
//! ray origins, `tmax` and hit distances are multiplied or divided by it on
//! the way in and out, which is exact in floating point, and primitives stay
//! in world space.

mod balance;
mod collapse;
mod packet;
mod pages;
mod wide;

pub use packet::{PACKET, PacketHits};
pub use wide::Simd;
use wide::{PlaneOffsets, octant_inv4};

use crate::geometry::{Cylinder, Prim, PrimHit, RayPre, triangle};
// `obvhs::traverse!` (in the tests' reference) names `UVec2` unqualified.
#[cfg(test)]
use glam::UVec2;
use glam::Vec3A;
use obvhs::{
    BvhBuildParams,
    aabb::Aabb,
    bvh2::reinsertion::ReinsertionOptimizer,
    cwbvh::{CwBvh, node::CwBvhNode},
    ploc::PlocBuilder,
    ray::Ray,
};
use rayon::prelude::*;
use std::mem::size_of_val;
use std::time::{Duration, Instant};

/// BVH build presets, from quick previews to final renders.
#[derive(Clone, Copy, Debug, PartialEq, Eq, serde::Deserialize, Default, clap::ValueEnum)]
#[serde(rename_all = "lowercase")]
pub enum Quality {
    /// obvhs `very_fast_build`: 0.7–0.9× `high`'s build time, 0.5–4% more traversal work
    Fast,
    /// obvhs `fast_build`: 0.9–1.0× `high`'s build time, up to 1.3% more traversal work
    Medium,
    /// obvhs `fast_build` with 2.5× its reinsertion, for final renders: as
    /// little traversal work as obvhs's `slow_build` (±0.8% on six scenes;
    /// without spatial splits, which apply to triangles only, its wider PLOC
    /// search and finer sort buy nothing) at 0.5–0.7× its build time
    #[default]
    High,
}

impl Quality {
    fn params(self) -> BvhBuildParams {
        match self {
            Quality::Fast => BvhBuildParams::very_fast_build(),
            Quality::Medium => BvhBuildParams::fast_build(),
            Quality::High => BvhBuildParams {
                reinsertion_batch_ratio: 0.05,
                ..BvhBuildParams::fast_build()
            },
        }
    }
}

/// Numbers about a build, for logs and the dashboard.
#[derive(Clone, Copy, Debug)]
pub struct BuildStats {
    /// primitives in the BVH
    pub primitives: usize,
    /// of which triangles
    pub triangles: usize,
    /// BVH nodes
    pub nodes: usize,
    /// wall time of the build
    pub time: Duration,
    /// of which the tree: obvhs's PLOC build and reinsertion, the collapse to 8 wide (the rest: bounds, reordering)
    pub core_time: Duration,
}

/// The acceleration structure with its primitives in leaf order.
pub struct Accel {
    bvh: CwBvh,
    /// primitives, reordered so BVH leaf index = position here (private:
    /// the walks index them unchecked and `triangles_only` describes them,
    /// so nothing may change them after the build)
    prims: Vec<Prim>,
    /// cylinder data referenced by `Prim::Cylinder`
    pub cylinders: Vec<Cylinder>,
    /// `order[i]` is the input index of `prims[i]` (taken by whoever maps
    /// per-primitive data into leaf order, then empty)
    pub order: Vec<u32>,
    /// build statistics
    pub stats: BuildStats,
    /// power of two from world space to BVH space
    scale: f32,
    /// the node test traversal uses
    simd: Simd,
    /// whether traversal prefetches the nodes and leaves it will read next
    /// (only where they outgrow the caches: see [`PREFETCH_BYTES`])
    prefetch: bool,
    /// whether every primitive is a triangle (the walks then test
    /// triangles alone: [`Accel::prim_hit`])
    triangles_only: bool,
}

/// Nodes and primitives beyond this many bytes outgrow a core's L2 cache
/// (1–2 MiB on current x86-64), and traversal waits on memory: there,
/// prefetching a node's inner children and hit leaves as soon as its test
/// is done traced 1.4–1.5× the incoherent rays on igea (268k triangles,
/// 12 MB). Below it everything is cached already and the prefetches only
/// cost instructions (about 0.9× on the room's 2300 primitives).
const PREFETCH_BYTES: usize = 1 << 20;

/// Cache lines prefetched from the line of a node's first child on.
/// A fixed count, 576 B (six or seven of the 80-byte nodes, by where the
/// first starts in its line), asked for whatever the node test found:
/// a loop over just the children's lines mispredicted at its end, as did
/// the test for any inner child at all, and igea renders in 0.93–0.94 of
/// the time without them. Nine lines measured faster than 4, 6 or 11.
const NODE_LINES: usize = 9;

/// Cache lines prefetched from the line of the first primitive a node's
/// test enters on: 256 B, five or six of the 40-byte primitives (a leaf
/// holds one to three), branch-free as [`NODE_LINES`].
const PRIM_LINES: usize = 4;

/// How far (relative) beyond the hit found a child must start to be
/// skipped: its entry distance comes from the quantized box's slab test
/// in BVH space and the hit's from the triangle test, and near a
/// coordinate of 0 the boxes' padding can be smaller than the slab test's
/// rounding; 1e-5 is about 80 ulps, far above that rounding and far below
/// any distance that would make skipping worth it.
const CULL_MARGIN: f32 = 1.0 + 1e-5;

/// Nodes a depth-first walk may hold on its stack: a node replaces itself
/// with up to eight children, and the build keeps the tree within
/// [`balance::height_bound`] levels for any primitive count, so the walk
/// cannot outgrow it.
const WALK_STACK: usize = 7 * balance::height_bound(u32::MAX) as usize + 1;

/// The power of two that maps a scene of size `extent` to about 1024 units.
fn bvh_scale(extent: f32) -> f32 {
    if !(extent > 0.0) || !extent.is_finite() {
        return 1.0;
    }
    let e = (10.0 - extent.log2()).round().clamp(-100.0, 100.0) as i32;
    2f32.powi(e)
}

/// The ray in BVH space. A direction component of −0.0 becomes +0.0: obvhs
/// picks the traversal octant by `d < 0` (false for −0.0) but inverts it to
/// −1/ε, so the slab test saw its interval reversed and rays along a
/// coordinate plane (say, from the centre of a mesh to a vertex at x = 0)
/// missed every node.
///
/// Its inverse direction is obvhs's `safe_inverse` of each component,
/// without dividing again: `pre` holds 1/d already (the same quotient
/// wherever obvhs divides, since only −0.0 changed), and obvhs's
/// ±1/ε for tiny components is an exact scaling by 2²³.
#[inline]
fn bvh_ray(pre: &RayPre, k: f32, tmax: f32) -> Ray {
    let d = Vec3A::from(pre.d) + Vec3A::ZERO;
    let tiny = d.abs().cmple(Vec3A::splat(f32::EPSILON));
    debug_assert!(d.is_finite() && pre.o.is_finite());
    Ray {
        origin: (pre.o * k).into(),
        direction: d,
        inv_direction: Vec3A::select(
            tiny,
            d.signum() * (1.0 / f32::EPSILON),
            Vec3A::from(pre.inv_d),
        ),
        tmin: 0.0,
        tmax: tmax * k,
    }
}

impl Accel {
    /// Builds the BVH; `prims` come back reordered (see [`Accel::order`]).
    pub fn build(prims: Vec<Prim>, cylinders: Vec<Cylinder>, quality: Quality) -> Accel {
        let start = Instant::now();
        let bounds: Vec<_> = prims.par_iter().map(|p| p.bounds(&cylinders)).collect();
        let empty = || {
            (
                glam::Vec3::splat(f32::INFINITY),
                glam::Vec3::splat(f32::NEG_INFINITY),
            )
        };
        let (lo, hi) = bounds
            .par_iter()
            .fold(empty, |(a, b), (lo, hi)| (a.min(*lo), b.max(*hi)))
            .reduce(empty, |(a, b), (c, d)| (a.min(c), b.max(d)));
        let scale = bvh_scale((hi - lo).max_element());
        // Boxes grow by a few ulps: a ray through a vertex or along an edge
        // enters and leaves a box that ends exactly there at the same t, and
        // rounding in the slab test can then reject the node although the
        // watertight triangle test would accept the hit.
        let aabbs: Vec<Aabb> = bounds
            .par_iter()
            .map(|(lo, hi)| {
                let (lo, hi) = (*lo * scale, *hi * scale);
                let pad = lo.abs().max(hi.abs()) * 4e-7 + 1e-30;
                Aabb::new(Vec3A::from(lo - pad), Vec3A::from(hi + pad))
            })
            .collect();
        let core_start = Instant::now();
        let p = quality.params();
        // Clusters of boxes with one centre make PLOC quadratic: each goes
        // in as one box and comes back as a balanced subtree.
        let clusters = balance::centre_clusters(&aabbs);
        let (stand_ins, ids) = if clusters.is_empty() {
            (None, (0..aabbs.len() as u32).collect())
        } else {
            let (boxes, ids) = balance::stand_ins(&aabbs, &clusters);
            (Some(boxes), ids)
        };
        let input = stand_ins.as_deref().unwrap_or(&aabbs);
        let mut bvh2 = PlocBuilder::with_capacity(input.len()).build(
            p.ploc_search_distance,
            input,
            ids,
            p.sort_precision,
            p.search_depth_threshold,
        );
        ReinsertionOptimizer::default().run(&mut bvh2, p.reinsertion_batch_ratio, None);
        if !clusters.is_empty() {
            balance::expand(&mut bvh2, &clusters, &aabbs);
        }
        let mut bvh = collapse::to_cwbvh(&mut bvh2);
        drop(bvh2);
        let core = core_start.elapsed();
        // Primitives move into leaf order, so traversal indexes them
        // directly and the BVH's own index list is not kept.
        let order = std::mem::take(&mut bvh.primitive_indices);
        let mut leaf_order = pages::with_huge_capacity(order.len());
        leaf_order.par_extend(order.par_iter().map(|&i| prims[i as usize]));
        let prims: Vec<Prim> = leaf_order;
        bvh.nodes = pages::on_huge_pages(std::mem::take(&mut bvh.nodes));
        let prefetch =
            size_of_val(bvh.nodes.as_slice()) + size_of_val(prims.as_slice()) > PREFETCH_BYTES;
        let triangles = prims
            .iter()
            .filter(|p| matches!(p, Prim::Triangle(_)))
            .count();
        let triangles_only = triangles == prims.len();
        let stats = BuildStats {
            primitives: prims.len(),
            triangles,
            nodes: bvh.nodes.len(),
            time: start.elapsed(),
            core_time: core,
        };
        Accel {
            bvh,
            prims,
            cylinders,
            order,
            stats,
            scale,
            simd: Simd::detect(),
            prefetch,
            triangles_only,
        }
    }

    /// The node test traversal uses.
    pub fn simd(&self) -> Simd {
        self.simd
    }

    /// This BVH traversed with `simd`'s node test, or the baseline one where
    /// the CPU lacks it (both find the same hits; for benchmarks).
    pub fn with_simd(mut self, simd: Simd) -> Accel {
        self.simd = if simd == Simd::best() {
            simd
        } else {
            Simd::Baseline
        };
        self
    }

    /// Whether traversal prefetches: the nodes and primitives outgrow the
    /// cache (`PREFETCH_BYTES`). The renderer takes it as the sign that its
    /// per-primitive arrays miss the cache too.
    pub fn prefetches(&self) -> bool {
        self.prefetch
    }

    /// The primitives, in BVH leaf order (a hit's index is a position here).
    pub fn prims(&self) -> &[Prim] {
        &self.prims
    }

    /// Bytes held: BVH nodes, primitives, cylinders, the order map (if not yet taken).
    pub fn bytes(&self) -> usize {
        size_of_val(self.bvh.nodes.as_slice())
            + size_of_val(self.prims.as_slice())
            + size_of_val(self.cylinders.as_slice())
            + size_of_val(self.order.as_slice())
    }

    /// Closest primitive along `(o, d)` closer than `tmax`: its index and hit.
    #[inline]
    pub fn closest(&self, pre: &RayPre, tmax: f32) -> Option<(u32, PrimHit)> {
        #[cfg(target_arch = "x86_64")]
        if self.simd == Simd::Avx2 {
            // SAFETY: `simd` is Avx2 only where `Simd::best` found its features.
            return unsafe {
                match (self.prefetch, self.triangles_only) {
                    (true, true) => self.closest_avx2::<false, true, true>(pre, tmax).0,
                    (true, false) => self.closest_avx2::<false, true, false>(pre, tmax).0,
                    (false, true) => self.closest_avx2::<false, false, true>(pre, tmax).0,
                    (false, false) => self.closest_avx2::<false, false, false>(pre, tmax).0,
                }
            };
        }
        self.closest_baseline(pre, tmax)
    }

    /// [`Accel::closest`] with the baseline node test. Out of line, so that
    /// `closest` stays a branch and a call where it is inlined: the walks'
    /// stacks (8 KiB here, 4 KiB in the any-hit walk) made its frame probe
    /// the stack page by page on every query, AVX2 or not.
    #[inline(never)]
    fn closest_baseline(&self, pre: &RayPre, tmax: f32) -> Option<(u32, PrimHit)> {
        // SAFETY: not WIDE, so no instruction beyond the baseline's.
        unsafe {
            match (self.prefetch, self.triangles_only) {
                (true, true) => self.closest_impl::<false, false, true, true>(pre, tmax).0,
                (true, false) => self.closest_impl::<false, false, true, false>(pre, tmax).0,
                (false, true) => self.closest_impl::<false, false, false, true>(pre, tmax).0,
                (false, false) => self.closest_impl::<false, false, false, false>(pre, tmax).0,
            }
        }
    }

    /// Like [`Accel::closest`], also counting the BVH nodes and primitives
    /// the query tested (for traversal heat maps and `snell bench`).
    pub fn closest_counted(&self, pre: &RayPre, tmax: f32) -> (Option<(u32, PrimHit)>, [u32; 2]) {
        #[cfg(target_arch = "x86_64")]
        if self.simd == Simd::Avx2 {
            // SAFETY: `simd` is Avx2 only where `Simd::best` found its features.
            return unsafe {
                if self.triangles_only {
                    self.closest_avx2::<true, false, true>(pre, tmax)
                } else {
                    self.closest_avx2::<true, false, false>(pre, tmax)
                }
            };
        }
        // SAFETY: not WIDE.
        unsafe { self.closest_impl::<true, false, false, false>(pre, tmax) }
    }

    /// True if any primitive lies on `(o, o + d tmax)`: traversal ends at
    /// the first hit found (any-hit).
    #[inline]
    pub fn occluded(&self, pre: &RayPre, tmax: f32) -> bool {
        #[cfg(target_arch = "x86_64")]
        if self.simd == Simd::Avx2 {
            // SAFETY: `simd` is Avx2 only where `Simd::best` found its features.
            return unsafe {
                match (self.prefetch, self.triangles_only) {
                    (true, true) => self.occluded_avx2::<true, true>(pre, tmax),
                    (true, false) => self.occluded_avx2::<true, false>(pre, tmax),
                    (false, true) => self.occluded_avx2::<false, true>(pre, tmax),
                    (false, false) => self.occluded_avx2::<false, false>(pre, tmax),
                }
            };
        }
        self.occluded_baseline(pre, tmax)
    }

    /// [`Accel::occluded`] with the baseline node test, out of line as
    /// [`Accel::closest_baseline`] is.
    #[inline(never)]
    fn occluded_baseline(&self, pre: &RayPre, tmax: f32) -> bool {
        // SAFETY: not WIDE, so no instruction beyond the baseline's.
        unsafe {
            match (self.prefetch, self.triangles_only) {
                (true, true) => self.occluded_walk::<false, true, true>(pre, tmax),
                (true, false) => self.occluded_walk::<false, true, false>(pre, tmax),
                (false, true) => self.occluded_walk::<false, false, true>(pre, tmax),
                (false, false) => self.occluded_walk::<false, false, false>(pre, tmax),
            }
        }
    }

    /// [`Accel::closest_impl`] compiled for AVX2, with the wide node test.
    ///
    /// # Safety
    /// The CPU must support AVX2, BMI1/2, LZCNT and POPCNT ([`Simd::Avx2`]).
    #[cfg(target_arch = "x86_64")]
    #[target_feature(enable = "avx2,bmi1,bmi2,lzcnt,popcnt")]
    unsafe fn closest_avx2<const COUNT: bool, const PREFETCH: bool, const TRIS: bool>(
        &self,
        pre: &RayPre,
        tmax: f32,
    ) -> (Option<(u32, PrimHit)>, [u32; 2]) {
        // SAFETY: AVX2 is present (this function's contract).
        unsafe { self.closest_impl::<COUNT, true, PREFETCH, TRIS>(pre, tmax) }
    }

    /// [`Accel::occluded_walk`] compiled for AVX2, with the wide node test.
    ///
    /// # Safety
    /// The CPU must support AVX2, BMI1/2, LZCNT and POPCNT ([`Simd::Avx2`]).
    #[cfg(target_arch = "x86_64")]
    #[target_feature(enable = "avx2,bmi1,bmi2,lzcnt,popcnt")]
    unsafe fn occluded_avx2<const PREFETCH: bool, const TRIS: bool>(
        &self,
        pre: &RayPre,
        tmax: f32,
    ) -> bool {
        // SAFETY: AVX2 is present (this function's contract).
        unsafe { self.occluded_walk::<true, PREFETCH, TRIS>(pre, tmax) }
    }

    /// Any-hit traversal: a walk of its own, as [`Accel::closest_walk`]'s
    /// without the culling (any hit ends it, so the order children are
    /// taken in cannot change the answer), on an uninitialised stack of
    /// node indices, with the AVX2 node test when `WIDE` (and `PREFETCH`
    /// and `TRIS` as in [`Accel::closest_impl`]). obvhs's loop,
    /// which keeps a node's children as one group to decode again as they
    /// come off, took 1.6% more of the room's instructions, and its stack
    /// of 32 groups overwrites its top when full.
    ///
    /// # Safety
    /// When `WIDE`, the CPU must support AVX2, BMI1/2, LZCNT and POPCNT
    /// ([`Simd::Avx2`]).
    #[inline(always)]
    unsafe fn occluded_walk<const WIDE: bool, const PREFETCH: bool, const TRIS: bool>(
        &self,
        pre: &RayPre,
        tmax: f32,
    ) -> bool {
        if self.bvh.nodes.is_empty() {
            return false;
        }
        let (k, inv_k) = (self.scale, 1.0 / self.scale);
        let ray = bvh_ray(pre, k, tmax);
        let t = ray.tmax * inv_k;
        let oct_inv4 = octant_inv4(ray.direction);
        let rows = PlaneOffsets::new(ray.direction);
        let octant = oct_inv4 & 0xff;
        // Only entries below `sp` are read.
        let mut stack = [std::mem::MaybeUninit::<u32>::uninit(); WALK_STACK];
        stack[0].write(0);
        let mut sp = 1usize;
        while sp > 0 {
            sp -= 1;
            // SAFETY: entries below the old `sp` (within the stack) were written.
            let index = unsafe { stack.get_unchecked(sp).assume_init() };
            // SAFETY: node 0 and the children the walk stacks are the
            // build's, within `nodes` (`inner_child`).
            let node = unsafe { self.bvh.nodes.get_unchecked(index as usize) };
            // SAFETY: the caller's contract.
            let (hits, _) =
                unsafe { self.node_test::<WIDE, PREFETCH>(node, &ray, &rows, oct_inv4) };
            for j in HighFirst(hits & 0x00ff_ffff) {
                let id = node.primitive_base_idx + j;
                if self.prim_hit::<TRIS>(id, pre, t).is_some() {
                    return true;
                }
            }
            let mut inner = hits >> 24;
            while inner != 0 {
                let slot = inner.trailing_zeros() ^ octant;
                inner &= inner - 1;
                // SAFETY: the stack holds seven children a level for the
                // levels the build allows (`WALK_STACK`).
                unsafe { stack.get_unchecked_mut(sp) }.write(inner_child(node, slot));
                sp += 1;
            }
        }
        false
    }

    /// Closest-hit traversal; counts the work only when `COUNT` (compiled
    /// out of the render's queries), with the AVX2 node test when `WIDE`,
    /// prefetching when `PREFETCH` (a constant, so cached scenes pay nothing),
    /// testing triangles alone when `TRIS` (only where every primitive is one).
    ///
    /// # Safety
    /// When `WIDE`, the CPU must support AVX2, BMI1/2, LZCNT and POPCNT
    /// ([`Simd::Avx2`]).
    #[inline(always)]
    unsafe fn closest_impl<
        const COUNT: bool,
        const WIDE: bool,
        const PREFETCH: bool,
        const TRIS: bool,
    >(
        &self,
        pre: &RayPre,
        tmax: f32,
    ) -> (Option<(u32, PrimHit)>, [u32; 2]) {
        // SAFETY: the caller's contract.
        unsafe { self.closest_below::<COUNT, WIDE, PREFETCH, TRIS>(0, pre, tmax) }
    }

    /// [`Accel::closest_impl`] over the subtree of node `root` alone (the
    /// whole tree from node 0).
    ///
    /// # Safety
    /// As [`Accel::closest_impl`], and `root` must be a node of this BVH
    /// (the walk indexes it unchecked).
    #[inline(always)]
    unsafe fn closest_below<
        const COUNT: bool,
        const WIDE: bool,
        const PREFETCH: bool,
        const TRIS: bool,
    >(
        &self,
        root: u32,
        pre: &RayPre,
        tmax: f32,
    ) -> (Option<(u32, PrimHit)>, [u32; 2]) {
        if self.bvh.nodes.is_empty() {
            return (None, [0, 0]);
        }
        debug_assert!((root as usize) < self.bvh.nodes.len());
        // SAFETY: the caller's contract.
        unsafe { self.closest_walk::<COUNT, WIDE, PREFETCH, TRIS>(root, pre, tmax) }
    }

    /// The closest hit through obvhs's own traversal loop and node test:
    /// the tests' reference, which every walk here must agree with.
    #[cfg(test)]
    fn closest_loop(&self, pre: &RayPre, tmax: f32) -> Option<(u32, PrimHit)> {
        if self.bvh.nodes.is_empty() {
            return None;
        }
        let (k, inv_k) = (self.scale, 1.0 / self.scale);
        let mut ray = bvh_ray(pre, k, tmax);
        let state = &mut self.bvh.new_traversal(ray.direction);
        let mut best = None;
        let mut node;
        obvhs::traverse!(
            self.bvh,
            node,
            state,
            node.intersect_ray(&ray, state.oct_inv4),
            {
                self.test_nearer::<false>(
                    state.primitive_id,
                    pre,
                    (k, inv_k),
                    &mut ray.tmax,
                    &mut best,
                );
            }
        );
        best
    }

    /// [`Accel::closest_below`]'s walk, in obvhs's order, with the AVX2
    /// node test when `WIDE`. With it, a child is skipped once a hit nearer
    /// than its entry distance is found (obvhs's loop keeps a node's
    /// remaining children as one group, and fetches and tests each of them
    /// to find that out). Children are stacked one by one, highest hit bit
    /// on top, so they come off in the loop's order. A child is skipped
    /// only where it starts beyond the hit by more than [`CULL_MARGIN`], so
    /// it holds no hit as near, and the hit, ties included, is the loop's.
    /// obvhs's test gives no entry distances, so without `WIDE` the walk
    /// skips nothing and visits the loop's nodes; it is still the walk, not
    /// the loop, because the loop's stack of 32 groups overwrites its top
    /// when full, which a tree deeper than that would reach.
    ///
    /// # Safety
    /// When `WIDE`, the CPU must support AVX2, BMI1/2, LZCNT and POPCNT
    /// ([`Simd::Avx2`]); `root` must be a node of this BVH.
    #[inline(always)]
    unsafe fn closest_walk<
        const COUNT: bool,
        const WIDE: bool,
        const PREFETCH: bool,
        const TRIS: bool,
    >(
        &self,
        root: u32,
        pre: &RayPre,
        tmax: f32,
    ) -> (Option<(u32, PrimHit)>, [u32; 2]) {
        use std::mem::MaybeUninit;
        let (k, inv_k) = (self.scale, 1.0 / self.scale);
        let mut ray = bvh_ray(pre, k, tmax);
        let oct_inv4 = octant_inv4(ray.direction);
        let rows = PlaneOffsets::new(ray.direction);
        let octant = oct_inv4 & 0xff;
        // Nodes still to visit with their entry distances; only entries
        // below `sp` are read.
        let mut stack = [MaybeUninit::<(u32, f32)>::uninit(); WALK_STACK];
        stack[0].write((root, f32::NEG_INFINITY));
        let mut sp = 1usize;
        let (mut nodes, mut tested) = (0u32, 0u32);
        let mut best = None;
        // Entry distances beyond this are skipped; tmax only changes in a
        // node's primitive loop, so it is worked out once after each.
        let mut cull = ray.tmax * CULL_MARGIN;
        while sp > 0 {
            sp -= 1;
            // SAFETY: entries below the old `sp` (within the stack) were written.
            let (index, entry) = unsafe { stack.get_unchecked(sp).assume_init() };
            if entry > cull {
                continue;
            }
            // SAFETY: `root` (the caller's contract) and the children the
            // walk stacks are the build's nodes (`inner_child`).
            let node = unsafe { self.bvh.nodes.get_unchecked(index as usize) };
            if COUNT {
                nodes += 1;
            }
            // SAFETY: the caller's contract.
            let (hits, near) =
                unsafe { self.node_test::<WIDE, PREFETCH>(node, &ray, &rows, oct_inv4) };
            for j in HighFirst(hits & 0x00ff_ffff) {
                if COUNT {
                    tested += 1;
                }
                let id = node.primitive_base_idx + j;
                self.test_nearer::<TRIS>(id, pre, (k, inv_k), &mut ray.tmax, &mut best);
            }
            cull = ray.tmax * CULL_MARGIN;
            // Inner children lowest bit first, so the highest comes off
            // the stack first; those already beyond the hit stay off.
            let mut inner = hits >> 24;
            while inner != 0 {
                let bit = inner.trailing_zeros();
                inner &= inner - 1;
                let slot = bit ^ octant;
                if near[slot as usize] > cull {
                    continue;
                }
                // SAFETY: within `WALK_STACK`, as in `occluded_walk`.
                unsafe { stack.get_unchecked_mut(sp) }
                    .write((inner_child(node, slot), near[slot as usize]));
                sp += 1;
            }
        }
        (best, [nodes, tested])
    }

    /// The node test of the walks: the hit mask in obvhs's form and the
    /// children's entry distances, from the AVX2 test (reading the child
    /// planes at the ray's `rows`) when `WIDE`, else
    /// from obvhs's, which has no distances (all -∞: none is skipped);
    /// asking for what it leads to when `PREFETCH`.
    ///
    /// # Safety
    /// When `WIDE`, the CPU must support AVX2.
    #[inline(always)]
    unsafe fn node_test<const WIDE: bool, const PREFETCH: bool>(
        &self,
        node: &CwBvhNode,
        ray: &Ray,
        rows: &PlaneOffsets,
        oct_inv4: u32,
    ) -> (u32, [f32; 8]) {
        let _ = rows;
        let (hits, near) = 'test: {
            #[cfg(target_arch = "x86_64")]
            if WIDE {
                // SAFETY: the caller's contract.
                break 'test unsafe { wide::node_hits_near_avx2(node, ray, rows, oct_inv4) };
            }
            (node.intersect_ray(ray, oct_inv4), [f32::NEG_INFINITY; 8])
        };
        if PREFETCH {
            self.prefetch_next(node, hits);
        }
        (hits, near)
    }

    /// Tests primitive `id` below `tmax` (BVH space; `k` and `inv_k` the
    /// scale and its inverse) and keeps its hit as [`keep_nearer`] does:
    /// every closest-hit walk here shares it, so that they agree to the bit.
    #[inline(always)]
    fn test_nearer<const TRIS: bool>(
        &self,
        id: u32,
        pre: &RayPre,
        (k, inv_k): (f32, f32),
        tmax: &mut f32,
        best: &mut Option<(u32, PrimHit)>,
    ) {
        let hit = self.prim_hit::<TRIS>(id, pre, *tmax * inv_k);
        keep_nearer(id, hit, k, tmax, best);
    }

    /// Primitive `id`'s hit below `tmax` (world space, along `pre`). Where
    /// the BVH holds triangles alone (`TRIS`, [`Accel::triangles_only`]),
    /// only the triangle test: the walks then carry no other shape's code,
    /// which cost a mesh's rays a jump table per test and registers spilled
    /// around the inlined shapes (4.5% of an igea ray's instructions).
    #[inline(always)]
    fn prim_hit<const TRIS: bool>(&self, id: u32, pre: &RayPre, tmax: f32) -> Option<PrimHit> {
        debug_assert!((id as usize) < self.prims.len());
        // SAFETY: a leaf's primitives are the node's `primitive_base_idx`
        // plus its offsets, which the collapse lays out over `prims`
        // (`collapse::to_cwbvh`), and `prims` is private, so unchanged.
        let prim = unsafe { self.prims.get_unchecked(id as usize) };
        if TRIS {
            match prim {
                Prim::Triangle(v) => triangle::intersect(v, pre, tmax),
                _ => None,
            }
        } else {
            prim.intersect(pre, tmax, &self.cylinders)
        }
    }

    /// Any-hit through obvhs's own traversal loop: the tests' reference.
    #[cfg(test)]
    fn occluded_loop(&self, pre: &RayPre, tmax: f32) -> bool {
        if self.bvh.nodes.is_empty() {
            return false;
        }
        let (k, inv_k) = (self.scale, 1.0 / self.scale);
        let ray = bvh_ray(pre, k, tmax);
        let t = ray.tmax * inv_k;
        let state = &mut self.bvh.new_traversal(ray.direction);
        let mut hit = false;
        {
            let mut node;
            'any: {
                obvhs::traverse!(
                    self.bvh,
                    node,
                    state,
                    node.intersect_ray(&ray, state.oct_inv4),
                    {
                        if self.prims[state.primitive_id as usize]
                            .intersect(pre, t, &self.cylinders)
                            .is_some()
                        {
                            hit = true;
                            break 'any;
                        }
                    }
                );
            }
        }
        hit
    }

    /// Asks for the memory traversal reads next, so the cache misses
    /// overlap: `node`'s inner children (they are contiguous; fetching only
    /// the hit ones, child by child, traced 0.9× as fast on igea) and the
    /// primitives from the first hit leaf's on, a fixed span of each
    /// (`NODE_LINES`, `PRIM_LINES`) whatever `hits` holds. Addresses
    /// past an array's end are computed with wrapping arithmetic and only
    /// prefetched, never read.
    #[inline(always)]
    fn prefetch_next(&self, node: &CwBvhNode, hits: u32) {
        let nodes = self
            .bvh
            .nodes
            .as_ptr()
            .wrapping_add(node.child_base_idx as usize);
        prefetch_lines(nodes as *const u8, NODE_LINES);
        let leaves = hits & 0x00ff_ffff;
        let first = node.primitive_base_idx as usize + leaves.trailing_zeros() as usize;
        prefetch_lines(
            self.prims.as_ptr().wrapping_add(first) as *const u8,
            PRIM_LINES,
        );
    }
}

/// Asks for `lines` cache lines from the one holding `p` on (none off
/// x86-64). The addresses are only prefetched, never read, so they may lie
/// past an array's end.
#[inline(always)]
pub(crate) fn prefetch_lines(p: *const u8, lines: usize) {
    let _ = (p, lines);
    #[cfg(target_arch = "x86_64")]
    for i in 0..lines {
        use std::arch::x86_64::{_MM_HINT_T0, _mm_prefetch};
        let a = (p as usize & !63).wrapping_add(64 * i);
        // SAFETY: prefetching never faults.
        unsafe { _mm_prefetch::<_MM_HINT_T0>(a as *const i8) };
    }
}

/// The set bits of a mask, highest first: the order obvhs's loop takes a
/// node's primitives in, which the walks keep so that ties resolve alike.
#[derive(Clone, Copy)]
struct HighFirst(u32);

impl Iterator for HighFirst {
    type Item = u32;

    #[inline(always)]
    fn next(&mut self) -> Option<u32> {
        if self.0 == 0 {
            return None;
        }
        let j = 31 - self.0.leading_zeros();
        self.0 &= !(1 << j);
        Some(j)
    }
}

/// obvhs's loop's acceptance of a primitive's `hit`: kept in `best` only
/// if strictly nearer than `tmax` (BVH space, scale `k`), which it then
/// shortens, so the last kept is the closest and of two at the same `t`
/// the first tested wins.
#[inline(always)]
fn keep_nearer(
    id: u32,
    hit: Option<PrimHit>,
    k: f32,
    tmax: &mut f32,
    best: &mut Option<(u32, PrimHit)>,
) {
    if let Some(h) = hit
        && h.t * k < *tmax
    {
        *best = Some((id, h));
        *tmax = h.t * k;
    }
}

/// The index of `node`'s inner child in `slot`: a node's inner children
/// are stored one after another in slot order, so it is the first one's
/// index plus the inner slots below `slot`.
#[inline(always)]
fn inner_child(node: &CwBvhNode, slot: u32) -> u32 {
    node.child_base_idx + (node.imask as u32 & !(u32::MAX << slot)).count_ones()
}

#[cfg(test)]
mod tests {
    use super::*;
    use glam::Vec3;

    /// Thousands of copies of one triangle (PLOC makes them a chain) build
    /// and are hit where they are.
    #[test]
    fn copies_of_one_triangle_build_and_are_hit() {
        let tri = [Vec3::ZERO, Vec3::X, Vec3::Y];
        let prims = vec![Prim::Triangle(tri); 3000];
        let accel = Accel::build(prims, vec![], Quality::Fast);
        let mut rng = snell_plugin::Sampler::for_pixel(1, 2, 3);
        for _ in 0..1000 {
            let (u, v) = (rng.next_f32() * 0.5, rng.next_f32() * 0.5);
            let o = Vec3::new(u, v, 2.0);
            let (_, hit) = accel
                .closest(&RayPre::new(o, -Vec3::Z), f32::INFINITY)
                .expect("a ray onto the triangle hits it");
            assert!((hit.t - 2.0).abs() < 1e-5, "t = {}", hit.t);
            assert!(accel.occluded(&RayPre::new(o, -Vec3::Z), 3.0));
        }
    }

    /// A mesh that outgrows the caches is traversed with prefetching (which
    /// asks for lines past the arrays' ends at the last nodes and
    /// primitives), and every walk, prefetching or not, finds obvhs's
    /// loop's hits.
    #[test]
    fn prefetching_traversal_finds_the_same_hits() {
        let mut rng = snell_plugin::Sampler::for_pixel(5, 0, 0);
        let mut r = || rng.next_f32();
        let prims: Vec<Prim> = (0..40_000)
            .map(|_| {
                let c = Vec3::new(r(), r(), r()) * 2.0 - 1.0;
                let e = |r: &mut dyn FnMut() -> f32| Vec3::new(r(), r(), r()) * 0.04 - 0.02;
                Prim::Triangle([c + e(&mut r), c + e(&mut r), c + e(&mut r)])
            })
            .collect();
        let accel = Accel::build(prims, vec![], Quality::Fast);
        assert!(accel.prefetch, "{} bytes", accel.bytes());
        // So the walks test triangles alone ([`Accel::prim_hit`]).
        assert!(accel.triangles_only);
        let mut hits = 0;
        for _ in 0..4000 {
            let o = Vec3::new(r(), r(), r()) * 3.0 - 1.5;
            let d = crate::geometry::sphere::uniform_direction(r(), r());
            let pre = RayPre::new(o, d);
            let tmax = if r() < 0.5 { f32::INFINITY } else { r() };
            let want = accel.closest_loop(&pre, tmax);
            let key = |h: Option<(u32, PrimHit)>| {
                h.map(|(i, h)| (i, h.t.to_bits(), h.uv.0.to_bits(), h.uv.1.to_bits()))
            };
            // The triangles-only walks with the AVX2 node test, prefetching
            // and not (a scene this size prefetches; smaller ones do not).
            #[cfg(target_arch = "x86_64")]
            if Simd::best() == Simd::Avx2 {
                let blocked = accel.occluded_loop(&pre, tmax);
                // SAFETY: the CPU has AVX2 (checked above).
                unsafe {
                    assert_eq!(
                        key(accel.closest_avx2::<false, false, true>(&pre, tmax).0),
                        key(want)
                    );
                    assert_eq!(
                        key(accel.closest_avx2::<false, true, true>(&pre, tmax).0),
                        key(want)
                    );
                    assert_eq!(accel.occluded_avx2::<false, true>(&pre, tmax), blocked);
                    assert_eq!(accel.occluded_avx2::<true, true>(&pre, tmax), blocked);
                }
            }
            // SAFETY: not WIDE.
            let (plain, fetching) = unsafe {
                (
                    accel
                        .closest_impl::<false, false, false, true>(&pre, tmax)
                        .0,
                    accel.closest_impl::<false, false, true, true>(&pre, tmax).0,
                )
            };
            assert_eq!(key(plain), key(want));
            assert_eq!(key(fetching), key(want));
            assert_eq!(key(accel.closest(&pre, tmax)), key(want));
            let blocked = accel.occluded_loop(&pre, tmax);
            // SAFETY: not WIDE.
            let (plain, fetching) = unsafe {
                (
                    accel.occluded_walk::<false, false, true>(&pre, tmax),
                    accel.occluded_walk::<false, true, true>(&pre, tmax),
                )
            };
            assert_eq!((plain, fetching), (blocked, blocked));
            assert_eq!(accel.occluded(&pre, tmax), blocked);
            hits += want.is_some() as u32;
        }
        assert!(hits > 400 && hits < 3600, "{hits} of 4000 rays hit");
    }

    /// The BVH-space ray's inverse direction, taken from `RayPre`'s, is
    /// obvhs's own (`Ray::new`) to the bit: ordinary directions, tiny and
    /// zero components of either sign, axis directions.
    #[test]
    fn bvh_ray_inverts_as_obvhs_does() {
        let mut rng = snell_plugin::Sampler::for_pixel(21, 0, 0);
        let mut r = || rng.next_f32();
        let specials = [
            0.0,
            -0.0,
            1e-9,
            -1e-9,
            1e-40,
            -1e-40,
            f32::EPSILON,
            -f32::EPSILON,
            f32::EPSILON.next_up(),
            -f32::EPSILON.next_up(),
            1e-7,
            1.0,
        ];
        for i in 0..20_000 {
            let mut d = crate::geometry::sphere::uniform_direction(r(), r());
            if i % 3 == 0 {
                d[(i / 3) % 3] = specials[(i / 9) % specials.len()];
            }
            if i % 7 == 0 {
                d[(i + 1) % 3] = specials[(i / 7) % specials.len()];
            }
            // Not normalised, so that the specials stay exact.
            if d.length_squared() == 0.0 {
                continue;
            }
            let pre = RayPre::new(Vec3::new(r(), r(), r()), d);
            let ours = bvh_ray(&pre, 4.0, 2.0);
            let theirs = Ray::new(ours.origin, ours.direction, 0.0, 8.0);
            for a in 0..3 {
                assert_eq!(
                    ours.inv_direction[a].to_bits(),
                    theirs.inv_direction[a].to_bits(),
                    "{d:?} axis {a}"
                );
            }
        }
    }

    /// The culled closest-hit walk and the baseline's find obvhs's loop's
    /// hits to the bit, and the any-hit walks its answers, where near ties
    /// are likeliest: coplanar duplicates (a triangle on
    /// a box face, two copies of a floor at y = 0 seen from afar), and a
    /// soup of small triangles over them.
    #[test]
    fn culled_walk_finds_the_loops_hits() {
        let mut rng = snell_plugin::Sampler::for_pixel(13, 0, 0);
        let mut r = || rng.next_f32();
        let mut prims = vec![
            Prim::Cuboid {
                min: Vec3::new(-2.0, -1.0, -2.0),
                max: Vec3::new(2.0, 0.0, 2.0),
            },
            Prim::Triangle([
                Vec3::new(-3.0, 0.0, -3.0),
                Vec3::new(3.0, 0.0, -3.0),
                Vec3::new(0.0, 0.0, 3.0),
            ]),
            Prim::Triangle([
                Vec3::new(-3.0, 0.0, -3.0),
                Vec3::new(3.0, 0.0, -3.0),
                Vec3::new(0.0, 0.0, 3.0),
            ]),
        ];
        for _ in 0..5000 {
            let c = Vec3::new(r() * 4.0 - 2.0, r() * 0.5, r() * 4.0 - 2.0);
            let e = |r: &mut dyn FnMut() -> f32| Vec3::new(r(), r(), r()) * 0.1 - 0.05;
            prims.push(Prim::Triangle([
                c + e(&mut r),
                c + e(&mut r),
                c + e(&mut r),
            ]));
        }
        let accel = Accel::build(prims, vec![], Quality::High);
        let bits = |h: Option<(u32, PrimHit)>| {
            h.map(|(id, h)| (id, h.t.to_bits(), h.uv.0.to_bits(), h.uv.1.to_bits()))
        };
        for i in 0..20_000 {
            let far = if i % 2 == 0 { 50.0 } else { 3.0 };
            let o = Vec3::new(r() - 0.5, 0.2 + r(), r() - 0.5) * far;
            let target = Vec3::new(r() * 4.0 - 2.0, r() * 0.3, r() * 4.0 - 2.0);
            let pre = RayPre::new(o, (target - o).normalize());
            let want = accel.closest_loop(&pre, f32::INFINITY);
            assert_eq!(
                bits(accel.closest(&pre, f32::INFINITY)),
                bits(want),
                "ray {i}"
            );
            // SAFETY: not WIDE.
            let baseline =
                unsafe { accel.closest_impl::<false, false, false, false>(&pre, f32::INFINITY) };
            assert_eq!(bits(baseline.0), bits(want), "ray {i}, baseline");
            // The any-hit walks, up to just before and just past the hit.
            for t in want.map_or(vec![f32::INFINITY], |(_, h)| vec![h.t * 0.999, h.t * 1.001]) {
                let blocked = accel.occluded_loop(&pre, t);
                assert_eq!(accel.occluded(&pre, t), blocked, "ray {i} to {t}");
                // SAFETY: not WIDE.
                let baseline = unsafe { accel.occluded_walk::<false, false, false>(&pre, t) };
                assert_eq!(baseline, blocked, "ray {i} to {t}, baseline");
            }
        }
    }

    /// 3000 concentric spheres (one cluster for the build): a ray from the
    /// centre meets the innermost, one from outside the outermost.
    #[test]
    fn concentric_spheres_build_and_the_nearest_is_hit() {
        let radius = |i: usize| 0.5 + i as f32 * 1e-3;
        let prims: Vec<Prim> = (0..3000)
            .map(|i| Prim::Sphere {
                center: Vec3::ZERO,
                radius: radius(i),
            })
            .collect();
        let accel = Accel::build(prims, vec![], Quality::High);
        let d = Vec3::new(0.3, -0.5, 0.8).normalize();
        let (_, inner) = accel
            .closest(&RayPre::new(Vec3::ZERO, d), f32::INFINITY)
            .unwrap();
        assert!((inner.t - radius(0)).abs() < 1e-5, "t = {}", inner.t);
        let (_, outer) = accel
            .closest(&RayPre::new(-10.0 * d, d), f32::INFINITY)
            .unwrap();
        assert!(
            (outer.t - (10.0 - radius(2999))).abs() < 1e-4,
            "t = {}",
            outer.t
        );
    }

    /// Rays from inside a closed box (with other shapes inside) must all hit,
    /// at any scale: the BVH may not lose hits to absolute epsilons.
    #[test]
    fn closed_room_has_no_leaks_at_any_scale() {
        for s in [1e-4f32, 1e-3, 1.0, 1e4] {
            let prims = vec![
                Prim::Cuboid {
                    min: Vec3::splat(-s),
                    max: Vec3::splat(s),
                },
                Prim::Sphere {
                    center: Vec3::new(0.3, 0.2, 0.1) * s,
                    radius: 0.2 * s,
                },
                Prim::Triangle([
                    Vec3::new(-0.5, -0.5, 0.0) * s,
                    Vec3::new(0.5, -0.5, 0.0) * s,
                    Vec3::new(0.0, 0.5, 0.0) * s,
                ]),
                Prim::Sphere {
                    center: Vec3::new(-0.5, 0.5, -0.5) * s,
                    radius: 0.1 * s,
                },
            ];
            for q in [Quality::Fast, Quality::Medium, Quality::High] {
                let accel = Accel::build(prims.clone(), vec![], q);
                let mut rng = snell_plugin::Sampler::for_pixel(7, 0, 0);
                let mut misses = 0;
                for _ in 0..20_000 {
                    let o = Vec3::new(
                        rng.next_f32() - 0.5,
                        rng.next_f32() - 0.5,
                        rng.next_f32() - 0.5,
                    ) * (1.2 * s);
                    let d =
                        crate::geometry::sphere::uniform_direction(rng.next_f32(), rng.next_f32());
                    if accel.closest(&RayPre::new(o, d), f32::INFINITY).is_none() {
                        misses += 1;
                    }
                }
                assert_eq!(
                    misses, 0,
                    "scale {s}, {q:?}: {misses} rays escaped a closed box"
                );
            }
        }
    }
}

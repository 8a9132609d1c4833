//! Packets: up to eight coherent rays (a row of camera rays) through the
//! BVH together. One walk of the tree serves all the packet's rays: each
//! node is fetched and its child planes decoded once for every ray still
//! in it, a leaf's triangle is tested against all the rays that reached it
//! at once (a ray to an AVX lane), and where one ray is left in a subtree
//! it finishes that subtree alone.
//!
//! Each ray gets exactly the hit [`Accel::closest`] finds for it alone, bit
//! for bit, ties included (`closest` skips children that start beyond its
//! hit, which holds no nearer one). The packet walks the tree depth first
//! in the order obvhs's loop walks it for one ray (the rays share a direction
//! octant, which fixes the order of a node's children), tests a node's
//! leaves before descending, in the same order, with the same arithmetic
//! per lane and each lane's own shrinking `tmax`; a ray's lane is active
//! exactly at the nodes and primitives its own traversal visits, so each
//! ray sees the same tests in the same order. Rays of mixed octants, or
//! whose triangle shears differ, fall back to what a single ray does.

use super::Accel;
use crate::geometry::{PrimHit, RayPre};
#[cfg(target_arch = "x86_64")]
use {
    super::wide::{ChildPlanes, octant_inv4},
    super::{WALK_STACK, bvh_ray, inner_child, keep_nearer},
    crate::geometry::{Prim, triangle},
    obvhs::cwbvh::node::CwBvhNode,
    std::arch::x86_64::*,
};

/// Rays in a packet.
pub const PACKET: usize = 8;

/// The closest hit of each ray of a packet: `None` where it hits nothing.
pub type PacketHits = [Option<(u32, PrimHit)>; PACKET];

impl Accel {
    /// The closest hits of up to eight rays (`rays[i]` below `tmax[i]`),
    /// each exactly [`Accel::closest`]'s; a packet of coherent rays (same
    /// direction octant) costs less than the rays one by one.
    pub fn closest_packet(&self, rays: &[RayPre], tmax: &[f32]) -> PacketHits {
        let n = rays.len().min(PACKET).min(tmax.len());
        #[cfg(target_arch = "x86_64")]
        if self.simd == super::Simd::Avx2 && n > 1 && !self.bvh.nodes.is_empty() {
            // SAFETY: `simd` is Avx2 only where `Simd::best` found its features.
            if let Some(hits) = unsafe { self.packet_avx2(&rays[..n], &tmax[..n]) } {
                return hits;
            }
        }
        let mut hits = [None; PACKET];
        for i in 0..n {
            hits[i] = self.closest(&rays[i], tmax[i]);
        }
        hits
    }

    /// The packet walk, or `None` where the rays cannot share one (mixed
    /// octants, or a walk that would outgrow [`WALK_STACK`]).
    ///
    /// # Safety
    /// The CPU must support AVX2, BMI1/2, LZCNT and POPCNT ([`super::Simd::Avx2`]).
    #[cfg(target_arch = "x86_64")]
    #[target_feature(enable = "avx2,bmi1,bmi2,lzcnt,popcnt")]
    unsafe fn packet_avx2(&self, rays: &[RayPre], tmax: &[f32]) -> Option<PacketHits> {
        let n = rays.len();
        let (k, inv_k) = (self.scale, 1.0 / self.scale);
        // Spare lanes repeat ray 0 and never count (they are not in `all`).
        let pre: [RayPre; PACKET] = std::array::from_fn(|i| rays[if i < n { i } else { 0 }]);
        let bvh: [obvhs::ray::Ray; PACKET] =
            std::array::from_fn(|i| bvh_ray(&pre[i], k, tmax[if i < n { i } else { 0 }]));
        let oct_inv4 = octant_inv4(bvh[0].direction);
        if bvh.iter().any(|r| octant_inv4(r.direction) != oct_inv4) {
            return None;
        }
        // SAFETY: AVX is present (this function's contract).
        let tri_rays = unsafe { triangle::Rays8::new(&pre) };
        let all = ((1u32 << n) - 1) as u8;
        // Each lane's tmax in BVH space, shrinking with its hits.
        let mut t_far: [f32; PACKET] = std::array::from_fn(|i| bvh[i].tmax);
        let mut best: PacketHits = [None; PACKET];
        // Entries below `sp` only are ever read: no need to clear the rest.
        let mut stack = [std::mem::MaybeUninit::<(u32, u8)>::uninit(); WALK_STACK];
        stack[0].write((0, all));
        let mut sp = 1;
        while sp > 0 {
            sp -= 1;
            // SAFETY: entries below `sp` were written.
            let (index, active) = unsafe { stack[sp].assume_init() };
            if active.count_ones() == 1 {
                // One ray left in this subtree: it goes on alone, which
                // walks the subtree in the same order.
                let lane = active.trailing_zeros() as usize;
                let (hit, _) = if self.prefetch {
                    // SAFETY: AVX2 is present (this function's contract).
                    unsafe {
                        self.closest_below::<false, true, true, false>(
                            index,
                            &pre[lane],
                            t_far[lane] * inv_k,
                        )
                    }
                } else {
                    // SAFETY: as above.
                    unsafe {
                        self.closest_below::<false, true, false, false>(
                            index,
                            &pre[lane],
                            t_far[lane] * inv_k,
                        )
                    }
                };
                if let Some((id, h)) = hit {
                    best[lane] = Some((id, h));
                    t_far[lane] = h.t * k;
                }
                continue;
            }
            let node = &self.bvh.nodes[index as usize];
            // SAFETY: AVX2 is present (this function's contract).
            let (inner, leaves) = unsafe { children(node, &bvh, &t_far, active, oct_inv4) };
            // The node's primitives first, highest offset first, each
            // against the lanes whose traversal reaches it.
            let mut prim_lanes = [0u8; 24];
            let mut prims = 0u32;
            for &(bits, lanes) in &leaves {
                prims |= bits;
                let mut b = bits;
                while b != 0 {
                    prim_lanes[b.trailing_zeros() as usize] = lanes;
                    b &= b - 1;
                }
            }
            if self.prefetch {
                // What any lane reads next, in obvhs's mask form, as the
                // single-ray walk asks for it.
                let inner_bits = inner
                    .iter()
                    .enumerate()
                    .fold(0u32, |m, (b, &l)| m | ((l != 0) as u32) << (24 + b));
                self.prefetch_next(node, inner_bits | prims);
            }
            while prims != 0 {
                let j = 31 - prims.leading_zeros();
                prims &= !(1 << j);
                let id = node.primitive_base_idx + j;
                let lanes = prim_lanes[j as usize];
                self.packet_prim(id, lanes, &pre, &tri_rays, &mut t_far, &mut best, k, inv_k);
            }
            // Inner children, pushed lowest bit first so that the highest
            // comes off the stack first, as obvhs's loop takes them.
            for (slot_bit, lanes) in inner.iter().enumerate() {
                if *lanes == 0 {
                    continue;
                }
                if sp == WALK_STACK {
                    return None;
                }
                let slot_index = (slot_bit as u32) ^ (oct_inv4 & 0xff);
                stack[sp].write((inner_child(node, slot_index), *lanes));
                sp += 1;
            }
        }
        Some(best)
    }

    /// Primitive `id` against the rays in `lanes`, each as its own
    /// traversal would test it: a hit is kept where it is strictly nearer
    /// than the lane's last.
    #[cfg(target_arch = "x86_64")]
    #[allow(clippy::too_many_arguments)]
    #[inline(always)]
    fn packet_prim(
        &self,
        id: u32,
        lanes: u8,
        pre: &[RayPre; PACKET],
        tri_rays: &Option<triangle::Rays8>,
        t_far: &mut [f32; PACKET],
        best: &mut PacketHits,
        k: f32,
        inv_k: f32,
    ) {
        let prim = &self.prims[id as usize];
        let mut scalar = lanes as u32;
        if let (Prim::Triangle(v), Some(r)) = (prim, tri_rays)
            && lanes.count_ones() > 1
        {
            // SAFETY: packets run only on AVX2 CPUs ([`Accel::packet_avx2`]);
            // the load reads one 8-float array. Each lane's `t · (1/k)`, as
            // the scalar test is given it.
            let h = unsafe {
                let far = _mm256_mul_ps(_mm256_loadu_ps(t_far.as_ptr()), _mm256_set1_ps(inv_k));
                triangle::intersect_rays8(v, r, far)
            };
            let mut hit = h.hit & lanes as u32;
            while hit != 0 {
                let lane = hit.trailing_zeros() as usize;
                hit &= hit - 1;
                let found = PrimHit {
                    t: h.t[lane],
                    uv: (h.b1[lane], h.b2[lane]),
                };
                keep_nearer(id, Some(found), k, &mut t_far[lane], &mut best[lane]);
            }
            scalar &= h.edge;
        }
        while scalar != 0 {
            let lane = scalar.trailing_zeros() as usize;
            scalar &= scalar - 1;
            self.test_nearer::<false>(
                id,
                &pre[lane],
                (k, inv_k),
                &mut t_far[lane],
                &mut best[lane],
            );
        }
    }
}

/// Which lanes of `active` enter each child of `node`: per inner child
/// (by its bit in obvhs's hit mask, less 24) a lane mask, and per hit leaf
/// child its primitives' offset bits with the lanes that reach them. The
/// children's planes are decoded once; each active lane then tests all
/// eight children with the single-ray test's own [`ChildPlanes::enter`],
/// so the cost follows the lanes still active.
///
/// # Safety
/// The CPU must support AVX2.
#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2")]
#[inline]
unsafe fn children(
    node: &CwBvhNode,
    rays: &[obvhs::ray::Ray; PACKET],
    t_far: &[f32; PACKET],
    active: u8,
    oct_inv4: u32,
) -> ([u8; 8], [(u32, u8); 8]) {
    // The rays share their direction signs, so their near and far planes.
    // SAFETY: AVX2 is present (this function's contract).
    let planes = unsafe { ChildPlanes::new(node, rays[0].direction) };
    let mut child_lanes = [0u8; 8];
    let mut lanes = active as u32;
    while lanes != 0 {
        let l = lanes.trailing_zeros() as usize;
        lanes &= lanes - 1;
        // SAFETY: as above.
        let (enters, _) = unsafe { planes.enter(&rays[l], t_far[l]) };
        let mut hit = _mm256_movemask_ps(enters) as u32;
        while hit != 0 {
            let c = hit.trailing_zeros() as usize;
            hit &= hit - 1;
            child_lanes[c] |= 1 << l;
        }
    }
    let mut inner = [0u8; 8];
    let mut leaves = [(0u32, 0u8); 8];
    let octant = oct_inv4 & 0xff;
    for c in 0..8 {
        let (meta, hit) = (node.child_meta[c] as u32, child_lanes[c]);
        // Empty children (meta 0) contribute no bits, as in obvhs's mask.
        if meta == 0 || hit == 0 {
            continue;
        }
        if meta & (meta << 1) & 0x10 != 0 {
            // Inner child: its bit in the hit mask is 24 + (slot ^ octant).
            inner[(((meta ^ octant) & 0x1f) - 24) as usize] = hit;
        } else {
            leaves[c] = (((meta >> 5) & 7) << (meta & 0x1f), hit);
        }
    }
    (inner, leaves)
}

#[cfg(all(test, target_arch = "x86_64"))]
mod tests {
    use super::*;
    use crate::accel::{Quality, Simd};
    use crate::geometry::Cylinder;
    use glam::Vec3;

    /// A grid of triangles sharing edges and vertices (so rays through them
    /// tie between triangles), a bumpy cloud of small ones, and a sphere,
    /// a box and a cylinder among them: leaves of every kind.
    fn scene() -> Accel {
        let mut rng = snell_plugin::Sampler::for_pixel(3, 0, 0);
        let mut r = || rng.next_f32();
        let mut prims = Vec::new();
        for i in 0..40i32 {
            for j in 0..40i32 {
                let p =
                    |a: i32, b: i32| Vec3::new(a as f32 * 0.05 - 1.0, b as f32 * 0.05 - 1.0, 0.0);
                prims.push(Prim::Triangle([p(i, j), p(i + 1, j), p(i + 1, j + 1)]));
                prims.push(Prim::Triangle([p(i, j), p(i + 1, j + 1), p(i, j + 1)]));
            }
        }
        for _ in 0..3000 {
            let c = Vec3::new(r(), r(), r()) * 2.0 - Vec3::new(1.0, 1.0, -0.1);
            let e = |r: &mut dyn FnMut() -> f32| Vec3::new(r(), r(), r()) * 0.06 - 0.03;
            prims.push(Prim::Triangle([
                c + e(&mut r),
                c + e(&mut r),
                c + e(&mut r),
            ]));
        }
        prims.push(Prim::Sphere {
            center: Vec3::new(0.2, 0.1, 0.5),
            radius: 0.2,
        });
        prims.push(Prim::Cuboid {
            min: Vec3::new(-0.6, -0.6, 0.2),
            max: Vec3::new(-0.3, -0.2, 0.6),
        });
        prims.push(Prim::Cylinder(0));
        let cylinders = vec![Cylinder::new(
            Vec3::new(0.5, -0.5, 0.1),
            Vec3::new(0.0, 0.0, 0.4),
            0.1,
        )];
        Accel::build(prims, cylinders, Quality::High)
    }

    /// Every lane of every packet gets [`Accel::closest`]'s hit for its ray
    /// alone, to the bit: coherent fans of rays from a camera, rays aimed
    /// exactly at the grid's shared vertices and edges, finite and infinite
    /// ends, and packets whose rays differ in octant or shear axis.
    #[test]
    fn every_lane_gets_the_single_ray_hit() {
        let accel = scene();
        if accel.simd() != Simd::Avx2 {
            eprintln!("this CPU has no AVX2: packets fall back to single rays here");
        }
        let mut rng = snell_plugin::Sampler::for_pixel(9, 0, 0);
        let mut r = || rng.next_f32();
        let (mut lanes, mut hits, mut ties, mut walked) = (0u32, 0u32, 0u32, 0u32);
        for k in 0..3000 {
            let eye = Vec3::new(r() - 0.5, r() - 0.5, 2.0 + r());
            let n = 2 + k % 7;
            let mut rays = Vec::new();
            let mut tmax = Vec::new();
            for i in 0..n {
                let target = match k % 4 {
                    // a grid vertex, or the midpoint of a grid edge
                    0 => Vec3::new((i as f32 - 4.0) * 0.05, (k % 40) as f32 * 0.05 - 1.0, 0.0),
                    1 => Vec3::new(
                        (i as f32 - 4.0) * 0.05 + 0.025,
                        0.025 * (k % 13) as f32,
                        0.0,
                    ),
                    // neighbouring pixels of a camera
                    2 => Vec3::new(i as f32 * 0.002 + r() * 1e-3 - 0.3, 0.2 * r() - 0.1, 0.0),
                    // anywhere (octants and shear axes differ)
                    _ => Vec3::new(r() * 4.0 - 2.0, r() * 4.0 - 2.0, r() * 6.0 - 3.0),
                };
                rays.push(RayPre::new(eye, (target - eye).normalize()));
                tmax.push(if (i + k) % 5 == 0 {
                    2.0 + r()
                } else {
                    f32::INFINITY
                });
            }
            let got = accel.closest_packet(&rays, &tmax);
            if accel.simd() == Simd::Avx2 {
                // SAFETY: the CPU has AVX2 (checked above).
                walked += unsafe { accel.packet_avx2(&rays, &tmax) }.is_some() as u32;
            }
            for i in 0..n {
                let want = accel.closest(&rays[i], tmax[i]);
                let bits = |h: Option<(u32, PrimHit)>| {
                    h.map(|(id, h)| (id, h.t.to_bits(), h.uv.0.to_bits(), h.uv.1.to_bits()))
                };
                assert_eq!(bits(got[i]), bits(want), "packet {k}, lane {i} of {n}");
                // The any-hit walks (AVX2's and the baseline's) answer as
                // obvhs's loop does, on the grid's shared edges and past
                // the sphere, box and cylinder too; so does the baseline's
                // closest-hit walk.
                let blocked = accel.occluded_loop(&rays[i], tmax[i]);
                assert_eq!(
                    accel.occluded(&rays[i], tmax[i]),
                    blocked,
                    "shadow ray {k}, lane {i}"
                );
                // SAFETY: not WIDE.
                let baseline =
                    unsafe { accel.occluded_walk::<false, false, false>(&rays[i], tmax[i]) };
                assert_eq!(baseline, blocked, "shadow ray {k}, lane {i}, baseline");
                // SAFETY: not WIDE.
                let baseline =
                    unsafe { accel.closest_impl::<false, false, false, false>(&rays[i], tmax[i]) };
                let reference = accel.closest_loop(&rays[i], tmax[i]);
                assert_eq!(
                    bits(baseline.0),
                    bits(reference),
                    "packet {k}, lane {i}, baseline"
                );
                assert_eq!(
                    bits(want),
                    bits(reference),
                    "packet {k}, lane {i}, the loop"
                );
                lanes += 1;
                hits += want.is_some() as u32;
                // A tie: more than one primitive hit at the very same t,
                // where only the order of the tests decides.
                if let Some((_, h)) = want
                    && k % 4 == 0
                    && k < 800
                {
                    let same_t = accel
                        .prims
                        .iter()
                        .filter_map(|p| p.intersect(&rays[i], tmax[i], &accel.cylinders))
                        .filter(|g| g.t == h.t)
                        .count();
                    ties += (same_t > 1) as u32;
                }
            }
        }
        assert!(
            hits > lanes / 3 && hits < lanes,
            "{hits} of {lanes} lanes hit"
        );
        assert!(ties > 50, "{ties} ties");
        // Most packets took the packet walk (the rest: mixed octants).
        if accel.simd() == Simd::Avx2 {
            assert!(walked > 1500, "{walked} of 3000 packets walked together");
        }
    }
}

//! Collapsing obvhs's binary BVH into its 8-wide compressed BVH, in parallel.
//!
//! The tree is the one obvhs's own `bvh2_to_cwbvh` makes, node for node: the
//! same cost model (Ylitie, Karras and Laine 2017, "Efficient incoherent ray
//! traversal on GPUs through compressed wide BVHs", §4.2: the SAH cost
//! `C(n, i)` of node `n` split into at most `i + 1` subtrees, leaves of at
//! most three primitives), the same ties, the same greedy child order by ray
//! octant and the same quantization. obvhs runs it on one thread, and on igea
//! it took two thirds of the build (110 of 165 ms with the fast preset).
//! Here the cost table fills bottom-up with `rayon::join` over the top of the
//! binary tree, and the wide nodes are written by subtree, each subtree into
//! its own arrays that are then stitched together.

use super::balance;
use glam::{UVec3, Vec3A};
use obvhs::{
    aabb::Aabb,
    bvh2::{Bvh2, node::Bvh2Node},
    cwbvh::{CwBvh, node::CwBvhNode},
};
use rayon::prelude::*;
use std::sync::atomic::{AtomicU64, Ordering::Relaxed};

/// Most primitives in one wide-BVH leaf (the node format's limit).
const MAX_LEAF: u32 = 3;
/// SAH cost of a primitive relative to a node.
const PRIM_COST: f32 = 0.3;
/// Binary-tree depth to which the cost table is filled in parallel.
const COST_PAR_DEPTH: u32 = 10;
/// Wide-tree depth to which nodes are written in parallel (8³ subtrees).
const EMIT_PAR_DEPTH: u32 = 3;
/// Quantization steps per axis of a child box.
const STEPS: f32 = 255.0;
/// An empty child slot.
const NONE: u32 = u32::MAX;

/// What node `n` becomes when it may take `i + 1` slots of its wide parent.
#[derive(Clone, Copy, PartialEq, Debug)]
enum Kind {
    /// one wide-BVH leaf holding every primitive below `n`
    Leaf = 1,
    /// one slot pointing to a wide node made from `n`'s subtree
    Internal = 2,
    /// `n` itself takes no slot: its children share the `i + 1` slots
    Distribute = 3,
}

/// One entry of the cost table, packed in a word so that the table can be
/// filled from several threads (each node's entries by exactly one).
#[derive(Clone, Copy, Debug)]
struct Decision {
    /// SAH cost of the choice
    cost: f32,
    /// what the node becomes
    kind: Kind,
    /// slots (minus one) given to the left child when distributing
    left: u8,
    /// slots (minus one) given to the right child when distributing
    right: u8,
}

impl Decision {
    fn pack(self) -> u64 {
        self.cost.to_bits() as u64
            | (self.kind as u64) << 32
            | (self.left as u64) << 40
            | (self.right as u64) << 48
    }

    fn unpack(w: u64) -> Decision {
        let kind = match (w >> 32) as u8 {
            1 => Kind::Leaf,
            2 => Kind::Internal,
            _ => Kind::Distribute,
        };
        Decision {
            cost: f32::from_bits(w as u32),
            kind,
            left: (w >> 40) as u8,
            right: (w >> 48) as u8,
        }
    }
}

/// The wide BVH of `bvh2`, whose leaves must each hold one primitive (as
/// obvhs's PLOC builds them). `primitive_indices` index `bvh2`'s inputs.
/// A degenerate `bvh2` (see [`balance`]) is rebalanced first.
pub fn to_cwbvh(bvh2: &mut Bvh2) -> CwBvh {
    if bvh2.nodes.is_empty() {
        return CwBvh::default();
    }
    // An inner node's entries sit at its children's pair index (siblings
    // are adjacent, so `first_index / 2` differs between pairs); a leaf's
    // entries are all the same and computed when read. This halves the
    // table, whose first touch of fresh pages is a good part of its cost.
    let table: Vec<AtomicU64> = (0..bvh2.nodes.len().div_ceil(2) * 7)
        .into_par_iter()
        .map(|_| AtomicU64::new(0))
        .collect();
    let limit = balance::height_bound(bvh2.primitive_indices.len() as u32);
    let fits = |bvh2: &Bvh2| {
        let c = Collapse {
            bvh2,
            table: &table,
            limit,
        };
        c.cost(0, 1).is_some()
    };
    if !fits(bvh2) {
        balance::rebalance(bvh2);
        assert!(fits(bvh2), "a rebalanced tree is within the height bound");
    }
    let c = Collapse {
        bvh2,
        table: &table,
        limit,
    };
    let part = c.emit_parallel(0, 0);
    CwBvh {
        nodes: part.nodes,
        primitive_indices: part.prims,
        total_aabb: *bvh2.nodes[0].aabb(),
        exact_node_aabbs: None,
        uses_spatial_splits: bvh2.uses_spatial_splits,
    }
}

/// The binary tree and its cost table: `C(n, i)` of inner node `n` at
/// `table[7 p + i]`, `p` the pair index of `n`'s children.
struct Collapse<'a> {
    bvh2: &'a Bvh2,
    table: &'a [AtomicU64],
    /// deepest node the cost pass visits before giving up (`depth` from 1)
    limit: u32,
}

/// Wide nodes (the subtree's root first) and their primitives.
struct Part {
    nodes: Vec<CwBvhNode>,
    prims: Vec<u32>,
}

impl Collapse<'_> {
    fn node(&self, n: usize) -> &Bvh2Node {
        &self.bvh2.nodes[n]
    }

    fn slot(&self, n: usize, i: usize) -> usize {
        7 * (self.node(n).first_index as usize / 2) + i
    }

    fn decision(&self, n: usize, i: usize) -> Decision {
        let node = self.node(n);
        if node.is_leaf() {
            return Decision {
                cost: node.aabb().half_area() * PRIM_COST,
                kind: Kind::Leaf,
                left: 0,
                right: 0,
            };
        }
        Decision::unpack(self.table[self.slot(n, i)].load(Relaxed))
    }

    fn set(&self, n: usize, i: usize, d: Decision) {
        self.table[self.slot(n, i)].store(d.pack(), Relaxed);
    }

    /// Fills `C(n, ·)` for `n`'s subtree; returns its primitive count, or
    /// `None` if the subtree reaches deeper than `limit` (its recursion,
    /// and the wide tree's, stay that shallow).
    fn cost(&self, n: usize, depth: u32) -> Option<u32> {
        if depth > self.limit {
            return None;
        }
        let node = self.node(n);
        let area = node.aabb().half_area();
        if node.is_leaf() {
            assert_eq!(
                node.prim_count, 1,
                "the collapse needs one primitive per binary leaf"
            );
            return Some(1);
        }
        let (l, r) = (node.first_index as usize, node.first_index as usize + 1);
        let (pl, pr) = if depth < COST_PAR_DEPTH {
            rayon::join(|| self.cost(l, depth + 1), || self.cost(r, depth + 1))
        } else {
            (self.cost(l, depth + 1), self.cost(r, depth + 1))
        };
        let (pl, pr) = (pl?, pr?);
        let prims = pl + pr;
        let cl: [f32; 7] = std::array::from_fn(|k| self.decision(l, k).cost);
        let cr: [f32; 7] = std::array::from_fn(|k| self.decision(r, k).cost);

        // i = 0: one slot, so a leaf, or a wide node whose eight slots the
        // children share (k + 1 to the left, 7 − k to the right).
        let leaf = if prims <= MAX_LEAF {
            prims as f32 * area * PRIM_COST
        } else {
            f32::INFINITY
        };
        let (mut best, mut split) = (f32::INFINITY, (u8::MAX, u8::MAX));
        for k in 0..7 {
            let c = cl[k] + cr[6 - k];
            if c < best {
                (best, split) = (c, (k as u8, 6 - k as u8));
            }
        }
        let internal = best + area;
        let (cost, kind) = if leaf < internal {
            (leaf, Kind::Leaf)
        } else {
            (internal, Kind::Internal)
        };
        let mut prev = Decision {
            cost,
            kind,
            left: split.0,
            right: split.1,
        };
        self.set(n, 0, prev);
        // i ≥ 1: as with one slot fewer, or the children share i + 1 slots.
        for i in 1..7 {
            let (mut best, mut split) = (prev.cost, None);
            for k in 0..i {
                let c = cl[k] + cr[i - k - 1];
                if c < best {
                    (best, split) = (c, Some((k as u8, (i - k - 1) as u8)));
                }
            }
            if let Some((left, right)) = split {
                prev = Decision {
                    cost: best,
                    kind: Kind::Distribute,
                    left,
                    right,
                };
            }
            self.set(n, i, prev);
        }
        Some(prims)
    }

    /// The binary nodes that fill the slots of the wide node made from `n`.
    fn slots(&self, n: usize, i: usize, slots: &mut [u32; 8], count: &mut usize) {
        let node = self.node(n);
        if node.is_leaf() {
            slots[*count] = n as u32;
            *count += 1;
            return;
        }
        let d = self.decision(n, i);
        let first = node.first_index as usize;
        for (c, share) in [(first, d.left), (first + 1, d.right)] {
            if self.decision(c, share as usize).kind == Kind::Distribute {
                self.slots(c, share as usize, slots, count);
            } else {
                slots[*count] = c as u32;
                *count += 1;
            }
        }
    }

    /// Puts the children in the slots so that a ray's octant gives a good
    /// front-to-back order: child `c` goes to the slot `s` whose octant
    /// direction points most against `c`'s offset from the node's centre,
    /// greedily, cheapest pair first (ties to the first child, then slot).
    fn order(&self, n: usize, slots: &mut [u32; 8], count: usize) {
        let centre = self.node(n).aabb().center();
        // cost[8 c + s]; a pair no longer free costs +∞.
        let mut cost = [f32::INFINITY; 64];
        for c in 0..count {
            let v = self.node(slots[c] as usize).aabb().center() - centre;
            for s in 0..8 {
                cost[8 * c + s] = octant(s).dot(v);
            }
        }
        let mut slot_of = [usize::MAX; 8];
        for _ in 0..count {
            let (mut min, mut pick) = (f32::MAX, usize::MAX);
            for (k, &x) in cost.iter().enumerate() {
                if x < min {
                    (min, pick) = (x, k);
                }
            }
            if pick == usize::MAX {
                break;
            }
            let (c, s) = (pick / 8, pick % 8);
            slot_of[c] = s;
            cost[8 * c..8 * c + 8].fill(f32::INFINITY);
            (0..8).for_each(|r| cost[8 * r + s] = f32::INFINITY);
        }
        let children = std::mem::replace(slots, [NONE; 8]);
        for c in 0..count {
            slots[slot_of[c]] = children[c];
        }
    }

    /// The wide node made from binary node `n`, its leaf primitives appended
    /// to `prims`; `child_base_idx` is left for the caller. Returns the
    /// binary nodes of its internal children, in slot order.
    fn wide_node(&self, n: usize, prims: &mut Vec<u32>) -> (CwBvhNode, [u32; 8], usize) {
        let aabb = self.node(n).aabb();
        let mut node = CwBvhNode {
            p: aabb.min.into(),
            primitive_base_idx: prims.len() as u32,
            ..Default::default()
        };
        // Power-of-two step per axis so that 255 steps span the box.
        let e = ((aabb.max - aabb.min).max(Vec3A::splat(1e-20)) * (1.0 / STEPS))
            .log2()
            .ceil()
            .exp2();
        let rcp_e = 1.0 / e;
        let bits: UVec3 = UVec3::new(e.x.to_bits(), e.y.to_bits(), e.z.to_bits()) >> 23u32;
        node.e = [bits.x as u8, bits.y as u8, bits.z as u8];

        let (mut slots, mut count) = ([NONE; 8], 0);
        self.slots(n, 0, &mut slots, &mut count);
        self.order(n, &mut slots, count);

        let mut internal = [NONE; 8];
        let mut internals = 0;
        let mut in_node = 0u32; // primitives in this node's leaves so far
        for (i, &c) in slots.iter().enumerate() {
            if c == NONE {
                continue;
            }
            let child: &Aabb = self.node(c as usize).aabb();
            let lo = ((child.min - aabb.min) * rcp_e)
                .floor()
                .clamp(Vec3A::ZERO, Vec3A::splat(STEPS));
            let hi = ((child.max - aabb.min) * rcp_e)
                .ceil()
                .clamp(Vec3A::ZERO, Vec3A::splat(STEPS));
            (
                node.child_min_x[i],
                node.child_min_y[i],
                node.child_min_z[i],
            ) = (lo.x as u8, lo.y as u8, lo.z as u8);
            (
                node.child_max_x[i],
                node.child_max_y[i],
                node.child_max_z[i],
            ) = (hi.x as u8, hi.y as u8, hi.z as u8);
            if self.decision(c as usize, 0).kind == Kind::Leaf {
                let before = prims.len();
                self.leaf_prims(c as usize, prims);
                let count = (prims.len() - before) as u32;
                // Primitive offset in the low five bits, the count in unary above.
                node.child_meta[i] = in_node as u8 | (((1u8 << count) - 1) << 5);
                in_node += count;
            } else {
                node.imask |= 1 << i;
                node.child_meta[i] = (24 + i as u8) | 0b0010_0000;
                internal[internals] = c;
                internals += 1;
            }
        }
        (node, internal, internals)
    }

    /// Appends the primitives below `n`, left to right.
    fn leaf_prims(&self, n: usize, prims: &mut Vec<u32>) {
        let node = self.node(n);
        if node.is_leaf() {
            prims.push(self.bvh2.primitive_indices[node.first_index as usize]);
        } else {
            self.leaf_prims(node.first_index as usize, prims);
            self.leaf_prims(node.first_index as usize + 1, prims);
        }
    }

    /// Writes the wide subtree of `n` at `out.nodes[at]`, its children's
    /// nodes appended depth first (each node's children contiguous).
    fn emit(&self, at: usize, n: usize, out: &mut Part) {
        let (mut node, internal, count) = self.wide_node(n, &mut out.prims);
        let base = out.nodes.len();
        node.child_base_idx = base as u32;
        out.nodes.resize(base + count, CwBvhNode::default());
        out.nodes[at] = node;
        for (j, &c) in internal[..count].iter().enumerate() {
            self.emit(base + j, c as usize, out);
        }
    }

    /// The wide subtree of `n` as a part of its own, the top `EMIT_PAR_DEPTH`
    /// levels' subtrees written in parallel.
    fn emit_parallel(&self, n: usize, depth: u32) -> Part {
        if depth >= EMIT_PAR_DEPTH {
            let mut out = Part {
                nodes: vec![CwBvhNode::default()],
                prims: Vec::new(),
            };
            self.emit(0, n, &mut out);
            return out;
        }
        let mut prims = Vec::new();
        let (mut node, internal, count) = self.wide_node(n, &mut prims);
        let parts: Vec<Part> = internal[..count]
            .par_iter()
            .map(|&c| self.emit_parallel(c as usize, depth + 1))
            .collect();
        // Layout: this node, its children's roots, then each child's other
        // nodes in turn; primitives: this node's, then each child's.
        node.child_base_idx = 1;
        let total: usize = parts.iter().map(|p| p.nodes.len()).sum();
        let mut nodes = Vec::with_capacity(1 + total);
        nodes.push(node);
        let mut rest = 1 + count; // where the next part's second node goes
        let mut offsets = Vec::with_capacity(count);
        let mut prim_base = prims.len() as u32;
        for p in &parts {
            offsets.push((rest as u32, prim_base));
            rest += p.nodes.len() - 1;
            prim_base += p.prims.len() as u32;
        }
        // A part's node `k ≥ 1` moves to `rest + k − 1`.
        let moved = |w: &CwBvhNode, (rest, prim_base): (u32, u32)| CwBvhNode {
            child_base_idx: rest + w.child_base_idx - 1,
            primitive_base_idx: prim_base + w.primitive_base_idx,
            ..*w
        };
        for (p, &off) in parts.iter().zip(&offsets) {
            nodes.push(moved(&p.nodes[0], off));
        }
        for (p, &off) in parts.iter().zip(&offsets) {
            nodes.extend(p.nodes[1..].iter().map(|w| moved(w, off)));
        }
        for p in parts {
            prims.extend(p.prims);
        }
        Part { nodes, prims }
    }
}

/// Unit direction of ray octant `s` (bit 2: −x, bit 1: −y, bit 0: −z).
fn octant(s: usize) -> Vec3A {
    let sign = |bit: usize| if s & bit != 0 { -1.0 } else { 1.0 };
    Vec3A::new(sign(0b100), sign(0b010), sign(0b001))
}

#[cfg(test)]
mod tests {
    use super::*;
    use obvhs::{
        BvhBuildParams, bvh2::reinsertion::ReinsertionOptimizer,
        cwbvh::bvh2_to_cwbvh::bvh2_to_cwbvh, ploc::PlocBuilder,
    };

    /// Boxes of a bumpy shell with a few big and many tiny ones, in a
    /// deterministic shuffle.
    fn boxes(n: usize) -> Vec<Aabb> {
        let mut rng = snell_plugin::Sampler::for_pixel(3, 1, 4);
        (0..n)
            .map(|i| {
                let c = Vec3A::new(rng.next_f32(), rng.next_f32(), rng.next_f32()) * 2.0 - 1.0;
                let c = c.normalize_or_zero() * (1.0 + 0.1 * (i as f32 * 0.37).sin());
                let r = if i % 97 == 0 {
                    0.3
                } else {
                    0.004 * rng.next_f32()
                };
                Aabb::new(c - r, c + r * Vec3A::new(1.0, 0.5, 2.0))
            })
            .collect()
    }

    fn bvh2(aabbs: &[Aabb], p: BvhBuildParams) -> Bvh2 {
        let indices = (0..aabbs.len() as u32).collect();
        let mut bvh2 = PlocBuilder::with_capacity(aabbs.len()).build(
            p.ploc_search_distance,
            aabbs,
            indices,
            p.sort_precision,
            p.search_depth_threshold,
        );
        ReinsertionOptimizer::default().run(&mut bvh2, p.reinsertion_batch_ratio, None);
        bvh2
    }

    /// Walks both trees from the root: every node and slot must be the same,
    /// and each leaf slot must hold the same primitives.
    fn assert_same(a: &CwBvh, an: usize, b: &CwBvh, bn: usize, checked: &mut usize) {
        let (x, y) = (&a.nodes[an], &b.nodes[bn]);
        assert_eq!(
            (x.p, x.e, x.imask, x.child_meta),
            (y.p, y.e, y.imask, y.child_meta)
        );
        assert_eq!(
            (x.child_min_x, x.child_min_y, x.child_min_z),
            (y.child_min_x, y.child_min_y, y.child_min_z)
        );
        assert_eq!(
            (x.child_max_x, x.child_max_y, x.child_max_z),
            (y.child_max_x, y.child_max_y, y.child_max_z)
        );
        *checked += 1;
        let mut internal = 0;
        for i in 0..8 {
            let meta = x.child_meta[i];
            if x.imask & (1 << i) != 0 {
                assert_same(
                    a,
                    (x.child_base_idx + internal) as usize,
                    b,
                    (y.child_base_idx + internal) as usize,
                    checked,
                );
                internal += 1;
            } else if meta != 0 {
                let count = (meta >> 5).count_ones() as usize;
                let (pa, pb) = (
                    x.primitive_base_idx as usize + (meta & 31) as usize,
                    y.primitive_base_idx as usize + (meta & 31) as usize,
                );
                assert_eq!(
                    a.primitive_indices[pa..pa + count],
                    b.primitive_indices[pb..pb + count]
                );
            }
        }
    }

    #[test]
    fn collapse_makes_obvhs_s_tree() {
        for (n, p) in [
            (1, BvhBuildParams::very_fast_build()),
            (2, BvhBuildParams::fast_build()),
            (9, BvhBuildParams::medium_build()),
            (5_000, BvhBuildParams::very_fast_build()),
            (40_000, BvhBuildParams::slow_build()),
        ] {
            let aabbs = boxes(n);
            let mut bvh2 = bvh2(&aabbs, p);
            let ours = to_cwbvh(&mut bvh2);
            let theirs = bvh2_to_cwbvh(&bvh2, MAX_LEAF, true, false);
            assert_eq!(ours.nodes.len(), theirs.nodes.len(), "{n} boxes");
            assert_eq!(ours.total_aabb, theirs.total_aabb);
            let mut sorted = ours.primitive_indices.clone();
            sorted.sort_unstable();
            assert_eq!(sorted, (0..n as u32).collect::<Vec<_>>(), "{n} boxes");
            let mut checked = 0;
            assert_same(&ours, 0, &theirs, 0, &mut checked);
            assert_eq!(
                checked,
                ours.nodes.len(),
                "{n} boxes: every node reached once"
            );
        }
    }

    /// Wide-tree depth, and every primitive exactly once.
    fn depth_and_prims(bvh: &CwBvh, at: usize) -> (usize, Vec<u32>) {
        let node = &bvh.nodes[at];
        let (mut depth, mut prims) = (1, Vec::new());
        let mut internal = 0;
        for i in 0..8 {
            let meta = node.child_meta[i];
            if node.imask & (1 << i) != 0 {
                let (d, p) = depth_and_prims(bvh, (node.child_base_idx + internal) as usize);
                depth = depth.max(d + 1);
                prims.extend(p);
                internal += 1;
            } else if meta != 0 {
                let first = node.primitive_base_idx as usize + (meta & 31) as usize;
                let count = (meta >> 5).count_ones() as usize;
                prims.extend(&bvh.primitive_indices[first..first + count]);
            }
        }
        (depth, prims)
    }

    /// PLOC chains 3000 equal boxes; collapsing such a chain as it is would
    /// recurse 3000 deep and make a wide tree ~430 deep.
    #[test]
    fn a_chain_of_equal_boxes_collapses_shallow() {
        let n = 3000;
        let aabbs = vec![Aabb::new(Vec3A::splat(-1.0), Vec3A::splat(1.0)); n];
        let mut bvh2 = bvh2(&aabbs, BvhBuildParams::medium_build());
        let ours = to_cwbvh(&mut bvh2);
        let (depth, mut prims) = depth_and_prims(&ours, 0);
        assert!(depth <= 6, "wide depth {depth}");
        prims.sort_unstable();
        assert_eq!(prims, (0..n as u32).collect::<Vec<_>>());
    }

    #[test]
    fn empty_bvh_collapses_to_empty() {
        assert!(to_cwbvh(&mut Bvh2::default()).nodes.is_empty());
    }
}

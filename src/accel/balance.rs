//! Degenerate subtrees of a binary BVH rebuilt balanced.
//!
//! PLOC merges mutual nearest neighbours. When many boxes are equal, or
//! nested around one centre, every box's nearest neighbour is the same one,
//! so each pass merges a single pair and the tree becomes a chain as deep as
//! it has primitives. Recursion over such a tree overflows a thread's stack
//! (20 000 copies of one triangle did). Such subtrees are rebuilt as
//! balanced trees over their leaves, in their order. Normal trees are
//! left alone: PLOC's depth is 1.3–2.6 log₂ n on the meshes measured, well
//! under [`height_bound`].

use obvhs::{aabb::Aabb, bvh2::Bvh2, bvh2::node::Bvh2Node};

/// Height past which a subtree of `leaves` leaves counts as degenerate:
/// 4 log₂ leaves + 16, so at most 144 for any `u32` count.
pub fn height_bound(leaves: u32) -> u32 {
    4 * (u32::BITS - leaves.leading_zeros()) + 16
}

/// Rebuilds every maximal subtree taller than [`height_bound`] of its leaf
/// count as a balanced tree over the same leaves and node slots, so that the
/// whole tree is then within the bound. Only `nodes` changes (parent links
/// and other side tables of `bvh2` go stale).
pub fn rebalance(bvh2: &mut Bvh2) {
    let (height, leaves) = heights(&bvh2.nodes);
    let mut todo = vec![0usize];
    while let Some(n) = todo.pop() {
        let node = bvh2.nodes[n];
        if node.is_leaf() {
            continue;
        }
        if height[n] > height_bound(leaves[n]) {
            rebuild(&mut bvh2.nodes, n);
        } else {
            todo.push(node.first_index as usize);
            todo.push(node.first_index as usize + 1);
        }
    }
}

/// Height (a leaf: 1) and leaf count of every node's subtree, without
/// recursion.
fn heights(nodes: &[Bvh2Node]) -> (Vec<u32>, Vec<u32>) {
    let (mut height, mut leaves) = (vec![0u32; nodes.len()], vec![0u32; nodes.len()]);
    // (node, children done)
    let mut todo = vec![(0usize, false)];
    while let Some((n, done)) = todo.pop() {
        let node = &nodes[n];
        if node.is_leaf() {
            (height[n], leaves[n]) = (1, 1);
        } else if done {
            let (l, r) = (node.first_index as usize, node.first_index as usize + 1);
            height[n] = 1 + height[l].max(height[r]);
            leaves[n] = leaves[l] + leaves[r];
        } else {
            todo.push((n, true));
            todo.push((node.first_index as usize, false));
            todo.push((node.first_index as usize + 1, false));
        }
    }
    (height, leaves)
}

/// Replaces the subtree of `root` by a balanced one: its leaves in
/// left-to-right order, in the sibling pairs its inner nodes pointed to.
fn rebuild(nodes: &mut [Bvh2Node], root: usize) {
    let (mut leaves, mut pairs) = (Vec::new(), Vec::new());
    let mut todo = vec![root];
    while let Some(n) = todo.pop() {
        let node = nodes[n];
        if node.is_leaf() {
            leaves.push(node);
        } else {
            pairs.push(node.first_index);
            // Right first, so the left subtree's leaves come out first.
            todo.push(node.first_index as usize + 1);
            todo.push(node.first_index as usize);
        }
    }
    let mut pairs = pairs.into_iter();
    place(nodes, root, &leaves, &mut pairs);
}

/// Writes a balanced tree over `leaves` at `slot`, taking sibling pairs
/// from `pairs`; returns its box. Recursion depth is log₂ of the leaves.
fn place(
    nodes: &mut [Bvh2Node],
    slot: usize,
    leaves: &[Bvh2Node],
    pairs: &mut impl Iterator<Item = u32>,
) -> Aabb {
    if let [leaf] = leaves {
        nodes[slot] = *leaf;
        return *leaf.aabb();
    }
    let pair = pairs
        .next()
        .expect("a binary tree has one pair per inner node");
    let (left, right) = leaves.split_at(leaves.len() / 2);
    let a = place(nodes, pair as usize, left, pairs);
    let b = place(nodes, pair as usize + 1, right, pairs);
    let aabb = a.union(&b);
    nodes[slot] = Bvh2Node::new(aabb, 0, pair);
    aabb
}

#[cfg(test)]
mod tests {
    use super::*;
    use glam::Vec3A;
    use obvhs::{BvhBuildParams, ploc::PlocBuilder};

    fn ploc(aabbs: &[Aabb]) -> Bvh2 {
        let p = BvhBuildParams::medium_build();
        PlocBuilder::with_capacity(aabbs.len()).build(
            p.ploc_search_distance,
            aabbs,
            (0..aabbs.len() as u32).collect(),
            p.sort_precision,
            p.search_depth_threshold,
        )
    }

    /// Every primitive once, every box holding its children's.
    fn assert_valid(bvh2: &Bvh2, n: usize) {
        let mut seen = vec![false; n];
        let mut todo = vec![0usize];
        while let Some(i) = todo.pop() {
            let node = &bvh2.nodes[i];
            if node.is_leaf() {
                let prim = bvh2.primitive_indices[node.first_index as usize] as usize;
                assert!(!seen[prim], "primitive {prim} twice");
                seen[prim] = true;
                continue;
            }
            for c in [node.first_index as usize, node.first_index as usize + 1] {
                let (outer, inner) = (node.aabb(), bvh2.nodes[c].aabb());
                assert!(outer.min.cmple(inner.min).all() && outer.max.cmpge(inner.max).all());
                todo.push(c);
            }
        }
        assert!(seen.iter().all(|&s| s), "a primitive is missing");
    }

    #[test]
    fn chains_of_equal_and_nested_boxes_become_balanced() {
        let n = 3000;
        let equal = vec![Aabb::new(Vec3A::splat(-1.0), Vec3A::splat(1.0)); n];
        let nested: Vec<Aabb> = (0..n)
            .map(|i| {
                let r = 1.0 + i as f32 * 1e-3;
                Aabb::new(Vec3A::splat(-r), Vec3A::splat(r))
            })
            .collect();
        for aabbs in [equal, nested] {
            let mut bvh2 = ploc(&aabbs);
            let (height, _) = heights(&bvh2.nodes);
            assert!(height[0] > height_bound(n as u32), "PLOC no longer chains");
            rebalance(&mut bvh2);
            let (height, _) = heights(&bvh2.nodes);
            // A balanced tree over 3000 leaves is 13 high.
            assert_eq!(height[0], 13);
            assert_valid(&bvh2, n);
        }
    }

    #[test]
    fn normal_trees_are_left_alone() {
        let mut rng = snell_plugin::Sampler::for_pixel(5, 2, 7);
        let aabbs: Vec<Aabb> = (0..20_000)
            .map(|_| {
                let c = Vec3A::new(rng.next_f32(), rng.next_f32(), rng.next_f32());
                Aabb::new(c - 0.002, c + 0.002)
            })
            .collect();
        let mut bvh2 = ploc(&aabbs);
        let key = |b: &Bvh2| -> Vec<_> {
            b.nodes
                .iter()
                .map(|n| (*n.aabb(), n.prim_count, n.first_index))
                .collect()
        };
        let before = key(&bvh2);
        rebalance(&mut bvh2);
        assert!(before == key(&bvh2));
    }
}

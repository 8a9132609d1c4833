//! Degenerate input for obvhs's PLOC: clusters of boxes that share a centre,
//! and the chains it builds from them.
//!
//! PLOC merges mutual nearest neighbours. When many boxes are equal, or
//! nested around one centre, every box's nearest neighbour is the same one,
//! so each pass merges a single pair: the build takes time quadratic in the
//! cluster (20 000 copies of one triangle took 13.7 s) and the tree becomes
//! a chain as deep as the cluster, over which recursion overflows a
//! thread's stack. So clusters of at least [`CLUSTER`] boxes with one
//! centre go into PLOC as one box each and come back as balanced subtrees
//! ([`centre_clusters`], [`stand_ins`], [`expand`]), and any subtree still
//! far deeper than its size warrants is rebuilt balanced ([`rebalance`]).
//! Normal input is left alone: PLOC's depth is 1.3–2.6 log₂ n on the meshes
//! measured, well under [`height_bound`].

use obvhs::{aabb::Aabb, bvh2::Bvh2, bvh2::node::Bvh2Node};
use rayon::prelude::*;
use std::collections::HashMap;

/// Fewest boxes with one centre handled as a cluster (PLOC on 64 equal
/// boxes costs nothing worth avoiding).
pub const CLUSTER: usize = 64;

/// The bits of a box's centre, as PLOC's Morton codes see it.
fn centre_bits(a: &Aabb) -> [u32; 3] {
    let c = a.center();
    [c.x.to_bits(), c.y.to_bits(), c.z.to_bits()]
}

/// Groups of at least [`CLUSTER`] boxes with the same centre, each sorted by
/// size, the groups by lowest id. A counting pass over hashed centres
/// comes first, so that a normal scene pays one cheap pass and no map.
pub fn centre_clusters(aabbs: &[Aabb]) -> Vec<Vec<u32>> {
    // About four boxes per bucket: a table that stays in cache, and a
    // bucket reaching 64 by chance is out of the question.
    let buckets = (aabbs.len() / 4).next_power_of_two().max(1 << 10);
    let bucket = |a: &Aabb| {
        let [x, y, z] = centre_bits(a);
        let h = (x as u64) ^ (y as u64) << 21 ^ (z as u64) << 42;
        let h = (h ^ h >> 31).wrapping_mul(0x9e37_79b9_7f4a_7c15);
        (h >> 32) as usize & (buckets - 1)
    };
    let chunk = aabbs
        .len()
        .div_ceil(rayon::current_num_threads())
        .max(1 << 14);
    let count = aabbs
        .par_chunks(chunk)
        .map(|part| {
            let mut count = vec![0u16; buckets];
            for a in part {
                let k = bucket(a);
                count[k] = count[k].saturating_add(1);
            }
            count
        })
        .reduce_with(|mut a, b| {
            a.iter_mut()
                .zip(b)
                .for_each(|(x, y)| *x = x.saturating_add(y));
            a
        })
        .unwrap_or_default();
    if count.iter().all(|&c| (c as usize) < CLUSTER) {
        return Vec::new();
    }
    let hot = |a: &Aabb| count[bucket(a)] as usize >= CLUSTER;
    let mut groups: HashMap<[u32; 3], Vec<u32>> = HashMap::new();
    for (i, a) in aabbs.iter().enumerate().filter(|(_, a)| hot(a)) {
        groups.entry(centre_bits(a)).or_default().push(i as u32);
    }
    let mut clusters: Vec<Vec<u32>> = groups
        .into_values()
        .filter(|g| g.len() >= CLUSTER)
        .collect();
    for c in &mut clusters {
        // Nested boxes: the balanced tree then groups similar sizes.
        c.sort_by(|&i, &j| {
            let (a, b) = (aabbs[i as usize].half_area(), aabbs[j as usize].half_area());
            a.total_cmp(&b).then(i.cmp(&j))
        });
    }
    clusters.sort_unstable_by_key(|c| c.iter().min().copied());
    clusters
}

/// PLOC's input with each cluster replaced by one box, the union of its
/// members, under the id of the cluster's first member.
pub fn stand_ins(aabbs: &[Aabb], clusters: &[Vec<u32>]) -> (Vec<Aabb>, Vec<u32>) {
    let mut clustered = vec![false; aabbs.len()];
    let (mut boxes, mut ids) = (Vec::new(), Vec::new());
    for c in clusters {
        let mut union = Aabb::empty();
        for &m in c {
            clustered[m as usize] = true;
            union = union.union(&aabbs[m as usize]);
        }
        boxes.push(union);
        ids.push(c[0]);
    }
    for (i, a) in aabbs.iter().enumerate().filter(|&(i, _)| !clustered[i]) {
        boxes.push(*a);
        ids.push(i as u32);
    }
    (boxes, ids)
}

/// Puts the clusters back into a tree built over [`stand_ins`]: each
/// stand-in's leaf becomes a balanced subtree over the cluster's members,
/// in new sibling pairs at the end of `nodes`. PLOC's leaves carry the
/// primitive id itself, so `primitive_indices` becomes the identity over
/// all of `aabbs`; parent links are cleared.
pub fn expand(bvh2: &mut Bvh2, clusters: &[Vec<u32>], aabbs: &[Aabb]) {
    let of: HashMap<u32, usize> = clusters
        .iter()
        .enumerate()
        .map(|(k, c)| (c[0], k))
        .collect();
    let stand_in_leaves: Vec<(usize, usize)> = (0..bvh2.nodes.len())
        .filter(|&n| bvh2.nodes[n].is_leaf())
        .filter_map(|n| of.get(&bvh2.nodes[n].first_index).map(|&k| (n, k)))
        .collect();
    for (slot, k) in stand_in_leaves {
        let leaves: Vec<Bvh2Node> = clusters[k]
            .iter()
            .map(|&m| Bvh2Node::new(aabbs[m as usize], 1, m))
            .collect();
        let first = bvh2.nodes.len() as u32;
        bvh2.nodes.resize(
            bvh2.nodes.len() + 2 * (leaves.len() - 1),
            Bvh2Node::default(),
        );
        let mut pairs = (0..leaves.len() as u32 - 1).map(|j| first + 2 * j);
        place(&mut bvh2.nodes, slot, &leaves, &mut pairs);
    }
    bvh2.primitive_indices = (0..aabbs.len() as u32).collect();
    bvh2.parents.clear();
}

/// Height past which a subtree of `leaves` leaves counts as degenerate:
/// 4 log₂ leaves + 16, so at most 144 for any `u32` count.
pub const fn height_bound(leaves: u32) -> u32 {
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
        ploc_with(aabbs, (0..aabbs.len() as u32).collect())
    }

    fn ploc_with(aabbs: &[Aabb], ids: Vec<u32>) -> Bvh2 {
        let p = BvhBuildParams::medium_build();
        PlocBuilder::with_capacity(aabbs.len()).build(
            p.ploc_search_distance,
            aabbs,
            ids,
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

    fn random_boxes(n: usize, seed: u64) -> Vec<Aabb> {
        let mut rng = snell_plugin::Sampler::for_pixel(seed, 2, 7);
        (0..n)
            .map(|_| {
                let c = Vec3A::new(rng.next_f32(), rng.next_f32(), rng.next_f32());
                Aabb::new(c - 0.002, c + 0.002)
            })
            .collect()
    }

    #[test]
    fn clusters_of_one_centre_are_found_and_nothing_else() {
        assert!(centre_clusters(&random_boxes(50_000, 1)).is_empty());
        // 300 equal boxes, 100 nested ones around another centre, and 63
        // equal ones (one short of a cluster), among random boxes.
        let mut aabbs = random_boxes(5_000, 2);
        aabbs.extend(vec![Aabb::new(Vec3A::splat(2.0), Vec3A::splat(3.0)); 300]);
        aabbs.extend((0..100).map(|i| {
            let r = 0.1 + i as f32 * 0.01;
            Aabb::new(Vec3A::splat(-5.0 - r), Vec3A::splat(-5.0 + r))
        }));
        aabbs.extend(vec![Aabb::new(Vec3A::splat(7.0), Vec3A::splat(8.0)); 63]);
        let clusters = centre_clusters(&aabbs);
        assert_eq!(clusters.len(), 2);
        let mut equal = clusters[0].clone();
        equal.sort_unstable();
        assert_eq!(equal, (5_000..5_300).collect::<Vec<u32>>());
        // Nested: sorted by size, smallest first.
        assert_eq!(clusters[1], (5_300..5_400).collect::<Vec<u32>>());
    }

    #[test]
    fn clusters_built_as_stand_ins_come_back_balanced() {
        let mut aabbs = random_boxes(2_000, 3);
        aabbs.extend(vec![Aabb::new(Vec3A::splat(0.4), Vec3A::splat(0.6)); 3000]);
        let clusters = centre_clusters(&aabbs);
        let (boxes, ids) = stand_ins(&aabbs, &clusters);
        assert_eq!(boxes.len(), 2_001);
        let mut bvh2 = ploc_with(&boxes, ids);
        expand(&mut bvh2, &clusters, &aabbs);
        assert_valid(&bvh2, aabbs.len());
        let (height, _) = heights(&bvh2.nodes);
        // 3000 leaves balanced are 13 high, under PLOC's tree over 2001 boxes.
        assert!(height[0] < 13 + 40, "height {}", height[0]);
        assert!(height[0] <= height_bound(aabbs.len() as u32));
    }

    #[test]
    fn normal_trees_are_left_alone() {
        let mut bvh2 = ploc(&random_boxes(20_000, 5));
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

//! A bounding volume hierarchy over the lights, for choosing one by what a
//! shading point may receive from it (Conty Estevez & Kulla 2018, "Importance
//! Sampling of Many Lights with Adaptive Tree Splitting"; the form of
//! pbrt-v4's `BVHLightSampler`). Each node bounds its lights' positions,
//! power and the cone of directions they emit into; a walk from the root
//! picks a child in proportion to an estimate of its contribution at the
//! point — power over squared distance, times the best cosines the bounds
//! allow at the light and at the point — so near lights, and lights facing
//! the point, are chosen more often, and lights that face away (the back of
//! a one-sided emitter) are never chosen. The probability of a light is the
//! product of the choices on its path from the root, which [`LightTree::pmf`]
//! retraces with the same arithmetic, so a sample's probability and the
//! one MIS asks for are the same number.

use glam::Vec3;
use std::f32::consts::PI;

/// Where a light or a group of lights lies, how much it sends, and into
/// which directions: positions in a box, surface normals within a cone
/// around `w` (half-angle θo), emission within θe beyond the normals.
#[derive(Clone, Copy, Debug)]
pub struct LightBounds {
    /// lowest corner of the positions
    pub min: Vec3,
    /// highest corner of the positions
    pub max: Vec3,
    /// power, the selection weight
    pub phi: f32,
    /// axis of the normals' cone
    pub w: Vec3,
    /// cos θo, the normals' cone half-angle (−1: every direction)
    pub cos_o: f32,
    /// cos θe, the spread of emission about a normal (0: a hemisphere)
    pub cos_e: f32,
    /// emits on both sides of its normals
    pub two_sided: bool,
}

#[inline]
fn safe_sqrt(x: f32) -> f32 {
    x.max(0.0).sqrt()
}

/// The angle between unit vectors, accurate near 0 and π.
fn angle_between(a: Vec3, b: Vec3) -> f32 {
    if a.dot(b) < 0.0 {
        PI - 2.0 * ((a + b).length() / 2.0).min(1.0).asin()
    } else {
        2.0 * ((b - a).length() / 2.0).min(1.0).asin()
    }
}

/// What a merged cone's half-angle is widened by.
const CONE_PAD: f32 = 1e-3;

/// The smallest cone (axis, cos half-angle) holding both cones, a little
/// widened.
fn cone_union(wa: Vec3, cos_a: f32, wb: Vec3, cos_b: f32) -> (Vec3, f32) {
    let (theta_a, theta_b) = (cos_a.clamp(-1.0, 1.0).acos(), cos_b.clamp(-1.0, 1.0).acos());
    let theta_d = angle_between(wa, wb);
    // One cone holds the other: it too is widened, since the test itself
    // rests on f32 arc cosines.
    let padded = |theta: f32| (theta + CONE_PAD).min(PI).cos();
    if (theta_d + theta_b).min(PI) <= theta_a {
        return (wa, padded(theta_a));
    }
    if (theta_d + theta_a).min(PI) <= theta_b {
        return (wb, padded(theta_b));
    }
    let theta_o = (theta_a + theta_d + theta_b) / 2.0;
    if theta_o >= PI {
        return (wa, -1.0);
    }
    // Turn `wa` towards `wb` by what the merged cone's spread adds to a's.
    let k = wa.cross(wb);
    if k.length_squared() == 0.0 {
        return (wa, -1.0);
    }
    let k = k.normalize();
    let theta_r = theta_o - theta_a;
    let w = wa * theta_r.cos() + k.cross(wa) * theta_r.sin();
    // Widened by what f32's arc cosine and cosine lose near 1 (about 3e-4
    // rad), so that no normal of either cone falls outside the union.
    (w.normalize(), padded(theta_o))
}

impl LightBounds {
    /// Both bounds in one (a powerless side adds nothing).
    pub fn union(&self, b: &LightBounds) -> LightBounds {
        if self.phi == 0.0 {
            return *b;
        }
        if b.phi == 0.0 {
            return *self;
        }
        let (w, cos_o) = cone_union(self.w, self.cos_o, b.w, b.cos_o);
        LightBounds {
            min: self.min.min(b.min),
            max: self.max.max(b.max),
            phi: self.phi + b.phi,
            w,
            cos_o,
            cos_e: self.cos_e.min(b.cos_e),
            two_sided: self.two_sided || b.two_sided,
        }
    }

    fn centroid(&self) -> Vec3 {
        (self.min + self.max) * 0.5
    }

    /// pbrt-v4's split cost: power times the solid angle the bounds emit
    /// into times the box's area, times `kr`, which stretches it where the
    /// range being split is thin along the split axis.
    fn cost(&self, kr: f32) -> f32 {
        let theta_o = self.cos_o.clamp(-1.0, 1.0).acos();
        let theta_e = self.cos_e.clamp(-1.0, 1.0).acos();
        let theta_w = (theta_o + theta_e).min(PI);
        let sin_o = theta_o.sin();
        let m_omega = 2.0 * PI * (1.0 - self.cos_o)
            + PI / 2.0
                * (2.0 * theta_w * sin_o - (theta_o - 2.0 * theta_w).cos() - 2.0 * theta_o * sin_o
                    + self.cos_o);
        let d = self.max - self.min;
        let area = 2.0 * (d.x * d.y + d.y * d.z + d.z * d.x);
        self.phi * m_omega * kr * area
    }
}

/// Children per node: the importances of a node's children are computed
/// in one pass over eight lanes.
const WIDTH: usize = 8;

/// A child slot's tag for a light (else the slot holds a node's index).
const LEAF: u32 = 1 << 31;

/// One number per child, aligned for one AVX load.
#[derive(Clone, Copy, Debug)]
#[repr(C, align(32))]
struct Lanes([f32; WIDTH]);

/// One node of the tree: up to eight children's bounds, one lane each, in
/// the form [`Node::importance`] reads. Empty lanes have no power.
#[derive(Clone, Copy, Debug)]
struct Node {
    /// centres of the children's boxes
    pc: [Lanes; 3],
    /// axes of the children's normal cones
    w: [Lanes; 3],
    /// radii of the boxes' bounding spheres, half their diagonals; also the
    /// least squared distance the importance divides by (pbrt-v4's bound,
    /// a length against a squared distance, so it depends on the scene's
    /// scale: it only keeps a point among the lights from taking them all,
    /// and as sample and pmf share it, it moves how well lights are
    /// chosen, never what the estimate converges to)
    r: Lanes,
    /// powers
    phi: Lanes,
    /// cos θo of the normal cones (−1 for closed shapes: every direction)
    cos_o: Lanes,
    /// sin θo
    sin_o: Lanes,
    /// cos θe, the spread of emission about a normal
    cos_e: Lanes,
    /// 1 in a lane that emits on both sides of its normals, else 0
    two_sided: Lanes,
    /// each slot's node index, or `LEAF | light`
    child: [u32; WIDTH],
    /// slots in use, the first ones
    count: u8,
    /// the parent node and this node's slot in it (the root's own index and 0)
    parent: (u32, u8),
}

impl Node {
    /// A node over `bounds` (at most eight), with empty lanes after them.
    fn new(bounds: &[LightBounds], child: [u32; WIDTH], parent: (u32, u8)) -> Node {
        let lane = |f: &dyn Fn(&LightBounds) -> f32, empty: f32| {
            let mut a = [empty; WIDTH];
            for (x, b) in a.iter_mut().zip(bounds) {
                *x = f(b);
            }
            Lanes(a)
        };
        let half_diag = |b: &LightBounds| (b.max - b.min).length() / 2.0;
        Node {
            pc: [
                lane(&|b| b.centroid().x, 0.0),
                lane(&|b| b.centroid().y, 0.0),
                lane(&|b| b.centroid().z, 0.0),
            ],
            w: [
                lane(&|b| b.w.x, 0.0),
                lane(&|b| b.w.y, 0.0),
                lane(&|b| b.w.z, 1.0),
            ],
            r: lane(&half_diag, 0.0),
            phi: lane(&|b| b.phi, 0.0),
            cos_o: lane(&|b| b.cos_o, -1.0),
            sin_o: lane(&|b| safe_sqrt(1.0 - b.cos_o * b.cos_o), 0.0),
            cos_e: lane(&|b| b.cos_e, 0.0),
            two_sided: lane(&|b| if b.two_sided { 1.0 } else { 0.0 }, 0.0),
            child,
            count: bounds.len() as u8,
            parent,
        }
    }

    /// For each child, an estimate of what a point `p` with normal `n`
    /// receives from its lights (see [`Node::importance_of`]), eight lanes
    /// at once where the machine has AVX, one at a time where not: the
    /// same operations in the same order, so the same bits either way.
    #[inline]
    fn importance(&self, p: Vec3, n: Vec3) -> [f32; WIDTH] {
        #[cfg(target_arch = "x86_64")]
        if std::arch::is_x86_feature_detected!("avx") {
            // SAFETY: AVX was just detected.
            return unsafe { avx::importance(self, p, n) };
        }
        std::array::from_fn(|k| self.importance_of(k, p, n))
    }

    /// What a point `p` with normal `n` receives from child `k`'s lights,
    /// as an estimate: 0 only where none of them can light it (facing away
    /// beyond the bounds' cones), else power over squared distance, times
    /// the largest cosines the bounds allow at the lights and at `p`.
    /// `n` = 0 leaves the cosine at `p` out.
    fn importance_of(&self, k: usize, p: Vec3, n: Vec3) -> f32 {
        let t = [
            p.x - self.pc[0].0[k],
            p.y - self.pc[1].0[k],
            p.z - self.pc[2].0[k],
        ];
        let dist2 = t[0] * t[0] + t[1] * t[1] + t[2] * t[2];
        let inv_len = if dist2 > 0.0 { 1.0 / dist2.sqrt() } else { 0.0 };
        // The cone of directions from p that the box's bounding sphere fills
        // (all of them from inside it).
        let r = self.r.0[k];
        let sin_b_out = (r * inv_len).min(1.0);
        let (sin_b, cos_b) = if dist2 < r * r {
            (0.0, -1.0)
        } else {
            (sin_b_out, safe_sqrt(1.0 - sin_b_out * sin_b_out))
        };
        // cos(max(a − b, 0)) from the angles' sines and cosines.
        let cos_sub = |sa: f32, ca: f32, sb: f32, cb: f32| {
            if ca > cb { 1.0 } else { ca * cb + sa * sb }
        };
        // The smallest angle between a normal in the cone and a direction
        // from the lights to p, less the sphere's spread (closed shapes,
        // whose normals take every direction, skip it: cos 0 = 1).
        let (cos_o, sin_o) = (self.cos_o.0[k], self.sin_o.0[k]);
        let dot_w =
            (t[0] * self.w[0].0[k] + t[1] * self.w[1].0[k] + t[2] * self.w[2].0[k]) * inv_len;
        let cos_w = if self.two_sided.0[k] > 0.0 {
            dot_w.abs()
        } else {
            dot_w
        };
        let sin_w = safe_sqrt(1.0 - cos_w * cos_w);
        let (cos_x, sin_x) = if cos_w > cos_o {
            (1.0, 0.0)
        } else {
            (cos_w * cos_o + sin_w * sin_o, sin_w * cos_o - cos_w * sin_o)
        };
        let cos_p = if cos_o > -1.0 {
            cos_sub(sin_x, cos_x, sin_b, cos_b)
        } else {
            1.0
        };
        let mut importance = self.phi.0[k] * cos_p / dist2.max(r);
        if n != Vec3::ZERO {
            // Transmission too: either side of the point counts.
            let dot_n = t[0] * n.x + t[1] * n.y + t[2] * n.z;
            let cos_i = (dot_n * inv_len).abs().min(1.0);
            let sin_i = safe_sqrt(1.0 - cos_i * cos_i);
            importance *= cos_sub(sin_i, cos_i, sin_b, cos_b);
        }
        // NaN (a point on a point light) compares false: no light.
        if cos_p > self.cos_e.0[k] && importance > 0.0 {
            importance
        } else {
            0.0
        }
    }

    /// The children's importances at `p`, `n` and their sum (in slot
    /// order, the same sum for sampling and for the pmf); `None` if no
    /// child can light `p`.
    #[inline]
    fn shares(&self, p: Vec3, n: Vec3) -> Option<([f32; WIDTH], f32)> {
        let imp = self.importance(p, n);
        let sum: f32 = imp[..self.count as usize].iter().sum();
        (sum > 0.0 && sum.is_finite()).then_some((imp, sum))
    }
}

/// [`Node::importance_of`] in eight AVX lanes, operation for operation.
#[cfg(target_arch = "x86_64")]
mod avx {
    use super::{Lanes, Node, WIDTH};
    use glam::Vec3;
    use std::arch::x86_64::*;

    #[target_feature(enable = "avx")]
    pub(super) unsafe fn importance(node: &Node, p: Vec3, n: Vec3) -> [f32; WIDTH] {
        // SAFETY: `Lanes` is 32-byte aligned and holds eight floats.
        let ld = |l: &Lanes| unsafe { _mm256_load_ps(l.0.as_ptr()) };
        let (add, sub, mul, div) = (_mm256_add_ps, _mm256_sub_ps, _mm256_mul_ps, _mm256_div_ps);
        let splat = _mm256_set1_ps;
        let (zero, one) = (_mm256_setzero_ps(), splat(1.0));
        let gt = |a, b| _mm256_cmp_ps::<_CMP_GT_OQ>(a, b);
        // The scalar code's `if c { t } else { f }`.
        let pick = |c, t, f| _mm256_blendv_ps(f, t, c);
        // f32::max / f32::min for operands that are not NaN (b is not).
        let max = |a, b| _mm256_max_ps(a, b);
        let min = |a, b| _mm256_min_ps(a, b);
        let sqrt = _mm256_sqrt_ps;
        let t = [
            sub(splat(p.x), ld(&node.pc[0])),
            sub(splat(p.y), ld(&node.pc[1])),
            sub(splat(p.z), ld(&node.pc[2])),
        ];
        let dist2 = add(add(mul(t[0], t[0]), mul(t[1], t[1])), mul(t[2], t[2]));
        let inv_len = pick(gt(dist2, zero), div(one, sqrt(dist2)), zero);
        let r = ld(&node.r);
        let sin_b_out = min(mul(r, inv_len), one);
        let inside = _mm256_cmp_ps::<_CMP_LT_OQ>(dist2, mul(r, r));
        let sin_b = pick(inside, zero, sin_b_out);
        let cos_b = pick(
            inside,
            splat(-1.0),
            sqrt(max(sub(one, mul(sin_b_out, sin_b_out)), zero)),
        );
        let cos_sub = |sa, ca, sb, cb| pick(gt(ca, cb), one, add(mul(ca, cb), mul(sa, sb)));
        let (cos_o, sin_o) = (ld(&node.cos_o), ld(&node.sin_o));
        let dot_w = mul(
            add(
                add(mul(t[0], ld(&node.w[0])), mul(t[1], ld(&node.w[1]))),
                mul(t[2], ld(&node.w[2])),
            ),
            inv_len,
        );
        let abs = |x| _mm256_andnot_ps(splat(-0.0), x);
        let cos_w = pick(gt(ld(&node.two_sided), zero), abs(dot_w), dot_w);
        let sin_w = sqrt(max(sub(one, mul(cos_w, cos_w)), zero));
        let within = gt(cos_w, cos_o);
        let cos_x = pick(within, one, add(mul(cos_w, cos_o), mul(sin_w, sin_o)));
        let sin_x = pick(within, zero, sub(mul(sin_w, cos_o), mul(cos_w, sin_o)));
        let cos_p = pick(
            gt(cos_o, splat(-1.0)),
            cos_sub(sin_x, cos_x, sin_b, cos_b),
            one,
        );
        let mut importance = div(mul(ld(&node.phi), cos_p), max(dist2, r));
        if n != Vec3::ZERO {
            let dot_n = add(
                add(mul(t[0], splat(n.x)), mul(t[1], splat(n.y))),
                mul(t[2], splat(n.z)),
            );
            let cos_i = min(abs(mul(dot_n, inv_len)), one);
            let sin_i = sqrt(max(sub(one, mul(cos_i, cos_i)), zero));
            importance = mul(importance, cos_sub(sin_i, cos_i, sin_b, cos_b));
        }
        let keep = _mm256_and_ps(gt(cos_p, ld(&node.cos_e)), gt(importance, zero));
        let mut out = Lanes([0.0; WIDTH]);
        // SAFETY: `out` is 32-byte aligned and holds eight floats.
        unsafe { _mm256_store_ps(out.0.as_mut_ptr(), pick(keep, importance, zero)) };
        out.0
    }
}

/// A binary node of the build, collapsed into [`Node`]s after it.
struct BinNode {
    bounds: LightBounds,
    /// the children, or `None` at a leaf
    children: Option<(usize, usize)>,
    /// the light at a leaf
    light: u32,
}

/// The tree, and where each light sits in it (node and slot).
#[derive(Clone, Debug, Default)]
pub struct LightTree {
    nodes: Vec<Node>,
    place: Vec<(u32, u8)>,
}

/// The largest `u` below 1.
const ONE_MINUS_EPSILON: f32 = 0.999_999_94;

/// Below this depth the binary build splits by cost; past it by count, so
/// that no path from the root is longer than [`MAX_DEPTH`].
const COST_DEPTH: u32 = 30;

/// The longest path from the root: COST_DEPTH cost splits, then halving
/// at most 2³² lights.
const MAX_DEPTH: usize = COST_DEPTH as usize + 33;

impl LightTree {
    /// A tree over the lights' bounds (index i: light i); lights without
    /// power are left out and never chosen.
    pub fn new(bounds: &[LightBounds]) -> LightTree {
        let mut tree = LightTree {
            nodes: Vec::new(),
            place: vec![(u32::MAX, 0); bounds.len()],
        };
        // Powers relative to the largest: their sums (and power over a
        // small squared distance) stay far from f32's overflow.
        // A power past f32's range is the largest finite one: such a light
        // is still chosen, and most often.
        let power = |b: &LightBounds| {
            if b.phi > 0.0 {
                b.phi.min(f32::MAX)
            } else {
                0.0
            }
        };
        let top = bounds.iter().map(power).fold(0.0f32, f32::max);
        let mut items: Vec<(u32, LightBounds)> = bounds
            .iter()
            .enumerate()
            .filter(|(_, b)| power(b) > 0.0)
            .map(|(i, b)| {
                let phi = power(b) / top;
                (i as u32, LightBounds { phi, ..*b })
            })
            .collect();
        if !items.is_empty() {
            let mut bin = Vec::with_capacity(2 * items.len());
            let root = build(&mut items, 0, &mut bin);
            tree.nodes.reserve(items.len() / (WIDTH - 1) + 1);
            tree.collapse(&bin, root, (0, 0));
        }
        tree
    }

    /// Makes the node for binary node `at`: its children, expanded (the most
    /// powerful first) until there are eight or only leaves. Returns its index.
    fn collapse(&mut self, bin: &[BinNode], at: usize, parent: (u32, u8)) -> u32 {
        let mut kids: Vec<usize> = match bin[at].children {
            Some((a, b)) => vec![a, b],
            None => vec![at],
        };
        while kids.len() < WIDTH {
            let inner = kids
                .iter()
                .enumerate()
                .filter(|(_, k)| bin[**k].children.is_some())
                .max_by(|a, b| bin[*a.1].bounds.phi.total_cmp(&bin[*b.1].bounds.phi));
            let Some((slot, &k)) = inner else { break };
            let (a, b) = bin[k].children.expect("an inner node");
            kids[slot] = a;
            kids.push(b);
        }
        let index = self.nodes.len() as u32;
        let parent = if self.nodes.is_empty() {
            (index, 0)
        } else {
            parent
        };
        let bounds: Vec<LightBounds> = kids.iter().map(|&k| bin[k].bounds).collect();
        self.nodes.push(Node::new(&bounds, [0; WIDTH], parent));
        for (slot, &k) in kids.iter().enumerate() {
            let child = match bin[k].children {
                None => {
                    self.place[bin[k].light as usize] = (index, slot as u8);
                    LEAF | bin[k].light
                }
                Some(_) => self.collapse(bin, k, (index, slot as u8)),
            };
            self.nodes[index as usize].child[slot] = child;
        }
        index
    }

    /// True if no light can be chosen.
    pub fn is_empty(&self) -> bool {
        self.nodes.is_empty()
    }

    /// Picks a light for the point `p` with normal `n` (0: none) with `u`:
    /// the light, its probability, and `u` rescaled to [0, 1). `None` where
    /// no light can reach `p`.
    #[inline]
    pub fn sample(&self, p: Vec3, n: Vec3, mut u: f32) -> Option<(usize, f32, f32)> {
        let mut node = self.nodes.first()?;
        let mut pmf = 1.0f32;
        loop {
            let (imp, sum) = node.shares(p, n)?;
            // The slot whose stretch of [0, sum) holds u·sum (the last one
            // with any share, should rounding leave u·sum past them all).
            let us = u * sum;
            let (mut slot, mut below) = (WIDTH, 0.0f32);
            let mut acc = 0.0f32;
            for (k, &x) in imp[..node.count as usize].iter().enumerate() {
                if x > 0.0 {
                    (slot, below) = (k, acc);
                    if us < acc + x {
                        break;
                    }
                    acc += x;
                }
            }
            let x = imp[slot];
            pmf *= x / sum;
            u = ((us - below) / x).clamp(0.0, ONE_MINUS_EPSILON);
            let child = node.child[slot];
            if child & LEAF != 0 {
                return Some(((child & !LEAF) as usize, pmf, u));
            }
            node = &self.nodes[child as usize];
        }
    }

    /// The probability that [`LightTree::sample`] picks `light` for `p`, `n`.
    #[inline]
    pub fn pmf(&self, light: usize, p: Vec3, n: Vec3) -> f32 {
        let Some(&(mut at, mut slot)) = self.place.get(light) else {
            return 0.0;
        };
        if at == u32::MAX {
            // Left out of the tree for want of power.
            return 0.0;
        }
        // The path from the light up to the root, then its choices from the
        // root down, in the order `sample` multiplies them.
        let mut path = [(0u32, 0u8); MAX_DEPTH];
        let mut depth = 0;
        loop {
            path[depth] = (at, slot);
            depth += 1;
            let parent = self.nodes[at as usize].parent;
            if parent.0 == at {
                break;
            }
            (at, slot) = parent;
        }
        let mut pmf = 1.0f32;
        for &(at, slot) in path[..depth].iter().rev() {
            let Some((imp, sum)) = self.nodes[at as usize].shares(p, n) else {
                return 0.0;
            };
            pmf *= imp[slot as usize] / sum;
        }
        pmf
    }

    /// Bytes held by the nodes and the lights' places.
    pub fn bytes(&self) -> usize {
        std::mem::size_of_val(self.nodes.as_slice()) + std::mem::size_of_val(self.place.as_slice())
    }
}

/// Builds the binary tree over `items` at `depth` into `bin`; returns its root.
fn build(items: &mut [(u32, LightBounds)], depth: u32, bin: &mut Vec<BinNode>) -> usize {
    if let [(light, b)] = items {
        bin.push(BinNode {
            bounds: *b,
            children: None,
            light: *light,
        });
        return bin.len() - 1;
    }
    // How a group of up to eight lights splits does not matter: the
    // collapse gathers them into one node's lanes.
    let mid = if depth < COST_DEPTH && items.len() > WIDTH {
        split_by_cost(items)
    } else {
        None
    }
    .unwrap_or_else(|| split_by_count(items));
    let (below, above) = items.split_at_mut(mid);
    let (a, b) = if below.len().min(above.len()) >= PARALLEL_ITEMS {
        // Each half into its own nodes on its own thread, then moved after
        // the nodes so far; the collapse walks from the root, so the tree
        // comes out the same as built on one thread.
        let half = |items: &mut [(u32, LightBounds)]| {
            let mut own = Vec::with_capacity(2 * items.len());
            let root = build(items, depth + 1, &mut own);
            (own, root)
        };
        let ((nodes_a, a), (nodes_b, b)) = rayon::join(|| half(below), || half(above));
        (append(bin, nodes_a) + a, append(bin, nodes_b) + b)
    } else {
        (build(below, depth + 1, bin), build(above, depth + 1, bin))
    };
    bin.push(BinNode {
        bounds: bin[a].bounds.union(&bin[b].bounds),
        children: Some((a, b)),
        light: 0,
    });
    bin.len() - 1
}

/// The fewest lights on each side of a split for the two sides to be
/// built on two threads (below it, a thread's start costs more than it saves).
const PARALLEL_ITEMS: usize = 4096;

/// Moves `nodes` to the end of `bin`, their children's indices shifted with
/// them; returns the shift.
fn append(bin: &mut Vec<BinNode>, nodes: Vec<BinNode>) -> usize {
    let shift = bin.len();
    bin.extend(nodes.into_iter().map(|n| BinNode {
        children: n.children.map(|(a, b)| (a + shift, b + shift)),
        ..n
    }));
    shift
}

/// The box of the items' centroids (lowest and highest corner).
fn centroid_bounds(items: &[(u32, LightBounds)]) -> (Vec3, Vec3) {
    items.iter().fold(
        (Vec3::splat(f32::INFINITY), Vec3::splat(f32::NEG_INFINITY)),
        |(lo, hi), (_, b)| (lo.min(b.centroid()), hi.max(b.centroid())),
    )
}

/// Buckets per axis for the cost split.
const BUCKETS: usize = 12;

/// Orders `items` about the cheapest of the bucket boundaries on the three
/// axes (by pbrt-v4's cost) and returns the first index above it; `None`
/// if the centroids do not spread or the split leaves a side empty.
fn split_by_cost(items: &mut [(u32, LightBounds)]) -> Option<usize> {
    let (cmin, cmax) = centroid_bounds(items);
    let extent = cmax - cmin;
    let scale = Vec3::splat(BUCKETS as f32) / extent;
    let diag = items
        .iter()
        .fold(Vec3::NEG_INFINITY, |hi, (_, b)| hi.max(b.max))
        - items
            .iter()
            .fold(Vec3::INFINITY, |lo, (_, b)| lo.min(b.min));
    let bucket = |c: Vec3, axis: usize| -> usize {
        (((c[axis] - cmin[axis]) * scale[axis]) as usize).min(BUCKETS - 1)
    };
    let mut best: Option<(f32, usize, usize)> = None;
    for axis in 0..3 {
        if !(extent[axis] > 0.0) {
            continue;
        }
        // The whole range's box, thin or not along this axis (pbrt-v4's Kr).
        let kr = if diag[axis] > 0.0 {
            diag.max_element() / diag[axis]
        } else {
            1.0
        };
        let buckets = bucket_bounds(items, |b| bucket(b.centroid(), axis));
        // The bounds below and above each boundary, in one sweep each way.
        let sweep = |order: &mut dyn Iterator<Item = usize>| {
            let mut acc: Option<LightBounds> = None;
            let mut out = [None; BUCKETS];
            for k in order {
                if let Some(b) = &buckets[k] {
                    acc = Some(acc.map_or(*b, |a| a.union(b)));
                }
                out[k] = acc;
            }
            out
        };
        let below = sweep(&mut (0..BUCKETS));
        let above = sweep(&mut (0..BUCKETS).rev());
        for split in 1..BUCKETS {
            let (Some(lo), Some(hi)) = (below[split - 1], above[split]) else {
                continue;
            };
            let cost = lo.cost(kr) + hi.cost(kr);
            if cost.is_finite() && best.is_none_or(|(c, _, _)| cost < c) {
                best = Some((cost, axis, split));
            }
        }
    }
    let (_, axis, split) = best?;
    let mut mid = 0;
    for j in 0..items.len() {
        if bucket(items[j].1.centroid(), axis) < split {
            items.swap(j, mid);
            mid += 1;
        }
    }
    (mid > 0 && mid < items.len()).then_some(mid)
}

/// The bounds of the lights in each bucket (`bucket` gives an item's),
/// in two passes over the items and without trigonometry, where a union
/// at a time would take each item's cone apart with arc cosines: the
/// positions, power and spread as the union has them, and a normals' cone
/// about the mean axis wide enough for every item's cone (not always the
/// smallest; the tree's own nodes take exact unions of these).
fn bucket_bounds(
    items: &[(u32, LightBounds)],
    bucket: impl Fn(&LightBounds) -> usize,
) -> [Option<LightBounds>; BUCKETS] {
    let mut out: [Option<LightBounds>; BUCKETS] = [None; BUCKETS];
    let mut axis = [Vec3::ZERO; BUCKETS];
    for (_, b) in items {
        let k = bucket(b);
        axis[k] += b.w;
        out[k] = Some(match out[k] {
            None => *b,
            Some(a) => LightBounds {
                min: a.min.min(b.min),
                max: a.max.max(b.max),
                phi: a.phi + b.phi,
                cos_e: a.cos_e.min(b.cos_e),
                two_sided: a.two_sided || b.two_sided,
                ..a
            },
        });
    }
    for (o, w) in out.iter_mut().zip(&mut axis) {
        if let Some(o) = o {
            *w = w.normalize_or_zero();
            o.w = if *w == Vec3::ZERO { Vec3::Z } else { *w };
            o.cos_o = if *w == Vec3::ZERO { -1.0 } else { 1.0 };
        }
    }
    // Each cone's farthest normal from the axis: cos(angle + θo), or every
    // direction once the angle passes π − θo.
    for (_, b) in items {
        let k = bucket(b);
        let Some(o) = &mut out[k] else { continue };
        if o.cos_o <= -1.0 {
            continue;
        }
        let c = axis[k].dot(b.w).clamp(-1.0, 1.0);
        let far = if c < -b.cos_o {
            -1.0
        } else {
            let sin_o = safe_sqrt(1.0 - b.cos_o * b.cos_o);
            c * b.cos_o - safe_sqrt(1.0 - c * c) * sin_o
        };
        o.cos_o = o.cos_o.min(far);
    }
    out
}

/// Halves `items` about the median centroid on the axis they spread most.
fn split_by_count(items: &mut [(u32, LightBounds)]) -> usize {
    let (cmin, cmax) = centroid_bounds(items);
    let axis = (cmax - cmin).max_position();
    let mid = items.len() / 2;
    items.select_nth_unstable_by(mid, |a, b| {
        a.1.centroid()[axis].total_cmp(&b.1.centroid()[axis])
    });
    mid
}

#[cfg(test)]
mod tests {
    use super::*;
    use snell_plugin::Sampler;

    fn v3(rng: &mut Sampler) -> Vec3 {
        Vec3::new(rng.next_f32(), rng.next_f32(), rng.next_f32())
    }

    fn point_light(p: Vec3, phi: f32) -> LightBounds {
        LightBounds {
            min: p,
            max: p,
            phi,
            w: Vec3::Z,
            cos_o: -1.0,
            cos_e: 0.0,
            two_sided: false,
        }
    }

    /// A one-sided square of side 0.2 at `c` facing `n`.
    fn panel(c: Vec3, n: Vec3, phi: f32) -> LightBounds {
        let (a, b) = n.any_orthonormal_pair();
        let corners = [a + b, a - b, -a + b, -a - b].map(|d| c + d * 0.1);
        LightBounds {
            min: corners.iter().fold(Vec3::INFINITY, |m, &q| m.min(q)),
            max: corners.iter().fold(Vec3::NEG_INFINITY, |m, &q| m.max(q)),
            phi,
            w: n,
            cos_o: 1.0,
            cos_e: 0.0,
            two_sided: false,
        }
    }

    fn random_lights(rng: &mut Sampler, n: usize) -> Vec<LightBounds> {
        (0..n)
            .map(|i| {
                let c = v3(rng) * 4.0 - 2.0;
                let phi = 0.01 + 10.0 * rng.next_f32();
                if i % 3 == 0 {
                    point_light(c, phi)
                } else {
                    let n = v3(rng) * 2.0 - 1.0;
                    panel(c, n.normalize_or(Vec3::Y), phi)
                }
            })
            .collect()
    }

    /// The probabilities `pmf` gives at a point add up to at most 1 over
    /// the lights (the rest is the chance that the walk reaches a node
    /// none of whose lights can light the point), and `sample` picks each
    /// light as often as its `pmf` says, reports that same probability, and
    /// fails as often as the rest says.
    #[test]
    fn picks_each_light_as_often_as_its_pmf_says() {
        let mut rng = Sampler::for_pixel(7, 0, 0);
        for n_lights in [2usize, 3, 17, 200] {
            let lights = random_lights(&mut rng, n_lights);
            let tree = LightTree::new(&lights);
            for _ in 0..20 {
                let p = v3(&mut rng) * 6.0 - 3.0;
                let n = (v3(&mut rng) * 2.0 - 1.0).normalize_or(Vec3::Y);
                let pmf: Vec<f32> = (0..n_lights).map(|i| tree.pmf(i, p, n)).collect();
                let total: f32 = pmf.iter().sum();
                assert!(total <= 1.0 + 1e-4, "{n_lights} lights: Σ pmf = {total}");
                let draws = 20_000;
                let mut counts = vec![0u32; n_lights];
                let mut failed = 0u32;
                for k in 0..draws {
                    let u = (k as f32 + 0.5) / draws as f32;
                    let Some((i, pr, ur)) = tree.sample(p, n, u) else {
                        failed += 1;
                        continue;
                    };
                    assert_eq!(pr, pmf[i], "sample's probability is pmf's");
                    assert!((0.0..1.0).contains(&ur));
                    counts[i] += 1;
                }
                let expected_failures = (1.0 - total) * draws as f32;
                assert!(
                    (failed as f32 - expected_failures).abs() <= 2.0 + 0.002 * draws as f32,
                    "{failed} failed draws, {expected_failures} expected"
                );
                for i in 0..n_lights {
                    let expected = pmf[i] * draws as f32;
                    // Stratified u: each light's count is within a couple of
                    // draws of its share (one per tree level it spans).
                    assert!(
                        (counts[i] as f32 - expected).abs() <= 2.0 + 0.002 * draws as f32,
                        "light {i}: {} draws, {expected} expected",
                        counts[i]
                    );
                }
            }
        }
    }

    /// A tree big enough for its halves to be built on threads holds every
    /// light once, where its place says, and samples as its pmf says.
    #[test]
    fn a_tree_built_on_threads_holds_every_light_where_its_place_says() {
        let mut rng = Sampler::for_pixel(5, 0, 0);
        let n_lights = 6 * PARALLEL_ITEMS;
        let lights = random_lights(&mut rng, n_lights);
        let tree = LightTree::new(&lights);
        let mut seen = vec![0u32; n_lights];
        for node in &tree.nodes {
            for &child in &node.child[..node.count as usize] {
                if child & LEAF != 0 {
                    seen[(child & !LEAF) as usize] += 1;
                }
            }
        }
        for (i, &(at, slot)) in tree.place.iter().enumerate() {
            assert_eq!(seen[i], 1, "light {i} is in the tree {} times", seen[i]);
            assert_eq!(
                tree.nodes[at as usize].child[slot as usize],
                LEAF | i as u32
            );
        }
        for _ in 0..200 {
            let p = v3(&mut rng) * 6.0 - 3.0;
            let n = (v3(&mut rng) * 2.0 - 1.0).normalize_or(Vec3::Y);
            if let Some((i, pr, _)) = tree.sample(p, n, rng.next_f32()) {
                assert_eq!(pr, tree.pmf(i, p, n));
            }
        }
    }

    /// A one-sided emitter is never chosen from behind, and a point in
    /// front of it always can choose it: no light that can light a point is
    /// left out (which would bias the estimate).
    #[test]
    fn never_chooses_a_light_from_behind_and_never_drops_one_in_front() {
        let mut rng = Sampler::for_pixel(3, 0, 0);
        let lights = random_lights(&mut rng, 64);
        let tree = LightTree::new(&lights);
        for _ in 0..2000 {
            let p = v3(&mut rng) * 6.0 - 3.0;
            for (i, l) in lights.iter().enumerate() {
                let q = l.centroid();
                let facing = l.cos_o < 0.0 || l.w.dot(p - q) > 1e-3;
                let pr = tree.pmf(i, p, Vec3::ZERO);
                if facing {
                    assert!(pr > 0.0, "light {i} faces {p} but has pmf 0");
                } else if l.w.dot(p - q) < -0.2 {
                    // Well behind the panel's plane, none of it faces p.
                    assert_eq!(pr, 0.0, "light {i} is behind {p}");
                }
            }
        }
    }

    /// Near lights are chosen more often than far ones of the same power.
    #[test]
    fn a_near_light_is_chosen_more_than_a_far_one() {
        let lights = [
            point_light(Vec3::new(0.0, 0.0, 0.0), 1.0),
            point_light(Vec3::new(10.0, 0.0, 0.0), 1.0),
        ];
        let tree = LightTree::new(&lights);
        let p = Vec3::new(1.0, 0.0, 0.0);
        assert!(tree.pmf(0, p, Vec3::ZERO) > 0.9);
        assert!(tree.pmf(1, p, Vec3::ZERO) > 0.0);
    }

    /// Many lights at one point (centroids that do not spread) and chains
    /// spread unevenly still build, with every light reachable.
    #[test]
    fn builds_over_coincident_and_uneven_lights() {
        let same: Vec<_> = (0..1000).map(|_| point_light(Vec3::ONE, 1.0)).collect();
        let chain: Vec<_> = (0..1000)
            .map(|i| point_light(Vec3::new(1.5f32.powi(i % 60), 0.0, 0.0), 1.0))
            .collect();
        for lights in [same, chain] {
            let tree = LightTree::new(&lights);
            let p = Vec3::new(0.3, 2.0, 0.1);
            let total: f32 = (0..lights.len()).map(|i| tree.pmf(i, p, Vec3::ZERO)).sum();
            assert!((total - 1.0).abs() < 1e-3, "Σ pmf = {total}");
        }
        // A power past f32's range is chosen (most often), one that is not
        // a number never.
        let mut lights: Vec<_> = (0..20)
            .map(|i| point_light(Vec3::new(i as f32, 0.0, 0.0), 1.0))
            .collect();
        lights[3].phi = f32::INFINITY;
        lights[7].phi = f32::NAN;
        let tree = LightTree::new(&lights);
        let p = Vec3::new(3.0, 1.0, 0.0);
        assert!(tree.pmf(3, p, Vec3::ZERO) > 0.9);
        assert_eq!(tree.pmf(7, p, Vec3::ZERO), 0.0);
    }

    /// The eight-lane importance gives the one-lane one's bits, lane for
    /// lane, for points near, inside and far from the bounds, and with and
    /// without a normal.
    #[test]
    fn lanes_give_the_scalar_importance_bit_for_bit() {
        let mut rng = Sampler::for_pixel(11, 0, 0);
        for round in 0..500 {
            let lights = random_lights(&mut rng, 1 + round % WIDTH);
            let mut lights = lights;
            if round % 4 == 1 {
                for l in &mut lights {
                    l.two_sided = true;
                }
            }
            let node = Node::new(&lights, [0; WIDTH], (0, 0));
            let scale = [0.1, 1.0, 10.0][round % 3];
            let p = (v3(&mut rng) * 2.0 - 1.0) * 3.0 * scale;
            let n = if round % 5 == 0 {
                Vec3::ZERO
            } else {
                (v3(&mut rng) * 2.0 - 1.0).normalize_or(Vec3::Y)
            };
            let lanes = node.importance(p, n).map(f32::to_bits);
            let one: [u32; WIDTH] = std::array::from_fn(|k| node.importance_of(k, p, n).to_bits());
            assert_eq!(lanes, one, "at {p}, normal {n}");
        }
    }

    /// The union of two cones holds both.
    #[test]
    fn a_cone_union_holds_both_cones() {
        let mut rng = Sampler::for_pixel(5, 0, 0);
        for _ in 0..1000 {
            let a = (v3(&mut rng) * 2.0 - 1.0).normalize();
            let b = (v3(&mut rng) * 2.0 - 1.0).normalize();
            let (ca, cb) = (rng.next_f32() * 2.0 - 1.0, rng.next_f32() * 2.0 - 1.0);
            let (w, c) = cone_union(a, ca, b, cb);
            if c <= -1.0 {
                // Every direction: it holds anything.
                continue;
            }
            let theta = c.clamp(-1.0, 1.0).acos() + 1e-3;
            for (v, cv) in [(a, ca), (b, cb)] {
                assert!(angle_between(w, v) + cv.clamp(-1.0, 1.0).acos() <= theta.min(PI) + 1e-3);
            }
        }
    }
}

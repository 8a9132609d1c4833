//! The node test of BVH traversal, eight children at once with AVX2 when the
//! CPU has it (picked at run time, so a portable build still gets it).
//!
//! obvhs's own test works four children at a time with SSE2 and builds the
//! hit mask child by child in scalar code; here the 8 quantized planes of an
//! axis load as one vector, and the hit mask is one variable shift and an OR
//! reduction. The arithmetic is obvhs's, operation for operation (multiply
//! then add, no fused multiply-add; the same min/max nesting, so NaNs fall
//! out the same way): the two tests return the same mask bit for bit, which
//! a test checks on every node of a real BVH.

use obvhs::cwbvh::node::CwBvhNode;
#[cfg(target_arch = "x86_64")]
use obvhs::ray::Ray;

/// The node-test implementation traversal uses.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Simd {
    /// obvhs's SSE2 test (every x86-64 CPU; other architectures: its scalar test)
    Baseline,
    /// eight children per instruction (x86-64 with AVX2, and the BMI1/2,
    /// LZCNT and POPCNT that come with it)
    Avx2,
}

impl Simd {
    /// The widest test this CPU runs, unless `SNELL_SIMD=baseline` asks for
    /// the portable one (for comparisons; both give the same images).
    pub fn detect() -> Simd {
        if std::env::var("SNELL_SIMD").is_ok_and(|v| v.eq_ignore_ascii_case("baseline")) {
            return Simd::Baseline;
        }
        Simd::best()
    }

    /// The widest test this CPU runs.
    pub fn best() -> Simd {
        #[cfg(target_arch = "x86_64")]
        // Every AVX2 CPU also has these; the traversal loop uses them for
        // its child index (popcount) and next child (leading zeros).
        if std::arch::is_x86_feature_detected!("avx2")
            && std::arch::is_x86_feature_detected!("bmi1")
            && std::arch::is_x86_feature_detected!("bmi2")
            && std::arch::is_x86_feature_detected!("lzcnt")
            && std::arch::is_x86_feature_detected!("popcnt")
        {
            return Simd::Avx2;
        }
        Simd::Baseline
    }

    /// Lower-case name, for logs and `snell bench`.
    pub fn name(self) -> &'static str {
        match self {
            Simd::Baseline => "baseline",
            Simd::Avx2 => "avx2",
        }
    }
}

/// obvhs's near-plane cull (`cwbvh::node::EPSILON`, not public).
#[cfg(target_arch = "x86_64")]
const EPSILON: f32 = 0.0001;

/// obvhs's `ray_get_octant_inv4`: the direction's octant, inverted, in
/// each byte (it fixes the order a traversal takes a node's children in).
#[inline]
pub fn octant_inv4(d: glam::Vec3A) -> u32 {
    (if d.x < 0.0 { 0 } else { 0x0404_0404 })
        | (if d.y < 0.0 { 0 } else { 0x0202_0202 })
        | (if d.z < 0.0 { 0 } else { 0x0101_0101 })
}

/// A node's eight child boxes as floats, near and far planes per axis for
/// rays whose direction signs are those of the `d` they were made for.
#[cfg(target_arch = "x86_64")]
#[derive(Clone, Copy)]
pub struct ChildPlanes {
    near: [std::arch::x86_64::__m256; 3],
    far: [std::arch::x86_64::__m256; 3],
    extent: glam::Vec3A,
    p: glam::Vec3A,
}

/// Where a ray's near and far child planes lie in a [`CwBvhNode`], per
/// axis: byte offsets, chosen once per ray by its direction's signs. The
/// node test then loads each row of eight planes straight from them,
/// instead of testing the signs and choosing between two rows at every
/// node (which also kept the direction in registers the leaves' tests
/// wanted).
#[derive(Clone, Copy, Debug)]
// Only the AVX2 node test reads the rows this way.
#[cfg_attr(not(target_arch = "x86_64"), allow(dead_code))]
pub struct PlaneOffsets {
    near: [usize; 3],
    far: [usize; 3],
}

impl PlaneOffsets {
    /// The rows a ray along `d` meets first (near) and last (far) per axis.
    #[inline]
    pub fn new(d: glam::Vec3A) -> PlaneOffsets {
        use std::mem::offset_of;
        let axis = |lo: usize, hi: usize, neg: bool| if neg { (hi, lo) } else { (lo, hi) };
        let x = axis(
            offset_of!(CwBvhNode, child_min_x),
            offset_of!(CwBvhNode, child_max_x),
            d.x < 0.0,
        );
        let y = axis(
            offset_of!(CwBvhNode, child_min_y),
            offset_of!(CwBvhNode, child_max_y),
            d.y < 0.0,
        );
        let z = axis(
            offset_of!(CwBvhNode, child_min_z),
            offset_of!(CwBvhNode, child_max_z),
            d.z < 0.0,
        );
        PlaneOffsets {
            near: [x.0, y.0, z.0],
            far: [x.1, y.1, z.1],
        }
    }
}

#[cfg(target_arch = "x86_64")]
impl ChildPlanes {
    /// The planes of `node`'s children, near and far as seen along `d`.
    ///
    /// # Safety
    /// The CPU must support AVX2.
    #[target_feature(enable = "avx2")]
    #[inline]
    pub unsafe fn new(node: &CwBvhNode, d: glam::Vec3A) -> ChildPlanes {
        // SAFETY: the caller's contract.
        unsafe { ChildPlanes::at(node, &PlaneOffsets::new(d)) }
    }

    /// The planes of `node`'s children at the rows `rows` names.
    ///
    /// # Safety
    /// The CPU must support AVX2.
    #[target_feature(enable = "avx2")]
    #[inline]
    pub unsafe fn at(node: &CwBvhNode, rows: &PlaneOffsets) -> ChildPlanes {
        use std::arch::x86_64::*;
        let base = node as *const CwBvhNode as *const u8;
        let q = |offset: usize| {
            // SAFETY: `offset` is that of one of the node's 8-byte rows
            // (`PlaneOffsets` holds nothing else).
            let b = unsafe { _mm_loadl_epi64(base.add(offset) as *const __m128i) };
            _mm256_cvtepi32_ps(_mm256_cvtepu8_epi32(b))
        };
        ChildPlanes {
            near: [q(rows.near[0]), q(rows.near[1]), q(rows.near[2])],
            far: [q(rows.far[0]), q(rows.far[1]), q(rows.far[2])],
            extent: node.compute_extent(),
            p: glam::Vec3A::from(node.p),
        }
    }

    /// Which children `ray` enters below `tmax` (a lane mask per child) and
    /// each child's entry distance: obvhs's slab test, operation for
    /// operation (multiply then add, its min/max nesting, its near cull).
    ///
    /// # Safety
    /// The CPU must support AVX2.
    #[target_feature(enable = "avx2")]
    #[inline]
    pub unsafe fn enter(
        &self,
        ray: &Ray,
        tmax: f32,
    ) -> (std::arch::x86_64::__m256, std::arch::x86_64::__m256) {
        use std::arch::x86_64::*;
        let dir_inv = self.extent * ray.inv_direction;
        let orig = (self.p - ray.origin) * ray.inv_direction;
        let slab = |a: usize, s: f32, o: f32| {
            let (s, o) = (_mm256_set1_ps(s), _mm256_set1_ps(o));
            (
                _mm256_add_ps(_mm256_mul_ps(self.near[a], s), o),
                _mm256_add_ps(_mm256_mul_ps(self.far[a], s), o),
            )
        };
        let (tmin_x, tmax_x) = slab(0, dir_inv.x, orig.x);
        let (tmin_y, tmax_y) = slab(1, dir_inv.y, orig.y);
        let (tmin_z, tmax_z) = slab(2, dir_inv.z, orig.z);
        let tmin = _mm256_max_ps(tmin_x, _mm256_max_ps(tmin_y, tmin_z));
        let tfar = _mm256_min_ps(tmax_x, _mm256_min_ps(tmax_y, tmax_z));
        let tmin = _mm256_max_ps(tmin, _mm256_set1_ps(EPSILON));
        let tfar = _mm256_min_ps(tfar, _mm256_set1_ps(tmax));
        (_mm256_cmp_ps::<_CMP_LE_OQ>(tmin, tfar), tmin)
    }
}

/// The hit mask of `node`'s children for `ray`, as `CwBvhNode::intersect_ray`
/// returns it (child bits shifted into traversal-order slots), and each
/// child slot's entry distance along the ray (meaningful where the mask
/// enters the child): once a closer hit is found, a child that starts
/// beyond it holds nothing nearer.
///
/// # Safety
/// The CPU must support AVX2.
#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2")]
#[inline]
pub unsafe fn node_hits_near_avx2(
    node: &CwBvhNode,
    ray: &Ray,
    rows: &PlaneOffsets,
    oct_inv4: u32,
) -> (u32, [f32; 8]) {
    use std::arch::x86_64::*;
    // SAFETY: AVX2 is present (this function's contract).
    let (hit, tmin) = unsafe { ChildPlanes::at(node, rows).enter(ray, ray.tmax) };
    let hit = _mm256_castps_si256(hit);
    // Each hit child contributes child_bits << bit_index, decoded from its
    // meta byte as obvhs's `get_child_and_index_bits` does, a lane per child:
    // inner children (meta 24..31) take slot (meta ^ octant) & 31 and one
    // bit; leaves their primitive offset and the unary count in bits 5..7.
    // SAFETY: an 8-byte load from an 8-byte array.
    let meta = _mm256_cvtepu8_epi32(unsafe {
        _mm_loadl_epi64(node.child_meta.as_ptr() as *const __m128i)
    });
    let k = |c: i32| _mm256_set1_epi32(c);
    let inner = _mm256_cmpeq_epi32(
        _mm256_and_si256(
            _mm256_and_si256(meta, _mm256_slli_epi32::<1>(meta)),
            k(0x10),
        ),
        k(0x10),
    );
    let octant = k((oct_inv4 & 0xff) as i32);
    let bit_index = _mm256_and_si256(
        _mm256_xor_si256(meta, _mm256_and_si256(octant, inner)),
        k(0x1f),
    );
    let child_bits = _mm256_and_si256(_mm256_srli_epi32::<5>(meta), k(7));
    let bits = _mm256_and_si256(_mm256_sllv_epi32(child_bits, bit_index), hit);
    let x = _mm_or_si128(
        _mm256_castsi256_si128(bits),
        _mm256_extracti128_si256::<1>(bits),
    );
    let x = _mm_or_si128(x, _mm_shuffle_epi32::<0b01_00_11_10>(x));
    let x = _mm_or_si128(x, _mm_shuffle_epi32::<0b10_11_00_01>(x));
    let mut near = [0.0f32; 8];
    // SAFETY: an 8-float store into an 8-float array.
    unsafe { _mm256_storeu_ps(near.as_mut_ptr(), tmin) };
    (_mm_cvtsi128_si32(x) as u32, near)
}

#[cfg(all(test, target_arch = "x86_64"))]
mod tests {
    use super::*;
    use crate::accel::{Accel, Quality};
    use crate::geometry::{Prim, sphere};
    use glam::Vec3;

    /// On every node of a real BVH (triangles of all sizes, spheres, boxes),
    /// for rays from inside and outside, along axes and with finite and
    /// infinite ends, the AVX2 test returns obvhs's mask bit for bit.
    #[test]
    fn wide_node_test_matches_obvhs_on_every_node() {
        if Simd::best() != Simd::Avx2 {
            eprintln!("this CPU has no AVX2: only the baseline node test runs here");
            return;
        }
        let mut rng = snell_plugin::Sampler::for_pixel(11, 0, 0);
        let mut r = || rng.next_f32();
        let mut prims = Vec::new();
        for i in 0..3000 {
            let c = Vec3::new(r(), r(), r()) * 4.0 - 2.0;
            let s = if i % 10 == 0 { 0.5 } else { 0.02 };
            let e = |r: &mut dyn FnMut() -> f32| Vec3::new(r() - 0.5, r() - 0.5, r() - 0.5) * s;
            prims.push(Prim::Triangle([
                c + e(&mut r),
                c + e(&mut r),
                c + e(&mut r),
            ]));
        }
        prims.push(Prim::Sphere {
            center: Vec3::ZERO,
            radius: 0.3,
        });
        prims.push(Prim::Cuboid {
            min: Vec3::splat(-3.0),
            max: Vec3::new(3.0, -2.5, 3.0),
        });
        let accel = Accel::build(prims, vec![], Quality::High);
        let (mut tested, mut hit, mut leaf) = (0u64, 0u64, 0u64);
        for node in &accel.bvh.nodes {
            // Rays aimed into one of this node's children, so most tests are
            // near hits, and the size of the node sets the distances.
            let size = Vec3::from(node.compute_extent()) * 255.0;
            let children: Vec<usize> = (0..8).filter(|&c| !node.is_child_empty(c)).collect();
            for k in 0..16 {
                let b = node.child_aabb(children[k % children.len()]);
                let target =
                    Vec3::from(b.min) + Vec3::from(b.max - b.min) * Vec3::new(r(), r(), r());
                let mut d = sphere::uniform_direction(r(), r());
                match k % 8 {
                    0 => d = Vec3::new(0.0, d.y, d.z).normalize(),
                    1 => d = Vec3::new(0.0, 0.0, if d.z < 0.0 { -1.0 } else { 1.0 }),
                    _ => {}
                }
                // From outside the box, or from inside it.
                let o =
                    target - d * (size.max_element() * if k % 2 == 0 { 2.0 } else { 0.2 * r() });
                let tmax = if k % 3 == 0 {
                    size.max_element() * r()
                } else {
                    f32::INFINITY
                };
                let ray = obvhs::ray::Ray::new(o.into(), (d + Vec3::ZERO).into(), 0.0, tmax);
                let oct_inv4 = accel.bvh.new_traversal(ray.direction).oct_inv4;
                let want = node.intersect_ray(&ray, oct_inv4);
                let rows = PlaneOffsets::new(ray.direction);
                // SAFETY: the CPU has AVX2 (checked above).
                let got = unsafe { node_hits_near_avx2(node, &ray, &rows, oct_inv4).0 };
                assert_eq!(got, want, "ray {o} {d} tmax {tmax}, node {node:?}");
                tested += 1;
                hit += (want >> 24 != 0) as u64;
                leaf += (want & 0xff_ffff != 0) as u64;
            }
        }
        // The comparison covers inner and leaf children, hit and missed.
        assert!(
            hit > tested / 20 && leaf > tested / 2 && (hit < tested || leaf < tested),
            "{tested} tests, {hit} with inner hits, {leaf} with leaf hits"
        );
    }
}

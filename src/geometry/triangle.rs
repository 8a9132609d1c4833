//! Watertight ray–triangle intersection (Woop, Benthin and Wald, JCGT 2013):
//! no ray slips through the shared edge of two triangles.

use super::{PrimHit, SurfacePoint};
use glam::{DVec3, Vec3, Vec3A};

/// Per-ray values shared by every triangle test along one traversal.
#[derive(Clone, Copy, Debug)]
pub struct RayPre {
    /// origin
    pub o: Vec3,
    /// unit direction
    pub d: Vec3,
    /// 1 / d, for slab tests
    pub inv_d: Vec3,
    /// the axis `d` is largest along (the paper's kz)
    kz: u8,
    s: Vec3,
}

impl RayPre {
    /// Precomputes the shear that maps the ray onto +Z.
    #[inline]
    pub fn new(o: Vec3, d: Vec3) -> RayPre {
        let a = d.abs();
        let kz = if a.x > a.y {
            if a.x > a.z { 0 } else { 2 }
        } else if a.y > a.z {
            1
        } else {
            2
        };
        // The paper swaps kx and ky when d[kz] < 0 to keep the winding;
        // this test accepts both windings, and the swap would only flip
        // the signs of U, V, W and det together (same t, same
        // barycentrics), so the axes are fixed by kz alone.
        let kx = (kz + 1) % 3;
        let ky = (kx + 1) % 3;
        // The shear is the paper's, divisions and all: reusing 1/d[kz]
        // (d[kx]·(1/d[kz])) let a ray aimed at a shared vertex slip
        // between two triangles in `shared_edge_is_watertight`. Each set
        // of three is one vector division (the same quotients, lane by
        // lane): six scalar divisions per ray queued on the divider at the
        // start of every trace.
        let s = Vec3A::new(d[kx], d[ky], 1.0) / Vec3A::splat(d[kz]);
        RayPre {
            o,
            d,
            inv_d: Vec3::from(Vec3A::from(d).recip()),
            kz: kz as u8,
            s: Vec3::from(s),
        }
    }
}

/// Closest hit with `t` in `(0, tmax)`; `uv` are the barycentrics of `v[1]`, `v[2]`.
#[inline]
pub fn intersect(v: &[Vec3; 3], r: &RayPre, tmax: f32) -> Option<PrimHit> {
    // One copy of the test per axis: constant component indices keep the
    // vertices in registers (a runtime index sent each through the stack).
    // The branch goes the same way for every triangle along one ray.
    match r.kz {
        0 => intersect_axes::<1, 2, 0>(v, r, tmax),
        1 => intersect_axes::<2, 0, 1>(v, r, tmax),
        _ => intersect_axes::<0, 1, 2>(v, r, tmax),
    }
}

/// [`intersect`] with the ray's axes as constants.
#[inline(always)]
fn intersect_axes<const KX: usize, const KY: usize, const KZ: usize>(
    v: &[Vec3; 3],
    r: &RayPre,
    tmax: f32,
) -> Option<PrimHit> {
    let (kx, ky, kz) = (KX, KY, KZ);
    let a = v[0] - r.o;
    let b = v[1] - r.o;
    let c = v[2] - r.o;
    let ax = a[kx] - r.s.x * a[kz];
    let ay = a[ky] - r.s.y * a[kz];
    let bx = b[kx] - r.s.x * b[kz];
    let by = b[ky] - r.s.y * b[kz];
    let cx = c[kx] - r.s.x * c[kz];
    let cy = c[ky] - r.s.y * c[kz];
    let mut u = cx * by - cy * bx;
    let mut vv = ax * cy - ay * cx;
    let mut w = bx * ay - by * ax;
    if u == 0.0 || vv == 0.0 || w == 0.0 {
        // On an edge in single precision: decide it in double, as the paper does.
        let (ax, ay, bx, by, cx, cy) = (
            ax as f64, ay as f64, bx as f64, by as f64, cx as f64, cy as f64,
        );
        u = (cx * by - cy * bx) as f32;
        vv = (ax * cy - ay * cx) as f32;
        w = (bx * ay - by * ax) as f32;
    }
    if (u < 0.0 || vv < 0.0 || w < 0.0) && (u > 0.0 || vv > 0.0 || w > 0.0) {
        return None;
    }
    let det = u + vv + w;
    if det == 0.0 {
        return None;
    }
    let az = r.s.z * a[kz];
    let bz = r.s.z * b[kz];
    let cz = r.s.z * c[kz];
    let t_scaled = u * az + vv * bz + w * cz;
    let inv = 1.0 / det;
    let t = t_scaled * inv;
    if !(t > 0.0 && t < tmax) {
        return None;
    }
    Some(PrimHit {
        t,
        uv: (vv * inv, w * inv),
    })
}

/// Eight rays in the lanes of AVX registers, for [`intersect_rays8`]: the
/// per-ray values of [`RayPre`], for rays whose directions are largest
/// along one axis (the shear then permutes all lanes' axes alike).
#[cfg(target_arch = "x86_64")]
#[derive(Clone, Copy)]
pub struct Rays8 {
    o: [std::arch::x86_64::__m256; 3],
    s: [std::arch::x86_64::__m256; 3],
    kz: u8,
}

#[cfg(target_arch = "x86_64")]
impl Rays8 {
    /// The rays in lanes, or `None` if their largest axes differ.
    ///
    /// # Safety
    /// The CPU must support AVX.
    #[target_feature(enable = "avx")]
    #[inline]
    pub unsafe fn new(r: &[RayPre; 8]) -> Option<Rays8> {
        use std::arch::x86_64::_mm256_setr_ps;
        if r.iter().any(|x| x.kz != r[0].kz) {
            return None;
        }
        let lanes = |f: &dyn Fn(&RayPre) -> f32| {
            _mm256_setr_ps(
                f(&r[0]),
                f(&r[1]),
                f(&r[2]),
                f(&r[3]),
                f(&r[4]),
                f(&r[5]),
                f(&r[6]),
                f(&r[7]),
            )
        };
        Some(Rays8 {
            o: [lanes(&|x| x.o.x), lanes(&|x| x.o.y), lanes(&|x| x.o.z)],
            s: [lanes(&|x| x.s.x), lanes(&|x| x.s.y), lanes(&|x| x.s.z)],
            kz: r[0].kz,
        })
    }
}

/// One triangle against eight rays: what [`intersect`] answers for each.
#[derive(Clone, Copy, Debug)]
pub struct RayHits8 {
    /// lanes that hit with `t` in `(0, tmax)`
    pub hit: u32,
    /// lanes on an edge in single precision: their answer is [`intersect`]'s
    /// double-precision decision, left to the caller
    pub edge: u32,
    /// distances of the hit lanes
    pub t: [f32; 8],
    /// barycentrics of vertex 1 of the hit lanes
    pub b1: [f32; 8],
    /// barycentrics of vertex 2 of the hit lanes
    pub b2: [f32; 8],
}

/// [`intersect`] of `v` with each ray of `r` (lane `i` below `tmax[i]`).
/// The arithmetic is the scalar test's, operation for operation (no fused
/// multiply-add, the same order of sums), so a lane's `t` and barycentrics
/// are the scalar ones bit for bit; lanes the scalar test would send to
/// double precision come back in `edge` instead.
///
/// # Safety
/// The CPU must support AVX.
#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx")]
#[inline]
pub unsafe fn intersect_rays8(
    v: &[Vec3; 3],
    r: &Rays8,
    tmax: std::arch::x86_64::__m256,
) -> RayHits8 {
    // Constant component indices, as in the scalar test.
    match r.kz {
        0 => intersect_rays8_axes::<1, 2, 0>(v, r, tmax),
        1 => intersect_rays8_axes::<2, 0, 1>(v, r, tmax),
        _ => intersect_rays8_axes::<0, 1, 2>(v, r, tmax),
    }
}

/// [`intersect_rays8`] with the rays' axes as constants.
#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx")]
#[inline]
fn intersect_rays8_axes<const KX: usize, const KY: usize, const KZ: usize>(
    v: &[Vec3; 3],
    r: &Rays8,
    tmax: std::arch::x86_64::__m256,
) -> RayHits8 {
    use std::arch::x86_64::*;
    let (sub, mul) = (
        |a: __m256, b: __m256| _mm256_sub_ps(a, b),
        |a: __m256, b: __m256| _mm256_mul_ps(a, b),
    );
    // Vertex k relative to each origin, sheared (z before its scale).
    let shear = |k: usize| {
        let rel = |c: usize| sub(_mm256_set1_ps(v[k][c]), r.o[c]);
        let (x, y, z) = (rel(KX), rel(KY), rel(KZ));
        (sub(x, mul(r.s[0], z)), sub(y, mul(r.s[1], z)), z)
    };
    let ((ax, ay, az), (bx, by, bz), (cx, cy, cz)) = (shear(0), shear(1), shear(2));
    let edge_fn = |p, q, r, s| sub(mul(p, q), mul(r, s));
    let u = edge_fn(cx, by, cy, bx);
    let vv = edge_fn(ax, cy, ay, cx);
    let w = edge_fn(bx, ay, by, ax);
    let zero = _mm256_setzero_ps();
    let any3 = |a, b, c| _mm256_or_ps(_mm256_or_ps(a, b), c);
    let eq = |a| _mm256_cmp_ps::<_CMP_EQ_OQ>(a, zero);
    let lt = |a, b| _mm256_cmp_ps::<_CMP_LT_OQ>(a, b);
    let gt = |a, b| _mm256_cmp_ps::<_CMP_GT_OQ>(a, b);
    let edge = any3(eq(u), eq(vv), eq(w));
    let neg = any3(lt(u, zero), lt(vv, zero), lt(w, zero));
    let pos = any3(gt(u, zero), gt(vv, zero), gt(w, zero));
    let det = _mm256_add_ps(_mm256_add_ps(u, vv), w);
    let sz = r.s[2];
    let t_scaled = _mm256_add_ps(
        _mm256_add_ps(mul(u, mul(sz, az)), mul(vv, mul(sz, bz))),
        mul(w, mul(sz, cz)),
    );
    let inv = _mm256_div_ps(_mm256_set1_ps(1.0), det);
    let t = mul(t_scaled, inv);
    // Not straddling an edge, not degenerate, and in range; NaNs fail
    // every ordered comparison, as they fail the scalar test's.
    let inside = _mm256_andnot_ps(
        _mm256_and_ps(neg, pos),
        _mm256_cmp_ps::<_CMP_NEQ_UQ>(det, zero),
    );
    let in_range = _mm256_and_ps(gt(t, zero), lt(t, tmax));
    let hit = _mm256_andnot_ps(edge, _mm256_and_ps(inside, in_range));
    let mut out = RayHits8 {
        hit: _mm256_movemask_ps(hit) as u32,
        edge: _mm256_movemask_ps(edge) as u32,
        t: [0.0; 8],
        b1: [0.0; 8],
        b2: [0.0; 8],
    };
    // SAFETY: unaligned stores into three 8-float arrays.
    unsafe {
        _mm256_storeu_ps(out.t.as_mut_ptr(), t);
        _mm256_storeu_ps(out.b1.as_mut_ptr(), mul(vv, inv));
        _mm256_storeu_ps(out.b2.as_mut_ptr(), mul(w, inv));
    }
    out
}

/// The hit point from barycentrics: more accurate than `o + t d`.
#[inline]
pub fn point(v: &[Vec3; 3], uv: (f32, f32)) -> Vec3 {
    let (b1, b2) = (uv.0 as f64, uv.1 as f64);
    let p = DVec3::from(v[0]) * (1.0 - b1 - b2) + DVec3::from(v[1]) * b1 + DVec3::from(v[2]) * b2;
    p.as_vec3()
}

/// A uniform point on the triangle (the square-root parameterisation).
pub fn sample(v: &[Vec3; 3], u1: f32, u2: f32) -> SurfacePoint {
    let su = u1.sqrt();
    let (b1, b2) = (su * (1.0 - u2), su * u2);
    SurfacePoint {
        p: point(v, (b1, b2)),
        n: (v[1] - v[0]).cross(v[2] - v[0]).normalize(),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn hits_inside_misses_outside() {
        let v = [
            Vec3::new(0.0, 0.0, 0.0),
            Vec3::new(1.0, 0.0, 0.0),
            Vec3::new(0.0, 1.0, 0.0),
        ];
        let r = RayPre::new(Vec3::new(0.25, 0.25, 1.0), Vec3::new(0.0, 0.0, -1.0));
        let h = intersect(&v, &r, f32::INFINITY).unwrap();
        assert!((h.t - 1.0).abs() < 1e-6);
        assert!((point(&v, h.uv) - Vec3::new(0.25, 0.25, 0.0)).length() < 1e-6);
        let r = RayPre::new(Vec3::new(0.75, 0.75, 1.0), Vec3::new(0.0, 0.0, -1.0));
        assert!(intersect(&v, &r, f32::INFINITY).is_none());
        // behind the origin and beyond tmax are misses
        let r = RayPre::new(Vec3::new(0.25, 0.25, -1.0), Vec3::new(0.0, 0.0, -1.0));
        assert!(intersect(&v, &r, f32::INFINITY).is_none());
        let r = RayPre::new(Vec3::new(0.25, 0.25, 1.0), Vec3::new(0.0, 0.0, -1.0));
        assert!(intersect(&v, &r, 0.5).is_none());
    }

    #[test]
    fn shared_edge_is_watertight() {
        // Two triangles sharing the diagonal of a square; rays aimed exactly
        // at the diagonal must hit at least one of them.
        let a = [
            Vec3::new(0.0, 0.0, 0.0),
            Vec3::new(1.0, 0.0, 0.0),
            Vec3::new(1.0, 1.0, 0.0),
        ];
        let b = [
            Vec3::new(0.0, 0.0, 0.0),
            Vec3::new(1.0, 1.0, 0.0),
            Vec3::new(0.0, 1.0, 0.0),
        ];
        let o = Vec3::new(0.1, 0.3, 2.0);
        let mut misses = 0;
        for i in 0..=1000 {
            let s = i as f32 / 1000.0;
            let target = Vec3::new(s, s, 0.0);
            let r = RayPre::new(o, (target - o).normalize());
            if intersect(&a, &r, f32::INFINITY).is_none()
                && intersect(&b, &r, f32::INFINITY).is_none()
            {
                misses += 1;
            }
        }
        assert_eq!(misses, 0);
    }
}

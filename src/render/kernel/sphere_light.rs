//! Light samples of eight lanes at once, for the scenes lit by one sphere:
//! `Lights::sample`'s cone sample and `light_sample`'s shadow-ray length,
//! operation for operation in SIMD lanes (IEEE products, quotients and
//! square roots give a lane the bits a scalar register gets; the sines
//! and cosines come from `snell_plugin::sampling::sin_cos`, as in
//! `Lights::sample`), so each lane gets exactly what `light_sample`
//! returns. A lane whose point is inside the sphere (no
//! cone) is left to `light_sample`.

// Negated comparisons (`!(x > 0.0)`) are deliberate: they also reject NaN.
#![allow(clippy::neg_cmp_op_on_partial_ord)]

use super::LANES;
use super::simd::V8;
use glam::Vec3;
use snell_plugin::abi::{LightSampleC, U3};
use snell_plugin::{Rgb, V3};
use std::f32::consts::PI;
use wide::{CmpGe, CmpGt, CmpLt, CmpNe, f32x8};

/// The one light of a scene lit by a single sphere (and nothing else).
#[derive(Clone, Copy, Debug)]
pub struct SphereLight {
    /// centre
    pub center: Vec3,
    /// radius
    pub radius: f32,
    /// emitted radiance
    pub le: Vec3,
}

/// Lane inputs: the hit's point, geometric normal, offset, and the three
/// numbers of its light sample.
#[derive(Clone, Copy, Debug, Default)]
pub struct Query {
    /// the shading point
    pub p: V3,
    /// its outward geometric normal
    pub ng: V3,
    /// its spawn offset
    pub offset: f32,
    /// the sample's numbers
    pub u: U3,
}

/// `light_sample` for each lane of `q` that `want` has a bit for:
/// `Some(result)` where the lane's cone sample decided, `None` in `todo`'s
/// bit where `light_sample` must do it (the point is inside the sphere).
pub fn sample(
    light: &SphereLight,
    extent: f32,
    q: &[Query; LANES],
    want: u32,
    out: &mut [Option<LightSampleC>; LANES],
) -> u32 {
    let lane =
        |f: &dyn Fn(&Query) -> f32| f32x8::from(std::array::from_fn::<f32, LANES, _>(|k| f(&q[k])));
    let p = V8 {
        x: lane(&|q| q.p.x),
        y: lane(&|q| q.p.y),
        z: lane(&|q| q.p.z),
    };
    let (u0, u1) = (lane(&|q| q.u.u1), lane(&|q| q.u.u2));
    let one = f32x8::splat(1.0);
    let zero = f32x8::splat(0.0);
    let radius = f32x8::splat(light.radius);
    let r2 = radius * radius;

    // Lights::sample, the sphere seen from outside.
    let to_c = V8::splat(light.center.x, light.center.y, light.center.z).sub(p);
    let dist2 = to_c.dot(to_c);
    let outside = dist2.cmp_gt(r2 * f32x8::splat(1.0001));
    let dc = dist2.sqrt();
    let w = to_c.div(dc);
    // sphere::sample_cone
    let sin2 = (r2 / dist2).min(one);
    let one_minus_cos_max = sin2 / (one + (one - sin2).sqrt());
    let h = u0 * one_minus_cos_max;
    // `f32::max(x, 0)` is 0 for a NaN x: `wide`'s max keeps its receiver then.
    let sin_t = zero.max(h * (f32x8::splat(2.0) - h)).sqrt();
    let cos_t = one - h;
    let phi = f32x8::splat(2.0 * PI) * u1 - f32x8::splat(PI);
    // glam's `any_orthonormal_pair` (Duff et al.)
    let sign = one.copysign(w.z);
    let a_ = f32x8::splat(-1.0) / (sign + w.z);
    let b_ = w.x * w.y * a_;
    let a = V8 {
        x: one + sign * w.x * w.x * a_,
        y: sign * b_,
        z: -sign * w.x,
    };
    let b = V8 {
        x: b_,
        y: sign + w.y * w.y * a_,
        z: -w.y,
    };
    let (sin, cos) = snell_plugin::sampling::sin_cos(phi);
    let v = a
        .scale(sin_t * cos)
        .add(b.scale(sin_t * sin))
        .add(w.scale(cos_t));
    // glam's normalize: times the reciprocal of the length.
    let dir = v.scale(one / v.dot(v).sqrt());
    let ds = dc * cos_t - zero.max(r2 - dist2 * sin_t * sin_t).sqrt();
    let at = p.add(dir.scale(ds));
    // sphere::cone_pdf, with the same sin² and 1 − cos as the sample.
    let pdf = one * (one / (f32x8::splat(2.0 * PI) * one_minus_cos_max));

    // light_sample's checks, then shadow_tmax for a front point: the
    // light's own surface met from the spawned origin.
    let valid = ds.cmp_gt(zero) & pdf.cmp_gt(zero) & pdf.cmp_ne(f32x8::splat(f32::INFINITY));
    let ng = V8 {
        x: lane(&|q| q.ng.x),
        y: lane(&|q| q.ng.y),
        z: lane(&|q| q.ng.z),
    };
    let offset = lane(&|q| q.offset);
    let side = dir.dot(ng).cmp_ge(zero).blend(one, f32x8::splat(-1.0));
    let o = p.add(ng.scale(offset * side));
    // sphere::intersect(center, radius, o, dir, ∞)
    let f = o.sub(V8::splat(light.center.x, light.center.y, light.center.z));
    let bb = f.dot(dir);
    let l = f.sub(dir.scale(bb));
    let disc = r2 - l.dot(l);
    let c = f.dot(f) - r2;
    let q_ = -bb - disc.sqrt().copysign(bb);
    let nonzero = q_.cmp_ne(zero);
    let t0 = nonzero.blend(c / q_, zero);
    let t1 = nonzero.blend(q_, zero);
    let swap = t0.cmp_lt(t1);
    let (t0, t1) = (swap.blend(t0, t1), swap.blend(t1, t0));
    let inf = f32x8::splat(f32::INFINITY);
    let hit0 = t0.cmp_gt(zero) & t0.cmp_lt(inf);
    let hit1 = t1.cmp_gt(zero) & t1.cmp_lt(inf);
    let missed = disc.cmp_lt(zero) | !(hit0 | hit1);
    let t = hit0.blend(t0, t1);
    // No hit: stop short of the point by twice its offset.
    let light_offset = f32x8::splat(1e-5) * at.x.abs().max(at.y.abs().max(at.z.abs()))
        + f32x8::splat(1e-6 * extent);
    let short = zero.max(ds - f32x8::splat(2.0) * light_offset);
    let tmax = missed.blend(short, t);

    let (outside, valid) = (outside.move_mask() as u32, valid.move_mask() as u32);
    let (dir, pdf, tmax) = (
        [dir.x.to_array(), dir.y.to_array(), dir.z.to_array()],
        pdf.to_array(),
        tmax.to_array(),
    );
    let le = Rgb::new(light.le.x, light.le.y, light.le.z);
    let mut todo = 0;
    for k in 0..LANES {
        if want & (1 << k) == 0 {
            continue;
        }
        if outside & (1 << k) == 0 {
            todo |= 1 << k;
            continue;
        }
        out[k] = (valid & (1 << k) != 0).then(|| LightSampleC {
            wi: V3::new(dir[0][k], dir[1][k], dir[2][k]),
            le,
            pdf: pdf[k],
            tmax: tmax[k],
        });
    }
    todo
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::render::host::light_sample;
    use crate::render::world::World;
    use snell_plugin::Sampler;
    use snell_plugin::abi::{BsdfRef, HitC};

    /// Every lane's sample equals `light_sample`'s to the bit, from points
    /// near, far, grazing and inside the sphere, with any normal.
    #[test]
    fn lanes_give_light_sample_bit_for_bit() {
        let mut scene = crate::scene::Scene::default();
        let text = "light 30 20 10\nsphere 1 2 1.5 0.25\n";
        crate::scene::scn::parse(text, std::path::Path::new("t.scn"), &mut scene).unwrap();
        let world = World::build(&scene, &|_| None, crate::accel::Quality::Fast).unwrap();
        let (center, radius, le) = world.lights.lone_sphere(&world.accel).unwrap();
        let light = SphereLight { center, radius, le };
        let mut rng = Sampler::for_pixel(7, 0, 0);
        let mut u = || rng.next_f32();
        let (mut vector, mut inside) = (0, 0);
        for _ in 0..4000 {
            let mut q = [Query::default(); LANES];
            for lane in q.iter_mut() {
                // Points from inside the sphere out to 40 radii away.
                let r = radius * (0.5 + 40.0 * u() * u());
                let d = V3::new(u() - 0.5, u() - 0.5, u() - 0.5).normalize();
                let n = V3::new(u() - 0.5, u() - 0.5, u() - 0.5).normalize();
                *lane = Query {
                    p: V3::new(center.x, center.y, center.z) + d * r,
                    ng: n,
                    offset: 1e-4 * u(),
                    u: U3 {
                        u1: u(),
                        u2: u(),
                        u3: u(),
                    },
                };
            }
            let want = (u() * 256.0) as u32 | 1;
            let mut out = [None; LANES];
            let todo = sample(&light, world.extent, &q, want, &mut out);
            for (k, q) in q.iter().enumerate() {
                if want & (1 << k) == 0 {
                    assert!(out[k].is_none());
                    continue;
                }
                if todo & (1 << k) != 0 {
                    inside += 1;
                    continue;
                }
                vector += 1;
                let hit = HitC {
                    t: 1.0,
                    p: q.p,
                    ng: q.ng,
                    ns: q.ng,
                    offset: q.offset,
                    le: snell_plugin::Rgb::BLACK,
                    attenuation: snell_plugin::Rgb::WHITE,
                    light: u32::MAX,
                    prim: 0,
                    bsdf: BsdfRef::NONE,
                };
                let want = light_sample(&world, &hit, q.u);
                let bits = |s: Option<LightSampleC>| {
                    s.map(|s| {
                        [
                            s.wi.x, s.wi.y, s.wi.z, s.le.r, s.le.g, s.le.b, s.pdf, s.tmax,
                        ]
                        .map(f32::to_bits)
                    })
                };
                assert_eq!(bits(out[k]), bits(want), "lane {k}: {q:?}");
            }
        }
        assert!(vector > 10_000 && inside > 100, "{vector} {inside}");
    }
}

//! The host side of the integrator callbacks: tracing and light queries
//! against the [`World`], exposed as `extern "C"` functions.

use super::lights::{ENVIRONMENT, Sampled};
use super::world::World;
use crate::geometry::{Prim, RayPre, offset_at, sphere};
use glam::Vec3;
use snell_plugin::abi::{
    BrdfBatchTable, BrdfTable, EnvironmentC, HitC, HostApi, LightSampleC, TraceCost, U3,
};
use snell_plugin::{Ray, Rgb, V3};
use std::cell::{Cell, RefCell};
use std::ffi::c_void;

thread_local! {
    /// Rays traced on this thread since the last [`take_ray_count`].
    static RAYS: Cell<u64> = const { Cell::new(0) };
    /// Rays the logging callbacks saw on this thread (see [`logging_host_api`]).
    static LOG: RefCell<Vec<Traced>> = const { RefCell::new(Vec::new()) };
}

/// A ray a render traced, kept to trace again without the rest of the render.
#[derive(Clone, Copy, Debug)]
pub struct Traced {
    /// origin
    pub o: Vec3,
    /// direction
    pub d: Vec3,
    /// length (closest hit: the integrator's `tmax`; shadow: up to the light)
    pub tmax: f32,
    /// an any-hit (shadow) query rather than a closest hit
    pub shadow: bool,
}

/// Rays traced by this thread since the last call (no shared counter per ray).
pub fn take_ray_count() -> u64 {
    RAYS.with(|r| r.replace(0))
}

#[inline]
fn vec(v: V3) -> Vec3 {
    Vec3::new(v.x, v.y, v.z)
}

#[inline]
fn world<'a>(ctx: *const c_void) -> &'a World {
    // SAFETY: `host_api` sets ctx to a World that outlives the render.
    unsafe { &*(ctx as *const World) }
}

/// Counts a ray traced by this thread (no shared counter per ray).
#[inline]
fn count_ray() {
    RAYS.with(|r| r.set(r.get() + 1));
}

/// A closest-hit query's ray, counted: its origin and direction, `None` if
/// either is not finite.
#[inline(always)]
fn intake(ray: &Ray) -> Option<(Vec3, Vec3)> {
    count_ray();
    let (o, d) = (vec(ray.o), vec(ray.d));
    (o.is_finite() && d.is_finite()).then_some((o, d))
}

extern "C" fn trace(ctx: *const c_void, ray: *const Ray, out: *mut HitC) -> u32 {
    // SAFETY: valid for the call (ABI contract).
    match closest_hit(world(ctx), unsafe { &*ray }) {
        Some(hit) => {
            // SAFETY: `out` is valid for writing (ABI contract).
            unsafe { *out = hit };
            1
        }
        None => 0,
    }
}

/// The hit record of the closest surface along `ray` (counted; `None` for a
/// miss or a non-finite ray): the `trace` callback, and the diffuse
/// kernel's trace.
#[inline(always)]
pub(crate) fn closest_hit(w: &World, ray: &Ray) -> Option<HitC> {
    Some(closest_found(w, ray)?.record(w, ray))
}

/// What [`closest_hit`] found before it reads the hit record: the
/// primitive and its hit.
#[derive(Clone, Copy, Default)]
pub(crate) struct Found {
    prim: u32,
    h: crate::geometry::PrimHit,
}

impl Found {
    /// The hit record, as [`closest_hit`] returns it for `ray`, the ray
    /// this was found along.
    #[inline(always)]
    pub(crate) fn record(&self, w: &World, ray: &Ray) -> HitC {
        w.hit_record(self.prim, self.h, vec(ray.o), vec(ray.d))
    }

    /// The primitive hit.
    pub(crate) fn prim(&self) -> u32 {
        self.prim
    }
}

/// [`closest_hit`]'s traversal alone (counted; `None` for a non-finite
/// ray or a miss), for callers that trace several rays before they read
/// the records, so that the records' cache misses overlap.
#[inline(always)]
pub(crate) fn closest_found(w: &World, ray: &Ray) -> Option<Found> {
    let (o, d) = intake(ray)?;
    let (prim, h) = if w.alpha_cut {
        closest_uncut(w, o, d, ray.tmax)
    } else {
        w.accel.closest(&RayPre::new(o, d), ray.tmax)
    }?;
    Some(Found { prim, h })
}

/// Most cut-out surfaces a ray looks past before it gives up (and stops
/// at the last one).
const MAX_CUTS: usize = 64;

/// The closest hit along `(o, d)` on a surface its alpha does not cut
/// away: past each cut-out hit the ray goes on from just beyond it. `t` is
/// measured from `o` throughout. A blended surface is passed with
/// probability 1 − alpha, decided by a hash of the ray and the primitive,
/// so the image stays deterministic.
fn closest_uncut(
    w: &World,
    o: Vec3,
    d: Vec3,
    tmax: f32,
) -> Option<(u32, crate::geometry::PrimHit)> {
    let mut t0 = 0.0f32;
    for _ in 0..MAX_CUTS {
        let from = o + d * t0;
        let (prim, mut h) = w.accel.closest(&RayPre::new(from, d), tmax - t0)?;
        h.t += t0;
        if !w.cut_away(prim, h, hash_unit(o, d, prim)) {
            return Some((prim, h));
        }
        t0 = h.t + offset_at(o + d * h.t, w.extent);
        if !(t0 < tmax) {
            return None;
        }
    }
    None
}

/// A uniform number in [0, 1) from a ray and a primitive (PCG-style mix).
fn hash_unit(o: Vec3, d: Vec3, prim: u32) -> f32 {
    let mut h: u64 = 0x9E37_79B9_7F4A_7C15 ^ prim as u64;
    for v in [o.x, o.y, o.z, d.x, d.y, d.z] {
        h = (h ^ v.to_bits() as u64).wrapping_mul(0x5851_F42D_4C95_7F2D);
        h ^= h >> 29;
    }
    (h >> 40) as f32 / (1u64 << 24) as f32
}

extern "C" fn trace_cost(ctx: *const c_void, ray: *const Ray, out: *mut TraceCost) -> u32 {
    let w = world(ctx);
    // SAFETY: valid for the call (ABI contract).
    let ray = unsafe { &*ray };
    let Some((o, d)) = intake(ray) else {
        return 0;
    };
    let (hit, [nodes, prims]) = w.accel.closest_counted(&RayPre::new(o, d), ray.tmax);
    // SAFETY: `out` is valid for writing (ABI contract).
    unsafe { *out = TraceCost { nodes, prims } };
    hit.is_some() as u32
}

extern "C" fn occluded(ctx: *const c_void, o: V3, d: V3, tmax: f32) -> u32 {
    blocked(world(ctx), o, d, tmax) as u32
}

/// True if anything lies on the segment from `o` along `d` up to `tmax`
/// (counted): the `occluded` callback, and the diffuse kernel's shadow ray.
#[inline(always)]
pub(crate) fn blocked(w: &World, o: V3, d: V3, tmax: f32) -> bool {
    count_ray();
    let (o, d) = (vec(o), vec(d));
    if !(o.is_finite() && d.is_finite() && tmax > 0.0) {
        return false;
    }
    if w.alpha_cut {
        return closest_uncut(w, o, d, tmax).is_some();
    }
    w.accel.occluded(&RayPre::new(o, d), tmax)
}

extern "C" fn sample_light(
    ctx: *const c_void,
    hit: *const HitC,
    u: U3,
    out: *mut LightSampleC,
) -> u32 {
    // SAFETY: valid for the call (ABI contract).
    match light_sample(world(ctx), unsafe { &*hit }, u) {
        Some(s) => {
            // SAFETY: `out` is valid for writing (ABI contract).
            unsafe { *out = s };
            1
        }
        None => 0,
    }
}

/// A light point sampled from `hit` with `u`, with its shadow ray's
/// length: the `sample_light` callback, and the diffuse kernel's.
#[inline(always)]
pub(crate) fn light_sample(w: &World, hit: &HitC, u: U3) -> Option<LightSampleC> {
    let p = vec(hit.p);
    let s = w.lights.sample(&w.accel, p, [u.u1, u.u2, u.u3])?;
    if !(s.dist > 0.0) || !(s.pdf > 0.0) || !s.pdf.is_finite() {
        return None;
    }
    let tmax = if s.light_prim == ENVIRONMENT {
        f32::INFINITY
    } else {
        shadow_tmax(w, hit, &s)
    };
    let wi = s.wi;
    Some(LightSampleC {
        wi: V3::new(wi.x, wi.y, wi.z),
        le: Rgb::new(s.le.x, s.le.y, s.le.z),
        pdf: s.pdf,
        tmax,
    })
}

extern "C" fn light_pdf(
    ctx: *const c_void,
    from: *const HitC,
    on_light: *const HitC,
    _wi: V3,
) -> f32 {
    // SAFETY: valid for the call (ABI contract).
    let (from, on) = unsafe { (&*from, &*on_light) };
    light_pdf_of(world(ctx), from.p, on)
}

/// Solid-angle pdf that [`light_sample`] from the point `from` picks the
/// point of `on` (0 unless `on` is on a light): the `light_pdf` callback,
/// and the diffuse kernel's.
#[inline(always)]
pub(crate) fn light_pdf_of(w: &World, from: V3, on: &HitC) -> f32 {
    if on.light == u32::MAX {
        return 0.0;
    }
    w.lights
        .pdf(&w.accel, on.light, vec(from), vec(on.p), vec(on.ng))
}

extern "C" fn environment(ctx: *const c_void, d: V3, out: *mut EnvironmentC) -> u32 {
    match environment_seen(world(ctx), d) {
        Some((le, pdf)) => {
            // SAFETY: `out` is valid for writing (ABI contract).
            unsafe { *out = EnvironmentC { le, pdf } };
            1
        }
        None => 0,
    }
}

/// What a ray escaping along `d` sees: the environment's radiance and the
/// pdf [`light_sample`] picks `d` with; `None` without an environment (the
/// `environment` callback, and the diffuse kernel's).
#[inline(always)]
pub(crate) fn environment_seen(w: &World, d: V3) -> Option<(Rgb, f32)> {
    w.lights.environment()?;
    let (le, pdf) = w.lights.environment_le(vec(d));
    Some((Rgb::new(le.x, le.y, le.z), pdf))
}

extern "C" fn brdf_batch(ctx: *const c_void, table: *const BrdfTable) -> *const BrdfBatchTable {
    world(ctx)
        .batches
        .iter()
        .find(|b| b.table == table)
        .map_or(std::ptr::null(), |b| b.batch)
}

/// Length of the shadow ray towards the light point `s`: it must stop
/// just before the light's own surface. Near a light's silhouette a ray from
/// the offset origin meets the surface well before `dist − offset` (a sphere
/// seen at grazing angles lost 3.5% of its light that way), so the light's
/// own primitive is intersected from the exact origin the integrator will
/// use, and the ray ends right before that hit. If that hit is well short of
/// the sampled point, the point lies behind the light's own front surface
/// and the full length lets the occlusion test find the front — unless
/// the sample is a front point by construction (`front`, a sphere's cone
/// sample): near a sphere's silhouette the offset origin moves the first
/// hit by √(2 r δ), far beyond any tolerance, and treating those samples as
/// hidden lost 0.3% of a sphere light subtending 60° (0.75% at 88°).
#[inline(always)]
fn shadow_tmax(w: &World, hit: &HitC, s: &Sampled) -> f32 {
    let (wi, dist) = (s.wi, s.dist);
    let light_offset = offset_at(s.p, w.extent);
    let o = vec(snell_plugin::host::spawn_origin(
        hit,
        V3::new(wi.x, wi.y, wi.z),
    ));
    let prim = &w.accel.prims()[s.light_prim as usize];
    // A sphere needs no per-ray precomputation (its reciprocals and shear
    // cost more than its own test); the others take the common path.
    let t = match *prim {
        Prim::Sphere { center, radius } => sphere::intersect(center, radius, o, wi, f32::INFINITY),
        _ => prim
            .intersect(&RayPre::new(o, wi), f32::INFINITY, &w.accel.cylinders)
            .map(|h| h.t),
    };
    match t {
        // `intersect` accepts t < tmax strictly, and the occlusion test
        // recomputes the very same t, so tmax = t excludes exactly this hit.
        Some(t) if s.front || t >= dist - 4.0 * light_offset - 1e-3 * dist => t,
        Some(_) => dist,
        None => (dist - 2.0 * light_offset).max(0.0),
    }
}

extern "C" fn trace_logged(ctx: *const c_void, ray: *const Ray, out: *mut HitC) -> u32 {
    // SAFETY: valid for the call (ABI contract).
    let r = unsafe { &*ray };
    log(Traced {
        o: vec(r.o),
        d: vec(r.d),
        tmax: r.tmax,
        shadow: false,
    });
    trace(ctx, ray, out)
}

extern "C" fn occluded_logged(ctx: *const c_void, o: V3, d: V3, tmax: f32) -> u32 {
    log(Traced {
        o: vec(o),
        d: vec(d),
        tmax,
        shadow: true,
    });
    occluded(ctx, o, d, tmax)
}

fn log(t: Traced) {
    LOG.with(|l| l.borrow_mut().push(t));
}

/// The rays this thread's logging callbacks saw since the last call.
pub fn take_log() -> Vec<Traced> {
    LOG.with(|l| std::mem::take(&mut *l.borrow_mut()))
}

/// Like [`host_api`], but every traced ray is also kept (per thread, for
/// [`take_log`]): for `snell bench`, which traces a render's rays again
/// alone. The render's own table has no such cost.
pub fn logging_host_api(world: &World) -> HostApi {
    HostApi {
        trace: trace_logged,
        occluded: occluded_logged,
        ..host_api(world)
    }
}

/// The callback table for `world`, valid while `world` lives.
pub fn host_api(world: &World) -> HostApi {
    HostApi {
        ctx: world as *const World as *const c_void,
        trace,
        occluded,
        sample_light,
        light_pdf,
        trace_cost,
        environment,
        brdf_batch,
    }
}

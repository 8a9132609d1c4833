//! The host side of the integrator callbacks: tracing and light queries
//! against the [`World`], exposed as `extern "C"` functions.

use super::lights::{ENVIRONMENT, Sampled};
use super::world::World;
use crate::accel::PACKET;
use crate::geometry::{Prim, RayPre, offset_at, sphere};
use glam::Vec3;
use snell_plugin::abi::{
    BrdfBatchTable, BrdfTable, EnvironmentC, HitC, HostApi, LANES, LightSampleC, TraceCost, U3,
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
    finite(ray)
}

/// A ray's origin and direction, `None` if either is not finite.
#[inline(always)]
fn finite(ray: &Ray) -> Option<(Vec3, Vec3)> {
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
/// miss or a non-finite ray): the `trace` callback, and the path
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

extern "C" fn trace_n(ctx: *const c_void, n: u32, rays: *const Ray, hits: *mut HitC) -> u32 {
    let n = n as usize;
    if !(1..=LANES).contains(&n) {
        return 0;
    }
    let w = world(ctx);
    // SAFETY: `n` valid rays for the call (ABI contract).
    let rays = unsafe { std::slice::from_raw_parts(rays, n) };
    let found = closest_found_n(w, rays);
    let mut mask = 0;
    for (i, f) in found[..n].iter().enumerate() {
        if let Some(f) = f {
            // SAFETY: `hits` has `n` slots valid for writing (ABI contract).
            unsafe { hits.add(i).write(f.record(w, &rays[i])) };
            mask |= 1 << i;
        }
    }
    mask
}

/// [`closest_found`] for each of up to [`LANES`] rays, and the memory
/// their records read asked for: the `trace_n` callback's traversal.
/// Each group of eight rays from one point (a pinhole camera's) is offered
/// to [`crate::accel::Accel::closest_packet`], which walks them together
/// where they also share a direction octant and the CPU has AVX2, and
/// finds each ray's own hit bit for bit either way; other rays go one by
/// one. Every ray is traced before the caller reads any record, and where
/// the records miss the cache ([`crate::accel::Accel::prefetches`]) each
/// group's attributes are asked for as soon as it is traced and then every
/// hit's normals, as the path kernel does, so the misses overlap.
pub(crate) fn closest_found_n(w: &World, rays: &[Ray]) -> [Option<Found>; LANES] {
    let mut found = [None; LANES];
    let rays = &rays[..rays.len().min(LANES)];
    let prefetch = w.accel.prefetches();
    for (c, chunk) in rays.chunks(PACKET).enumerate() {
        let found = &mut found[c * PACKET..][..chunk.len()];
        match closest_found_packet(w, chunk) {
            Some(hits) => found.copy_from_slice(&hits[..chunk.len()]),
            None => {
                for (f, r) in found.iter_mut().zip(chunk) {
                    *f = closest_found(w, r);
                }
            }
        }
        // Asked for before the next group is traced, so the misses
        // overlap its traversal.
        if prefetch {
            for f in found.iter().flatten() {
                w.prefetch_attrs(f.prim);
            }
        }
    }
    if prefetch {
        for f in found.iter().flatten() {
            w.prefetch_normals(f.prim);
        }
    }
    found
}

/// [`closest_found`] for each of up to [`PACKET`] rays from one point (a
/// pinhole camera's), traced together as one packet; `None` (and nothing
/// traced or counted) where the rays do not share a finite origin, a
/// direction is not finite, or alpha cuts restart rays one at a time.
#[inline]
pub(crate) fn closest_found_packet(w: &World, rays: &[Ray]) -> Option<[Option<Found>; PACKET]> {
    let n = rays.len();
    if !(1..=PACKET).contains(&n)
        || w.alpha_cut
        || !rays.iter().all(|r| r.o == rays[0].o && finite(r).is_some())
    {
        return None;
    }
    RAYS.with(|c| c.set(c.get() + n as u64));
    let pre: [RayPre; PACKET] = std::array::from_fn(|i| {
        let r = &rays[i.min(n - 1)];
        RayPre::new(vec(r.o), vec(r.d))
    });
    let tmax: [f32; PACKET] = std::array::from_fn(|i| rays[i.min(n - 1)].tmax);
    let hits = w.accel.closest_packet(&pre[..n], &tmax[..n]);
    Some(hits.map(|h| h.map(|(prim, h)| Found { prim, h })))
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

extern "C" fn occluded_n(ctx: *const c_void, n: u32, rays: *const Ray) -> u32 {
    let n = n as usize;
    if !(1..=LANES).contains(&n) {
        return 0;
    }
    let w = world(ctx);
    // SAFETY: `n` valid rays for the call (ABI contract).
    let rays = unsafe { std::slice::from_raw_parts(rays, n) };
    let mut mask = 0;
    for (i, r) in rays.iter().enumerate() {
        mask |= (blocked(w, r.o, r.d, r.tmax) as u32) << i;
    }
    mask
}

/// True if anything lies on the segment from `o` along `d` up to `tmax`
/// (counted): the `occluded` callback, and the path kernel's shadow ray.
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
/// length: the `sample_light` callback, and the path kernel's.
#[inline(always)]
pub(crate) fn light_sample(w: &World, hit: &HitC, u: U3) -> Option<LightSampleC> {
    let s = w
        .lights
        .sample(&w.accel, vec(hit.p), vec(hit.ns), [u.u1, u.u2, u.u3])?;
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
    light_pdf_of(world(ctx), from.p, from.ns, on)
}

/// Solid-angle pdf that [`light_sample`] from the point `from` (shading
/// normal `from_n`) picks the point of `on` (0 unless `on` is on a light):
/// the `light_pdf` callback, and the path kernel's.
#[inline(always)]
pub(crate) fn light_pdf_of(w: &World, from: V3, from_n: V3, on: &HitC) -> f32 {
    if on.light == u32::MAX {
        return 0.0;
    }
    w.lights.pdf(
        &w.accel,
        on.light,
        vec(from),
        vec(from_n),
        vec(on.p),
        vec(on.ng),
    )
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
/// `environment` callback, and the path kernel's).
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

extern "C" fn trace_n_logged(ctx: *const c_void, n: u32, rays: *const Ray, out: *mut HitC) -> u32 {
    log_n(n, rays, false);
    trace_n(ctx, n, rays, out)
}

extern "C" fn occluded_n_logged(ctx: *const c_void, n: u32, rays: *const Ray) -> u32 {
    log_n(n, rays, true);
    occluded_n(ctx, n, rays)
}

/// Logs the rays of a batch query the host will answer (`n` in range).
fn log_n(n: u32, rays: *const Ray, shadow: bool) {
    if (1..=LANES).contains(&(n as usize)) {
        // SAFETY: `n` valid rays for the call (ABI contract).
        for r in unsafe { std::slice::from_raw_parts(rays, n as usize) } {
            log(Traced {
                o: vec(r.o),
                d: vec(r.d),
                tmax: r.tmax,
                shadow,
            });
        }
    }
}

fn log(t: Traced) {
    LOG.with(|l| l.borrow_mut().push(t));
}

/// The rays this thread's logging callbacks saw since the last call.
pub fn take_log() -> Vec<Traced> {
    LOG.with(|l| std::mem::take(&mut *l.borrow_mut()))
}

/// Like [`host_api`], but every ray of `trace`, `occluded`, `trace_n` and
/// `occluded_n` is also kept (per thread, for
/// [`take_log`]): for `snell bench`, which traces a render's rays again
/// alone. The render's own table has no such cost.
pub fn logging_host_api(world: &World) -> HostApi {
    HostApi {
        trace: trace_logged,
        occluded: occluded_logged,
        trace_n: trace_n_logged,
        occluded_n: occluded_n_logged,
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
        trace_n,
        occluded_n,
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::render::world::World;
    use snell_plugin::Sampler;

    /// A room's shapes (a box, a sphere, a cylinder, all lights: a world
    /// without BRDF plugins) and a wavy sheet of triangles with smooth
    /// normals, so records read a mesh's attributes.
    fn world() -> World {
        let mut scene = crate::scene::Scene::default();
        let text = "light 1 1 1\nbox -2 -0.1 -2 4 0.1 4\nsphere 0.5 0.9 0 0.3\n\
                    cylinder -0.6 0 0.2 0 0.7 0 0.2\n";
        crate::scene::scn::parse(text, std::path::Path::new("t.scn"), &mut scene).unwrap();
        let height = |x: f32, z: f32| 0.4 + 0.1 * (3.0 * x).sin() * (3.0 * z).cos();
        let normal = |x: f32, z: f32| {
            let (dx, dz) = (
                0.3 * (3.0 * x).cos() * (3.0 * z).cos(),
                -0.3 * (3.0 * x).sin() * (3.0 * z).sin(),
            );
            Vec3::new(-dx, 1.0, -dz).normalize()
        };
        let at = |i: usize, j: usize| {
            let (x, z) = (-1.0 + i as f32 / 20.0, -1.0 + j as f32 / 20.0);
            (Vec3::new(x, height(x, z), z), normal(x, z))
        };
        for i in 0..40 {
            for j in 0..40 {
                let (a, b, c, d) = (at(i, j), at(i + 1, j), at(i + 1, j + 1), at(i, j + 1));
                scene.add_triangle([a.0, b.0, c.0], Some([a.1, b.1, c.1]), 0);
                scene.add_triangle([a.0, c.0, d.0], Some([a.1, c.1, d.1]), 0);
            }
        }
        World::build(&scene, &|_| None, crate::accel::Quality::Fast).unwrap()
    }

    /// `trace_n` gives each lane `trace`'s record (compared field by field,
    /// through `Debug`, which prints each float's exact value) and
    /// `occluded_n` each lane `occluded`'s answer, for 1 to 16 rays from
    /// one point (the packets' path), from many points, and with lanes
    /// whose rays are not finite; any other count reads nothing.
    #[test]
    fn batch_queries_answer_each_lane_as_the_single_ones_do() {
        let world = world();
        let api = host_api(&world);
        let mut rng = Sampler::for_pixel(3, 0, 0);
        let mut u = || rng.next_f32();
        // A record to fill the slots with before the calls write them.
        let filler = || {
            closest_hit(
                &world,
                &Ray {
                    o: V3::new(0.0, 1.0, 0.0),
                    d: V3::new(0.0, -1.0, 0.0),
                    tmax: f32::INFINITY,
                },
            )
            .unwrap()
        };
        // (Made once: `closest_hit` counts the ray it traces.)
        let fill = filler();
        let untouched = format!("{fill:?}");
        let (mut packed, mut hits_seen) = (0, 0);
        for round in 0..600 {
            let n = 1 + round % LANES;
            // From one point the lanes share a direction octant and their
            // largest component (-z), so the packets walk together; the
            // side of the eye the targets lie on picks the octant.
            let eye = V3::new(0.0, 1.5 + 0.5 * u(), 3.0);
            let side = if round % 2 == 0 { 1.0 } else { -1.0 };
            let rays: [Ray; LANES] = std::array::from_fn(|i| {
                let (o, target) = if round % 3 == 1 {
                    let o = V3::new(4.0 * u() - 2.0, 2.0 * u(), 4.0 * u() - 2.0);
                    (o, V3::new(2.0 * u() - 1.0, 0.5 * u(), 2.0 * u() - 1.0))
                } else {
                    let x = side * (0.05 + 0.95 * u());
                    (eye, V3::new(x, 1.2 * u(), 2.0 * u() - 1.0))
                };
                let mut d = (target - o).normalize();
                if round % 3 == 2 && i == 3 {
                    d.x = f32::NAN;
                }
                let tmax = if i % 4 == 0 { 3.0 * u() } else { f32::INFINITY };
                Ray { o, d, tmax }
            });
            packed += (round % 3 == 0 && n > 1) as u32;
            let mut got = [fill; LANES];
            take_ray_count();
            let mask = (api.trace_n)(api.ctx, n as u32, rays.as_ptr(), got.as_mut_ptr());
            let blocked = (api.occluded_n)(api.ctx, n as u32, rays.as_ptr());
            assert_eq!(take_ray_count(), 2 * n as u64, "rays counted");
            assert_eq!(mask >> n, 0, "lanes past n");
            for (i, r) in rays[..n].iter().enumerate() {
                let mut want = fill;
                let hit = (api.trace)(api.ctx, r, &mut want);
                assert_eq!(mask >> i & 1, hit, "round {round} lane {i}: {r:?}");
                if hit == 1 {
                    hits_seen += 1;
                    assert_eq!(
                        format!("{:?}", got[i]),
                        format!("{want:?}"),
                        "round {round} lane {i}"
                    );
                } else {
                    assert_eq!(format!("{:?}", got[i]), untouched, "a missed lane's slot");
                }
                assert_eq!(
                    blocked >> i & 1,
                    (api.occluded)(api.ctx, r.o, r.d, r.tmax),
                    "round {round} lane {i}: {r:?}"
                );
            }
            assert_eq!(take_ray_count(), 2 * n as u64, "rays counted one at a time");
            for g in &got[n..] {
                assert_eq!(format!("{g:?}"), untouched, "a slot past n");
            }
        }
        assert!(
            packed > 100 && hits_seen > 2000,
            "{packed} packets, {hits_seen} hits"
        );
        let ray = Ray {
            o: V3::ZERO,
            d: V3::Z,
            tmax: 1.0,
        };
        let mut out = [fill; LANES + 1];
        for n in [0, LANES as u32 + 1] {
            let rays = [ray; LANES + 1];
            assert_eq!(
                (api.trace_n)(api.ctx, n, rays.as_ptr(), out.as_mut_ptr()),
                0
            );
            assert_eq!((api.occluded_n)(api.ctx, n, rays.as_ptr()), 0);
        }
    }
}

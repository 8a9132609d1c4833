//! The path kernel: the shipped `path` integrator's estimator run in the
//! host, eight paths at a time, for any scene (textures and alpha are
//! bound and cut by the host functions it shares with the callbacks). A
//! surface with the shipped `diffuse` BRDF is shaded in the kernel itself
//! with no plugin call; any other BRDF through its plugin's batch entries
//! (ABI v1.6, [`batch`]), one call per plugin and stage for the lanes that
//! need it. Where every material is Lambert's (the diffuse kernel) the
//! kernel is compiled without the plugins' stages, media and delta lobes.
//!
//! Each path does `PathTracer::li`'s operations in `li`'s order, on the
//! values the callbacks and `Diffuse` would have computed, through the same
//! host functions (`closest_hit`, `light_sample`, `light_pdf_of`, `blocked`,
//! `environment_seen`) and the same shared math (`Hit::facing`, frames,
//! `cosine_hemisphere`, here in lanes, the MIS weights), so its film is the
//! plugins' film bit for bit (tests/render.rs holds it to that). With the
//! plugins' stages it follows all of `li`: media and Beer's law, delta
//! lobes, η² in the roulette. Without them it leaves out what a
//! diffuse-only scene never reaches there (Lambert neither transmits nor
//! has a delta lobe, so η² stays 1).
//!
//! Eight paths are in flight at once ([`band`]), each stage of a vertex run
//! for every lane before the next, and a lane whose path ends takes the
//! band's next pixel. Where one sphere lights the scene, the light samples
//! of all eight lanes are computed in SIMD lanes ([`sphere_light`]): that
//! stage is a chain of square roots and divisions, which eight lanes share.
//! The lanes' sampler requests are drawn together too
//! ([`snell_plugin::sampler::next_u3_lanes`]: their scrambles are integer
//! multiplies, which eight lanes share), and so are the BRDF's cosine
//! samples ([`simd::cosine_hemisphere`]: the sines and cosines of eight
//! lanes are one polynomial, `snell_plugin::sampling::sin_cos`, which the
//! plugins' scalar warp evaluates too). The other stages stay scalar per
//! lane: in SIMD lanes too they measured no faster (docs/performance.md,
//! "The diffuse kernel").
//!
//! Whoever changes `plugins/diffuse` or `snell-transport` changes this file
//! with them: tests/render.rs compares the two films and fails until they
//! agree again.

// Negated comparisons (`!(x > 0.0)`) are deliberate: they also reject NaN.
#![allow(clippy::neg_cmp_op_on_partial_ord)]

mod batch;
mod simd;
mod sphere_light;

use super::host::{
    Found, blocked, closest_found, closest_hit, environment_seen, light_pdf_of, light_sample,
};
use super::world::{Shading, World};
use batch::Brdf;
use snell_plugin::abi::U3;
use snell_plugin::math::Frame;
use snell_plugin::sampler::{REQUEST_LANES, next_u3_and_1d_lanes, next_u3_lanes};
use snell_plugin::{BrdfSample, Hit, Lobes, Ray, Rgb, Sampler, V3};
use snell_transport::{PathTracer, Strategy, agrees_with_face, beer, shadow_medium};
use std::f32::consts::FRAC_1_PI;

/// The kernel `job` may run in place of its integrator plugin, if any.
pub fn for_job<'a>(job: &'a super::Job) -> Option<&'a PathTracer> {
    applies(job.integrator)
}

/// The estimator of `integrator` if the kernel stands in for it: the
/// shipped `path`, unless the pipeline asked for the plugins (or, with
/// `render.kernel = "auto"`, the kernel does not [`pays`] on the scene).
pub fn applies(integrator: &crate::plugin::IntegratorInstance) -> Option<&PathTracer> {
    integrator.kernel.as_ref()
}

/// Whether `render.kernel = "auto"` lets the kernel run on `world`: always
/// where every surface is Lambert's or no environment light opens the
/// scene, and under one where a surface transmits. Under a sky, opaque
/// plugin BRDFs end most paths after a vertex or two: the kernel's plugin
/// stages then save no instructions (what they gain elsewhere, the sphere
/// light's lanes and Lambert's walls shaded in place, is not there) while
/// their branches per lane, over lanes in different states, mispredict
/// more (in callgrind's model): it ran 1.09-1.13x slower than the
/// plugins. Glass keeps the paths going (0.97 under a sky), and the
/// all-`ggx` room ran 0.83x (docs/performance.md, "The path kernel").
pub fn pays(world: &World) -> bool {
    world.shading == Shading::Lambert
        || world.lights.environment().is_none()
        || world.summary().transmissive > 0
}

/// What the log says of the kernel that renders on `world` (where
/// [`applies`] found one).
pub fn log_name(world: &World) -> &'static str {
    match world.shading {
        Shading::Lambert => "diffuse kernel in the host, in place of the path and diffuse plugins",
        Shading::Plugins => {
            "path kernel in the host, in place of the path plugin, BRDFs through their batch entries"
        }
    }
}

/// `PathTracer::found_weight`: the weight of emission a BRDF sample from
/// `prev` found, against `q`, the pdf a light sample from that vertex would
/// have had for it (1 after a delta lobe, which light samples never find).
#[inline]
fn found_weight(
    pt: &PathTracer,
    prev: &Option<(V3, V3, f32, bool)>,
    q: impl FnOnce(V3, V3) -> f32,
) -> f32 {
    match prev {
        None | Some((_, _, _, true)) => 1.0,
        Some((from, n, pdf, false)) => {
            let q = if pt.strategy != Strategy::Bsdf {
                q(*from, *n)
            } else {
                0.0
            };
            pt.strategy.bsdf_weight(*pdf, q)
        }
    }
}

/// How the surface `hit` is on scatters: Lambert's Kd, or (with
/// `PLUGINS`) its plugin BRDF; `None` if it only emits.
#[inline]
fn shade<const PLUGINS: bool>(world: &World, hit: &Hit) -> Option<(Rgb, Option<Brdf>)> {
    let s = &world.surfaces[world.attrs[hit.c.prim as usize].surface as usize];
    match s.lambert {
        Some(kd) => Some((kd, None)),
        None if PLUGINS && !hit.c.bsdf.table.is_null() => Some((
            Rgb::BLACK,
            Some(Brdf {
                batch: s.batch,
                inst: hit.c.bsdf.inst,
            }),
        )),
        None => None,
    }
}

/// Paths in flight together in [`band`]: as many as the sampler draws
/// requests for at once, and `f32x8`'s lanes for the light samples.
const LANES: usize = REQUEST_LANES;

/// One path in flight: its pixel, random numbers and state between vertices.
#[derive(Clone, Copy)]
struct Path {
    pixel: usize,
    s: Sampler,
    ray: Ray,
    beta: Rgb,
    l: Rgb,
    /// the previous vertex's point and shading normal, the pdf its BRDF
    /// sampled `ray` with (all a light's pdf needs of it), and whether that
    /// lobe was a delta
    prev: Option<(V3, V3, f32, bool)>,
    depth: u32,
    /// the medium `ray` travels through: its attenuation per unit length
    medium: Option<Rgb>,
    /// the product of η² over the refractions so far (for the roulette)
    eta2: f32,
}

/// What a vertex's stages hand on to the next, per lane.
#[derive(Clone, Copy)]
struct Vertex {
    hit: Hit,
    /// Lambert's Kd, where the surface has no plugin BRDF (`shade` gave no `Brdf`)
    kd: Rgb,
    wo: V3,
    q_cont: f32,
    rr_active: bool,
    q_rr: f32,
    light: Option<snell_plugin::abi::LightSampleC>,
}

/// The film values of `out`'s pixels, `LANES` paths at a time (`first(i)`
/// starts pixel `i`'s path: its sampler after the camera jitter, and its
/// camera ray); returns the samples that were NaN or infinite, or what a
/// BRDF plugin's failure says.
pub fn band(
    world: &World,
    pt: &PathTracer,
    out: &mut [Rgb],
    first: impl Fn(usize) -> (Sampler, Ray),
) -> Result<u64, String> {
    let plugins = world.shading == Shading::Plugins;
    match (world.accel.prefetches(), plugins) {
        (true, false) => band_with::<true, false>(world, pt, out, first),
        (false, false) => band_with::<false, false>(world, pt, out, first),
        (true, true) => band_with::<true, true>(world, pt, out, first),
        (false, true) => band_with::<false, true>(world, pt, out, first),
    }
}

/// [`band`], reading the lanes' hit records after all their traces when
/// `OVERLAP` (scenes too large for the cache, [`crate::accel::Accel::prefetches`]),
/// each after its own trace otherwise (where the records are cached, the
/// split costs 2–3.5% of the room's instructions and saves no wait); with
/// the plugins' stages, media and delta lobes when `PLUGINS`.
#[inline(always)]
fn band_with<const OVERLAP: bool, const PLUGINS: bool>(
    world: &World,
    pt: &PathTracer,
    out: &mut [Rgb],
    first: impl Fn(usize) -> (Sampler, Ray),
) -> Result<u64, String> {
    let within = |segments: u32| pt.max_depth == 0 || segments <= pt.max_depth;
    let sample_lights = pt.strategy != Strategy::Bsdf;
    let start = |pixel: usize| {
        let (s, ray) = first(pixel);
        Path {
            pixel,
            s,
            ray,
            beta: Rgb::WHITE,
            l: Rgb::BLACK,
            prev: None,
            depth: 1,
            medium: None,
            eta2: 1.0,
        }
    };
    let mut next = 0;
    let mut lanes: [Option<Path>; LANES] = [None; LANES];
    for lane in lanes.iter_mut() {
        if next < out.len() {
            *lane = Some(start(next));
            next += 1;
        }
    }
    let mut vertices: [Option<Vertex>; LANES] = [None; LANES];
    let sphere = world
        .lights
        .lone_sphere(&world.accel)
        .map(|(center, radius, le)| sphere_light::SphereLight { center, radius, le });
    let mut dropped = 0;
    // The lanes' closest hits, where `hits` has their bits.
    let mut found = [Found::default(); LANES];
    // The vertices' plugin BRDFs, for their batch calls (with `PLUGINS`).
    let mut calls = batch::Calls::new();
    loop {
        // Trace, emission and the vertex's roulette.
        let mut any = false;
        // Lanes whose path may go on past its vertex: they draw a BRDF
        // sample's numbers there, and those of `lighting` (all but delta
        // lobes) a light sample's before.
        let mut drawing = 0u32;
        let mut lighting = 0u32;
        // Where the records miss the cache, every lane's ray is traced
        // before any record is read, and the records' memory asked for in
        // two rounds (the attributes, then the normals they point to), so
        // that the lanes' misses overlap instead of coming one after
        // another.
        let mut hits = 0u32;
        if OVERLAP {
            for (k, lane) in lanes.iter().enumerate() {
                if let Some(p) = lane
                    && let Some(f) = closest_found(world, &p.ray)
                {
                    world.prefetch_attrs(f.prim());
                    found[k] = f;
                    hits |= 1 << k;
                }
            }
            for (k, f) in found.iter().enumerate() {
                if hits & (1 << k) != 0 {
                    world.prefetch_normals(f.prim());
                }
            }
        }
        for (k, (lane, vertex)) in lanes.iter_mut().zip(vertices.iter_mut()).enumerate() {
            *vertex = None;
            if PLUGINS {
                calls.set(k, None, V3::ZERO);
            }
            let Some(p) = lane else { continue };
            any = true;
            let c = if OVERLAP {
                (hits & (1 << k) != 0).then(|| found[k].record(world, &p.ray))
            } else {
                closest_hit(world, &p.ray)
            };
            let Some(c) = c else {
                if let Some((le, q)) = environment_seen(world, p.ray.d) {
                    let w = found_weight(pt, &p.prev, |_, _| q);
                    if w > 0.0 {
                        match p.medium {
                            Some(a) if PLUGINS => {
                                p.l += p.beta * beer(a, f32::INFINITY) * le * w;
                            }
                            _ => p.l += p.beta * le * w,
                        }
                    }
                }
                continue;
            };
            let hit = Hit {
                c,
                frame: Frame::from_normal(c.ns),
            }
            .facing(-p.ray.d);
            if PLUGINS && let Some(a) = p.medium {
                p.beta *= beer(a, hit.c.t);
            }
            if hit.is_light() {
                let w = found_weight(pt, &p.prev, |from, n| light_pdf_of(world, from, n, &hit.c));
                if w > 0.0 {
                    p.l += p.beta * hit.le() * w;
                }
            } else if !hit.le().is_black() {
                // `li`'s emission that light sampling cannot pick.
                p.l += p.beta * hit.le();
            }
            let Some((kd, brdf)) = shade::<PLUGINS>(world, &hit) else {
                continue;
            };
            let wo = hit.to_local(-p.ray.d);
            // Without the plugins η² is 1: Lambert does not refract.
            let eta2 = if PLUGINS { p.eta2 } else { 1.0 };
            let q_cont = pt.continuation(p.depth, p.beta, eta2);
            let rr_active = q_cont < 1.0;
            if PLUGINS {
                calls.set(k, brdf, wo);
            }
            *vertex = Some(Vertex {
                hit,
                kd,
                wo,
                q_cont,
                rr_active,
                q_rr: if rr_active && pt.rr_in_mis {
                    q_cont
                } else {
                    1.0
                },
                light: None,
            });
            if within(p.depth + 1) {
                drawing |= 1 << k;
                if !PLUGINS || Lobes(hit.c.bsdf.lobes).has_non_delta() {
                    lighting |= 1 << k;
                }
            }
        }
        if !any {
            break;
        }
        // Light samples.
        // (Where no lane draws, as when the camera rays of a band miss the
        // scene, the stages that only draw are skipped.)
        if sample_lights && lighting != 0 {
            let mut queries = [sphere_light::Query::default(); LANES];
            let u = samplers_where(&mut lanes, lighting, next_u3_lanes);
            for (k, vertex) in vertices.iter().enumerate() {
                if let Some(v) = vertex
                    && lighting & (1 << k) != 0
                {
                    queries[k] = sphere_light::Query {
                        p: v.hit.c.p,
                        ng: v.hit.c.ng,
                        offset: v.hit.c.offset,
                        u: u[k],
                    };
                }
            }
            let mut samples = [None; LANES];
            let todo = match &sphere {
                Some(light) => {
                    sphere_light::sample(light, world.extent, &queries, lighting, &mut samples)
                }
                _ => lighting,
            };
            for (k, vertex) in vertices.iter_mut().enumerate() {
                if let Some(v) = vertex {
                    v.light = if todo & (1 << k) != 0 {
                        light_sample(world, &v.hit.c, queries[k].u)
                    } else {
                        samples[k]
                    };
                }
            }
            // Their shadow rays and contributions.
            if PLUGINS {
                lights_through_plugins(world, pt, &mut lanes, &vertices, &mut calls)?;
            } else {
                lights_lambert(world, pt, &mut lanes, &vertices);
            }
        }
        // The BRDF samples that continue the paths; ended paths hand
        // their lane to the next pixel.
        let (u, (x, y, z)) = if drawing != 0 {
            let u = samplers_where(&mut lanes, drawing, next_u3_and_1d_lanes);
            // The lanes' cosine samples together: a polynomial for eight
            // sines and cosines in place of eight libm calls.
            let of_lanes = |f: &dyn Fn(&(U3, f32)) -> f32| simd::F8::from(u.each_ref().map(f));
            let wi = simd::cosine_hemisphere(of_lanes(&|u| u.0.u1), of_lanes(&|u| u.0.u2));
            (u, (wi.x.to_array(), wi.y.to_array(), wi.z.to_array()))
        } else {
            (
                [(U3::default(), 0.0); LANES],
                ([0.0; LANES], [0.0; LANES], [0.0; LANES]),
            )
        };
        // The plugins' samples, where a lane's surface has one.
        let mut sampled = [None; LANES];
        if PLUGINS {
            calls.sample(world, drawing & calls.mask(), &u, &mut sampled)?;
        }
        for (k, (lane, vertex)) in lanes.iter_mut().zip(vertices.iter()).enumerate() {
            let Some(p) = lane else { continue };
            if let Some(v) = vertex
                && drawing & (1 << k) != 0
                && if PLUGINS && calls.mask() & (1 << k) != 0 {
                    continues_sampled(p, v, sampled[k], u[k].1)
                } else {
                    continues(p, v, V3::new(x[k], y[k], z[k]), u[k].1)
                }
            {
                continue;
            }
            if !p.l.is_finite() {
                dropped += 1;
            }
            out[p.pixel] = p.l;
            *lane = (next < out.len()).then(|| start(next));
            next += 1;
        }
    }
    Ok(dropped)
}

/// The light samples' shadow rays and contributions where every surface is
/// Lambert's.
#[inline(always)]
fn lights_lambert(
    world: &World,
    pt: &PathTracer,
    lanes: &mut [Option<Path>; LANES],
    vertices: &[Option<Vertex>; LANES],
) {
    for (lane, vertex) in lanes.iter_mut().zip(vertices.iter()) {
        let (Some(p), Some(v)) = (lane, vertex) else {
            continue;
        };
        let Some(ls) = v.light else { continue };
        let (hit, wo) = (&v.hit, v.wo);
        let wi = hit.to_local(ls.wi);
        let f = if agrees_with_face(hit, wi, ls.wi) && wo.z * wi.z > 0.0 {
            v.kd * FRAC_1_PI
        } else {
            Rgb::BLACK
        };
        if !f.is_black() && !blocked(world, hit.spawn_origin(ls.wi), ls.wi, ls.tmax) {
            let pdf = if wo.z * wi.z > 0.0 {
                wi.z.abs() * FRAC_1_PI
            } else {
                0.0
            };
            let w = pt.strategy.light_weight(ls.pdf, pdf * v.q_rr);
            p.l += p.beta * f * ls.le * (wi.z.abs() * w / ls.pdf);
        }
    }
}

/// The light samples' shadow rays and contributions with the BRDFs' values
/// and pdfs from Lambert's lobe in the kernel or the plugins' batch
/// entries, in `li`'s steps: a value for each lane whose light sample is on
/// the face's side, the shadow rays of those not black, then a pdf for
/// each unblocked one.
#[inline(always)]
fn lights_through_plugins(
    world: &World,
    pt: &PathTracer,
    lanes: &mut [Option<Path>; LANES],
    vertices: &[Option<Vertex>; LANES],
    calls: &mut batch::Calls,
) -> Result<(), String> {
    let mut wi = [V3::ZERO; LANES];
    let plugin = calls.mask();
    let mut f = [Rgb::BLACK; LANES];
    let mut evals = 0u32;
    for (k, vertex) in vertices.iter().enumerate() {
        let Some(v) = vertex else { continue };
        let Some(ls) = v.light else { continue };
        wi[k] = v.hit.to_local(ls.wi);
        if agrees_with_face(&v.hit, wi[k], ls.wi) {
            if plugin & (1 << k) != 0 {
                evals |= 1 << k;
                batch::set(&mut calls.wi, k, wi[k]);
            } else if v.wo.z * wi[k].z > 0.0 {
                f[k] = v.kd * FRAC_1_PI;
            }
        }
    }
    calls.eval(world, evals, &mut f)?;
    let mut pdf = [0.0f32; LANES];
    let (mut lit, mut pdfs) = (0u32, 0u32);
    for (k, vertex) in vertices.iter().enumerate() {
        let Some(v) = vertex else { continue };
        let Some(ls) = v.light else { continue };
        if f[k].is_black() || blocked(world, v.hit.spawn_origin(ls.wi), ls.wi, ls.tmax) {
            continue;
        }
        lit |= 1 << k;
        if plugin & (1 << k) != 0 {
            pdfs |= 1 << k;
        } else if v.wo.z * wi[k].z > 0.0 {
            pdf[k] = wi[k].z.abs() * FRAC_1_PI;
        }
    }
    calls.pdf(world, pdfs, &mut pdf)?;
    for (k, (lane, vertex)) in lanes.iter_mut().zip(vertices).enumerate() {
        let (Some(p), Some(v)) = (lane, vertex) else {
            continue;
        };
        let Some(ls) = v.light.filter(|_| lit & (1 << k) != 0) else {
            continue;
        };
        let w = pt.strategy.light_weight(ls.pdf, pdf[k] * v.q_rr);
        let tr = shadow_medium(&v.hit, p.medium, -p.ray.d, ls.wi)
            .map_or(Rgb::WHITE, |a| beer(a, ls.tmax));
        p.l += p.beta * tr * f[k] * ls.le * (wi[k].z.abs() * w / ls.pdf);
    }
    Ok(())
}

/// The next request of the samplers of the paths in the lanes of `mask`,
/// drawn eight at a time by `draw` (the others draw nothing): each path's
/// own numbers, bit for bit, as if it drew them alone.
#[inline]
fn samplers_where<T>(
    lanes: &mut [Option<Path>; LANES],
    mask: u32,
    draw: fn([Option<&mut Sampler>; LANES]) -> [T; LANES],
) -> [T; LANES] {
    let mut bit = 1;
    draw(lanes.each_mut().map(|lane| {
        let picked = mask & bit != 0;
        bit <<= 1;
        lane.as_mut().filter(|_| picked).map(|p| &mut p.s)
    }))
}

/// The BRDF sample at `v` that continues path `p` (`li`'s last stage),
/// with the cosine sample `wi` of the request it drew and the request's
/// roulette number `u_rr`: false if the path ends here.
#[inline(always)]
fn continues(p: &mut Path, v: &Vertex, mut wi: V3, u_rr: f32) -> bool {
    let (hit, wo) = (&v.hit, v.wo);
    if wo.z == 0.0 {
        return false;
    }
    if wo.z < 0.0 {
        wi.z = -wi.z;
    }
    let pdf = wi.z.abs() * FRAC_1_PI;
    if !(pdf > 0.0) || v.kd.is_black() {
        return false;
    }
    let wi_world = hit.to_world(wi);
    if !agrees_with_face(hit, wi, wi_world) {
        return false;
    }
    p.beta *= v.kd;
    if v.rr_active {
        if !(u_rr < v.q_cont) {
            return false;
        }
        p.beta = p.beta / v.q_cont;
    }
    p.prev = Some((hit.c.p, hit.c.ns, pdf * v.q_rr, false));
    p.ray = hit.spawn_ray(wi_world);
    p.depth += 1;
    true
}

/// [`continues`] for a plugin BRDF's sample `bs`, as `li`'s last stage
/// is, transmission and delta lobes included: false if the path ends.
#[inline]
fn continues_sampled(p: &mut Path, v: &Vertex, bs: Option<BrdfSample>, u_rr: f32) -> bool {
    let hit = &v.hit;
    let Some(bs) = bs else { return false };
    if !(bs.pdf > 0.0) || bs.weight.is_black() {
        return false;
    }
    let wi = hit.to_world(bs.wi);
    if !agrees_with_face(hit, bs.wi, wi) {
        return false;
    }
    p.beta *= bs.weight;
    if v.rr_active {
        if !(u_rr < v.q_cont) {
            return false;
        }
        p.beta = p.beta / v.q_cont;
    }
    if bs.lobe.has(Lobes::TRANSMISSION) {
        p.medium = (wi.dot(hit.c.ng) < 0.0).then(|| hit.attenuation());
        p.eta2 *= bs.eta * bs.eta;
    }
    p.prev = Some((
        hit.c.p,
        hit.c.ns,
        bs.pdf * v.q_rr,
        bs.lobe.has(Lobes::SPECULAR),
    ));
    p.ray = hit.spawn_ray(wi);
    p.depth += 1;
    true
}

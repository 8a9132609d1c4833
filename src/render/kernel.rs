//! The diffuse kernel: the shipped `path` integrator's estimator with the
//! shipped `diffuse` BRDF, run in the host with no plugin call, for scenes
//! that need nothing else (every material Lambertian, no textures or alpha,
//! no environment).
//!
//! It does `PathTracer::li`'s operations in `li`'s order, on the values the
//! callbacks and `Diffuse` would have computed, through the same host
//! functions (`closest_hit`, `light_sample`, `light_pdf_of`, `blocked`) and
//! the same shared math (`Hit::facing`, frames, `cosine_hemisphere`, the MIS
//! weights), so its film is the plugins' film bit for bit (tests/render.rs
//! holds it to that). What it leaves out is what a diffuse-only scene never
//! reaches in `li`: media (Lambert does not transmit), delta lobes, the
//! environment, and η² in the roulette (1 without refraction).

// Negated comparisons (`!(x > 0.0)`) are deliberate: they also reject NaN.
#![allow(clippy::neg_cmp_op_on_partial_ord)]

use super::host::{blocked, closest_hit, light_pdf_of, light_sample};
use super::world::World;
use snell_plugin::abi::HitC;
use snell_plugin::math::Frame;
use snell_plugin::sampling::cosine_hemisphere;
use snell_plugin::{Hit, Ray, Rgb, Sampler};
use snell_transport::{PathTracer, Roulette, Strategy, agrees_with_face};
use std::f32::consts::FRAC_1_PI;

/// The kernel `job` may run in place of its integrator plugin, if any.
pub fn for_job<'a>(job: &'a super::Job) -> Option<&'a PathTracer> {
    applies(job.integrator, job.world)
}

/// The estimator of `integrator` if the diffuse kernel can stand in for it
/// on `world`: the shipped `path` (unless the pipeline asked for the
/// plugins), every material the shipped `diffuse`, no environment.
pub fn applies<'a>(
    integrator: &'a crate::plugin::IntegratorInstance,
    world: &World,
) -> Option<&'a PathTracer> {
    integrator
        .kernel
        .as_ref()
        .filter(|_| world.lambert_only && world.lights.environment().is_none())
}

/// What the log says of the kernel that renders: the host's diffuse
/// kernel, or nothing when the plugins do.
pub const LOG_NAME: &str = "diffuse kernel in the host, in place of the path and diffuse plugins";

/// Radiance arriving at the camera along `camera_ray`: `PathTracer::li` for
/// `pt` with every BRDF `diffuse`.
pub fn li(world: &World, pt: &PathTracer, camera_ray: Ray, s: &mut Sampler) -> Rgb {
    let mut l = Rgb::BLACK;
    let mut beta = Rgb::WHITE;
    let mut ray = camera_ray;
    // The previous vertex and the pdf its BRDF sampled `ray` with (Lambert
    // has no delta lobe, so light sampling always competes).
    let mut prev: Option<(Hit, f32)> = None;
    let within = |segments: u32| pt.max_depth == 0 || segments <= pt.max_depth;
    let mut depth = 1u32;
    let sample_lights = pt.strategy != Strategy::Bsdf;
    // A path that escapes ends: the kernel's scenes have no environment.
    while let Some(c) = closest_hit(world, &ray) {
        let hit = Hit {
            c,
            frame: Frame::from_normal(c.ns),
        }
        .facing(-ray.d);
        if hit.is_light() {
            let w = match &prev {
                None => 1.0,
                Some((from, pdf)) => {
                    let q = if sample_lights {
                        light_pdf_of(world, &from.c, &hit.c)
                    } else {
                        0.0
                    };
                    pt.strategy.bsdf_weight(*pdf, q)
                }
            };
            if w > 0.0 {
                l += beta * hit.le() * w;
            }
        }
        let Some(kd) = lambert(world, &hit.c) else {
            break;
        };
        let wo = hit.to_local(-ray.d);
        let q_cont = if depth < pt.rr_depth {
            1.0
        } else {
            match pt.rr {
                Roulette::Fixed(q) => q,
                Roulette::Throughput => beta.r.max(beta.g).max(beta.b).min(0.95),
            }
        };
        let rr_active = q_cont < 1.0;
        let q_rr = if rr_active && pt.rr_in_mis {
            q_cont
        } else {
            1.0
        };

        // Explicit light connection.
        if sample_lights
            && within(depth + 1)
            && let Some(ls) = light_sample(world, &hit.c, s.next_u3())
        {
            let wi = hit.to_local(ls.wi);
            let f = if agrees_with_face(&hit, wi, ls.wi) && wo.z * wi.z > 0.0 {
                kd * FRAC_1_PI
            } else {
                Rgb::BLACK
            };
            if !f.is_black() && !blocked(world, hit.spawn_origin(ls.wi), ls.wi, ls.tmax) {
                let pdf = if wo.z * wi.z > 0.0 {
                    wi.z.abs() * FRAC_1_PI
                } else {
                    0.0
                };
                let w = pt.strategy.light_weight(ls.pdf, pdf * q_rr);
                l += beta * f * ls.le * (wi.z.abs() * w / ls.pdf);
            }
        }

        // Continue the path by sampling the BRDF.
        if !within(depth + 1) {
            break;
        }
        let (u_bsdf, u_rr) = s.next_u3_and_1d();
        if wo.z == 0.0 {
            break;
        }
        let mut wi = cosine_hemisphere(u_bsdf.u1, u_bsdf.u2);
        if wo.z < 0.0 {
            wi.z = -wi.z;
        }
        let pdf = wi.z.abs() * FRAC_1_PI;
        if !(pdf > 0.0) || kd.is_black() {
            break;
        }
        let wi_world = hit.to_world(wi);
        if !agrees_with_face(&hit, wi, wi_world) {
            break;
        }
        beta *= kd;
        if rr_active {
            if !(u_rr < q_cont) {
                break;
            }
            beta = beta / q_cont;
        }
        prev = Some((hit, pdf * q_rr));
        ray = hit.spawn_ray(wi_world);
        depth += 1;
    }
    l
}

/// Kd of the surface `hit` is on, or `None` if it only emits.
#[inline]
fn lambert(world: &World, hit: &HitC) -> Option<Rgb> {
    let surface = world.attrs[hit.prim as usize].surface;
    world.surfaces[surface as usize].lambert
}

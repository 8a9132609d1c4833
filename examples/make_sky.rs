//! Writes `scenes/sky.exr`, the environment map snell ships: an analytic
//! clear sky (a zenith-to-horizon gradient, a glow around the sun, a sun
//! disc of 2° radius) over a grey-brown ground, 512 × 256 texels in
//! Mitsuba's equirectangular layout (row 0 at +Y, u = atan2(x, −z)/2π),
//! half-float RGB, ZIP-compressed.
//!
//! `cargo run --release --example make_sky -- scenes/sky.exr`

use exr::prelude::*;
use glam::Vec3;
use std::f32::consts::PI;

/// Sun elevation and azimuth (degrees; azimuth from +Z towards −X): high on
/// the left behind a camera that looks along −Z, so fronts are lit.
const SUN_ELEVATION: f32 = 35.0;
const SUN_AZIMUTH: f32 = 40.0;
/// Angular radius of the sun disc, radians (4× the real sun's, so a path
/// tracer finds it by BRDF sampling too).
const SUN_RADIUS: f32 = 2.0 * PI / 180.0;

fn smoothstep(e0: f32, e1: f32, x: f32) -> f32 {
    let t = ((x - e0) / (e1 - e0)).clamp(0.0, 1.0);
    t * t * (3.0 - 2.0 * t)
}

/// Radiance arriving from direction `d` (unit, +Y up).
fn sky(d: Vec3, sun: Vec3) -> Vec3 {
    let zenith = Vec3::new(0.18, 0.32, 0.75);
    let horizon = Vec3::new(0.78, 0.84, 0.95);
    let ground = Vec3::new(0.30, 0.27, 0.23);
    let up = d.y.max(0.0).sqrt();
    let air = horizon.lerp(zenith, up);
    let angle = d.dot(sun).clamp(-1.0, 1.0).acos();
    let glow =
        Vec3::new(1.0, 0.85, 0.6) * (0.8 * (-angle / 0.12).exp() + 0.15 * (-angle / 0.6).exp());
    // The ground meets the sky over a few degrees, not at a step.
    let l = ground.lerp(air + glow, smoothstep(-0.04, 0.02, d.y));
    let disc = 1.0 - smoothstep(SUN_RADIUS * 0.8, SUN_RADIUS, angle);
    l + Vec3::new(1.0, 0.93, 0.85) * (1200.0 * disc)
}

fn main() {
    let path = std::env::args()
        .nth(1)
        .unwrap_or_else(|| "scenes/sky.exr".into());
    let (w, h) = (512usize, 256usize);
    let (el, az) = (SUN_ELEVATION.to_radians(), SUN_AZIMUTH.to_radians());
    let sun = Vec3::new(-az.sin() * el.cos(), el.sin(), az.cos() * el.cos());
    // Average the analytic sky over 4 × 4 points per texel: a texel holds
    // the mean of its solid angle, so the sun's edge is not aliased.
    let texel = |x: usize, y: usize| {
        let mut sum = Vec3::ZERO;
        for k in 0..16 {
            let u = (x as f32 + ((k % 4) as f32 + 0.5) / 4.0) / w as f32;
            let v = (y as f32 + ((k / 4) as f32 + 0.5) / 4.0) / h as f32;
            let (theta, phi) = (PI * v, 2.0 * PI * u);
            let d = Vec3::new(
                theta.sin() * phi.sin(),
                theta.cos(),
                -theta.sin() * phi.cos(),
            );
            sum += sky(d, sun);
        }
        sum / 16.0
    };
    let channels = SpecificChannels::rgb(|p: Vec2<usize>| {
        let c = texel(p.x(), p.y());
        (f16::from_f32(c.x), f16::from_f32(c.y), f16::from_f32(c.z))
    });
    let layer = Layer::new(
        (w, h),
        LayerAttributes::named("sky"),
        Encoding::SMALL_LOSSLESS,
        channels,
    );
    Image::from_layer(layer)
        .write()
        .to_file(&path)
        .unwrap_or_else(|e| panic!("cannot write {path}: {e}"));
    println!("wrote {path} ({w} × {h}); sun at {sun:?}");
}

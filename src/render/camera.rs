//! The seed's pinhole camera: primary rays through jittered pixel positions.

use crate::scene::Camera;
use glam::Vec3;
use snell_plugin::{Ray, V3};

/// A camera prepared for one image size.
#[derive(Clone, Copy, Debug)]
pub struct PixelCamera {
    eye: Vec3,
    x: Vec3,
    y: Vec3,
    z: Vec3,
    width: f32,
    height: f32,
}

impl PixelCamera {
    /// Prepares `cam` for a `width × height` image (`rx = ry W / H`).
    pub fn new(cam: &Camera, width: u32, height: u32) -> PixelCamera {
        let ry = cam.ry;
        let rx = ry * width as f32 / height as f32;
        PixelCamera {
            eye: cam.eye,
            x: cam.rotation * Vec3::X * rx,
            y: cam.rotation * Vec3::Y * ry,
            z: cam.rotation * Vec3::Z,
            width: width as f32,
            height: height as f32,
        }
    }

    /// The ray through image position `(px, py)` in pixels; row 0 is the top.
    #[inline]
    pub fn ray(&self, px: f32, py: f32) -> Ray {
        let dx = 2.0 * px / self.width - 1.0;
        let dy = 1.0 - 2.0 * py / self.height;
        let d = (self.x * dx + self.y * dy - self.z).normalize();
        Ray {
            o: V3::new(self.eye.x, self.eye.y, self.eye.z),
            d: V3::new(d.x, d.y, d.z),
            tmax: f32::INFINITY,
        }
    }
}

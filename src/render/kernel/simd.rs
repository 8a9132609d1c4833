//! Eight lanes of `f32` (the `wide` crate's `f32x8`: AVX where the build
//! targets it, two SSE registers on any x86-64) and of 3-vectors, with the
//! scalar code's operations in its order, so a lane holds exactly the bits
//! the scalar code computes.

use wide::f32x8;

/// Lanes of one scalar.
pub type F8 = f32x8;

/// Lanes of 3-vectors, one register per coordinate.
#[derive(Clone, Copy)]
pub struct V8 {
    /// x coordinates
    pub x: F8,
    /// y coordinates
    pub y: F8,
    /// z coordinates
    pub z: F8,
}

impl V8 {
    /// The same vector in every lane.
    #[inline(always)]
    pub fn splat(x: f32, y: f32, z: f32) -> V8 {
        V8 {
            x: F8::splat(x),
            y: F8::splat(y),
            z: F8::splat(z),
        }
    }
    /// `(x·x' + y·y') + z·z'`: glam's and `V3`'s order.
    #[inline(always)]
    pub fn dot(self, o: V8) -> F8 {
        self.x * o.x + self.y * o.y + self.z * o.z
    }
    /// Lane-wise difference.
    #[inline(always)]
    pub fn sub(self, o: V8) -> V8 {
        V8 {
            x: self.x - o.x,
            y: self.y - o.y,
            z: self.z - o.z,
        }
    }
    /// Lane-wise sum.
    #[inline(always)]
    pub fn add(self, o: V8) -> V8 {
        V8 {
            x: self.x + o.x,
            y: self.y + o.y,
            z: self.z + o.z,
        }
    }
    /// Each coordinate times `s`.
    #[inline(always)]
    pub fn scale(self, s: F8) -> V8 {
        V8 {
            x: self.x * s,
            y: self.y * s,
            z: self.z * s,
        }
    }
    /// Each coordinate over `s`.
    #[inline(always)]
    pub fn div(self, s: F8) -> V8 {
        V8 {
            x: self.x / s,
            y: self.y / s,
            z: self.z / s,
        }
    }
}

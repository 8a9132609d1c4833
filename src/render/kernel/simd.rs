//! Eight lanes of `f32` (the `wide` crate's `f32x8`: AVX where the build
//! targets it, two SSE registers on any x86-64) and of 3-vectors, with the
//! scalar code's operations in its order, so a lane holds exactly the bits
//! the scalar code computes.

use wide::{CmpEq, CmpGt, f32x8};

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

/// `snell_plugin::sampling::cosine_hemisphere` in eight lanes: each lane
/// takes both of the concentric map's branches and keeps the one the
/// scalar code takes, so it holds the scalar direction's bits.
#[inline(always)]
pub fn cosine_hemisphere(u1: F8, u2: F8) -> V8 {
    use std::f32::consts::PI;
    let (zero, one, two) = (F8::splat(0.0), F8::splat(1.0), F8::splat(2.0));
    let (a, b) = (two * u1 - one, two * u2 - one);
    let wide_a = (a * a).cmp_gt(b * b);
    let centre = a.cmp_eq(zero) & b.cmp_eq(zero);
    let r = centre.blend(zero, wide_a.blend(a, b));
    let phi = centre.blend(
        zero,
        wide_a.blend(
            F8::splat(PI / 4.0) * (b / a),
            F8::splat(PI / 2.0) - F8::splat(PI / 4.0) * (a / b),
        ),
    );
    let (sin, cos) = snell_plugin::sampling::sin_cos(phi);
    let (x, y) = (r * cos, r * sin);
    // `f32::max(v, 0)` is 0 for a NaN v: `wide`'s max keeps its receiver then.
    V8 {
        x,
        y,
        z: zero.max(one - x * x - y * y).sqrt(),
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use snell_plugin::sampling::cosine_hemisphere as scalar;

    /// Every lane holds the scalar warp's bits, at the concentric map's
    /// centre, on its diagonals and edges (where its branches meet), and
    /// at random numbers.
    #[test]
    fn cosine_hemisphere_lanes_are_the_scalar_warp() {
        let mut rng = snell_plugin::Sampler::for_pixel(3, 0, 0);
        let special = [
            0.0,
            0.5,
            1.0 - f32::EPSILON / 2.0,
            0.25,
            0.75,
            0.5f32.next_up(),
        ];
        let mut us: Vec<(f32, f32)> = special
            .iter()
            .flat_map(|&a| special.iter().map(move |&b| (a, b)))
            .collect();
        us.extend((0..40_000).map(|_| (rng.next_f32(), rng.next_f32())));
        for chunk in us.chunks(8) {
            let lane = |f: fn(&(f32, f32)) -> f32| {
                F8::from(std::array::from_fn::<f32, 8, _>(|k| {
                    f(&chunk[k % chunk.len()])
                }))
            };
            let v = cosine_hemisphere(lane(|u| u.0), lane(|u| u.1));
            let (x, y, z) = (v.x.to_array(), v.y.to_array(), v.z.to_array());
            for (k, &(u1, u2)) in chunk.iter().enumerate() {
                let want = scalar(u1, u2);
                assert_eq!(
                    [x[k], y[k], z[k]].map(f32::to_bits),
                    [want.x, want.y, want.z].map(f32::to_bits),
                    "u = ({u1}, {u2})"
                );
            }
        }
    }

    /// `sin_cos` in lanes is the scalar polynomial, bit for bit, over its
    /// whole range and at its ends.
    #[test]
    fn sin_cos_lanes_are_the_scalar_polynomial() {
        use snell_plugin::sampling::sin_cos;
        use std::f32::consts::PI;
        let xs: Vec<f32> = (0..=80_000)
            .map(|i| -PI + 2.0 * PI * i as f32 / 80_000.0)
            .chain([-PI, PI, 0.0, -0.0, 1e-30, -1e-30])
            .collect();
        for chunk in xs.chunks(8) {
            let x = F8::from(std::array::from_fn::<f32, 8, _>(|k| chunk[k % chunk.len()]));
            let (s, c) = sin_cos(x);
            let (s, c) = (s.to_array(), c.to_array());
            for (k, &x) in chunk.iter().enumerate() {
                let (ws, wc) = sin_cos(x);
                assert_eq!(
                    (s[k].to_bits(), c[k].to_bits()),
                    (ws.to_bits(), wc.to_bits()),
                    "x = {x}"
                );
            }
        }
    }
}

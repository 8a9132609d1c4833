//! The per-sample random stream: PCG32 (O'Neill 2014).
//!
//! Every (pixel, pass) pair gets its own stream derived from the render seed,
//! so an image does not depend on thread count or scheduling, and passes can
//! be split across processes and merged.

use crate::abi::{SamplerC, U3};

/// A PCG32 random stream.
#[derive(Clone, Copy, Debug)]
pub struct Sampler {
    state: u64,
    inc: u64,
}

/// SplitMix64 finaliser: decorrelates nearby seeds.
#[inline]
fn mix64(mut z: u64) -> u64 {
    z = (z ^ (z >> 30)).wrapping_mul(0xbf58_476d_1ce4_e5b9);
    z = (z ^ (z >> 27)).wrapping_mul(0x94d0_49bb_1331_11eb);
    z ^ (z >> 31)
}

impl Sampler {
    /// The stream of sample `pass` of pixel `pixel` for a render seeded with `seed`.
    pub fn for_pixel(seed: u64, pixel: u64, pass: u64) -> Sampler {
        let a = mix64(seed ^ 0x9e37_79b9_7f4a_7c15);
        let b = mix64(a ^ pixel.wrapping_mul(0xd6e8_feb8_6659_fd93));
        let c = mix64(b ^ pass.wrapping_mul(0xa076_1d64_78bd_642f));
        let mut s = Sampler {
            state: 0,
            inc: (mix64(c ^ 0x5851_f42d_4c95_7f2d) << 1) | 1,
        };
        s.next_u32();
        s.state = s.state.wrapping_add(c);
        s.next_u32();
        s
    }

    /// Next 32 random bits.
    #[inline]
    pub fn next_u32(&mut self) -> u32 {
        let old = self.state;
        self.state = old
            .wrapping_mul(6_364_136_223_846_793_005)
            .wrapping_add(self.inc);
        let xorshifted = (((old >> 18) ^ old) >> 27) as u32;
        let rot = (old >> 59) as u32;
        xorshifted.rotate_right(rot)
    }

    /// Uniform in `[0, 1)`, never 1.
    #[inline]
    pub fn next_f32(&mut self) -> f32 {
        (self.next_u32() >> 8) as f32 * (1.0 / 16_777_216.0)
    }

    /// Two uniforms.
    #[inline]
    pub fn next_2d(&mut self) -> (f32, f32) {
        (self.next_f32(), self.next_f32())
    }

    /// Three uniforms, as the ABI passes them.
    #[inline]
    pub fn next_u3(&mut self) -> U3 {
        U3 {
            u1: self.next_f32(),
            u2: self.next_f32(),
            u3: self.next_f32(),
        }
    }

    /// The ABI form of this stream.
    pub fn to_c(self) -> SamplerC {
        SamplerC {
            state: self.state,
            inc: self.inc,
        }
    }

    /// A stream from its ABI form.
    pub fn from_c(c: SamplerC) -> Sampler {
        Sampler {
            state: c.state,
            inc: c.inc | 1,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn streams_are_uniform_and_distinct() {
        let mut s = Sampler::for_pixel(1, 0, 0);
        let n = 200_000;
        let mut bins = [0u32; 10];
        let mut sum = 0.0f64;
        for _ in 0..n {
            let u = s.next_f32();
            assert!((0.0..1.0).contains(&u));
            bins[(u * 10.0) as usize] += 1;
            sum += u as f64;
        }
        // mean within 5 standard errors of 1/2 (sd of U(0,1) is 1/sqrt(12))
        let se = (1.0 / 12.0f64).sqrt() / (n as f64).sqrt();
        assert!((sum / n as f64 - 0.5).abs() < 5.0 * se);
        // chi-square with 9 dof: 99.99% quantile is about 33.7
        let e = n as f64 / 10.0;
        let chi2: f64 = bins.iter().map(|&b| (b as f64 - e).powi(2) / e).sum();
        assert!(chi2 < 33.7, "chi2 = {chi2}");
        let a = Sampler::for_pixel(1, 5, 3).next_u32();
        let b = Sampler::for_pixel(1, 5, 4).next_u32();
        let c = Sampler::for_pixel(1, 6, 3).next_u32();
        let d = Sampler::for_pixel(2, 5, 3).next_u32();
        assert!(a != b && a != c && a != d);
    }
}

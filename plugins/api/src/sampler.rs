//! The per-sample random numbers: an Owen-scrambled Sobol sequence
//! (Burley 2020, through the `sobol_burley` crate) or independent PCG32
//! numbers (O'Neill 2014).
//!
//! Every (pixel, pass) pair gets its own stream derived from the render seed,
//! so an image does not depend on thread count or scheduling, and passes can
//! be split across processes and merged.
//!
//! With Sobol, pass `i` of a pixel is point `i` of that pixel's own
//! scrambled sequence, so the passes of a pixel stratify each other: error
//! falls faster than the independent 1/√N where the integrand is smooth
//! (soft shadows, the first bounces). Each request (a 1-, 2- or 3-D
//! sample) takes the first dimensions of its own 4-D Sobol set, scrambled
//! and shuffled with its own seed (Burley's "padding"): the best-stratified
//! dimensions every time, and no limit on path length. The sequence has
//! 2¹⁶ points; later passes continue in a fresh independent scramble per
//! block of 2¹⁶, so any pass count stays unbiased.

use crate::abi::{SAMPLER_INDEPENDENT, SAMPLER_SOBOL, SamplerC, U3};
use sobol_burley::parts::{hash, owen_scramble_rev, sobol_rev};
use std::sync::OnceLock;

mod lanes;
pub use lanes::{REQUEST_LANES, next_u3_and_1d_lanes, next_u3_lanes};

/// Which numbers a [`Sampler`] draws.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Default)]
pub enum SamplerKind {
    /// independent uniform numbers (PCG32)
    Independent,
    /// Owen-scrambled Sobol points, one per pass (the default)
    #[default]
    Sobol,
}

/// The random numbers of one camera sample.
#[derive(Clone, Copy, Debug)]
pub struct Sampler {
    state: u64,
    inc: u64,
    /// the pixel's scramble seed
    seed: u32,
    /// the point of the pixel's sequence: the pass
    index: u32,
    /// requests drawn so far: the next 4-D set
    set: u32,
    kind: SamplerKind,
    /// `index` within its block, bit-reversed (derived, not in the ABI form)
    index_rev: u32,
}

/// The bit-reversed position of point `index` within its block of 2¹⁶.
#[inline]
fn block_rev(index: u32) -> u32 {
    (index & ((1 << SOBOL_BITS) - 1)).reverse_bits()
}

/// SplitMix64 finaliser: decorrelates nearby seeds.
#[inline]
fn mix64(mut z: u64) -> u64 {
    z = (z ^ (z >> 30)).wrapping_mul(0xbf58_476d_1ce4_e5b9);
    z = (z ^ (z >> 27)).wrapping_mul(0x94d0_49bb_1331_11eb);
    z ^ (z >> 31)
}

/// Points in one Sobol block.
const SOBOL_BITS: u32 = 16;

/// The first four Sobol dimensions of the low and of the high byte of a
/// 16-bit (bit-reversed) index, as `sobol_burley::parts::sobol_rev`
/// computes them. Sobol points are linear over GF(2), so a point is the XOR
/// of its two bytes' entries: two lookups in 4 KiB (which stay in L1)
/// replace the per-bit loop that made `sobol_burley::sample_4d` cost 45 ns
/// on this machine's baseline x86-64 build, and give the very same numbers.
/// (A 512 KiB table of whole indices missed the cache on half its lookups.)
fn sobol_table() -> &'static [[[u16; 4]; 256]; 2] {
    static TABLE: OnceLock<[[[u16; 4]; 256]; 2]> = OnceLock::new();
    TABLE.get_or_init(|| {
        std::array::from_fn(|half| {
            std::array::from_fn(|k| {
                let key = (k as u32) << (16 + 8 * half);
                // With 2¹⁶ points the values have 16 significant bits.
                std::array::from_fn(|d| sobol_rev(key, d as u32) as u16)
            })
        })
    })
}

/// Each byte bit-reversed: x86-64 has no bit-reversal instruction, and
/// `u32::reverse_bits` costs about 15 instructions.
const REV8: [u8; 256] = {
    let mut t = [0u8; 256];
    let mut i = 0;
    while i < 256 {
        t[i] = (i as u8).reverse_bits();
        i += 1;
    }
    t
};

/// `u32_to_f32_norm(n_rev.reverse_bits())` from three byte lookups: the
/// float keeps 23 bits, the reversal of `n_rev`'s low 23.
#[inline(always)]
fn rev_to_f32(n_rev: u32) -> f32 {
    let top24 = (REV8[(n_rev & 0xff) as usize] as u32) << 16
        | (REV8[((n_rev >> 8) & 0xff) as usize] as u32) << 8
        | REV8[((n_rev >> 16) & 0xff) as usize] as u32;
    f32::from_bits((top24 >> 1) | 0x3f80_0000) - 1.0
}

/// The first `N` of `sobol_burley::sample_4d(index, 0, seed)` (index <
/// 2¹⁶, passed bit-reversed) through [`sobol_table`]: only the dimensions
/// asked for are scrambled (each costs a hash and a bit reversal).
#[inline]
fn sobol_nd<const N: usize>(index_rev: u32, seed: u32) -> [f32; N] {
    // Shuffle the index, then Owen-scramble each dimension: the crate's
    // own steps and constants, so results match it bit for bit.
    let shuffled_rev = owen_scramble_rev(index_rev, hash(seed ^ 0x79c6_8e4a));
    let t = sobol_table();
    let (lo, hi) = (
        t[0][((shuffled_rev >> 16) & 0xff) as usize],
        t[1][(shuffled_rev >> 24) as usize],
    );
    let seed = seed.wrapping_mul(0x9c8f_2d3b);
    let lane = [0x912f_69ba, 0x174f_18ab, 0x691e_72ca, 0xb40c_c1b8u32];
    std::array::from_fn(|d| {
        let sobol = (lo[d] ^ hi[d]) as u32;
        rev_to_f32(owen_scramble_rev(sobol, hash(seed ^ lane[d])))
    })
}

impl Sampler {
    /// Independent numbers for sample `pass` of pixel `pixel` of a render seeded with `seed`.
    pub fn for_pixel(seed: u64, pixel: u64, pass: u64) -> Sampler {
        Sampler::new(SamplerKind::Independent, seed, pixel, pass)
    }

    /// The numbers of `kind` for sample `pass` of pixel `pixel` of a render seeded with `seed`.
    pub fn new(kind: SamplerKind, seed: u64, pixel: u64, pass: u64) -> Sampler {
        let a = mix64(seed ^ 0x9e37_79b9_7f4a_7c15);
        let b = mix64(a ^ pixel.wrapping_mul(0xd6e8_feb8_6659_fd93));
        let c = mix64(b ^ pass.wrapping_mul(0xa076_1d64_78bd_642f));
        let index = pass.min(u32::MAX as u64) as u32;
        let mut s = Sampler {
            state: 0,
            inc: (mix64(c ^ 0x5851_f42d_4c95_7f2d) << 1) | 1,
            // The scramble belongs to the pixel, not the pass: all passes
            // of a pixel are points of one sequence.
            seed: (b >> 32) as u32,
            index,
            set: 0,
            kind,
            index_rev: block_rev(index),
        };
        s.next_u32();
        s.state = s.state.wrapping_add(c);
        s.next_u32();
        s
    }

    /// The first `N` dimensions of the next 4-D set of this sample's Sobol point.
    #[inline]
    fn next_set<const N: usize>(&mut self) -> [f32; N] {
        sobol_nd(self.index_rev, self.next_key())
    }

    /// The scramble key of the next 4-D set (advancing to the one after).
    #[inline]
    fn next_key(&mut self) -> u32 {
        let block = (self.index >> SOBOL_BITS) as u64;
        let key = mix64(
            ((self.seed as u64) << 32 | self.set as u64)
                ^ block.wrapping_mul(0x9e37_79b9_7f4a_7c15),
        );
        self.set = self.set.wrapping_add(1);
        key as u32
    }

    /// Next 32 random bits (always independent: for choices, not integrands).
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

    /// An independent uniform in `[0, 1)`.
    #[inline]
    fn independent(&mut self) -> f32 {
        (self.next_u32() >> 8) as f32 * (1.0 / 16_777_216.0)
    }

    /// Uniform in `[0, 1)`, never 1.
    #[inline]
    pub fn next_f32(&mut self) -> f32 {
        match self.kind {
            SamplerKind::Sobol => self.next_set::<1>()[0],
            SamplerKind::Independent => self.independent(),
        }
    }

    /// Two uniforms, stratified together.
    #[inline]
    pub fn next_2d(&mut self) -> (f32, f32) {
        match self.kind {
            SamplerKind::Sobol => {
                let [a, b] = self.next_set();
                (a, b)
            }
            SamplerKind::Independent => (self.independent(), self.independent()),
        }
    }

    /// Three uniforms, stratified together, as the ABI passes them.
    #[inline]
    pub fn next_u3(&mut self) -> U3 {
        match self.kind {
            SamplerKind::Sobol => {
                let [u1, u2, u3] = self.next_set();
                U3 { u1, u2, u3 }
            }
            SamplerKind::Independent => U3 {
                u1: self.independent(),
                u2: self.independent(),
                u3: self.independent(),
            },
        }
    }

    /// Three uniforms for a direction and a fourth for a choice after it
    /// (say, Russian roulette), all four stratified together: one request.
    #[inline]
    pub fn next_u3_and_1d(&mut self) -> (U3, f32) {
        match self.kind {
            SamplerKind::Sobol => {
                let [u1, u2, u3, u4] = self.next_set();
                (U3 { u1, u2, u3 }, u4)
            }
            SamplerKind::Independent => (self.next_u3(), self.independent()),
        }
    }

    /// The ABI form of this stream.
    pub fn to_c(self) -> SamplerC {
        SamplerC {
            state: self.state,
            inc: self.inc,
            seed: self.seed,
            index: self.index,
            set: self.set,
            kind: match self.kind {
                SamplerKind::Sobol => SAMPLER_SOBOL,
                SamplerKind::Independent => SAMPLER_INDEPENDENT,
            },
        }
    }

    /// A stream from its ABI form; a kind this build does not know is
    /// refused (as `Err(kind)`), never drawn as some other numbers.
    pub fn from_c(c: SamplerC) -> Result<Sampler, u32> {
        let kind = match c.kind {
            SAMPLER_SOBOL => SamplerKind::Sobol,
            SAMPLER_INDEPENDENT => SamplerKind::Independent,
            k => return Err(k),
        };
        Ok(Sampler {
            state: c.state,
            inc: c.inc | 1,
            seed: c.seed,
            index: c.index,
            set: c.set,
            kind,
            index_rev: block_rev(c.index),
        })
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

    /// The passes of one pixel stratify each 2-D request: 256 Sobol points
    /// put exactly one point in each cell of a 16×16 grid (a (0,2)-net),
    /// for the camera jitter and for a later request alike.
    #[test]
    fn sobol_passes_stratify_each_request() {
        for request in [0usize, 5] {
            let mut cells = [0u32; 256];
            for pass in 0..256 {
                let mut s = Sampler::new(SamplerKind::Sobol, 9, 1234, pass);
                for _ in 0..request {
                    s.next_u3();
                }
                let (a, b) = s.next_2d();
                assert!((0.0..1.0).contains(&a) && (0.0..1.0).contains(&b));
                cells[(a * 16.0) as usize * 16 + (b * 16.0) as usize] += 1;
            }
            assert!(
                cells.iter().all(|&c| c == 1),
                "request {request}: {cells:?}"
            );
        }
    }

    /// The table path returns exactly what `sobol_burley` computes.
    #[test]
    fn sobol_table_matches_the_crate() {
        for seed in [0u32, 1, 0xdead_beef, 77_777] {
            for index in (0..1u32 << 16).step_by(97).chain([65_535]) {
                assert_eq!(
                    sobol_nd::<4>(index.reverse_bits(), seed),
                    sobol_burley::sample_4d(index, 0, seed),
                    "index {index}, seed {seed}"
                );
            }
        }
    }

    /// A kind from a newer contract is refused by name, not drawn as
    /// independent numbers.
    #[test]
    fn an_unknown_kind_is_refused() {
        let mut c = Sampler::new(SamplerKind::Sobol, 1, 2, 3).to_c();
        c.kind = 7;
        assert_eq!(Sampler::from_c(c).err(), Some(7));
    }

    /// Past the 2¹⁶ points of one sequence, and across pixels, the numbers
    /// stay uniform (mean within 5 standard errors of 1/2) and the ABI form
    /// round-trips.
    #[test]
    fn sobol_is_uniform_across_blocks_and_pixels() {
        let mut sum = 0.0f64;
        let n = 40_000u64;
        for i in 0..n {
            let mut s = Sampler::new(SamplerKind::Sobol, 3, i % 97, (1 << 16) - 20_000 + i);
            s.next_2d();
            let mut t = Sampler::from_c(s.to_c()).unwrap();
            let u = t.next_f32();
            assert_eq!(u, s.next_f32());
            sum += u as f64;
        }
        let se = (1.0 / 12.0f64).sqrt() / (n as f64).sqrt();
        assert!((sum / n as f64 - 0.5).abs() < 5.0 * se);
        let a = Sampler::new(SamplerKind::Sobol, 1, 5, 3).next_f32();
        let b = Sampler::new(SamplerKind::Sobol, 1, 6, 3).next_f32();
        let c = Sampler::new(SamplerKind::Sobol, 2, 5, 3).next_f32();
        assert!(a != b && a != c);
    }
}

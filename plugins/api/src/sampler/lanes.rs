//! Eight samples' next requests at once: the Owen scrambles and bit
//! reversals of [`super::sobol_nd`] in the 32-bit lanes of AVX2 registers
//! (picked at run time; elsewhere one sample at a time). Integer
//! arithmetic is exact, so every lane is the scalar request bit for bit.

use super::{Sampler, SamplerKind, sobol_nd};
use crate::abi::U3;

/// Samples whose requests are drawn together.
pub const REQUEST_LANES: usize = 8;

/// Short for [`REQUEST_LANES`] inside this module.
const LANES: usize = REQUEST_LANES;

/// A Sobol request of one sample: its point and the request's scramble key.
#[derive(Clone, Copy, Default)]
struct Request {
    index_rev: u32,
    key: u32,
}

impl Sampler {
    /// The next request of a Sobol sample (advancing it), `None` for
    /// independent numbers.
    #[inline]
    fn sobol_request(&mut self) -> Option<Request> {
        (self.kind == SamplerKind::Sobol).then(|| Request {
            index_rev: self.index_rev,
            key: self.next_key(),
        })
    }
}

/// [`Sampler::next_u3`] of each sample given (lanes left `None` get zeros).
#[inline]
pub fn next_u3_lanes(samplers: [Option<&mut Sampler>; LANES]) -> [U3; LANES] {
    let mut out = [U3::default(); LANES];
    let (sets, sobol) = next_sets::<3>(samplers, |k, s| out[k] = s.next_u3());
    for k in (0..LANES).filter(|k| sobol & (1 << k) != 0) {
        out[k] = u3(&sets, k);
    }
    out
}

/// [`Sampler::next_u3_and_1d`] of each sample given (lanes left `None` get zeros).
#[inline]
pub fn next_u3_and_1d_lanes(samplers: [Option<&mut Sampler>; LANES]) -> [(U3, f32); LANES] {
    let mut out = [(U3::default(), 0.0); LANES];
    let (sets, sobol) = next_sets::<4>(samplers, |k, s| out[k] = s.next_u3_and_1d());
    for k in (0..LANES).filter(|k| sobol & (1 << k) != 0) {
        out[k] = (u3(&sets, k), sets[3][k]);
    }
    out
}

/// Lane `k` of the first three dimensions of `sets`.
#[inline(always)]
fn u3(sets: &[[f32; LANES]], k: usize) -> U3 {
    U3 {
        u1: sets[0][k],
        u2: sets[1][k],
        u3: sets[2][k],
    }
}

/// The next `N`-D sets of the Sobol samples among `samplers` (dimension by
/// dimension, a lane per sample), and the mask of their lanes; the others
/// draw through `independent`.
#[inline]
fn next_sets<const N: usize>(
    samplers: [Option<&mut Sampler>; LANES],
    mut independent: impl FnMut(usize, &mut Sampler),
) -> ([[f32; LANES]; N], u32) {
    // A 4-D Sobol set serves requests of at most four dimensions.
    const { assert!(N >= 1 && N <= 4) };
    let mut requests = [Request::default(); LANES];
    let mut sobol = 0u32;
    for (k, s) in samplers.into_iter().enumerate() {
        let Some(s) = s else { continue };
        match s.sobol_request() {
            Some(r) => {
                requests[k] = r;
                sobol |= 1 << k;
            }
            None => independent(k, s),
        }
    }
    #[cfg(target_arch = "x86_64")]
    if sobol.count_ones() > 1 && std::arch::is_x86_feature_detected!("avx2") {
        // SAFETY: AVX2 was just detected.
        return (unsafe { avx2::sobol_lanes(&requests) }, sobol);
    }
    let mut sets = [[0.0; LANES]; N];
    for k in (0..LANES).filter(|k| sobol & (1 << k) != 0) {
        let set: [f32; N] = sobol_nd(requests[k].index_rev, requests[k].key);
        for d in 0..N {
            sets[d][k] = set[d];
        }
    }
    (sets, sobol)
}

#[cfg(target_arch = "x86_64")]
mod avx2 {
    use super::super::sobol_table;
    use super::{LANES, Request};
    use std::arch::x86_64::*;

    /// Each nibble bit-reversed, in the low nibble of a byte.
    const REV4_LOW: [u8; 16] = rev4_table(0);
    /// Each nibble bit-reversed, in the high nibble of a byte.
    const REV4_HIGH: [u8; 16] = rev4_table(4);

    /// The nibbles' bit reversals, shifted left by `shift`.
    const fn rev4_table(shift: u32) -> [u8; 16] {
        let mut t = [0u8; 16];
        let mut i = 0;
        while i < 16 {
            t[i] = ((i as u8).reverse_bits() >> 4) << shift;
            i += 1;
        }
        t
    }

    /// `sobol_burley::parts::hash` in each lane.
    #[target_feature(enable = "avx2")]
    #[inline]
    fn hash(n: __m256i) -> __m256i {
        let n = _mm256_xor_si256(n, _mm256_set1_epi32(0xe6fe_3bebu32 as i32));
        let n = _mm256_xor_si256(n, _mm256_srli_epi32::<16>(n));
        let n = _mm256_mullo_epi32(n, _mm256_set1_epi32(0x7feb_352d));
        let n = _mm256_xor_si256(n, _mm256_srli_epi32::<15>(n));
        let n = _mm256_mullo_epi32(n, _mm256_set1_epi32(0x846c_a68bu32 as i32));
        _mm256_xor_si256(n, _mm256_srli_epi32::<16>(n))
    }

    /// `sobol_burley::parts::owen_scramble_rev` in each lane.
    #[target_feature(enable = "avx2")]
    #[inline]
    fn owen_scramble_rev(n: __m256i, scramble: __m256i) -> __m256i {
        let mul = |a, c: u32| _mm256_mullo_epi32(a, _mm256_set1_epi32(c as i32));
        let n = _mm256_xor_si256(n, mul(n, 0x3d20_adea));
        let n = _mm256_add_epi32(n, scramble);
        let odd = _mm256_or_si256(_mm256_srli_epi32::<16>(scramble), _mm256_set1_epi32(1));
        let n = _mm256_mullo_epi32(n, odd);
        let n = _mm256_xor_si256(n, mul(n, 0x0552_6c56));
        _mm256_xor_si256(n, mul(n, 0x53a2_2864))
    }

    /// `super::super::rev_to_f32` in each lane: the top 24 bits of the
    /// lane's bit reversal as a float in [0, 1) (nibbles reversed by table
    /// lookup, then the bytes of each lane swapped).
    #[target_feature(enable = "avx2")]
    #[inline]
    fn rev_to_f32(n: __m256i) -> __m256 {
        let rev4 = |t: &[u8; 16]| {
            // SAFETY: a 16-byte load from a 16-byte array.
            _mm256_broadcastsi128_si256(unsafe { _mm_loadu_si128(t.as_ptr() as *const __m128i) })
        };
        let low = _mm256_set1_epi8(0x0f);
        let lo = _mm256_and_si256(n, low);
        let hi = _mm256_and_si256(_mm256_srli_epi32::<4>(n), low);
        let bytes = _mm256_or_si256(
            _mm256_shuffle_epi8(rev4(&REV4_HIGH), lo),
            _mm256_shuffle_epi8(rev4(&REV4_LOW), hi),
        );
        let swap = _mm256_setr_epi8(
            3, 2, 1, 0, 7, 6, 5, 4, 11, 10, 9, 8, 15, 14, 13, 12, 3, 2, 1, 0, 7, 6, 5, 4, 11, 10,
            9, 8, 15, 14, 13, 12,
        );
        let top24 = _mm256_srli_epi32::<8>(_mm256_shuffle_epi8(bytes, swap));
        let bits = _mm256_or_si256(
            _mm256_srli_epi32::<1>(top24),
            _mm256_set1_epi32(0x3f80_0000),
        );
        _mm256_sub_ps(_mm256_castsi256_ps(bits), _mm256_set1_ps(1.0))
    }

    /// [`super::sobol_nd`] of each request, dimension by dimension.
    ///
    /// # Safety
    /// The CPU must support AVX2.
    #[target_feature(enable = "avx2")]
    pub(super) unsafe fn sobol_lanes<const N: usize>(
        requests: &[Request; LANES],
    ) -> [[f32; LANES]; N] {
        let lanes = |f: &dyn Fn(&Request) -> u32| {
            let v: [u32; LANES] = std::array::from_fn(|k| f(&requests[k]));
            // SAFETY: a 32-byte load from a 32-byte array.
            unsafe { _mm256_loadu_si256(v.as_ptr() as *const __m256i) }
        };
        let (index_rev, key) = (lanes(&|r| r.index_rev), lanes(&|r| r.key));
        // The point's place in its shuffled sequence, then its Sobol
        // numbers: the XOR of the entries of its two bytes, each entry
        // two words of two dimensions.
        let shuffle = hash(_mm256_xor_si256(key, _mm256_set1_epi32(0x79c6_8e4a)));
        let shuffled = owen_scramble_rev(index_rev, shuffle);
        let table = sobol_table().as_ptr() as *const i32;
        // Word offsets of the entries (two words each): bits 16–23's in
        // the first table, bits 24–31's in the second, 256 entries on.
        let lo = _mm256_slli_epi32::<1>(_mm256_and_si256(
            _mm256_srli_epi32::<16>(shuffled),
            _mm256_set1_epi32(0xff),
        ));
        let hi = _mm256_add_epi32(
            _mm256_slli_epi32::<1>(_mm256_srli_epi32::<24>(shuffled)),
            _mm256_set1_epi32(512),
        );
        let words = |half: i32| {
            let at = |i: __m256i| {
                // SAFETY: offsets are at most 1022, plus `half` ≤ 1: at most
                // word 1023 of the table's 1024.
                unsafe { _mm256_i32gather_epi32::<4>(table.add(half as usize), i) }
            };
            _mm256_xor_si256(at(lo), at(hi))
        };
        let pairs = [
            words(0),
            if N > 2 {
                words(1)
            } else {
                _mm256_setzero_si256()
            },
        ];
        let seed = _mm256_mullo_epi32(key, _mm256_set1_epi32(0x9c8f_2d3bu32 as i32));
        let dim_key = [0x912f_69bau32, 0x174f_18ab, 0x691e_72ca, 0xb40c_c1b8];
        let mut out = [[0.0f32; LANES]; N];
        for (d, out) in out.iter_mut().enumerate() {
            let pair = pairs[d / 2];
            let v = if d % 2 == 0 {
                _mm256_and_si256(pair, _mm256_set1_epi32(0xffff))
            } else {
                _mm256_srli_epi32::<16>(pair)
            };
            let scramble = hash(_mm256_xor_si256(seed, _mm256_set1_epi32(dim_key[d] as i32)));
            // SAFETY: a 32-byte store into a 32-byte array.
            unsafe {
                _mm256_storeu_ps(out.as_mut_ptr(), rev_to_f32(owen_scramble_rev(v, scramble)))
            };
        }
        out
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Drawn eight at a time, every sample's requests are the ones it
    /// draws alone, bit for bit, with Sobol or independent numbers mixed
    /// in, in any lanes, across the 2¹⁶-point blocks.
    #[test]
    fn lanes_draw_each_samples_own_numbers() {
        let bits = |u: U3| [u.u1.to_bits(), u.u2.to_bits(), u.u3.to_bits()];
        for round in 0..2000u64 {
            let kind = |k: u64| {
                if (round + k).is_multiple_of(7) {
                    SamplerKind::Independent
                } else {
                    SamplerKind::Sobol
                }
            };
            let pass = |k: u64| match round % 3 {
                0 => round * 8 + k,
                1 => 65_530 + k,
                _ => (round * 2_654_435_761 + k * 97) % 300_000,
            };
            let mut alone: Vec<Sampler> = (0..8)
                .map(|k| Sampler::new(kind(k), round, k * 31 + round, pass(k)))
                .collect();
            let mut together = alone.clone();
            let skip = (round % 5) as usize;
            for step in 0..6 {
                let mut it = together.iter_mut().enumerate();
                let pick: [Option<&mut Sampler>; LANES] =
                    std::array::from_fn(|_| it.next().and_then(|(k, s)| (k != skip).then_some(s)));
                if step % 2 == 0 {
                    let got = next_u3_lanes(pick);
                    for k in (0..8).filter(|&k| k != skip) {
                        assert_eq!(
                            bits(got[k]),
                            bits(alone[k].next_u3()),
                            "round {round} lane {k}"
                        );
                    }
                } else {
                    let got = next_u3_and_1d_lanes(pick);
                    for k in (0..8).filter(|&k| k != skip) {
                        let want = alone[k].next_u3_and_1d();
                        assert_eq!(bits(got[k].0), bits(want.0), "round {round} lane {k}");
                        assert_eq!(got[k].1.to_bits(), want.1.to_bits());
                    }
                }
            }
            // The skipped lane drew nothing.
            assert_eq!(bits(together[skip].next_u3()), bits(alone[skip].next_u3()));
        }
    }
}

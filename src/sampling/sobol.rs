//! Owen-scrambled Sobol points (Burley 2020), the values of `sobol_burley`'s `sample` and
//! `sample_4d` bit for bit, with the Sobol matrix–vector product read from two byte tables
//! per set of four dimensions instead of a loop over the index's bits: the loop was about
//! 85 instructions of every point on the depth-of-field scenes. The hash, the scrambles
//! and the conversion are the crate's own functions.

use sobol_burley::parts::{
    hash, hash_int4, owen_scramble_int4_rev, owen_scramble_rev, sobol_rev, u32_to_f32_norm, Int4,
};
use std::sync::OnceLock;

/// Sets of four dimensions the sequence has.
pub const SETS: u32 = sobol_burley::NUM_DIMENSION_SETS_4D;

/// One set's product with the index's top byte (`high`) and with its second byte (`low`):
/// the product is linear over GF(2), so the two entries' xor is the whole product.
struct SetTable {
    high: [[u32; 4]; 256],
    low: [[u32; 4]; 256],
}

impl SetTable {
    fn new(set: u32) -> Box<SetTable> {
        let mut t = Box::new(SetTable {
            high: [[0; 4]; 256],
            low: [[0; 4]; 256],
        });
        for b in 0..256u32 {
            for k in 0..4 {
                t.high[b as usize][k] = sobol_rev(b << 24, 4 * set + k as u32);
                t.low[b as usize][k] = sobol_rev(b << 16, 4 * set + k as u32);
            }
        }
        t
    }

    /// The product with the top 16 bits of a reversed index (the sequence's 2¹⁶ points).
    #[inline(always)]
    fn product(&self, index_rev: u32) -> [u32; 4] {
        let (h, l) = (
            &self.high[(index_rev >> 24) as usize],
            &self.low[(index_rev >> 16 & 0xff) as usize],
        );
        [h[0] ^ l[0], h[1] ^ l[1], h[2] ^ l[2], h[3] ^ l[3]]
    }
}

/// Each set's table, built on its first use (8 KiB, a few tens of microseconds).
fn table(set: u32) -> &'static SetTable {
    static TABLES: [OnceLock<Box<SetTable>>; SETS as usize] =
        [const { OnceLock::new() }; SETS as usize];
    TABLES[set as usize].get_or_init(|| SetTable::new(set))
}

/// The index's place in the scrambled order, reversed (as the crate shuffles it).
#[inline(always)]
fn shuffled_rev(index: u32, seed: u32) -> u32 {
    owen_scramble_rev(index.reverse_bits(), hash(seed ^ 0x79c68e4a))
}

const SUB_DIMENSION_KEYS: [u32; 4] = [0x912f69ba, 0x174f18ab, 0x691e72ca, 0xb40cc1b8];

/// Dimension `dim` of point `index` (below 2¹⁶) of the sequence scrambled by `seed`.
#[inline]
pub fn sample(index: u32, dim: u32, seed: u32) -> f32 {
    let (set, k) = (dim >> 2, (dim & 3) as usize);
    let sobol = table(set).product(shuffled_rev(index, seed))[k];
    let scramble = set ^ seed.wrapping_mul(0x9c8f2d3b) ^ SUB_DIMENSION_KEYS[k];
    u32_to_f32_norm(owen_scramble_rev(sobol, hash(scramble)).reverse_bits())
}

/// Dimensions `4·set .. 4·set + 3` of point `index` (below 2¹⁶), as one SIMD evaluation.
#[inline]
pub fn sample_4d(index: u32, set: u32, seed: u32) -> [f32; 4] {
    let sobol: Int4 = table(set).product(shuffled_rev(index, seed)).into();
    let scramble =
        Int4::from([seed.wrapping_mul(0x9c8f2d3b) ^ set; 4]) ^ Int4::from(SUB_DIMENSION_KEYS);
    owen_scramble_int4_rev(sobol, hash_int4(scramble))
        .reverse_bits()
        .to_f32_norm()
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::sampling::mix64;

    #[test]
    fn points_are_the_crates_bit_for_bit() {
        let mut h = 7u64;
        for round in 0..20_000u32 {
            h = mix64(h ^ round as u64);
            // Every index bit pattern of the first 4096 points, then random ones below 2^16.
            let index = if round < 4096 {
                round
            } else {
                (h >> 48) as u32
            };
            let seed = (h >> 8) as u32;
            let set = round % SETS;
            let want = sobol_burley::sample_4d(index, set, seed);
            assert_eq!(sample_4d(index, set, seed), want, "{index} {set} {seed}");
            for k in 0..4 {
                let d = 4 * set + k;
                assert_eq!(sample(index, d, seed).to_bits(), want[k as usize].to_bits());
                assert_eq!(sobol_burley::sample(index, d, seed), want[k as usize]);
            }
        }
        // The last point and the last set.
        let last = (1 << 16) - 1;
        assert_eq!(
            sample_4d(last, SETS - 1, 3),
            sobol_burley::sample_4d(last, SETS - 1, 3)
        );
    }
}

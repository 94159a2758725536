//! Random-number streams for chains: one independent stream per
//! `(seed, chain, sweep)`.
//!
//! Each sweep of each chain draws from its own [`StdRng`] (ChaCha12), keyed by
//! the 256-bit key
//!
//! ```text
//! [ splitmix64(seed), splitmix64(chain ^ C1), splitmix64(sweep ^ C2), DOMAIN ]
//! ```
//!
//! where `splitmix64` is the finaliser of Steele, Lea & Flood's SplitMix64
//! ("Fast splittable pseudorandom number generators", OOPSLA 2014). The
//! finaliser is a bijection of `u64`, so distinct `(seed, chain, sweep)` give
//! distinct keys, and ChaCha streams under distinct keys are independent for
//! every practical purpose (ChaCha is a pseudorandom function of its key).
//!
//! Why a stream per sweep rather than per chain: the draws of sweep `s` then
//! depend only on the state after sweep `s - 1` and on `(seed, chain, s)`, so
//!
//! - results are identical whatever the number of threads or the order in
//!   which rayon schedules chains;
//! - a run interrupted after sweep `s` and resumed from its state continues
//!   with exactly the draws the uninterrupted run would have made (the CLI's
//!   `--resume`), with no RNG state to save.
//!
//! Re-keying costs one ChaCha key setup (tens of nanoseconds) per sweep,
//! negligible next to a sweep. Sweep `0` is the stream of [`Model::init`](crate::model::Model::init).

use rand::SeedableRng;
use rand::rngs::StdRng;

const CHAIN_SALT: u64 = 0x243F_6A88_85A3_08D3; // digits of pi
const SWEEP_SALT: u64 = 0x1319_8A2E_0370_7344;
const DOMAIN: u64 = 0x6470_6d6d_2d63_6831; // "dpmm-ch1"

/// The SplitMix64 output function (Steele, Lea & Flood 2014): a bijective
/// mixer of 64-bit words.
///
/// ```
/// use dpmm_core::chain::splitmix64;
/// assert_ne!(splitmix64(0), splitmix64(1));
/// // Reference value of the SplitMix64 generator seeded with 0 (first output).
/// assert_eq!(splitmix64(0x9E37_79B9_7F4A_7C15), 0xE220_A839_7B1D_CDAF);
/// ```
#[must_use]
pub fn splitmix64(x: u64) -> u64 {
    let mut z = x;
    z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
    z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
    z ^ (z >> 31)
}

/// The RNG of sweep `sweep` of chain `chain` under `seed` (sweep `0` is the
/// initialisation). See the module doc for the key derivation.
///
/// ```
/// use dpmm_core::chain::stream;
/// use rand::RngExt;
/// let a: u64 = stream(7, 0, 1).random();
/// let b: u64 = stream(7, 0, 1).random();
/// let c: u64 = stream(7, 1, 1).random();
/// assert_eq!(a, b);
/// assert_ne!(a, c);
/// ```
#[must_use]
pub fn stream(seed: u64, chain: usize, sweep: usize) -> StdRng {
    let words = [
        splitmix64(seed),
        splitmix64(chain as u64 ^ CHAIN_SALT),
        splitmix64(sweep as u64 ^ SWEEP_SALT),
        DOMAIN,
    ];
    let mut key = [0u8; 32];
    for (dst, w) in key.chunks_exact_mut(8).zip(words) {
        dst.copy_from_slice(&w.to_le_bytes());
    }
    StdRng::from_seed(key)
}

/// A sub-seed from a seed and a path of indices (splitmix64 finaliser), so a
/// trajectory's (or a run's) randomness does not depend on how many others
/// are drawn.
///
/// ```
/// use dpmm_core::chain::seed::derive_seed;
/// assert_eq!(derive_seed(7, &[1, 2]), derive_seed(7, &[1, 2]));
/// assert_ne!(derive_seed(7, &[1, 2]), derive_seed(7, &[2, 1]));
/// ```
#[must_use]
pub fn derive_seed(seed: u64, path: &[u64]) -> u64 {
    let mut z = seed;
    for &p in path {
        z = z
            .wrapping_add(0x9E37_79B9_7F4A_7C15)
            .wrapping_add(p.wrapping_mul(0xD1B5_4A32_D192_ED03));
        z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
        z ^= z >> 31;
    }
    z
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::RngExt;

    #[test]
    fn splitmix_reference_sequence() {
        // SplitMix64 seeded with 1234567: first outputs from the reference C code.
        let mut state: u64 = 1_234_567;
        let mut next = || {
            state = state.wrapping_add(0x9E37_79B9_7F4A_7C15);
            splitmix64(state)
        };
        assert_eq!(next(), 6_457_827_717_110_365_317);
        assert_eq!(next(), 3_203_168_211_198_807_973);
    }

    #[test]
    fn streams_differ_across_seed_chain_and_sweep() {
        let mut seen = std::collections::HashSet::new();
        for seed in 0..4 {
            for chain in 0..4 {
                for sweep in 0..16 {
                    let x: u64 = stream(seed, chain, sweep).random();
                    assert!(seen.insert(x), "collision at {seed} {chain} {sweep}");
                }
            }
        }
    }
}

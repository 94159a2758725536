//! Shared helpers of the whole-sampler partition tests: the enumeration of
//! set partitions and the CRP prior (re-exported from
//! `dpmm_core::testing::partition`), and the total-variation distance with a
//! threshold derived from the Monte Carlo error.
#![allow(dead_code)]

// the enumeration helpers are the public ones of the partition check (not
// every test file uses all of them)
#[allow(unused_imports)]
pub use dpmm_core::testing::partition::{blocks, canonical, ln_crp, normalise, set_partitions};

/// Result of comparing sampled partition indices with exact probabilities.
#[derive(Debug)]
pub struct TvCheck {
    /// Total-variation distance between frequencies and `exact`.
    pub tv: f64,
    /// Threshold: `0.5 * sum_c 4 se_c`, where `se_c` is the batch-means
    /// standard error of cell `c`'s frequency (50 batches), floored at the
    /// multinomial value `sqrt(pi_c (1 - pi_c) / N)`. If every cell is within
    /// 4 of its standard errors the TV is below it; for a correct sampler
    /// the chance that some one of 15 cells is not is about 15 * 6.3e-5 ~ 1e-3
    /// (normal approximation).
    pub threshold: f64,
    /// Sampled frequencies.
    pub freq: Vec<f64>,
}

/// TV distance and its Monte Carlo threshold (see [`TvCheck`]).
pub fn tv_check(draws: &[usize], exact: &[f64]) -> TvCheck {
    let n = draws.len();
    let cells = exact.len();
    let batches = 50;
    let per = n / batches;
    let mut freq = vec![0.0; cells];
    for &d in draws {
        freq[d] += 1.0 / n as f64;
    }
    let mut bf = vec![vec![0.0; cells]; batches];
    for b in 0..batches {
        for &d in &draws[b * per..(b + 1) * per] {
            bf[b][d] += 1.0 / per as f64;
        }
    }
    let mut threshold = 0.0;
    for c in 0..cells {
        let mean: f64 = bf.iter().map(|f| f[c]).sum::<f64>() / batches as f64;
        let var: f64 =
            bf.iter().map(|f| (f[c] - mean).powi(2)).sum::<f64>() / (batches as f64 - 1.0);
        let se_bm = (var / batches as f64).sqrt();
        let se_mult = (exact[c] * (1.0 - exact[c]) / n as f64).sqrt();
        threshold += 0.5 * 4.0 * se_bm.max(se_mult);
    }
    let tv = 0.5
        * freq
            .iter()
            .zip(exact)
            .map(|(a, b)| (a - b).abs())
            .sum::<f64>();
    TvCheck {
        tv,
        threshold,
        freq,
    }
}

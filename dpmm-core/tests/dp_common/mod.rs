//! Shared helpers of the whole-sampler partition tests: enumeration of set
//! partitions, the CRP prior, and the total-variation distance with a
//! threshold derived from the Monte Carlo error.
#![allow(dead_code)]

/// All set partitions of `m` items as restricted growth strings (labels in
/// order of first appearance): 15 for `m = 4`.
pub fn set_partitions(m: usize) -> Vec<Vec<usize>> {
    fn rec(prefix: &mut Vec<usize>, m: usize, out: &mut Vec<Vec<usize>>) {
        if prefix.len() == m {
            out.push(prefix.clone());
            return;
        }
        let next = prefix.iter().copied().max().map_or(0, |x| x + 1);
        for l in 0..=next {
            prefix.push(l);
            rec(prefix, m, out);
            prefix.pop();
        }
    }
    let mut out = Vec::new();
    rec(&mut Vec::new(), m, &mut out);
    out
}

/// Relabel in order of first appearance.
pub fn canonical(labels: &[usize]) -> Vec<usize> {
    let mut map: Vec<(usize, usize)> = Vec::new();
    labels
        .iter()
        .map(|&l| match map.iter().find(|(a, _)| *a == l) {
            Some(&(_, b)) => b,
            None => {
                map.push((l, map.len()));
                map.len() - 1
            }
        })
        .collect()
}

/// Blocks (member lists) of a partition given as labels.
pub fn blocks(labels: &[usize]) -> Vec<Vec<usize>> {
    let k = labels.iter().copied().max().map_or(0, |x| x + 1);
    let mut b = vec![Vec::new(); k];
    for (i, &l) in labels.iter().enumerate() {
        b[l].push(i);
    }
    b
}

/// Log CRP prior of a partition up to its normaliser: `K ln alpha + sum ln (n_k - 1)!`.
pub fn ln_crp(labels: &[usize], alpha: f64) -> f64 {
    blocks(labels)
        .iter()
        .map(|b| alpha.ln() + (1..b.len()).map(|j| (j as f64).ln()).sum::<f64>())
        .sum()
}

/// Normalise log weights to probabilities.
pub fn normalise(ln_w: &[f64]) -> Vec<f64> {
    let max = ln_w.iter().copied().fold(f64::NEG_INFINITY, f64::max);
    let w: Vec<f64> = ln_w.iter().map(|&x| (x - max).exp()).collect();
    let s: f64 = w.iter().sum();
    w.into_iter().map(|x| x / s).collect()
}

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

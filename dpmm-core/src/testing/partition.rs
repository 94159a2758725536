//! The partition-enumeration check: a sampler's partition frequencies on a
//! few items against the exact posterior over every set partition, one cell
//! at a time.
//!
//! For `m` items there are `B_m` set partitions (15 for `m = 4`, 52 for
//! `m = 5`). Write each as a restricted growth string ([`set_partitions`],
//! [`canonical`]); compute its exact posterior probability `pi_c` (CRP
//! prior, [`ln_crp`], times the product of its blocks' marginals); run the
//! sampler for `N` sweeps and count the partitions it visits. Each cell's
//! frequency `f_c` gets a standard error from `B` batch means of its
//! indicator, floored at the multinomial value `sqrt(pi_c (1 - pi_c) / N)`
//! (a chain's draws are positively correlated, so the floor only guards a
//! batch estimate that came out too small), and
//!
//! ```text
//! z_c = (f_c - pi_c) / se_c,      reject if max_c |z_c| > t_{B-1}(1 - alpha / (2 C))
//! ```
//!
//! with `C` the number of cells: a Bonferroni bound over the cells with the
//! Student-t quantile of the batch-means estimate, so the family-wise
//! false-alarm rate of a correct sampler is at most `alpha` (up to the
//! normal approximation of each batch mean). A total-variation threshold
//! summing the cells' allowances is weaker: its noise is the sum of every
//! cell's, so a mistake concentrated in one or two cells can hide under it.
//!
//! ```
//! use dpmm_core::testing::partition::{partition_check, set_partitions};
//! let parts = set_partitions(3);
//! assert_eq!(parts.len(), 5);
//! let exact = [0.4, 0.15, 0.15, 0.2, 0.1];
//! // an iid sampler of `exact`, by inversion of a low-discrepancy sequence
//! let draws: Vec<usize> = (0..20_000)
//!     .map(|t| {
//!         let u = (t as f64 * 0.618_033_988_749_895).fract();
//!         let mut acc = 0.0;
//!         exact.iter().position(|&p| { acc += p; u < acc }).unwrap_or(4)
//!     })
//!     .collect();
//! let check = partition_check(&draws, &exact, 50, 1e-3).unwrap();
//! assert!(check.passed(), "{check}");
//! ```

use crate::error::{DpmmError, Result};
use statrs::distribution::{ContinuousCDF, StudentsT};

/// All set partitions of `m` items as restricted growth strings (labels in
/// order of first appearance): 15 for `m = 4`.
#[must_use]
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

/// `labels` relabelled in order of first appearance (the restricted growth
/// string of [`set_partitions`]).
#[must_use]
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

/// The blocks (member lists) of a partition given as labels `0..K`.
#[must_use]
pub fn blocks(labels: &[usize]) -> Vec<Vec<usize>> {
    let k = labels.iter().copied().max().map_or(0, |x| x + 1);
    let mut b = vec![Vec::new(); k];
    for (i, &l) in labels.iter().enumerate() {
        b[l].push(i);
    }
    b.retain(|b| !b.is_empty());
    b
}

/// Log CRP prior of the partition given by `labels` ([`crate::dp::ln_crp`]
/// of its block sizes).
#[must_use]
pub fn ln_crp(labels: &[usize], alpha: f64) -> f64 {
    let sizes: Vec<usize> = blocks(labels).iter().map(Vec::len).collect();
    crate::dp::ln_crp(alpha, &sizes)
}

/// Probabilities from log weights (log-sum-exp).
#[must_use]
pub fn normalise(ln_w: &[f64]) -> Vec<f64> {
    let max = ln_w.iter().copied().fold(f64::NEG_INFINITY, f64::max);
    let w: Vec<f64> = ln_w.iter().map(|&x| (x - max).exp()).collect();
    let s: f64 = w.iter().sum();
    w.into_iter().map(|x| x / s).collect()
}

/// The verdict of [`partition_check`].
#[derive(Debug, Clone)]
pub struct PartitionCheck {
    /// Sampled frequency of each cell.
    pub freq: Vec<f64>,
    /// `z_c`: frequency minus exact probability, over its standard error.
    pub z: Vec<f64>,
    /// The critical value `t_{B-1}(1 - alpha / (2 C))`.
    pub threshold: f64,
    /// The family-wise false-alarm rate `alpha`.
    pub false_alarm: f64,
    /// Total-variation distance between the frequencies and the exact law
    /// (reported, not tested).
    pub total_variation: f64,
}

impl PartitionCheck {
    /// `max_c |z_c|`.
    #[must_use]
    pub fn max_abs_z(&self) -> f64 {
        self.z.iter().fold(0.0, |m, z| m.max(z.abs()))
    }

    /// Whether every cell is within the threshold (the sampler is not rejected).
    #[must_use]
    pub fn passed(&self) -> bool {
        self.max_abs_z() <= self.threshold
    }
}

impl std::fmt::Display for PartitionCheck {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        let worst = (0..self.z.len())
            .max_by(|&a, &b| self.z[a].abs().total_cmp(&self.z[b].abs()))
            .unwrap_or(0);
        write!(
            f,
            "partition check: {} (max |z| {:.2} at cell {worst}, threshold {:.2} at family-wise alpha {}; TV {:.4})",
            if self.passed() { "passed" } else { "REJECTED" },
            self.max_abs_z(),
            self.threshold,
            self.false_alarm,
            self.total_variation
        )
    }
}

/// Compare `draws` (cell indices, in chain order) with `exact` (cell
/// probabilities, summing to 1) cell by cell, with standard errors from
/// `batches` batch means, at family-wise false-alarm rate `false_alarm`
/// (module docs).
///
/// Errors: fewer than 2 batches or fewer draws than `10 * batches`, a draw
/// outside the cells, probabilities that are negative or do not sum to 1,
/// or `false_alarm` outside `(0, 1)`.
pub fn partition_check(
    draws: &[usize],
    exact: &[f64],
    batches: usize,
    false_alarm: f64,
) -> Result<PartitionCheck> {
    let (n, cells) = (draws.len(), exact.len());
    if batches < 2 || n < 10 * batches {
        return Err(DpmmError::Config(format!(
            "partition check: {n} draws in {batches} batches (need >= 2 batches of >= 10)"
        )));
    }
    if !(false_alarm > 0.0 && false_alarm < 1.0) {
        return Err(DpmmError::invalid(
            "false_alarm",
            false_alarm,
            "must be in (0, 1)",
        ));
    }
    let total: f64 = exact.iter().sum();
    if exact.iter().any(|&p| p.is_nan() || p < 0.0) || (total - 1.0).abs() > 1e-9 {
        return Err(DpmmError::invalid(
            "exact partition probabilities",
            total,
            "must be >= 0 and sum to 1",
        ));
    }
    if let Some(&d) = draws.iter().find(|&&d| d >= cells) {
        return Err(DpmmError::DimensionMismatch {
            trajectory: "-".into(),
            field: "partition check draw".into(),
            expected: cells,
            got: d,
        });
    }
    let per = n / batches;
    let mut batch_freq = vec![vec![0.0; cells]; batches];
    for (b, f) in batch_freq.iter_mut().enumerate() {
        for &d in &draws[b * per..(b + 1) * per] {
            f[d] += 1.0 / per as f64;
        }
    }
    let mut freq = vec![0.0; cells];
    for &d in draws {
        freq[d] += 1.0 / n as f64;
    }
    let bf = batches as f64;
    let z = (0..cells)
        .map(|c| {
            let mean = batch_freq.iter().map(|f| f[c]).sum::<f64>() / bf;
            let var = batch_freq
                .iter()
                .map(|f| (f[c] - mean).powi(2))
                .sum::<f64>()
                / (bf - 1.0);
            let se_batch = (var / bf).sqrt();
            let se_iid = (exact[c] * (1.0 - exact[c]) / n as f64).sqrt();
            let se = se_batch.max(se_iid);
            let diff = freq[c] - exact[c];
            if se > 0.0 {
                diff / se
            } else if diff == 0.0 {
                0.0
            } else {
                f64::INFINITY
            }
        })
        .collect();
    let t = StudentsT::new(0.0, 1.0, bf - 1.0)
        .map_err(|e| DpmmError::Config(format!("partition check: {e}")))?;
    let threshold = t.inverse_cdf(1.0 - false_alarm / (2.0 * cells as f64));
    let total_variation = 0.5
        * freq
            .iter()
            .zip(exact)
            .map(|(a, b)| (a - b).abs())
            .sum::<f64>();
    Ok(PartitionCheck {
        freq,
        z,
        threshold,
        false_alarm,
        total_variation,
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::{RngExt, SeedableRng};

    /// iid draws from `exact` (inversion), `n` of them.
    fn iid(exact: &[f64], n: usize, seed: u64) -> Vec<usize> {
        let mut rng = rand::rngs::StdRng::seed_from_u64(seed);
        (0..n)
            .map(|_| {
                let u: f64 = rng.random();
                let mut acc = 0.0;
                exact
                    .iter()
                    .position(|&p| {
                        acc += p;
                        u < acc
                    })
                    .unwrap_or(exact.len() - 1)
            })
            .collect()
    }

    /// The false-alarm rate is what the docs say: over 400 correct
    /// samplers at alpha = 0.05 the rejections are binomial(400, <= 0.05),
    /// so at most 34 (upper 0.1% tail of binomial(400, 0.05): 33.6).
    #[test]
    fn false_alarm_rate_is_at_most_alpha() {
        let ln_w: Vec<f64> = set_partitions(4).iter().map(|l| ln_crp(l, 1.0)).collect();
        let exact = normalise(&ln_w);
        let rejected = (0..400)
            .filter(|&s| {
                !partition_check(&iid(&exact, 5_000, s), &exact, 50, 0.05)
                    .unwrap()
                    .passed()
            })
            .count();
        assert!(rejected <= 34, "{rejected} of 400 rejected at alpha 0.05");
        // and the test is not vacuous: a cell off by 0.02 is found
        let mut wrong = exact.clone();
        wrong[0] += 0.02;
        wrong[14] -= 0.02;
        let check = partition_check(&iid(&wrong, 20_000, 1), &exact, 50, 1e-3).unwrap();
        assert!(!check.passed(), "{check}");
    }

    #[test]
    fn bad_arguments_are_errors() {
        let exact = [0.5, 0.5];
        assert!(partition_check(&[0, 1, 2], &exact, 2, 0.01).is_err());
        assert!(partition_check(&[0; 100], &[0.5, 0.6], 2, 0.01).is_err());
        assert!(partition_check(&[0; 100], &exact, 2, 1.5).is_err());
        assert!(partition_check(&[0; 10], &exact, 2, 0.01).is_err());
    }
}

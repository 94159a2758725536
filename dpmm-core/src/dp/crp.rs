//! The Chinese-restaurant-process prior of a partition (Antoniak 1974),
//! written once: the log joint of every mixture, the partition-enumeration
//! oracle and the split-merge acceptance ratio all call these.
//!
//! For cluster sizes `n_1 .. n_K` summing to `m`,
//!
//! ```text
//! ln p(partition | alpha) = K ln alpha + sum_k ln Gamma(n_k) + ln Gamma(alpha) - ln Gamma(alpha + m)
//! ```

use statrs::function::gamma::ln_gamma;

/// `ln p(partition | alpha)` of a partition with cluster sizes `counts`
/// (every size `>= 1`; `m` is their sum).
///
/// ```
/// use dpmm_core::dp::ln_crp;
/// // three items in one block: alpha Gamma(3) Gamma(alpha) / Gamma(alpha + 3)
/// let alpha: f64 = 0.7;
/// let one = ln_crp(alpha, &[3]).exp();
/// let want = 2.0 / ((alpha + 1.0) * (alpha + 2.0));
/// assert!((one - want).abs() < 1e-12);
/// ```
#[must_use]
pub fn ln_crp(alpha: f64, counts: &[usize]) -> f64 {
    let m: usize = counts.iter().sum();
    let sizes: f64 = counts.iter().map(|&n| ln_gamma(n as f64)).sum();
    counts.len() as f64 * alpha.ln() + sizes + ln_gamma(alpha) - ln_gamma(alpha + m as f64)
}

/// `ln p(split) - ln p(merge)` for a cluster of `n_a + n_b` items split into
/// sizes `n_a` and `n_b` (the other clusters unchanged):
/// `ln alpha + ln Gamma(n_a) + ln Gamma(n_b) - ln Gamma(n_a + n_b)`, the
/// difference of two [`ln_crp`] values in `O(1)`.
#[must_use]
pub fn ln_crp_split_ratio(alpha: f64, n_a: usize, n_b: usize) -> f64 {
    let (na, nb) = (n_a as f64, n_b as f64);
    alpha.ln() + ln_gamma(na) + ln_gamma(nb) - ln_gamma(na + nb)
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The CRP probabilities of the five partitions of three items sum to
    /// one (sizes {3}, {2,1} three ways, {1,1,1}).
    #[test]
    fn probabilities_of_three_items_sum_to_one() {
        for alpha in [0.1, 1.0, 7.5] {
            let total = ln_crp(alpha, &[3]).exp()
                + 3.0 * ln_crp(alpha, &[2, 1]).exp()
                + ln_crp(alpha, &[1, 1, 1]).exp();
            assert!((total - 1.0).abs() < 1e-12, "alpha {alpha}: {total}");
        }
    }

    /// The split ratio is the difference of the two full log priors.
    #[test]
    fn split_ratio_is_the_difference_of_log_priors() {
        for (alpha, na, nb) in [(0.3, 1, 1), (2.0, 5, 17), (1.0, 40, 3)] {
            let split = ln_crp(alpha, &[na, nb, 4]);
            let merged = ln_crp(alpha, &[na + nb, 4]);
            let r = ln_crp_split_ratio(alpha, na, nb);
            assert!(
                (r - (split - merged)).abs() < 1e-10,
                "{r} vs {}",
                split - merged
            );
        }
    }
}

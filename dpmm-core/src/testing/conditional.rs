//! Check a conditional's draws against importance-weighted prior draws, for
//! conditionals with no closed-form CDF (or to check a closed form
//! independently of its own formula).
//!
//! If `theta ~ p(theta)` (the prior) and `w(theta) ∝ p(data | theta)`, then the
//! self-normalised average `sum w_s f(theta_s) / sum w_s` estimates the
//! posterior expectation of `f`. The check compares, for `J` scalar
//! functions `f_j(theta) = 1{g(theta) <= t_j}` (the CDF of a projection `g`
//! at `J` thresholds, placed at the quantiles `j / (J + 1)` of the
//! conditional's draws), the plain average over the conditional's draws with
//! the importance estimate. Each difference is divided by its standard error,
//! `sqrt(p (1 - p) / n + sum w_s^2 (f_s - mu)^2 / (sum w_s)^2)` (the second term
//! is the delta-method variance of the self-normalised estimator; Owen,
//! *Monte Carlo theory, methods and examples*, 2013, section 9.2), and the
//! check passes when `max_j |z_j|` is below the Bonferroni critical value
//! `Phi^-1(1 - false_alarm / (2 J))`, so a correct conditional fails with
//! probability at most `false_alarm` (asymptotically). The effective sample
//! size `(sum w)^2 / sum w^2` is reported; below [`MIN_ESS`] the check is
//! refused as uninformative.

use super::marginal_check::normal_upper_quantile;
use crate::error::{DpmmError, Result};
use rand::SeedableRng;
use rand::rngs::StdRng;

/// The smallest effective sample size of the importance weights for which a
/// comparison is made.
pub const MIN_ESS: f64 = 50.0;

/// The outcome of a conditional check.
#[derive(Debug, Clone, PartialEq)]
pub struct ConditionalCheck {
    /// The thresholds `t_j` at which the CDFs are compared.
    pub thresholds: Vec<f64>,
    /// `z_j` at each threshold (conditional minus importance estimate, over its SE).
    pub z: Vec<f64>,
    /// `max_j |z_j|`, the statistic.
    pub max_abs_z: f64,
    /// The Bonferroni critical value.
    pub z_crit: f64,
    /// Effective sample size of the importance weights.
    pub ess: f64,
    /// The false-alarm rate.
    pub false_alarm: f64,
    /// `max_abs_z <= z_crit`.
    pub passed: bool,
}

/// Settings of [`check_conditional_importance`].
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ImportanceSettings {
    /// Number of prior draws.
    pub n_prior: usize,
    /// Number of draws from the conditional under test.
    pub n_conditional: usize,
    /// Number of thresholds `J`.
    pub n_thresholds: usize,
    /// Seed of the `StdRng` used for all draws.
    pub seed: u64,
    /// False-alarm rate of the verdict.
    pub false_alarm: f64,
}

impl Default for ImportanceSettings {
    fn default() -> Self {
        Self {
            n_prior: 200_000,
            n_conditional: 20_000,
            n_thresholds: 9,
            seed: 0,
            false_alarm: 1e-3,
        }
    }
}

/// Compare unweighted `draws` of a conditional with `reference` values
/// weighted by `exp(log_weights)` (unnormalised), on the CDF at
/// `n_thresholds` quantiles of `draws`. See the module documentation.
///
/// Errors: empty inputs, `reference` and `log_weights` of different lengths,
/// non-finite draws or reference values, NaN or `+inf` log-weights,
/// `false_alarm` outside `(0, 1)`, `n_thresholds = 0`, or an effective
/// sample size below [`MIN_ESS`].
pub fn weighted_comparison(
    draws: &[f64],
    reference: &[f64],
    log_weights: &[f64],
    n_thresholds: usize,
    false_alarm: f64,
) -> Result<ConditionalCheck> {
    if draws.is_empty() || reference.is_empty() {
        return Err(DpmmError::Empty {
            what: "conditional check: no draws or no reference draws".into(),
        });
    }
    if reference.len() != log_weights.len() {
        return Err(DpmmError::DimensionMismatch {
            trajectory: "-".into(),
            field: "log_weights".into(),
            expected: reference.len(),
            got: log_weights.len(),
        });
    }
    if n_thresholds == 0 {
        return Err(DpmmError::Config("n_thresholds must be >= 1".into()));
    }
    if !(false_alarm > 0.0 && false_alarm < 1.0) {
        return Err(DpmmError::invalid(
            "false_alarm",
            false_alarm,
            "must be in (0, 1)",
        ));
    }
    for (name, xs) in [("draws", draws), ("reference", reference)] {
        if let Some((i, &v)) = xs.iter().enumerate().find(|(_, v)| !v.is_finite()) {
            return Err(DpmmError::invalid(
                &format!("{name}[{i}]"),
                v,
                "must be finite",
            ));
        }
    }
    if let Some((i, &v)) = log_weights
        .iter()
        .enumerate()
        .find(|(_, v)| v.is_nan() || **v == f64::INFINITY)
    {
        return Err(DpmmError::invalid(
            &format!("log_weights[{i}]"),
            v,
            "must not be NaN or +inf",
        ));
    }
    let mx = log_weights
        .iter()
        .copied()
        .fold(f64::NEG_INFINITY, f64::max);
    if mx == f64::NEG_INFINITY {
        return Err(DpmmError::Numerical {
            context: "conditional check: every importance weight is zero".into(),
        });
    }
    let w: Vec<f64> = log_weights.iter().map(|l| (l - mx).exp()).collect();
    let sw: f64 = w.iter().sum();
    let sw2: f64 = w.iter().map(|x| x * x).sum();
    let ess = sw * sw / sw2;
    if ess < MIN_ESS {
        return Err(DpmmError::Numerical {
            context: format!(
                "conditional check: importance weights degenerate (effective sample size {ess:.1} < {MIN_ESS})"
            ),
        });
    }
    let mut sorted = draws.to_vec();
    sorted.sort_by(f64::total_cmp);
    let n = sorted.len();
    let thresholds: Vec<f64> = (1..=n_thresholds)
        .map(|j| {
            let q = j as f64 / (n_thresholds + 1) as f64;
            sorted[((q * n as f64) as usize).min(n - 1)]
        })
        .collect();
    let mut z = Vec::with_capacity(n_thresholds);
    for &t in &thresholds {
        // Count of draws <= t in the sorted draws.
        let p = sorted.partition_point(|&x| x <= t) as f64 / n as f64;
        let mu = reference
            .iter()
            .zip(&w)
            .filter(|(x, _)| **x <= t)
            .map(|(_, wi)| wi)
            .sum::<f64>()
            / sw;
        let var_is = reference
            .iter()
            .zip(&w)
            .map(|(x, wi)| {
                let f = if *x <= t { 1.0 } else { 0.0 };
                wi * wi * (f - mu) * (f - mu)
            })
            .sum::<f64>()
            / (sw * sw);
        let var_draws = p * (1.0 - p) / n as f64;
        let se = (var_draws + var_is).sqrt();
        z.push(if se > 0.0 { (p - mu) / se } else { 0.0 });
    }
    let max_abs_z = z.iter().fold(0.0f64, |m, v| m.max(v.abs()));
    let z_crit = normal_upper_quantile(false_alarm / (2.0 * n_thresholds as f64));
    Ok(ConditionalCheck {
        thresholds,
        z,
        max_abs_z,
        z_crit,
        ess,
        false_alarm,
        passed: max_abs_z <= z_crit,
    })
}

/// Draw `n_prior` values from the prior (`sample_prior`), weight them by the
/// likelihood (`log_likelihood`), draw `n_conditional` values from the
/// conditional under test (`sample_conditional`), and compare the
/// projections `project(theta)` with [`weighted_comparison`]. All draws use
/// one `StdRng` seeded with `settings.seed`.
///
/// ```
/// use dpmm_core::dist::{Dist, Gamma};
/// use dpmm_core::testing::conditional::{check_conditional_importance, ImportanceSettings};
/// // Gamma(2, 1) prior on a Poisson rate, counts 3 and 5: posterior Gamma(10, 3).
/// let prior = Gamma::new(2.0, 1.0).unwrap();
/// let post = Gamma::new(10.0, 3.0).unwrap();
/// let settings = ImportanceSettings { n_prior: 40_000, n_conditional: 5_000, ..Default::default() };
/// let check = check_conditional_importance(
///     |rng| prior.draw(rng),
///     |&th: &f64| 8.0 * th.ln() - 2.0 * th,
///     |rng| post.draw(rng),
///     |&th| th,
///     settings,
/// ).unwrap();
/// assert!(check.passed, "{check:?}");
/// ```
pub fn check_conditional_importance<T>(
    mut sample_prior: impl FnMut(&mut StdRng) -> T,
    log_likelihood: impl Fn(&T) -> f64,
    mut sample_conditional: impl FnMut(&mut StdRng) -> T,
    project: impl Fn(&T) -> f64,
    settings: ImportanceSettings,
) -> Result<ConditionalCheck> {
    let mut rng = StdRng::seed_from_u64(settings.seed);
    let mut reference = Vec::with_capacity(settings.n_prior);
    let mut log_w = Vec::with_capacity(settings.n_prior);
    for _ in 0..settings.n_prior {
        let th = sample_prior(&mut rng);
        log_w.push(log_likelihood(&th));
        reference.push(project(&th));
    }
    let draws: Vec<f64> = (0..settings.n_conditional)
        .map(|_| project(&sample_conditional(&mut rng)))
        .collect();
    weighted_comparison(
        &draws,
        &reference,
        &log_w,
        settings.n_thresholds,
        settings.false_alarm,
    )
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::dist::{Dist, Gamma};

    fn settings(seed: u64) -> ImportanceSettings {
        ImportanceSettings {
            n_prior: 50_000,
            n_conditional: 10_000,
            seed,
            ..Default::default()
        }
    }

    /// Gamma(2, 1) prior on a Poisson rate; counts 3 and 5 give Gamma(10, 3).
    /// The correct posterior passes; Gamma(9, 3) (a count lost) fails.
    #[test]
    fn passes_the_right_posterior_and_fails_a_wrong_one() {
        let prior = Gamma::new(2.0, 1.0).unwrap();
        let loglik = |&th: &f64| 8.0 * th.ln() - 2.0 * th;
        let right = Gamma::new(10.0, 3.0).unwrap();
        let wrong = Gamma::new(9.0, 3.0).unwrap();
        let ok = check_conditional_importance(
            |r| prior.draw(r),
            loglik,
            |r| right.draw(r),
            |&t| t,
            settings(1),
        )
        .unwrap();
        assert!(ok.passed, "{ok:?}");
        assert!(ok.ess > 1000.0);
        let bad = check_conditional_importance(
            |r| prior.draw(r),
            loglik,
            |r| wrong.draw(r),
            |&t| t,
            settings(1),
        )
        .unwrap();
        assert!(!bad.passed, "{bad:?}");
    }

    /// The verdict's false-alarm rate: over 100 seeds at 5%, the correct
    /// posterior is rejected at most 15 times (Bonferroni is conservative).
    #[test]
    fn false_alarm_rate_is_respected() {
        let prior = Gamma::new(2.0, 1.0).unwrap();
        let right = Gamma::new(10.0, 3.0).unwrap();
        let mut rejected = 0;
        for seed in 0..100 {
            let c = check_conditional_importance(
                |r| prior.draw(r),
                |&th: &f64| 8.0 * th.ln() - 2.0 * th,
                |r| right.draw(r),
                |&t| t,
                ImportanceSettings {
                    n_prior: 5_000,
                    n_conditional: 2_000,
                    n_thresholds: 5,
                    seed,
                    false_alarm: 0.05,
                },
            )
            .unwrap();
            rejected += usize::from(!c.passed);
        }
        assert!(rejected <= 15, "rejected {rejected} of 100");
    }

    #[test]
    fn refuses_degenerate_weights_and_bad_input() {
        let w = vec![0.0, -1e6, -1e6];
        assert!(weighted_comparison(&[1.0], &[1.0, 2.0, 3.0], &w, 3, 0.01).is_err());
        assert!(weighted_comparison(&[1.0], &[1.0], &[0.0, 0.0], 3, 0.01).is_err());
        assert!(weighted_comparison(&[], &[1.0], &[0.0], 3, 0.01).is_err());
        assert!(weighted_comparison(&[1.0], &[1.0], &[f64::NAN], 3, 0.01).is_err());
    }
}

//! Check a claimed log marginal likelihood against a Monte Carlo estimate.
//!
//! Given the claimed value `c`, a Monte Carlo estimate `m` of the same log
//! marginal and its standard error `se`, the check computes `z = (c - m) /
//! se` and passes when `|z| <= z_crit`, `z_crit` the two-sided normal
//! quantile at the stated false-alarm rate. It takes the estimate as input so
//! it does not depend on how the estimate was made; [`log_mean_exp`] gives the
//! usual estimate `log mean_s exp(l_s)` (for example `l_s = log N(Y | X beta_s,
//! s2 I)` with `beta_s` drawn from the prior, MATH.md section 8) with its
//! delta-method standard error `sd(w) / (sqrt(S) mean(w))`, `w_s = exp(l_s)`.
//! The log of a mean is biased low by about `se^2 / 2`; the check adds that
//! back before comparing, so `se` should be small (say `< 0.3`).

use crate::error::{DpmmError, Result};

/// The outcome of a marginal check.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct MarginalCheck {
    /// The claimed log marginal.
    pub claimed: f64,
    /// The Monte Carlo estimate, bias-corrected by `+ se^2 / 2`.
    pub estimate: f64,
    /// Its standard error.
    pub std_error: f64,
    /// `(claimed - estimate) / std_error`.
    pub z: f64,
    /// The two-sided critical value `z_crit` at `false_alarm`.
    pub z_crit: f64,
    /// The false-alarm rate.
    pub false_alarm: f64,
    /// `|z| <= z_crit`.
    pub passed: bool,
}

/// `log mean exp(l_s)` and its delta-method standard error (see the module
/// documentation). Errors: no values, or a NaN or `+inf` value (named).
///
/// ```
/// use dpmm_core::testing::marginal_check::log_mean_exp;
/// let (m, se) = log_mean_exp(&[0.0, 0.0, 0.0]).unwrap();
/// assert!(m.abs() < 1e-15 && se == 0.0);
/// ```
pub fn log_mean_exp(log_values: &[f64]) -> Result<(f64, f64)> {
    if log_values.is_empty() {
        return Err(DpmmError::Empty {
            what: "log_mean_exp: no values".into(),
        });
    }
    if let Some((i, &v)) = log_values
        .iter()
        .enumerate()
        .find(|(_, v)| v.is_nan() || **v == f64::INFINITY)
    {
        return Err(DpmmError::invalid(
            &format!("log_values[{i}]"),
            v,
            "must not be NaN or +inf",
        ));
    }
    let mx = log_values.iter().copied().fold(f64::NEG_INFINITY, f64::max);
    if mx == f64::NEG_INFINITY {
        return Err(DpmmError::Numerical {
            context: "log_mean_exp: every value is -inf".into(),
        });
    }
    let n = log_values.len() as f64;
    let (mut s1, mut s2) = (0.0, 0.0);
    for &l in log_values {
        let w = (l - mx).exp();
        s1 += w;
        s2 += w * w;
    }
    let mean = s1 / n;
    let var = (s2 / n - mean * mean).max(0.0) * n / (n - 1.0).max(1.0);
    Ok((mx + mean.ln(), (var / n).sqrt() / mean))
}

/// Compare a claimed log marginal with a Monte Carlo estimate and its
/// standard error, at the two-sided false-alarm rate `false_alarm`.
///
/// Errors: non-finite inputs, `std_error <= 0`, `false_alarm` outside `(0, 1)`.
///
/// ```
/// use dpmm_core::testing::marginal_check::check_log_marginal;
/// let c = check_log_marginal(-10.02, -10.0, 0.05, 1e-3).unwrap();
/// assert!(c.passed);
/// assert!(!check_log_marginal(-11.0, -10.0, 0.05, 1e-3).unwrap().passed);
/// ```
pub fn check_log_marginal(
    claimed: f64,
    mc_estimate: f64,
    std_error: f64,
    false_alarm: f64,
) -> Result<MarginalCheck> {
    for (name, v) in [("claimed", claimed), ("mc_estimate", mc_estimate)] {
        if !v.is_finite() {
            return Err(DpmmError::invalid(name, v, "must be finite"));
        }
    }
    let se = crate::error::positive("std_error", std_error)?;
    if !(false_alarm > 0.0 && false_alarm < 1.0) {
        return Err(DpmmError::invalid(
            "false_alarm",
            false_alarm,
            "must be in (0, 1)",
        ));
    }
    let z_crit = normal_upper_quantile(false_alarm / 2.0);
    let estimate = mc_estimate + 0.5 * se * se;
    let z = (claimed - estimate) / se;
    Ok(MarginalCheck {
        claimed,
        estimate,
        std_error: se,
        z,
        z_crit,
        false_alarm,
        passed: z.abs() <= z_crit,
    })
}

/// The upper `q` quantile of the standard normal, `Phi^-1(1 - q)`, via statrs' `erfc_inv`.
pub(crate) fn normal_upper_quantile(q: f64) -> f64 {
    std::f64::consts::SQRT_2 * statrs::function::erf::erfc_inv(2.0 * q)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::dist::{Dist, Normal};
    use rand::SeedableRng;
    use rand::rngs::StdRng;

    /// `y ~ N(theta, 1)`, `theta ~ N(0, 4)`: the marginal is `N(y | 0, 5)`.
    fn mc_estimate(y: f64, n: usize, seed: u64) -> (f64, f64) {
        let prior = Normal::new(0.0, 4.0).unwrap();
        let mut rng = StdRng::seed_from_u64(seed);
        let ls: Vec<f64> = (0..n)
            .map(|_| Normal::new(prior.draw(&mut rng), 1.0).unwrap().ln_pdf(&y))
            .collect();
        log_mean_exp(&ls).unwrap()
    }

    #[test]
    fn exact_marginal_passes_and_an_offset_fails() {
        let y = 1.3;
        let exact = Normal::new(0.0, 5.0).unwrap().ln_pdf(&y);
        let (m, se) = mc_estimate(y, 20_000, 3);
        let c = check_log_marginal(exact, m, se, 1e-3).unwrap();
        assert!(c.passed, "{c:?}");
        // Off by 0.1 nats: about 10 standard errors.
        let c = check_log_marginal(exact - 0.1, m, se, 1e-3).unwrap();
        assert!(!c.passed, "{c:?}");
    }

    /// The reported standard error matches the spread of repeated estimates
    /// (ratio within 0.8-1.25 over 200 repetitions, about 3.5 of its own SEs).
    #[test]
    fn standard_error_is_calibrated() {
        let (mut s1, mut s2, mut se_sum) = (0.0, 0.0, 0.0);
        let reps = 200;
        for seed in 0..reps {
            let (m, se) = mc_estimate(2.0, 2_000, 100 + seed);
            s1 += m;
            s2 += m * m;
            se_sum += se;
        }
        let mean = s1 / reps as f64;
        let sd = (s2 / reps as f64 - mean * mean).sqrt();
        let ratio = sd / (se_sum / reps as f64);
        assert!((0.8..1.25).contains(&ratio), "ratio {ratio}");
    }

    #[test]
    fn rejects_bad_input() {
        assert!(check_log_marginal(f64::NAN, 0.0, 0.1, 0.01).is_err());
        assert!(check_log_marginal(0.0, 0.0, 0.0, 0.01).is_err());
        assert!(check_log_marginal(0.0, 0.0, 0.1, 0.0).is_err());
        assert!(log_mean_exp(&[]).is_err());
        assert!(log_mean_exp(&[f64::NEG_INFINITY]).is_err());
        assert!((normal_upper_quantile(0.025) - 1.959_963_984_540_054).abs() < 1e-9);
    }
}

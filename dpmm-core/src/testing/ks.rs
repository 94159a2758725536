//! One-sample Kolmogorov-Smirnov test of draws against an exact CDF.
//!
//! The statistic is `D_n = sup_x |F_n(x) - F(x)|`; its p-value comes from the
//! Kolmogorov limit law `P(sqrt(n) D_n > x) -> Q(x) = 2 sum_{k>=1} (-1)^(k-1)
//! exp(-2 k^2 x^2)` evaluated at Stephens' (1970) small-sample corrected
//! argument `(sqrt(n) + 0.12 + 0.11 / sqrt(n)) D_n` (also Press et al.,
//! *Numerical Recipes*, section 14.3), accurate for `n >= 5`. The test
//! passes when the p-value is at least the stated false-alarm rate, so a
//! correct CDF fails with probability `false_alarm`; with a fixed seed the
//! verdict is deterministic.

use crate::dist::Univariate;
use crate::error::{DpmmError, Result};
use rand::SeedableRng;
use rand::rngs::StdRng;

/// The outcome of a KS test.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct KsResult {
    /// `D_n = sup |F_n - F|`.
    pub statistic: f64,
    /// Number of draws `n`.
    pub n: usize,
    /// Asymptotic p-value (Stephens-corrected Kolmogorov law).
    pub p_value: f64,
    /// The false-alarm rate the verdict is taken at.
    pub false_alarm: f64,
    /// `p_value >= false_alarm`.
    pub passed: bool,
}

/// The Kolmogorov survival function `Q(x) = P(K > x) = 2 sum_{k>=1}
/// (-1)^(k-1) exp(-2 k^2 x^2)`; `1` for `x <= 0`. For small `x` the
/// alternating series converges slowly, so there the equivalent form
/// `1 - sqrt(2 pi) / x sum_{k>=1} exp(-(2k-1)^2 pi^2 / (8 x^2))` is used.
///
/// ```
/// use dpmm_core::testing::ks::kolmogorov_sf;
/// // The 5% critical value of the Kolmogorov law is 1.3581.
/// assert!((kolmogorov_sf(1.358_1) - 0.05).abs() < 1e-4);
/// ```
#[must_use]
pub fn kolmogorov_sf(x: f64) -> f64 {
    if x.is_nan() || x <= 0.0 {
        return 1.0;
    }
    if x < 1.0 {
        let pi2 = std::f64::consts::PI * std::f64::consts::PI;
        let mut s = 0.0;
        for k in 1..=20 {
            let j = (2 * k - 1) as f64;
            s += (-j * j * pi2 / (8.0 * x * x)).exp();
        }
        (1.0 - (2.0 * std::f64::consts::PI).sqrt() / x * s).clamp(0.0, 1.0)
    } else {
        let mut s = 0.0;
        for k in 1..=100 {
            let kf = k as f64;
            let term = (-2.0 * kf * kf * x * x).exp();
            s += if k % 2 == 1 { term } else { -term };
            if term < 1e-17 {
                break;
            }
        }
        (2.0 * s).clamp(0.0, 1.0)
    }
}

fn check_false_alarm(false_alarm: f64) -> Result<f64> {
    if false_alarm > 0.0 && false_alarm < 1.0 {
        Ok(false_alarm)
    } else {
        Err(DpmmError::invalid(
            "false_alarm",
            false_alarm,
            "must be in (0, 1)",
        ))
    }
}

/// KS test of `samples` against the CDF `cdf`, at the false-alarm rate
/// `false_alarm` (e.g. `1e-3`).
///
/// Errors: no samples, a non-finite sample (named by index), `false_alarm`
/// outside `(0, 1)`, or a CDF value outside `[0, 1]`.
///
/// ```
/// use dpmm_core::testing::ks::ks_test;
/// // Evenly spread points are uniform-looking.
/// let xs: Vec<f64> = (0..100).map(|i| (i as f64 + 0.5) / 100.0).collect();
/// let r = ks_test(&xs, |x| x.clamp(0.0, 1.0), 0.01).unwrap();
/// assert!(r.passed && r.statistic <= 0.005 + 1e-12);
/// ```
pub fn ks_test(samples: &[f64], cdf: impl Fn(f64) -> f64, false_alarm: f64) -> Result<KsResult> {
    let false_alarm = check_false_alarm(false_alarm)?;
    if samples.is_empty() {
        return Err(DpmmError::Empty {
            what: "KS test: no samples".into(),
        });
    }
    if let Some((i, &v)) = samples.iter().enumerate().find(|(_, v)| !v.is_finite()) {
        return Err(DpmmError::invalid(
            &format!("sample[{i}]"),
            v,
            "must be finite",
        ));
    }
    let mut xs = samples.to_vec();
    xs.sort_by(f64::total_cmp);
    let n = xs.len();
    let nf = n as f64;
    let mut d: f64 = 0.0;
    for (i, &x) in xs.iter().enumerate() {
        let f = cdf(x);
        if !(0.0..=1.0).contains(&f) {
            return Err(DpmmError::invalid(
                &format!("cdf({x})"),
                f,
                "must be in [0, 1]",
            ));
        }
        d = d.max((i as f64 + 1.0) / nf - f).max(f - i as f64 / nf);
    }
    let sn = nf.sqrt();
    let p_value = kolmogorov_sf((sn + 0.12 + 0.11 / sn) * d);
    Ok(KsResult {
        statistic: d,
        n,
        p_value,
        false_alarm,
        passed: p_value >= false_alarm,
    })
}

/// Draw `n` values from `dist` with a `StdRng` seeded by `seed` and KS-test
/// them against `dist`'s own CDF: a self-consistency check of a
/// distribution value's sampler and CDF.
///
/// ```
/// use dpmm_core::dist::Gamma;
/// use dpmm_core::testing::ks::ks_test_dist;
/// let r = ks_test_dist(&Gamma::new(2.0, 3.0).unwrap(), 2000, 7, 1e-3).unwrap();
/// assert!(r.passed);
/// ```
pub fn ks_test_dist<D: Univariate>(
    dist: &D,
    n: usize,
    seed: u64,
    false_alarm: f64,
) -> Result<KsResult> {
    let mut rng = StdRng::seed_from_u64(seed);
    let xs: Vec<f64> = (0..n).map(|_| dist.draw(&mut rng)).collect();
    ks_test(&xs, |x| dist.cdf(x), false_alarm)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::dist::{Dist, Normal};
    use rand::RngExt;

    #[test]
    fn kolmogorov_sf_known_values() {
        // Critical values of the Kolmogorov law (e.g. Smirnov 1948 tables).
        for (x, q) in [
            (1.2238, 0.10),
            (1.3581, 0.05),
            (1.6276, 0.01),
            (1.9495, 0.001),
        ] {
            assert!(
                (kolmogorov_sf(x) - q).abs() < 2e-4,
                "Q({x}) = {}",
                kolmogorov_sf(x)
            );
        }
        // Both series agree where they switch.
        let pi2 = std::f64::consts::PI.powi(2);
        let small: f64 = 1.0
            - (2.0 * std::f64::consts::PI).sqrt()
                * (1..=20)
                    .map(|k| (-((2 * k - 1) as f64).powi(2) * pi2 / 8.0).exp())
                    .sum::<f64>();
        assert!((kolmogorov_sf(1.0) - small).abs() < 1e-12);
        assert!((kolmogorov_sf(0.999_999_9) - kolmogorov_sf(1.0)).abs() < 1e-6);
        assert_eq!(kolmogorov_sf(0.0), 1.0);
    }

    /// Under the null, the rejection rate at 5% over 400 seeded tests of 200
    /// uniforms is within 4 binomial standard deviations of 20.
    #[test]
    fn ks_is_calibrated_under_the_null() {
        let mut rng = StdRng::seed_from_u64(1);
        let mut rejected = 0;
        for _ in 0..400 {
            let xs: Vec<f64> = (0..200).map(|_| rng.random::<f64>()).collect();
            if !ks_test(&xs, |x| x.clamp(0.0, 1.0), 0.05).unwrap().passed {
                rejected += 1;
            }
        }
        let sd = (400.0f64 * 0.05 * 0.95).sqrt();
        assert!(
            (rejected as f64 - 20.0).abs() < 4.0 * sd,
            "rejected {rejected}"
        );
    }

    #[test]
    fn ks_detects_a_shift_and_rejects_bad_input() {
        let d = Normal::new(0.1, 1.0).unwrap();
        let mut rng = StdRng::seed_from_u64(2);
        let xs: Vec<f64> = (0..20_000).map(|_| d.draw(&mut rng)).collect();
        let null = Normal::new(0.0, 1.0).unwrap();
        let r = ks_test(&xs, |x| null.cdf(x), 1e-3).unwrap();
        assert!(!r.passed, "{r:?}");
        assert!(ks_test(&[], |x| x, 0.01).is_err());
        assert!(ks_test(&[0.5, f64::NAN], |x| x, 0.01).is_err());
        assert!(ks_test(&[0.5], |x| x, 1.5).is_err());
        assert!(ks_test(&[0.5], |_| 2.0, 0.01).is_err());
    }
}

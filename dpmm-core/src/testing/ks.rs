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

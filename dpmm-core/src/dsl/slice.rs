//! Univariate slice sampling (Neal 2003, "Slice sampling", Ann. Statist.
//! 31(3), section 4: stepping out, Fig. 3, and shrinkage, Fig. 5): the
//! fallback update of a scalar node of a `dpmm::model!` block that no
//! conjugate rule covers (its `PLAN` entry reads "slice (no conjugate
//! rule)"). The caller supplies the node's log full conditional up to a
//! constant, computed from its Markov blanket; the step leaves that
//! conditional invariant.
//!
//! A positive node is sampled on `u = ln x` ([`slice_step_positive`]), where
//! the density gains the Jacobian `x`, so one width fits nodes whose scale is
//! unknown (a Student-t degrees of freedom can be 0.5 or 50).

use crate::error::{DpmmError, Result};
use rand::{Rng, RngExt};

/// Tuning of one slice step: the initial interval width `w`, the most
/// stepping-out extensions `m` (Neal's `m`), and the largest number of
/// shrinkage proposals before the step reports an error.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SliceConfig {
    /// Initial interval width `w` (on the sampled scale).
    pub width: f64,
    /// Most steps out, `m` (Neal 2003, Fig. 3).
    pub max_steps_out: usize,
    /// Most shrinkage proposals before giving up.
    pub max_shrinks: usize,
}

impl Default for SliceConfig {
    /// `w = 1`, `m = 32`, 200 shrinkage proposals: on the log scale of a
    /// positive node an interval of `e^32` in ratio.
    fn default() -> Self {
        Self {
            width: 1.0,
            max_steps_out: 32,
            max_shrinks: 200,
        }
    }
}

/// One slice-sampling transition of `x0` for the log density `ln_f` (up to a
/// constant; `-inf` outside the support). Named `var` in errors.
///
/// Errors: `ln_f(x0)` not finite (the current value is outside the support or
/// the density is NaN there), a non-positive width, or no accepted point
/// after `max_shrinks` proposals.
///
/// ```
/// use dpmm_core::dsl::slice::{SliceConfig, slice_step};
/// use rand::SeedableRng;
/// let mut rng = rand::rngs::StdRng::seed_from_u64(1);
/// // a standard normal target
/// let x = slice_step("z", 0.3, |x| -0.5 * x * x, &SliceConfig::default(), &mut rng).unwrap();
/// assert!(x.is_finite());
/// ```
pub fn slice_step<R: Rng + ?Sized>(
    var: &str,
    x0: f64,
    mut ln_f: impl FnMut(f64) -> f64,
    cfg: &SliceConfig,
    rng: &mut R,
) -> Result<f64> {
    let w = cfg.width;
    if !(w.is_finite() && w > 0.0) {
        return Err(DpmmError::invalid(
            &format!("slice width of {var}"),
            w,
            "must be finite and > 0",
        ));
    }
    let f0 = ln_f(x0);
    if !f0.is_finite() {
        return Err(DpmmError::invalid(
            &format!("log full conditional of {var} at its current value {x0}"),
            f0,
            "must be finite (is the value inside the support?)",
        ));
    }
    // the slice: {x : ln f(x) > y}, y = ln f(x0) - Exp(1)
    let e: f64 = -(1.0 - rng.random::<f64>()).ln();
    let y = f0 - e;
    // stepping out (Fig. 3)
    let mut l = x0 - w * rng.random::<f64>();
    let mut r = l + w;
    let m = cfg.max_steps_out.max(1);
    let mut j = (m as f64 * rng.random::<f64>()).floor() as usize;
    let mut k = (m - 1).saturating_sub(j);
    while j > 0 && y < ln_f(l) {
        l -= w;
        j -= 1;
    }
    while k > 0 && y < ln_f(r) {
        r += w;
        k -= 1;
    }
    // shrinkage (Fig. 5)
    for _ in 0..cfg.max_shrinks.max(1) {
        let x1 = l + rng.random::<f64>() * (r - l);
        if y < ln_f(x1) {
            return Ok(x1);
        }
        if x1 < x0 {
            l = x1;
        } else {
            r = x1;
        }
    }
    Err(DpmmError::Config(format!(
        "slice sampler for {var}: no point accepted after {} shrinkage proposals (interval [{l}, {r}] around {x0})",
        cfg.max_shrinks
    )))
}

/// One slice-sampling transition of a positive `x0 > 0` for the log density
/// `ln_f` on `(0, inf)`, sampled on `u = ln x` (density `f(e^u) e^u`), so the
/// result is positive.
///
/// ```
/// use dpmm_core::dsl::slice::{SliceConfig, slice_step_positive};
/// use rand::SeedableRng;
/// let mut rng = rand::rngs::StdRng::seed_from_u64(1);
/// // a Gamma(3, 2) target
/// let ln_f = |x: f64| 2.0 * x.ln() - 2.0 * x;
/// let x = slice_step_positive("nu", 1.0, ln_f, &SliceConfig::default(), &mut rng).unwrap();
/// assert!(x > 0.0);
/// ```
pub fn slice_step_positive<R: Rng + ?Sized>(
    var: &str,
    x0: f64,
    mut ln_f: impl FnMut(f64) -> f64,
    cfg: &SliceConfig,
    rng: &mut R,
) -> Result<f64> {
    if !(x0.is_finite() && x0 > 0.0) {
        return Err(DpmmError::invalid(var, x0, "must be finite and > 0"));
    }
    let u = slice_step(
        var,
        x0.ln(),
        |u| {
            let x = u.exp();
            if x > 0.0 && x.is_finite() {
                ln_f(x) + u
            } else {
                f64::NEG_INFINITY
            }
        },
        cfg,
        rng,
    )?;
    Ok(u.exp().max(f64::MIN_POSITIVE))
}

#[cfg(test)]
mod tests {
    //! Invariance tests: a start drawn exactly from the target, moved by the
    //! slice transition, must still follow the target; with independent
    //! replicates the KS test applies exactly (false-alarm rate stated).
    use super::*;
    use crate::dist::{Beta, Dist, Gamma, Univariate};
    use crate::testing::ks::ks_test;
    use rand::SeedableRng;
    use rand::rngs::StdRng;

    const FALSE_ALARM: f64 = 1e-3;
    const N: usize = 2000;

    #[test]
    fn positive_step_keeps_a_gamma_invariant() {
        let target = Gamma::new(3.0, 2.0).unwrap();
        let mut rng = StdRng::seed_from_u64(11);
        let cfg = SliceConfig::default();
        let xs: Vec<f64> = (0..N)
            .map(|_| {
                let x0 = target.draw(&mut rng);
                // three transitions: each leaves the target invariant
                let mut x = x0;
                for _ in 0..3 {
                    x = slice_step_positive("x", x, |x| target.ln_pdf(&x), &cfg, &mut rng).unwrap();
                }
                x
            })
            .collect();
        let r = ks_test(&xs, |x| target.cdf(x), FALSE_ALARM).unwrap();
        assert!(r.passed, "{r:?}");
    }

    #[test]
    fn bounded_step_keeps_a_beta_invariant() {
        // support (0, 1) by -inf outside; a narrow width forces stepping out
        let target = Beta::new(2.0, 5.0).unwrap();
        let ln_f = |x: f64| {
            if x > 0.0 && x < 1.0 {
                target.ln_pdf(&x)
            } else {
                f64::NEG_INFINITY
            }
        };
        let cfg = SliceConfig {
            width: 0.05,
            ..SliceConfig::default()
        };
        let mut rng = StdRng::seed_from_u64(12);
        let xs: Vec<f64> = (0..N)
            .map(|_| {
                let x0 = target.draw(&mut rng);
                slice_step("x", x0, ln_f, &cfg, &mut rng).unwrap()
            })
            .collect();
        let r = ks_test(&xs, |x| target.cdf(x), FALSE_ALARM).unwrap();
        assert!(r.passed, "{r:?}");
    }

    #[test]
    fn a_long_chain_from_a_bad_start_reaches_the_target_mean() {
        // mixing check: the chain mean of a Gamma(3, 2) (mean 1.5, sd 0.866)
        // from x0 = 100, thinned enough that the standard error is ~ sd/sqrt(n)
        let target = Gamma::new(3.0, 2.0).unwrap();
        let mut rng = StdRng::seed_from_u64(13);
        let cfg = SliceConfig::default();
        let mut x = 100.0;
        let mut sum = 0.0;
        let n = 4000;
        for t in 0..(n + 100) {
            x = slice_step_positive("x", x, |x| target.ln_pdf(&x), &cfg, &mut rng).unwrap();
            if t >= 100 {
                sum += x;
            }
        }
        let mean = sum / n as f64;
        // 5 standard errors, allowing an integrated autocorrelation time of 4
        let se = 0.866 * (4.0 / n as f64).sqrt();
        assert!((mean - 1.5).abs() < 5.0 * se, "mean {mean}");
    }

    #[test]
    fn errors_name_the_variable() {
        let mut rng = StdRng::seed_from_u64(1);
        let cfg = SliceConfig::default();
        let e = slice_step("nu", 0.0, |_| f64::NAN, &cfg, &mut rng).unwrap_err();
        assert!(e.to_string().contains("nu"), "{e}");
        let e = slice_step_positive("nu", -1.0, |_| 0.0, &cfg, &mut rng).unwrap_err();
        assert!(e.to_string().contains("nu"), "{e}");
        let bad = SliceConfig { width: 0.0, ..cfg };
        assert!(slice_step("nu", 0.0, |_| 0.0, &bad, &mut rng).is_err());
    }
}

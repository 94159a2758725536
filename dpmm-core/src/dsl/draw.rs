//! Small numerical helpers of generated samplers. The laws themselves are the
//! registry's distribution types ([`crate::dist`]) returned by the conjugate
//! rules ([`crate::conjugate`]); this module only checks draws and picks an
//! index from log weights.

use crate::error::{DpmmError, Result};
use rand::Rng;
use rand::RngExt;

/// A draw of the positive variable `name`, checked: `0` (a gamma variate
/// underflowing for a tiny shape) becomes `f64::MIN_POSITIVE`; NaN, infinite
/// or negative values are a [`DpmmError::Numerical`] naming the variable, so a
/// chain never carries a silent NaN.
///
/// ```
/// use dpmm_core::dsl::draw::positive;
/// assert_eq!(positive("sigma2", 0.5).unwrap(), 0.5);
/// assert!(positive("sigma2", 0.0).unwrap() > 0.0);
/// assert!(positive("sigma2", f64::NAN).is_err());
/// ```
pub fn positive(name: &str, v: f64) -> Result<f64> {
    if v.is_finite() && v >= 0.0 {
        Ok(v.max(f64::MIN_POSITIVE))
    } else {
        Err(DpmmError::Numerical {
            context: format!("draw of {name} = {v}"),
        })
    }
}

/// `ln Gamma(x)` (statrs).
#[must_use]
pub fn ln_gamma_fn(x: f64) -> f64 {
    statrs::function::gamma::ln_gamma(x)
}

/// Draw an index with probability proportional to `exp(ln_w[k])`, stably
/// (subtracting the maximum). Returns `None` if no weight is finite.
pub fn categorical_ln<R: Rng + ?Sized>(ln_w: &[f64], rng: &mut R) -> Option<usize> {
    let max = ln_w
        .iter()
        .copied()
        .filter(|w| w.is_finite())
        .fold(f64::NEG_INFINITY, f64::max);
    if !max.is_finite() {
        return None;
    }
    let total: f64 = ln_w.iter().map(|w| (w - max).exp()).sum();
    let mut u: f64 = rng.random::<f64>() * total;
    let mut last = None;
    for (k, w) in ln_w.iter().enumerate() {
        let e = (w - max).exp();
        if e > 0.0 {
            last = Some(k);
        }
        if u < e {
            return Some(k);
        }
        u -= e;
    }
    last
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::SeedableRng;
    use rand::rngs::StdRng;

    /// Frequencies of 20k draws match the normalised weights (5 SE each).
    #[test]
    fn categorical_frequencies() {
        let mut rng = StdRng::seed_from_u64(1);
        let w = [0.2f64, 0.5, 0.3];
        let ln_w: Vec<f64> = w.iter().map(|x| x.ln() + 700.0).collect();
        let n = 20_000;
        let mut counts = [0usize; 3];
        for _ in 0..n {
            counts[categorical_ln(&ln_w, &mut rng).unwrap()] += 1;
        }
        for k in 0..3 {
            let f = counts[k] as f64 / n as f64;
            let se = (w[k] * (1.0 - w[k]) / n as f64).sqrt();
            assert!((f - w[k]).abs() < 5.0 * se, "{k}: {f}");
        }
        assert!(categorical_ln(&[f64::NEG_INFINITY], &mut rng).is_none());
        assert_eq!(categorical_ln(&[f64::NEG_INFINITY, 0.0], &mut rng), Some(1));
    }
}

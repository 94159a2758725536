//! The Bernoulli distribution on `{false, true}`: the law of a spike-and-slab
//! indicator.

use super::Dist;
use crate::error::{DpmmError, Result};
use rand::{Rng, RngExt};

/// `Bernoulli(p)`: `true` with probability `p`.
///
/// ```
/// use dpmm_core::dist::{Bernoulli, Dist};
/// let b = Bernoulli::new(0.25)?;
/// assert!((b.ln_pdf(&true) - 0.25f64.ln()).abs() < 1e-15);
/// assert!((b.ln_pdf(&false) - 0.75f64.ln()).abs() < 1e-15);
/// # Ok::<(), dpmm_core::DpmmError>(())
/// ```
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Bernoulli {
    p: f64,
    /// `ln p` and `ln (1 - p)`, kept apart so that a probability within
    /// rounding of 0 or 1 keeps a finite log of its complement.
    ln_p: f64,
    ln_q: f64,
}

/// `ln (1 + e^x)` without overflow.
fn softplus(x: f64) -> f64 {
    x.max(0.0) + (-x.abs()).exp().ln_1p()
}

impl Bernoulli {
    /// Errors unless `0 <= p <= 1`.
    pub fn new(p: f64) -> Result<Self> {
        if !(0.0..=1.0).contains(&p) {
            return Err(DpmmError::invalid("p", p, "must be in [0, 1]"));
        }
        Ok(Self {
            p,
            ln_p: p.ln(),
            ln_q: (-p).ln_1p(),
        })
    }

    /// From log-weights of `true` and `false` (unnormalised, not both
    /// `-inf`): `p = 1 / (1 + exp(ln_false - ln_true))`, with `ln p` and `ln
    /// (1 - p)` exact at any scale (a weight ratio of `e^700` keeps both
    /// logs finite).
    pub fn from_ln_weights(ln_true: f64, ln_false: f64) -> Result<Self> {
        if ln_true.is_nan()
            || ln_false.is_nan()
            || (ln_true == f64::NEG_INFINITY && ln_false == f64::NEG_INFINITY)
            || ln_true == f64::INFINITY
            || ln_false == f64::INFINITY
        {
            return Err(DpmmError::invalid(
                "log-weights of a Bernoulli",
                ln_true,
                "must be finite or -inf, not both -inf",
            ));
        }
        if ln_false == f64::NEG_INFINITY {
            return Self::new(1.0);
        }
        if ln_true == f64::NEG_INFINITY {
            return Self::new(0.0);
        }
        let d = ln_false - ln_true;
        let (ln_p, ln_q) = (-softplus(d), -softplus(-d));
        Ok(Self {
            p: ln_p.exp(),
            ln_p,
            ln_q,
        })
    }

    /// `P(true)`.
    #[must_use]
    pub fn p(&self) -> f64 {
        self.p
    }
}

impl Dist for Bernoulli {
    type Value = bool;
    fn draw<R: Rng + ?Sized>(&self, rng: &mut R) -> bool {
        rng.random::<f64>() < self.p
    }
    fn ln_pdf(&self, x: &bool) -> f64 {
        if *x { self.ln_p } else { self.ln_q }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn from_ln_weights_normalises_at_any_scale() {
        let b = Bernoulli::from_ln_weights(-1000.0, -1000.0 - 3.0_f64.ln()).unwrap();
        assert!((b.p() - 0.75).abs() < 1e-12);
        assert_eq!(
            Bernoulli::from_ln_weights(0.0, f64::NEG_INFINITY)
                .unwrap()
                .p(),
            1.0
        );
        assert!(Bernoulli::from_ln_weights(f64::NAN, 0.0).is_err());
        assert!(Bernoulli::new(1.5).is_err());
        // far in the tail both logs stay finite and exact
        let b = Bernoulli::from_ln_weights(0.0, -800.0).unwrap();
        assert_eq!(b.p(), 1.0);
        assert!((b.ln_pdf(&false) + 800.0).abs() < 1e-9);
        assert!(b.ln_pdf(&true).abs() < 1e-300);
    }
}

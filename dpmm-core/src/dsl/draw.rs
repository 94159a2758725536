//! Small numerical helpers of generated samplers. The laws themselves are the
//! registry's distribution types ([`crate::dist`]) returned by the conjugate
//! rules ([`crate::conjugate`]); this module only checks draws.

use crate::error::{DpmmError, Result};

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

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn positive_clamps_and_rejects() {
        assert_eq!(positive("x", 0.0).unwrap(), f64::MIN_POSITIVE);
        assert!(positive("x", -1.0).is_err());
        assert!(positive("x", f64::INFINITY).is_err());
    }
}

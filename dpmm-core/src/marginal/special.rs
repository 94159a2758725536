//! The scaled complementary error function `erfcx(x) = exp(x^2) erfc(x)` and
//! its logarithm for every real `x`, as the Laplace marginal needs them
//! (MATH.md section 5, erratum 3: `exp(z^2) erfc(z)` overflows in plain
//! floating point for the values that occur).
//!
//! Method (all in double precision, no external special functions):
//! - `0 <= x < 1`: `erfcx(x) = exp(x^2) - (2x / sqrt(pi)) sum_n (2x^2)^n / (1 3 5 ... (2n+1))`
//!   (Abramowitz and Stegun 7.1.6, a series of positive terms; at most about 20 terms);
//! - `x >= 1`: the Laplace continued fraction (Abramowitz and Stegun 7.1.14;
//!   Cody 1969 uses the same expansion for large arguments)
//!   `erfcx(x) = (1 / sqrt(pi)) / (x + (1/2) / (x + 1 / (x + (3/2) / (x + 2 / (x + ...)))))`,
//!   evaluated by the modified Lentz algorithm (Press et al., *Numerical
//!   Recipes* 3rd ed., section 5.2; at most about 190 steps, at `x = 1`);
//! - `x < 0`: `erfc(x) = 2 - erfc(-x)`, so `ln erfcx(x) = x^2 + ln(2 - erfc(-x))`
//!   with no cancellation and no overflow.
//!
//! Measured against 30-digit `mpmath` values: relative error below `3e-15` on
//! `[-10, 100]` (see the `marginal_laplace` tests). statrs's `erfc` was not
//! used: it is only accurate to about `1e-10` relative (for example at `x = 0.5`).

use std::f64::consts::PI;

/// Switch from the series to the continued fraction.
const CF_THRESHOLD: f64 = 1.0;

/// `erfcx(x) = exp(x^2) erfc(x)`. Finite for every `x >= -26.6`; overflows to
/// `+inf` below (use [`ln_erfcx`] there). NaN in, NaN out.
///
/// ```
/// use dpmm_core::marginal::special::erfcx;
/// assert!((erfcx(0.0) - 1.0).abs() < 1e-15);
/// // Large x: erfcx(x) ~ 1 / (x sqrt(pi)).
/// let x = 1e8;
/// assert!((erfcx(x) * x * std::f64::consts::PI.sqrt() - 1.0).abs() < 1e-15);
/// ```
#[must_use]
pub fn erfcx(x: f64) -> f64 {
    if x.is_nan() {
        x
    } else if x < 0.0 {
        2.0 * (x * x).exp() - erfcx(-x)
    } else if x < CF_THRESHOLD {
        series(x)
    } else if x > 1e150 {
        // The continued fraction's x^2 terms would overflow; here the first
        // term of the asymptotic series is exact to double precision.
        1.0 / (x * PI.sqrt())
    } else {
        continued_fraction(x) / PI.sqrt()
    }
}

/// `ln erfcx(x) = x^2 + ln erfc(x)`, finite for every finite `x`.
///
/// ```
/// use dpmm_core::marginal::special::ln_erfcx;
/// // Very negative x: erfc(x) -> 2, so ln erfcx(x) -> x^2 + ln 2.
/// assert!((ln_erfcx(-1e3) - (1e6 + 2f64.ln())).abs() < 1e-9);
/// assert!(ln_erfcx(1e300).is_finite());
/// ```
#[must_use]
pub fn ln_erfcx(x: f64) -> f64 {
    if x >= 0.0 {
        erfcx(x).ln()
    } else {
        // erfc(-|x|) = 2 - erfc(|x|), with erfc(|x|) in [0, 1].
        x * x + (2.0 - erfc_nonneg(-x)).ln()
    }
}

/// `erfc(x)` for `x >= 0` (underflows gracefully to 0).
fn erfc_nonneg(x: f64) -> f64 {
    if x < 27.0 {
        erfcx(x) * (-x * x).exp()
    } else {
        0.0
    }
}

/// `exp(x^2) - (2x / sqrt(pi)) sum_n (2x^2)^n / (2n+1)!!` for `0 <= x < 1`.
fn series(x: f64) -> f64 {
    let x2 = 2.0 * x * x;
    let mut term = 1.0;
    let mut sum = 1.0;
    let mut n = 0.0;
    while term > 1e-17 * sum {
        n += 1.0;
        term *= x2 / (2.0 * n + 1.0);
        sum += term;
    }
    (x * x).exp() - 2.0 * x / PI.sqrt() * sum
}

/// `1 / (x + (1/2) / (x + (2/2) / (x + (3/2) / ...)))` by modified Lentz, for `x >= 1`.
fn continued_fraction(x: f64) -> f64 {
    const TINY: f64 = 1e-300;
    let mut f = x;
    let mut c = x;
    let mut d = 0.0;
    for k in 1..10_000 {
        let a = 0.5 * k as f64;
        d = x + a * d;
        if d.abs() < TINY {
            d = TINY;
        }
        c = x + a / c;
        if c.abs() < TINY {
            c = TINY;
        }
        d = 1.0 / d;
        let delta = c * d;
        f *= delta;
        if (delta - 1.0).abs() < 1e-16 {
            break;
        }
    }
    1.0 / f
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn series_and_fraction_agree_at_the_switch() {
        let series_value = series(CF_THRESHOLD);
        let fraction = continued_fraction(CF_THRESHOLD) / PI.sqrt();
        assert!(
            (series_value / fraction - 1.0).abs() < 1e-14,
            "{series_value} {fraction}"
        );
    }
}

//! The scaled complementary error function `erfcx(x) = exp(x^2) erfc(x)` and
//! its logarithm for every real `x`, as the Laplace marginal needs them
//! (MATH.md section 5, erratum 3: `exp(z^2) erfc(z)` overflows in plain
//! floating point for the values that occur).
//!
//! Method (all in double precision, no external special functions):
//! - `0 <= x < 50`: one Chebyshev expansion of degree 23 in
//!   `u = 2 t - 1`, `t = 4 / (4 + x)`, of `erfcx(x) / t` (the change of
//!   variable of Press et al., *Numerical Recipes* 3rd ed., section 6.2.2;
//!   coefficients from `mpmath` at 50 digits; see `crate::numeric`), branch-free
//!   so that the Laplace marginal evaluates it in SIMD lanes;
//! - `x >= 50`: the asymptotic series
//!   `erfcx(x) = (1 / (x sqrt(pi))) sum_k (-1)^k (2k - 1)!! / (2 x^2)^k`
//!   (Abramowitz and Stegun 7.1.23) to `k = 6`, whose truncation error is
//!   below `2e-20` relative there;
//! - `x < 0`: `erfc(x) = 2 - erfc(-x)`, so `erfcx(x) = 2 exp(x^2) - erfcx(-x)`
//!   and `ln erfcx(x) = x^2 + ln(2 - erfcx(-x) exp(-x^2))`, with no
//!   cancellation (the argument of the log is in `[1, 2]`) and no overflow.
//!
//! Measured against 60-digit `mpmath` values in the `special_reference`
//! test (323 points): relative error at most `6.7e-16` on `[0, 1e200]`; on
//! `x < 0` at most `5.3e-17 (1 + 2 x^2)`, the factor being the condition
//! number of `erfcx` there (`exp(x^2)` moves by `2 x^2 eps` when `x` moves
//! by one rounding).
//! statrs's `erfc` was not used: it is only accurate to about `1e-10`
//! relative (for example at `x = 0.5`).

use crate::numeric::erfcx_nonneg;
use std::f64::consts::PI;

/// Start of the asymptotic series.
const ASYMPTOTIC_START: f64 = 50.0;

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
        2.0 * (x * x).exp() - erfcx_nonneg(-x)
    } else if x < ASYMPTOTIC_START {
        erfcx_nonneg(x)
    } else {
        asymptotic(x)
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
        // erfc(-|x|) = 2 - erfc(|x|), with erfc(|x|) = erfcx(|x|) exp(-x^2) in [0, 1]
        x * x + (2.0 - erfcx_nonneg(-x) * (-x * x).exp()).ln()
    }
}

/// The asymptotic series of `erfcx` (module doc), for `x >= 50`.
fn asymptotic(x: f64) -> f64 {
    let inv = 1.0 / x;
    // y = 1 / (2 x^2); underflows harmlessly to 0 for huge x
    let y = 0.5 * inv * inv;
    // 1 - y + 3 y^2 - 15 y^3 + 105 y^4 - 945 y^5 + 10395 y^6
    let s = 10395.0f64
        .mul_add(y, -945.0)
        .mul_add(y, 105.0)
        .mul_add(y, -15.0)
        .mul_add(y, 3.0)
        .mul_add(y, -1.0)
        .mul_add(y, 1.0);
    s * (1.0 / PI.sqrt()) / x
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn chebyshev_and_asymptotic_agree_at_the_switch() {
        // the marginal's kernel uses the Chebyshev expansion on the whole
        // half-line: it must agree with the series everywhere beyond 50
        let mut worst: f64 = 0.0;
        for i in 0..=3000 {
            let x = ASYMPTOTIC_START * 10f64.powf(i as f64 * 0.1);
            let (a, b) = (erfcx_nonneg(x), asymptotic(x));
            worst = worst.max((a / b - 1.0).abs());
        }
        eprintln!("worst {worst:e}");
        assert!(worst < 1e-15, "worst {worst:e}");
    }

    #[test]
    fn erfcx_solves_its_differential_equation() {
        // y' = 2 x y - 2 / sqrt(pi): check by a 4th-order central difference
        for i in 0..400 {
            let x = -3.0 + i as f64 * 0.1 + 0.013;
            let h = 1e-3;
            let d = (erfcx(x - 2.0 * h) - 8.0 * erfcx(x - h) + 8.0 * erfcx(x + h)
                - erfcx(x + 2.0 * h))
                / (12.0 * h);
            let want = 2.0 * x * erfcx(x) - 2.0 / PI.sqrt();
            assert!(
                (d - want).abs() < 1e-9 * want.abs().max(1.0),
                "x {x}: {d} vs {want}"
            );
        }
    }
}

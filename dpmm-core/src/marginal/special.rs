//! The scaled complementary error function `erfcx(x) = exp(x^2) erfc(x)` and
//! its logarithm for every real `x`, as the Laplace marginal needs them
//! (MATH.md section 5, erratum 3: `exp(z^2) erfc(z)` overflows in plain
//! floating point for the values that occur).
//!
//! Method (all in double precision, no external special functions):
//! - `0 <= x < 10`: a degree-8 Taylor expansion about the nearest point of a
//!   grid of spacing `1/32`, with the derivatives from the differential
//!   equation `y' = 2 x y - 2 / sqrt(pi)` (so `y^(k+1) = 2 x y^(k) + 2 k y^(k-1)`),
//!   and the grid values computed once (a `OnceLock`) by the two methods below;
//! - grid values for `x < 1`: `erfcx(x) = exp(x^2) - (2x / sqrt(pi)) sum_n (2x^2)^n / (1 3 5 ... (2n+1))`
//!   (Abramowitz and Stegun 7.1.6, a series of positive terms; at most about 20 terms);
//! - grid values for `x >= 1`, and `x >= 10`: the Laplace continued fraction
//!   (Abramowitz and Stegun 7.1.14; Cody 1969 uses the same expansion for large
//!   arguments)
//!   `erfcx(x) = (1 / sqrt(pi)) / (x + (1/2) / (x + 1 / (x + (3/2) / (x + 2 / (x + ...)))))`,
//!   evaluated by the modified Lentz algorithm (Press et al., *Numerical
//!   Recipes* 3rd ed., section 5.2; at most about 10 steps for `x >= 10`);
//! - `x < 0`: `erfc(x) = 2 - erfc(-x)`, so `ln erfcx(x) = x^2 + ln(2 - erfc(-x))`
//!   with no cancellation and no overflow.
//!
//! Measured against 30-digit `mpmath` values: relative error below `3e-15` on
//! `[-10, 100]` (see the `marginal_laplace` tests). statrs's `erfc` was not
//! used: it is only accurate to about `1e-10` relative (for example at `x = 0.5`).

use std::f64::consts::PI;

/// Switch from the series to the continued fraction (grid values).
const CF_THRESHOLD: f64 = 1.0;
/// Upper end of the tabulated range.
const TABLE_END: f64 = 10.0;
/// Grid points per unit.
const TABLE_DENSITY: f64 = 32.0;
/// Taylor degree.
const TAYLOR_DEGREE: usize = 8;

/// `erfcx` at `k / 32`, `k = 0..=320`.
fn table() -> &'static [f64] {
    static TABLE: std::sync::OnceLock<Vec<f64>> = std::sync::OnceLock::new();
    TABLE.get_or_init(|| {
        let n = (TABLE_END * TABLE_DENSITY) as usize;
        (0..=n)
            .map(|k| {
                let x = k as f64 / TABLE_DENSITY;
                if x < CF_THRESHOLD {
                    series(x)
                } else {
                    continued_fraction(x) / PI.sqrt()
                }
            })
            .collect()
    })
}

/// Taylor expansion of `erfcx` about the nearest grid point, `0 <= x < 10`.
fn tabulated(x: f64) -> f64 {
    let k = (x * TABLE_DENSITY).round() as usize;
    let x0 = k as f64 / TABLE_DENSITY;
    let h = x - x0;
    let two_x0 = 2.0 * x0;
    // y^(j) / j! by the recurrence y^(j+1) = 2 x0 y^(j) + 2 j y^(j-1).
    let y0 = table()[k];
    let mut prev = y0; // y^(j-1)
    let mut cur = two_x0 * y0 - 2.0 / PI.sqrt(); // y^(j)
    let mut sum = y0 + cur * h;
    let mut hp_over_fact = h; // h^j / j!
    for j in 1..TAYLOR_DEGREE {
        let next = two_x0 * cur + 2.0 * j as f64 * prev;
        hp_over_fact *= h / (j + 1) as f64;
        sum += next * hp_over_fact;
        prev = cur;
        cur = next;
    }
    sum
}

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
    } else if x < TABLE_END {
        tabulated(x)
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

/// `1 / (x + (1/2) / (x + (2/2) / (x + (3/2) / ...)))` by modified Lentz, for `x >= 1` (slow near 1: about 190 steps).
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

    #[test]
    fn taylor_matches_direct_evaluation() {
        for i in 0..2000 {
            let x = i as f64 * TABLE_END / 2000.0 + 0.0037;
            let direct = if x < CF_THRESHOLD {
                series(x)
            } else {
                continued_fraction(x) / PI.sqrt()
            };
            assert!(
                (tabulated(x.min(TABLE_END - 1e-9)) / direct - 1.0).abs() < 5e-15 || x >= TABLE_END,
                "x {x}"
            );
        }
    }
}

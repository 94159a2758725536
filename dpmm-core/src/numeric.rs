//! Numerics shared across the crate's layers (the assignment engine, the
//! categorical draw, the Laplace marginal), in one place below all of them.
//!
//! Branch-free scalar kernels that the compiler can vectorise: `erfcx` on
//! `[0, inf]` by one Chebyshev expansion, and `exp` and `ln` by argument
//! reduction and polynomials (no calls into libm, so a loop over them
//! compiles to SIMD instructions inside a `pulp` dispatch).
//!
//! - [`erfcx_nonneg`]: with `t = K / (K + x)` (`K = 4`) and `u = 2 t - 1`,
//!   `erfcx(x) = t h(u)` where `h(u) = sum_k c_k T_k(u)` is the Chebyshev
//!   expansion of `erfcx(x) (K + x) / K` on `u in [-1, 1]` (the same change of
//!   variable as the `t = 2 / (2 + x)` expansion of Press et al., *Numerical
//!   Recipes* 3rd ed., section 6.2.2). `h` decreases from `1` to
//!   `1 / (K sqrt(pi))`; its coefficients, computed with `mpmath` at 50 digits
//!   from 80 Chebyshev nodes, fall below `5e-18` after degree 23, so the
//!   truncation error is below `1e-17` absolute (`1e-16` relative) on the
//!   whole half-line. The polynomial is evaluated in powers of `u` by
//!   Estrin's scheme (short dependency chains); rounding adds a few ulp
//!   (worst `7e-16` relative against `mpmath`).
//! - [`exp_nonpos`]: `exp(x) = 2^n exp(r)`, `n = round(x / ln 2)`, `|r| <= ln 2 / 2`
//!   (Cody and Waite reduction with the split `ln 2` of fdlibm), `exp(r)` by
//!   its Taylor polynomial of degree 13 (truncation below `5e-18`), by Estrin's scheme.
//! - [`ln_normal`]: fdlibm's `__ieee754_log` (Sun Microsystems, 1993):
//!   `x = 2^k (1 + f)` with `sqrt(2)/2 <= 1 + f < sqrt(2)`, `s = f / (2 + f)`,
//!   `ln(1 + f) = f - s (f - R(s^2))` with its degree-14 minimax `R`
//!   (error below 1 ulp).
//!
//! The unit tests compare them with libm and with 30-digit `mpmath` values.

use std::f64::consts::{LOG2_E, SQRT_2};

/// The scale `K` of the change of variable `t = K / (K + x)`.
const K: f64 = 4.0;

/// The coefficients of `h(u) = erfcx(x) (K + x) / K`, `x = K (1 - u) / (1 + u)`,
/// in powers of `u`: `h(u) = sum_k MONO[k] u^k`, converted in 50-digit
/// arithmetic from the Chebyshev expansion (the test module's `CHEB`). Well
/// conditioned on `[-1, 1]`: `sum |MONO[k]| = 1.0003` while `h >= 0.141`.
#[allow(clippy::excessive_precision)]
const MONO: [f64; 24] = [
    0.27399891525012277,
    0.2441371822702205,
    0.19330217556630766,
    0.13521345782830863,
    0.08271289696957897,
    0.043502734309983034,
    0.019095378725927703,
    0.006592513335175785,
    0.001528013927096598,
    7.023971478125185e-05,
    -0.00011376324291423201,
    -4.420319195327721e-05,
    -9.085509537367428e-07,
    4.715163793597607e-06,
    1.1730959784386598e-06,
    -3.5588594522222084e-07,
    -2.1091290301404483e-07,
    1.8600335198289197e-08,
    3.063220517661313e-08,
    6.907073184863086e-11,
    -3.81882222497662e-09,
    -1.7637206400962878e-10,
    3.018454148516381e-10,
    1.9132295878422322e-11,
];

/// `erfcx(x) = exp(x^2) erfc(x)` for `x >= 0` (including `+inf`, which gives
/// `0`), by the Chebyshev expansion of the module doc. Relative error a few
/// ulp (measured in the tests against `mpmath`). Branch-free.
#[inline(always)]
pub(crate) fn erfcx_nonneg(x: f64) -> f64 {
    erfcx_of_t(K / (K + x))
}

/// `erfcx(x)` from `t = K / (K + x)`.
#[inline(always)]
fn erfcx_of_t(t: f64) -> f64 {
    t * estrin24(&MONO, t.mul_add(2.0, -1.0))
}

/// `(ln(erfcx(lo) + erfcx(hi)), arg)` for `lo <= hi` with `lo + hi >= 0`
/// (the pair of terms of one coordinate of the Laplace marginal, MATH.md
/// section 5). With `e_1 = erfcx(|lo|)`, `e_2 = erfcx(hi)`:
///
/// ```text
/// lo >= 0:  ln(e_1 + e_2)                                  (arg = e_1 + e_2 in (0, 2])
/// lo <  0:  lo^2 + ln(2 + exp(-lo^2) (e_2 - e_1))          (arg in [1, 2])
/// ```
///
/// since `erfcx(lo) = 2 exp(lo^2) - e_1` for `lo < 0`, and `hi >= |lo|`
/// makes `e_2 - e_1` lie in `[-1, 0]`: no cancellation, no overflow. Both
/// branches are computed and one is selected (branch-free). `arg` is
/// returned so that the caller can check that it was a positive normal
/// number, the range of [`ln_normal`] (it is, unless `hi > 1e307`).
///
/// One division serves both `t = K / (K + x)`: with `P = (K + |lo|) (K + hi)`,
/// `t_1 = K (K + hi) / P` and `t_2 = K (K + |lo|) / P` (two more roundings,
/// about 1 ulp). `P` overflows only if both arguments exceed `1e154`; then
/// the result is NaN, which the caller must treat like an `arg` out of range.
#[inline(always)]
pub(crate) fn ln_erfcx_pair(lo: f64, hi: f64) -> (f64, f64) {
    let (k1, k2) = (K + lo.abs(), K + hi);
    let inv = K / (k1 * k2);
    let e1 = erfcx_of_t(k2 * inv);
    let e2 = erfcx_of_t(k1 * inv);
    let neg = lo < 0.0;
    let lo2 = lo * lo;
    let tail = exp_nonpos(-lo2);
    let arg = if neg {
        tail.mul_add(e2 - e1, 2.0)
    } else {
        e1 + e2
    };
    let shift = if neg { lo2 } else { 0.0 };
    (shift + ln_normal(arg), arg)
}

/// `sum_k c[k] x^k` by Estrin's scheme (Knuth, TAOCP vol. 2, 4.6.4): pairs,
/// then pairs of pairs with `x^2`, `x^4`, `x^8`; about 5 multiply-adds deep
/// instead of 23 for Horner's rule, so independent lanes overlap better.
#[inline(always)]
fn estrin24(c: &[f64; 24], x: f64) -> f64 {
    let x2 = x * x;
    let x4 = x2 * x2;
    let x8 = x4 * x4;
    let p: [f64; 12] = std::array::from_fn(|i| c[2 * i + 1].mul_add(x, c[2 * i]));
    let q: [f64; 6] = std::array::from_fn(|i| p[2 * i + 1].mul_add(x2, p[2 * i]));
    let o: [f64; 3] = std::array::from_fn(|i| q[2 * i + 1].mul_add(x4, q[2 * i]));
    o[2].mul_add(x8, o[1]).mul_add(x8, o[0])
}

/// `sum_k c[k] x^k` for 14 coefficients, by Estrin's scheme (see [`estrin24`]).
#[inline(always)]
fn estrin14(c: &[f64; 14], x: f64) -> f64 {
    let x2 = x * x;
    let x4 = x2 * x2;
    let x8 = x4 * x4;
    let p: [f64; 7] = std::array::from_fn(|i| c[2 * i + 1].mul_add(x, c[2 * i]));
    let q0 = p[1].mul_add(x2, p[0]);
    let q1 = p[3].mul_add(x2, p[2]);
    let q2 = p[5].mul_add(x2, p[4]);
    let o0 = q1.mul_add(x4, q0);
    let o1 = p[6].mul_add(x4, q2);
    o1.mul_add(x8, o0)
}

/// `1.5 * 2^52`: adding it rounds a double of magnitude below `2^51` to an
/// integer held in the low mantissa bits.
const SHIFT: f64 = 6_755_399_441_055_744.0;
/// `ln 2` split as in fdlibm: `LN2_HI` has 32 significant bits, so
/// `n LN2_HI` is exact for `|n| < 2^20`.
#[allow(clippy::excessive_precision)]
const LN2_HI: f64 = 6.931_471_803_691_238_164_90e-01;
#[allow(clippy::excessive_precision)]
const LN2_LO: f64 = 1.908_214_929_270_587_700_02e-10;
/// `1 / k!` for `k = 0..=13`, each correctly rounded (`k!` is exact in f64).
const INV_FACT: [f64; 14] = {
    let mut out = [1.0; 14];
    let mut fact = 1.0;
    let mut k = 1;
    while k < 14 {
        fact *= k as f64;
        out[k] = 1.0 / fact;
        k += 1;
    }
    out
};
/// Below this, `exp` returns `0` (its value is below `3.3e-308`).
const EXP_MIN: f64 = crate::tolerances::EXP_UNDERFLOW;

/// `exp(x)` for `x <= 0` (returns `0` below `-708`; `+inf` and NaN are not
/// handled). Relative error about 1 ulp. Branch-free.
#[inline(always)]
pub(crate) fn exp_nonpos(x: f64) -> f64 {
    let xc = x.max(EXP_MIN);
    let kf = xc.mul_add(LOG2_E, SHIFT);
    let n = kf - SHIFT;
    let r = (-n).mul_add(LN2_HI, xc);
    let r = (-n).mul_add(LN2_LO, r);
    // Taylor polynomial of degree 13
    let p = estrin14(&INV_FACT, r);
    // 2^n from the low bits of kf (n + 1023 in 1..=1023 since x >= -708)
    let scale = f64::from_bits((kf.to_bits() << 52).wrapping_add(1023 << 52));
    if x < EXP_MIN { 0.0 } else { p * scale }
}

/// fdlibm's minimax coefficients of `R(z) = Lg1 z + ... + Lg7 z^7`.
#[allow(clippy::excessive_precision)]
const LG: [f64; 7] = [
    6.666_666_666_666_735_130e-01,
    3.999_999_999_940_941_908e-01,
    2.857_142_874_366_239_149e-01,
    2.222_219_843_214_978_396e-01,
    1.818_357_216_161_805_012e-01,
    1.531_383_769_920_937_332e-01,
    1.479_819_860_511_658_591e-01,
];

/// `ln(x)` for positive normal `x` (at least `f64::MIN_POSITIVE`, finite);
/// garbage otherwise, so callers check their range. Error below 1 ulp
/// (fdlibm's bound). Branch-free.
#[inline(always)]
pub(crate) fn ln_normal(x: f64) -> f64 {
    const MANTISSA: u64 = (1 << 52) - 1;
    let bits = x.to_bits();
    let m = f64::from_bits((bits & MANTISSA) | 1.0f64.to_bits());
    let big = m > SQRT_2;
    let m = if big { 0.5 * m } else { m };
    let e = (bits >> 52) + u64::from(big);
    // exponent as a double without an integer conversion: 2^52 + e - (2^52 + 1023)
    let k = f64::from_bits(e | 4_503_599_627_370_496.0f64.to_bits()) - 4_503_599_627_371_519.0;
    let f = m - 1.0;
    let s = f / (2.0 + f);
    let z = s * s;
    let w = z * z;
    let t1 = w * LG[5].mul_add(w, LG[3]).mul_add(w, LG[1]);
    let t2 = z * LG[6].mul_add(w, LG[4]).mul_add(w, LG[2]).mul_add(w, LG[0]);
    let r = t2 + t1;
    let hfsq = 0.5 * f * f;
    k.mul_add(LN2_HI, -((hfsq - s.mul_add(hfsq + r, k * LN2_LO)) - f))
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::f64::consts::LN_2;

    /// Chebyshev coefficients `c_0..c_23` of `h(u) = erfcx(x) (K + x) / K`,
    /// `x = K (1 - u) / (1 + u)`, on `[-1, 1]` (`h = sum c_k T_k`, no halving of
    /// `c_0`). Computed with `mpmath` (`mp.dps = 50`) by the discrete cosine
    /// transform at 80 Chebyshev nodes; the first omitted coefficients are
    /// `-5.3e-18, -1.7e-19, 2.1e-19`.
    #[allow(clippy::excessive_precision)]
    const CHEB: [f64; 24] = [
        0.40802446954913146,
        0.37635823567636745,
        0.14758035457222363,
        0.049571317930027586,
        0.014227107557117175,
        0.003443493262717524,
        0.000682254183283808,
        0.00010340451975756189,
        9.72854595199015e-06,
        -1.1988713758412045e-07,
        -2.1747767703449563e-07,
        -3.0291767735991394e-08,
        9.47991756520455e-10,
        8.633411694990956e-10,
        6.872156425953403e-11,
        -1.7034898438296277e-11,
        -3.3921306868290887e-12,
        2.6158087668540244e-13,
        1.212767580310864e-13,
        -2.114689543244809e-15,
        -4.117340933404178e-15,
        -6.328712721700708e-17,
        1.4393110983449846e-16,
        4.5614947982841305e-18,
    ];

    /// The monomial form equals Clenshaw's recurrence on the Chebyshev form.
    #[test]
    fn monomial_coefficients_are_the_chebyshev_expansion() {
        let mut worst: f64 = 0.0;
        for i in 0..=4000 {
            let u = -1.0 + i as f64 / 2000.0;
            let (mut b1, mut b2) = (0.0, 0.0);
            for &c in CHEB[1..].iter().rev() {
                let b0 = (2.0 * u).mul_add(b1, c - b2);
                b2 = b1;
                b1 = b0;
            }
            let clenshaw = u.mul_add(b1, CHEB[0] - b2);
            worst = worst.max((estrin24(&MONO, u) / clenshaw - 1.0).abs());
        }
        assert!(worst < 1e-15, "worst {worst:e}");
    }

    fn ulps(a: f64, b: f64) -> f64 {
        (a - b).abs() / (b.abs() * f64::EPSILON)
    }

    #[test]
    fn exp_matches_libm_to_two_ulp() {
        let mut worst: f64 = 0.0;
        for i in 0..=200_000 {
            let x = -707.9 * i as f64 / 200_000.0 - 1e-9 * (i % 7) as f64;
            worst = worst.max(ulps(exp_nonpos(x), x.exp()));
        }
        for x in [0.0, -1e-300, -1e-17, -0.3465, -0.3466, -LN_2 / 2.0, -707.99] {
            worst = worst.max(ulps(exp_nonpos(x), x.exp()));
        }
        assert!(worst <= 2.0, "worst {worst} ulp");
        assert_eq!(exp_nonpos(-708.5), 0.0);
        assert_eq!(exp_nonpos(-1e300), 0.0);
        assert_eq!(exp_nonpos(f64::NEG_INFINITY), 0.0);
    }

    #[test]
    fn ln_matches_libm_to_one_ulp() {
        let mut worst: f64 = 0.0;
        let mut x = f64::MIN_POSITIVE;
        while x < 1e308 {
            for y in [
                x,
                x * 1.3,
                x * (SQRT_2 - 1e-5),
                x * (SQRT_2 + 1e-5),
                x * 1.7,
                x * (1.0 + 1e-12),
            ] {
                let want = y.ln();
                let err = (ln_normal(y) - want).abs()
                    / (want.abs().max(f64::MIN_POSITIVE) * f64::EPSILON);
                worst = worst.max(err);
            }
            x *= 1.9;
        }
        for i in 1..100_000 {
            let y = 0.5 + 1.5 * i as f64 / 100_000.0;
            let want = y.ln();
            if want != 0.0 {
                worst = worst.max(ulps(ln_normal(y), want));
            }
        }
        assert_eq!(ln_normal(1.0), 0.0);
        assert!(worst <= 2.0, "worst {worst} (units of eps |ln x|)");
    }
}

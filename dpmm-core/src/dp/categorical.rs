//! The log-sum-exp categorical draw of every assignment step: from a row of
//! log weights ([`sample_log_weights`], in place, or lazily with some entries
//! known only by an upper bound).

use crate::error::{DpmmError, Result};
use crate::numeric::exp_nonpos;
use rand::{Rng, RngExt};

/// Draw an index with probability proportional to `exp(ln_w[k])`, by
/// log-sum-exp (subtract the maximum before exponentiating). Entries equal to
/// `-inf` have probability zero. Errors if no entry is finite or one is NaN
/// or `+inf`.
///
/// ```
/// use rand::SeedableRng;
/// let mut rng = rand::rngs::StdRng::seed_from_u64(1);
/// let k = dpmm_core::dp::sample_log_weights(&[f64::NEG_INFINITY, 0.0], &mut rng).unwrap();
/// assert_eq!(k, 1);
/// ```
pub fn sample_log_weights<R: Rng + ?Sized>(ln_w: &[f64], rng: &mut R) -> Result<usize> {
    let max = max_log_weight(ln_w)?;
    let total: f64 = ln_w.iter().map(|&w| exp_nonpos(w - max)).sum();
    let u = rng.random::<f64>() * total;
    Ok(pick(ln_w.iter().map(|&w| exp_nonpos(w - max)), u))
}

/// [`sample_log_weights`] that overwrites `w` with the unnormalised weights
/// `exp(w_k - max)` (one exponential per entry instead of two, computed in
/// SIMD lanes); the same draw from the same random number.
///
/// ```
/// use rand::SeedableRng;
/// let mut w = [0.0, 1.0, f64::NEG_INFINITY];
/// let rng = || rand::rngs::StdRng::seed_from_u64(4);
/// let a = dpmm_core::dp::sample_log_weights(&w, &mut rng()).unwrap();
/// let b = dpmm_core::dp::sample_log_weights_in_place(&mut w, &mut rng()).unwrap();
/// assert_eq!(a, b);
/// assert_eq!(w[1], 1.0);
/// ```
pub fn sample_log_weights_in_place<R: Rng + ?Sized>(w: &mut [f64], rng: &mut R) -> Result<usize> {
    let max = max_log_weight(w)?;
    pulp::Arch::new().dispatch(ExpShifted { w, max });
    // summed in order (not in lanes), so the total is the same on every
    // instruction set
    let total: f64 = w.iter().sum();
    let u = rng.random::<f64>() * total;
    Ok(pick(w.iter().copied(), u))
}

/// [`sample_log_weights_in_place`] with some log weights known only by an
/// upper bound until the draw needs them: the entries of `w` at the indices
/// `lazy` hold upper bounds, and `resolve(k)` returns the exact log weight of
/// entry `k` (at most its bound). The result is the draw
/// [`sample_log_weights_in_place`] makes on the resolved weights from the
/// same `rng` state, bit for bit, and `resolve` is called (once per index)
/// only when the bounds cannot settle it: when the uniform lands within the
/// bounded mass of a boundary it could move, or on a lazy entry (a
/// probability of about the bounded mass over the total).
///
/// Why it is the same draw: bounds below the largest known weight leave the
/// maximum, and so every known `exp(w_k - max)`, unchanged; each lazy
/// weight lies in `[0, cap]`, `cap` twice its bound's exponential; the
/// total, summed in order with rounding that is non-decreasing in each
/// term, lies between the sums with the lazy terms at `0` and at `cap`; and
/// the walk of `pick`, subtracting weights from the scaled uniform with
/// the same monotone rounding, is followed for the whole interval of
/// residuals at once: when every residual in it stops at the same known
/// entry, that is the eager draw's index. A bound at
/// least as large as the largest known weight is resolved first. `w` is left
/// holding the unnormalised weights of the known entries (and of all when
/// it resolved). Errors as
/// [`sample_log_weights`], and when a resolved weight exceeds its bound.
///
/// ```
/// use rand::SeedableRng;
/// let rng = || rand::rngs::StdRng::seed_from_u64(5);
/// let exact = [0.0, -1.0, -30.0];
/// let mut w = [0.0, -1.0, -20.0]; // entry 2 only bounded
/// let mut calls = 0;
/// let k = dpmm_core::dp::sample_log_weights_lazy(&mut w, &[2], |_| {
///     calls += 1;
///     Ok(exact[2])
/// }, &mut rng()).unwrap();
/// assert_eq!(k, dpmm_core::dp::sample_log_weights(&exact, &mut rng()).unwrap());
/// assert_eq!(calls, 0);
/// ```
pub fn sample_log_weights_lazy<R, F>(
    w: &mut [f64],
    lazy: &[usize],
    mut resolve: F,
    rng: &mut R,
) -> Result<usize>
where
    R: Rng + ?Sized,
    F: FnMut(usize) -> Result<f64>,
{
    if lazy.is_empty() {
        return sample_log_weights_in_place(w, rng);
    }
    let is_lazy = |k: usize| lazy.contains(&k);
    // each lazy index once, with its first position in `lazy`
    let firsts = || {
        lazy.iter()
            .enumerate()
            .filter(|&(n, k)| !lazy[..n].contains(k))
            .map(|(n, &k)| (n, k))
    };
    let mut max = f64::NEG_INFINITY;
    for (k, &v) in w.iter().enumerate() {
        if v.is_nan() || v == f64::INFINITY {
            return Err(DpmmError::Numerical {
                context: "assignment kernel: a log weight (or bound) is NaN or +inf".into(),
            });
        }
        if !is_lazy(k) && v > max {
            max = v;
        }
    }
    if lazy.iter().any(|&k| w[k] >= max) {
        // a bound could be the maximum: resolve everything
        for (_, k) in firsts() {
            w[k] = checked(k, w[k], resolve(k)?)?;
        }
        return sample_log_weights_in_place(w, rng);
    }
    // the lazy bounds set aside (on the stack when at most eight), their
    // entries -inf while the known ones are exponentiated in SIMD lanes
    let mut small = [f64::NEG_INFINITY; 8];
    let mut large = Vec::new();
    let bounds: &mut [f64] = if lazy.len() <= small.len() {
        &mut small[..lazy.len()]
    } else {
        large.resize(lazy.len(), f64::NEG_INFINITY);
        &mut large
    };
    for (n, k) in firsts() {
        bounds[n] = std::mem::replace(&mut w[k], f64::NEG_INFINITY);
    }
    pulp::Arch::new().dispatch(ExpShifted { w, max });
    // a lazy weight is at most `cap`
    let cap = |k: usize| {
        lazy.iter()
            .position(|&l| l == k)
            .map(|n| 2.0 * exp_nonpos(bounds[n] - max))
    };
    let lo: f64 = w.iter().sum();
    let hi = w
        .iter()
        .enumerate()
        .fold(0.0, |s, (k, &e)| s + cap(k).unwrap_or(e));
    let u = rng.random::<f64>();
    if let Some(k) = pick_settled(w, cap, u * lo, u * hi) {
        return Ok(k);
    }
    for (n, k) in firsts() {
        w[k] = exp_nonpos(checked(k, bounds[n], resolve(k)?)? - max);
    }
    let total: f64 = w.iter().sum();
    Ok(pick(w.iter().copied(), u * total))
}

/// [`pick`] for every argument in `[lo, hi]` and every lazy weight `k` in
/// `[0, cap(k)]` (`cap` is `None` for the known ones), walking the
/// interval of residuals: the index if they all agree, else `None`.
fn pick_settled(
    w: &[f64],
    cap: impl Fn(usize) -> Option<f64>,
    mut lo: f64,
    mut hi: f64,
) -> Option<usize> {
    for (k, &e) in w.iter().enumerate() {
        if let Some(c) = cap(k) {
            // passed over whatever its weight, if lo is at least its cap
            if c == 0.0 {
                continue;
            }
            if lo < c {
                return None;
            }
            lo -= c;
        } else if e > 0.0 {
            if hi < e {
                return Some(k);
            }
            if lo < e {
                return None;
            }
            lo -= e;
            hi -= e;
        }
    }
    None
}

/// `exact`, or an error if it is NaN or above its `bound`.
fn checked(k: usize, bound: f64, exact: f64) -> Result<f64> {
    if exact <= bound || exact == f64::NEG_INFINITY {
        Ok(exact)
    } else {
        Err(DpmmError::Numerical {
            context: format!(
                "assignment kernel: log weight {k} resolved to {exact}, above its bound {bound}"
            ),
        })
    }
}

/// `w_k <- exp(w_k - max)` (`max >= w_k`), compiled for the best
/// instruction set found at run time.
struct ExpShifted<'a> {
    w: &'a mut [f64],
    max: f64,
}

impl pulp::WithSimd for ExpShifted<'_> {
    type Output = ();
    #[inline(always)]
    fn with_simd<S: pulp::Simd>(self, _simd: S) {
        for v in self.w.iter_mut() {
            *v = exp_nonpos(*v - self.max);
        }
    }
}

/// The maximum of `ln_w`; errors on NaN, `+inf` or no finite entry.
fn max_log_weight(ln_w: &[f64]) -> Result<f64> {
    let mut max = f64::NEG_INFINITY;
    for &w in ln_w {
        if w.is_nan() || w == f64::INFINITY {
            return Err(DpmmError::Numerical {
                context: "assignment kernel: a log weight is NaN or +inf".into(),
            });
        }
        if w > max {
            max = w;
        }
    }
    if max == f64::NEG_INFINITY {
        return Err(DpmmError::Numerical {
            context: "assignment kernel: every log weight is -inf".into(),
        });
    }
    Ok(max)
}

/// The first index whose cumulative weight exceeds `u` (the last positive
/// weight if rounding leaves `u` past the total).
fn pick(weights: impl Iterator<Item = f64>, mut u: f64) -> usize {
    let mut last = 0;
    for (k, e) in weights.enumerate() {
        if e > 0.0 {
            last = k;
            if u < e {
                return k;
            }
            u -= e;
        }
    }
    last
}

//! The paper's Laplace marginal (Appendix A), in log space.
//!
//! With the eigen-decomposition `X'X = S diag(mu) S'` (so `A = X'X / s2 = S D S'`,
//! `D = diag(mu) / s2`), `E = S' X'Y / s2`, `r_i = sum_j |S_ji|`,
//! `b_i = -lambda r_i / sigma` (MATH.md section 5, with erratum 1):
//!
//! ```text
//! log q0 = p log(lambda / (2 sigma)) - n/2 log(2 pi s2) - Y'Y / (2 s2)
//!          + sum_{i <= rank} log(T1_i + T2_i) + sum_{i > rank} log(2 sigma / (lambda r_i))
//! T1_i = sqrt(pi / (2 d_i)) exp((b_i - e_i)^2 / (2 d_i)) erfc(-(b_i - e_i) / sqrt(2 d_i))
//! T2_i = same with (b_i + e_i)
//! ```
//!
//! Each `T` is `sqrt(pi / (2 d)) erfcx(z)` with `z = -(b -+ e) / sqrt(2 d)`
//! (erratum 3: scaled terms, no overflow for any `n`, `p` or `lambda`). With
//! `a_i = |q_i| / sqrt(2 mu_i)`, `c_i = r_i / sqrt(2 mu_i)` (`q = S' X'Y`) the
//! two arguments are `z = lambda c_i -+ a_i / sigma`, and the constants
//! regroup: `sigma` cancels between `log(lambda / (2 sigma))` and
//! `log sqrt(pi s2 / (2 mu_i))`, and a null-space coordinate contributes
//! only `-log r_i`, so
//!
//! ```text
//! log q0 = -n/2 log(2 pi s2) - Y'Y / (2 s2) + rank (log lambda + log(pi / 8) / 2)
//!          - sum_{i <= rank} log(mu_i) / 2 - sum_{i > rank} log r_i
//!          + sum_{i <= rank} log(erfcx(lambda c_i - a_i / sigma) + erfcx(lambda c_i + a_i / sigma))
//! ```
//!
//! Everything but the last sum and the first three terms is cached
//! ([`LaplaceCache`]); the last sum runs in SIMD lanes (`sum` submodule:
//! a branch-free Chebyshev `erfcx` and polynomial `exp`/`ln`, no libm calls).

mod sum;

use super::special::ln_erfcx;
use super::{BaseParams, Marginal};
use crate::data::SuffStats;
use crate::error::{DpmmError, Result, positive};
use nalgebra::{DMatrix, DVector, SymmetricEigen};
use std::f64::consts::PI;

/// The paper's closed-form "marginal" under the Laplace prior (Appendix A,
/// MATH.md section 5). Exact only when `X'X` is diagonal; otherwise a lower bound.
///
/// **Exact only for orthogonal designs; a lower bound otherwise.** The
/// substitution `beta = S g` replaces `sum_j |(S g)_j|` by the larger
/// `sum_i r_i |g_i|` (triangle inequality), so the prior is under-weighted
/// whenever `S` is not a signed permutation. The gap is measured in the
/// `marginal_laplace` and `marginal_scale` tests against 2-D quadrature and the
/// exact scale-mixture identity: 0.7 to 2 nats on correlated `p = 2` designs,
/// 7 to 15 nats on robot-like potential-field features (`p = 12`, 400 rows,
/// `lambda2` from 0.1 to 10), and 80 to 290 nats on 71 correlated features
/// with 44 rows. A sampler that
/// uses it under-weights new clusters; the exact alternative is
/// [`super::AuxiliaryScales`] (MATH.md section 6).
///
/// Ranks: eigenvalues `mu_i <= p * eps * max(mu)` are treated as zero and
/// contribute `log(2 sigma / (lambda r_i))` (the integral of
/// `exp(-lambda r_i |g| / sigma)`); the formula is continuous in `d_i -> 0`, so
/// the threshold is not delicate. A design whose `X'X` is diagonal to 12
/// digits (`|G_jk| <= 1e-12 sqrt(G_jj G_kk)`) uses `S = I` exactly, so tied
/// column norms do not produce an arbitrary rotation.
///
/// ```
/// use dpmm_core::marginal::{BaseParams, LaplaceMarginal, Marginal};
/// use dpmm_core::data::LinearSystem;
/// use nalgebra::{DMatrix, DVector};
/// let s = LinearSystem::new("t", DVector::from_vec(vec![0.8, -0.3, 0.1]),
///     DMatrix::from_row_slice(3, 2, &[1.0, 0.0, 0.0, 1.0, 0.5, 0.5])).unwrap().suff_stats();
/// let cache = LaplaceMarginal.prepare(&s).unwrap();   // once per trajectory
/// let params = BaseParams { sigma2: 0.5, lambda2: 2.0 };
/// let lq0 = LaplaceMarginal.ln_marginal(&s, &cache, &params).unwrap();
/// assert!(lq0.is_finite());
/// ```
#[derive(Debug, Clone, Copy, Default)]
pub struct LaplaceMarginal;

/// Cached eigen-decomposition of `X'X` for one trajectory.
///
/// Holds what does not depend on `(sigma2, lambda2)`: the eigenvalues `mu_i`
/// of `X'X` (clamped at 0), `r_i = sum_j |S_ji|`, `S' X'Y`, the rank mask,
/// and, for the coordinates outside the null space, `a_i` and `c_i` of the
/// module formula in struct-of-arrays form together with the constant
/// `-sum log(mu_i) / 2 - sum_null log r_i`. `O(p)` memory beyond the `p x p`
/// eigenvectors (kept for inspection); computing it costs one symmetric
/// eigen-decomposition (`O(p^3)`), after which
/// [`LaplaceMarginal::ln_marginal`] is `O(rank)`.
#[derive(Debug, Clone)]
pub struct LaplaceCache {
    eigenvectors: DMatrix<f64>,
    mu: DVector<f64>,
    r: DVector<f64>,
    rank: usize,
    /// `|q_i| / sqrt(2 mu_i)` for the `rank` non-null coordinates, then
    /// zeros up to a multiple of `sum::LANES`.
    a: Vec<f64>,
    /// `r_i / sqrt(2 mu_i)`, padded likewise.
    c: Vec<f64>,
    /// `1` for the non-null coordinates, `0` for the padding.
    w: Vec<f64>,
    /// `-sum_{non-null} log(mu_i) / 2 - sum_{null} log r_i`.
    constant: f64,
}

impl LaplaceCache {
    /// Eigenvalues of `X'X` (not divided by `sigma2`), clamped at 0.
    #[must_use]
    pub fn eigenvalues(&self) -> &DVector<f64> {
        &self.mu
    }
    /// Eigenvectors `S` of `X'X` (columns).
    #[must_use]
    pub fn eigenvectors(&self) -> &DMatrix<f64> {
        &self.eigenvectors
    }
    /// `r_i = sum_j |S_ji|` (`>= 1`; all equal to 1 iff `S` is a signed permutation).
    #[must_use]
    pub fn r(&self) -> &DVector<f64> {
        &self.r
    }
    /// Numerical rank of `X'X` used by the formula.
    #[must_use]
    pub fn rank(&self) -> usize {
        self.rank
    }
}

impl LaplaceMarginal {
    /// The eigen-decomposition cache of `stats` (same as [`Marginal::prepare`]).
    pub fn cache(stats: &SuffStats) -> Result<LaplaceCache> {
        let p = stats.p();
        let g = &stats.xtx;
        if g.nrows() != p || g.ncols() != p {
            return Err(DpmmError::DimensionMismatch {
                trajectory: "-".into(),
                field: "X'X".into(),
                expected: p,
                got: g.nrows(),
            });
        }
        if let Some(v) = g.iter().chain(stats.xty.iter()).find(|v| !v.is_finite()) {
            return Err(DpmmError::invalid(
                "sufficient statistics",
                *v,
                "must be finite",
            ));
        }
        let diagonal = (0..p).all(|j| {
            (0..j).all(|k| g[(j, k)].abs() <= 1e-12 * (g[(j, j)] * g[(k, k)]).abs().sqrt())
        });
        let (eigenvectors, mu) = if diagonal {
            (DMatrix::identity(p, p), g.diagonal())
        } else {
            let sym = (g + g.transpose()) * 0.5;
            let eig = SymmetricEigen::try_new(sym, f64::EPSILON, 0).ok_or_else(|| {
                DpmmError::Numerical {
                    context: "Laplace marginal: eigen-decomposition of X'X did not converge".into(),
                }
            })?;
            (eig.eigenvectors, eig.eigenvalues)
        };
        let mu = mu.map(|m| m.max(0.0));
        let tol = p as f64 * f64::EPSILON * mu.max();
        let null: Vec<bool> = mu.iter().map(|&m| m <= tol).collect();
        let r = DVector::from_fn(p, |i, _| {
            eigenvectors.column(i).iter().map(|v| v.abs()).sum::<f64>()
        });
        let q = eigenvectors.tr_mul(&stats.xty);
        let rank = null.iter().filter(|z| !**z).count();
        let padded = rank.div_ceil(sum::LANES) * sum::LANES;
        let (mut a, mut c, mut w) = (
            Vec::with_capacity(padded),
            Vec::with_capacity(padded),
            Vec::with_capacity(padded),
        );
        let mut constant = 0.0;
        for i in 0..p {
            if null[i] {
                constant -= r[i].ln();
            } else {
                let root = (2.0 * mu[i]).sqrt();
                a.push(q[i].abs() / root);
                c.push(r[i] / root);
                w.push(1.0);
                constant -= 0.5 * mu[i].ln();
            }
        }
        a.resize(padded, 0.0);
        c.resize(padded, 0.0);
        w.resize(padded, 0.0);
        Ok(LaplaceCache {
            eigenvectors,
            mu,
            r,
            rank,
            a,
            c,
            w,
            constant,
        })
    }

    /// `log q0` from a cache (see the type-level formula). `O(p)`, no allocation.
    pub fn ln_marginal_cached(
        stats: &SuffStats,
        cache: &LaplaceCache,
        params: &BaseParams,
    ) -> Result<f64> {
        let s2 = positive("sigma2", params.sigma2)?;
        let lambda2 = positive("lambda2", params.lambda2)?;
        let p = stats.p();
        if cache.mu.len() != p {
            return Err(DpmmError::DimensionMismatch {
                trajectory: "-".into(),
                field: "Laplace cache features".into(),
                expected: p,
                got: cache.mu.len(),
            });
        }
        let sigma = s2.sqrt();
        let lambda = lambda2.sqrt();
        let (mut sum, low) = sum::ln_erfcx_sums(&cache.a, &cache.c, &cache.w, lambda, 1.0 / sigma);
        if !(sum.is_finite() && low >= f64::MIN_POSITIVE) {
            // outside the kernel's range (an argument of erfcx above 1e307,
            // or an infinite term): the libm-based evaluation decides
            sum = reference_sum(cache, lambda, sigma);
        }
        let total = -0.5 * stats.n as f64 * (2.0 * PI * s2).ln() - stats.yty / (2.0 * s2)
            + cache.rank as f64 * (0.5 * lambda2.ln() + 0.5 * (PI / 8.0).ln())
            + cache.constant
            + sum;
        if total.is_finite() {
            Ok(total)
        } else {
            Err(DpmmError::Numerical {
                context: format!(
                    "Laplace marginal at sigma2 = {s2}, lambda2 = {lambda2} (n = {})",
                    stats.n
                ),
            })
        }
    }
}

/// `sum_i ln(erfcx(z_i-) + erfcx(z_i+))` over the non-null coordinates
/// (module formula) by the libm-based [`ln_erfcx`] and a log-sum-exp: the
/// scalar reference of the SIMD sum, used where that one is out of range.
fn reference_sum(cache: &LaplaceCache, lambda: f64, sigma: f64) -> f64 {
    let mut total = 0.0;
    for (a, c) in cache.a.iter().zip(&cache.c).take(cache.rank) {
        let (u, v) = (a / sigma, c * lambda);
        // erfcx is decreasing: the smaller argument gives the larger term
        let hi = ln_erfcx(v - u);
        let lo = ln_erfcx(v + u);
        total += hi + (lo - hi).exp().ln_1p();
    }
    total
}

impl Marginal for LaplaceMarginal {
    type Cache = LaplaceCache;
    fn name(&self) -> &'static str {
        "laplace"
    }
    fn prepare(&self, stats: &SuffStats) -> Result<LaplaceCache> {
        Self::cache(stats)
    }
    fn ln_marginal(
        &self,
        stats: &SuffStats,
        cache: &LaplaceCache,
        params: &BaseParams,
    ) -> Result<f64> {
        Self::ln_marginal_cached(stats, cache, params)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::rngs::StdRng;
    use rand::{RngExt, SeedableRng};

    /// A cache holding the given `(a_i, c_i)` directly (padded like `cache`).
    fn cache_of(a: &[f64], c: &[f64]) -> LaplaceCache {
        let rank = a.len();
        let padded = rank.div_ceil(sum::LANES) * sum::LANES;
        let pad = |v: &[f64], fill: f64| {
            let mut v = v.to_vec();
            v.resize(padded, fill);
            v
        };
        LaplaceCache {
            eigenvectors: DMatrix::identity(rank, rank),
            mu: DVector::from_element(rank, 1.0),
            r: DVector::from_element(rank, 1.0),
            rank,
            a: pad(a, 0.0),
            c: pad(c, 0.0),
            w: pad(&vec![1.0; rank], 0.0),
            constant: 0.0,
        }
    }

    /// The SIMD sum equals the libm-based reference (a log-sum-exp of
    /// `ln_erfcx` values with the asymptotic series beyond 50) to `8 eps`
    /// times the sum of the absolute values of the terms, over random
    /// coordinates whose arguments range from about `-1e7` to `1e7`, at
    /// every rank from 1 to 40 (so every padding pattern).
    #[test]
    fn simd_sum_matches_reference_sum() {
        let mut rng = StdRng::seed_from_u64(11);
        let mut worst: f64 = 0.0;
        for rank in 1..=40 {
            for _ in 0..10 {
                let a: Vec<f64> = (0..rank)
                    .map(|_| {
                        if rng.random::<f64>() < 0.1 {
                            0.0
                        } else {
                            10f64.powf(rng.random_range(-6.0..4.0))
                        }
                    })
                    .collect();
                let b: Vec<f64> = (0..rank)
                    .map(|_| 10f64.powf(rng.random_range(-4.0..4.0)))
                    .collect();
                let lambda = 10f64.powf(rng.random_range(-4.0..3.0));
                let sigma = 10f64.powf(rng.random_range(-1.5..1.5));
                let cache = cache_of(&a, &b);
                let (got, low) =
                    sum::ln_erfcx_sums(&cache.a, &cache.c, &cache.w, lambda, 1.0 / sigma);
                assert!(low >= f64::MIN_POSITIVE);
                let want = reference_sum(&cache, lambda, sigma);
                let scale: f64 = a
                    .iter()
                    .zip(&b)
                    .map(|(a, b)| reference_sum(&cache_of(&[*a], &[*b]), lambda, sigma).abs())
                    .sum();
                let err = (got - want).abs() / (f64::EPSILON * scale.max(1.0));
                worst = worst.max(err);
                assert!(
                    err <= 8.0,
                    "rank {rank}, lambda {lambda}, sigma {sigma}: {got} vs {want}"
                );
            }
        }
        eprintln!("SIMD vs reference sum: worst {worst:.2} eps scale");
    }

    /// Beyond the kernel's range (an argument of `erfcx` near `1e308`, where
    /// the sum of the two terms is subnormal) the reference path takes over.
    #[test]
    fn out_of_range_arguments_use_the_reference_path() {
        let cache = cache_of(&[0.0, 1.0], &[1e308, 2.0]);
        let (_, low) = sum::ln_erfcx_sums(&cache.a, &cache.c, &cache.w, 1.0, 1.0);
        assert!(low < f64::MIN_POSITIVE);
        let stats = SuffStats {
            xtx: DMatrix::identity(2, 2),
            xty: DVector::zeros(2),
            yty: 0.0,
            n: 3,
        };
        let params = BaseParams {
            sigma2: 1.0,
            lambda2: 1.0,
        };
        let got = LaplaceMarginal::ln_marginal_cached(&stats, &cache, &params).unwrap();
        // erfcx(1e308) = 1 / (1e308 sqrt(pi)) to double precision
        let first = (2.0 / (1e308 * PI.sqrt())).ln();
        let second = (ln_erfcx(3.0) - ln_erfcx(1.0)).exp().ln_1p() + ln_erfcx(1.0);
        let want = -1.5 * (2.0 * PI).ln() + 2.0 * 0.5 * (PI / 8.0).ln() + first + second;
        assert!((got - want).abs() < 1e-12 * want.abs(), "{got} vs {want}");
    }
}

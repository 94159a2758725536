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
//! Each `T` is `sqrt(pi / (2 d)) erfcx(z)` with `z = -(b -+ e) / sqrt(2 d)`, so the
//! sum is evaluated as a log-sum-exp of [`ln_erfcx`] values (erratum 3): no
//! overflow for any `n`, `p` or `lambda`.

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
/// of `X'X` (clamped at 0), `r_i = sum_j |S_ji|`, `S' X'Y`, and the rank mask.
/// `O(p)` memory beyond the `p x p` eigenvectors (kept for inspection);
/// computing it costs one symmetric eigen-decomposition (`O(p^3)`), after
/// which [`LaplaceMarginal::ln_marginal`] is `O(p)`.
#[derive(Debug, Clone)]
pub struct LaplaceCache {
    eigenvectors: DMatrix<f64>,
    mu: DVector<f64>,
    r: DVector<f64>,
    q: DVector<f64>,
    null: Vec<bool>,
    /// `log mu_i` (`0` where `mu_i` is in the null space).
    ln_mu: DVector<f64>,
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
        self.null.iter().filter(|z| !**z).count()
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
            eigenvectors.column(i).iter().map(|v| v.abs()).sum()
        });
        let q = eigenvectors.tr_mul(&stats.xty);
        let ln_mu = DVector::from_fn(p, |i, _| if null[i] { 0.0 } else { mu[i].ln() });
        Ok(LaplaceCache {
            eigenvectors,
            mu,
            r,
            q,
            null,
            ln_mu,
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
        let n = stats.n as f64;
        let mut total = p as f64 * (lambda / (2.0 * sigma)).ln()
            - 0.5 * n * (2.0 * PI * s2).ln()
            - stats.yty / (2.0 * s2);
        let inv_sigma = 1.0 / sigma;
        let half_ln_pi_s2_over_2 = 0.5 * (0.5 * PI * s2).ln();
        for i in 0..p {
            let c = lambda * cache.r[i] * inv_sigma; // c = -b_i
            if cache.null[i] {
                total += (2.0 / c).ln();
                continue;
            }
            let d = cache.mu[i] / s2;
            let e = cache.q[i] / s2;
            let sq = (2.0 * d).sqrt();
            // T1: z = -(b - e) / sqrt(2 d); T2: z = -(b + e) / sqrt(2 d);
            // z1 + z2 = 2 c / sqrt(2 d) > 0, so the larger is positive
            let (z1, z2) = ((e + c) / sq, (c - e) / sq);
            let (zmin, zmax) = if z1 <= z2 { (z1, z2) } else { (z2, z1) };
            // erfcx is decreasing: the smaller argument gives the larger term
            let hi = if zmin < -6.0 {
                // erfc(-|z|) = 2 - erfc(|z|) and erfc(6) < 3e-17: exactly 2 in f64
                zmin * zmin + std::f64::consts::LN_2
            } else {
                ln_erfcx(zmin)
            };
            // hi >= zmin^2 when zmin < 0 and ln_erfcx(zmax) <= 0: if
            // zmin^2 > 40 the other term adds below exp(-40) (under 1 ulp)
            if !(zmin < 0.0 && zmin * zmin > 40.0) {
                let lo = ln_erfcx(zmax);
                total += (lo - hi).exp().ln_1p();
            }
            // 0.5 log(pi / (2 d)) with d = mu / s2
            total += half_ln_pi_s2_over_2 - 0.5 * cache.ln_mu[i] + hi;
        }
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

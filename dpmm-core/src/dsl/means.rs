//! A coefficient mean shared across the clusters of a generated mixture:
//! `mu[j] ~ Normal(m0, s)` and `beta[j] ~ Normal(mu[j], v_kj)` in the DP
//! block.
//!
//! The assignment engine's cluster family has zero-mean coefficients
//! (`engine::LinearGaussianPrior`). With `b_k = beta_k - mu` the model is
//! that family on the residual responses `Y_i - X_i mu`: `Y_i - X_i mu | c_i =
//! k ~ N(X_i b_k, s2_k I)`, `b_kj ~ N(0, v_kj)`, exactly. So a generated
//! mixture keeps each cluster's deviation `b_k` for the engine, runs every
//! coefficient, scale and noise update on the statistics of the residual
//! responses ([`shifted_stats`]), and rebuilds those statistics and the
//! engine's factors of them when `mu` moves ([`reshift`]). Rebuilding costs a
//! factorisation per trajectory per sweep; an engine-side shift of the built
//! factors (`c_i -> c_i - R_i mu`, `O(sum r_i p)`, as
//! `LinearShared::rescaled` does for weights) would remove it.
//!
//! The mean itself is updated from every cluster's coefficients through the
//! registry rule `Normal x NormalMeanHetero` ([`mean_law`]).

use crate::conjugate::{Conjugate, NormalMeanHetero, PrecisionStats};
use crate::data::SuffStats;
use crate::dist::Normal;
use crate::error::{DpmmError, Result};
use crate::sparse::LinearShared;
use nalgebra::DVector;

/// Write the statistics of the residual responses `Y - X mu` into `out`
/// (reusing its allocations): `X'X` and `n` kept, `X'(Y - X mu) = X'Y - X'X
/// mu`, `||Y - X mu||^2`.
///
/// ```
/// use dpmm_core::data::LinearSystem;
/// use dpmm_core::dsl::means::shifted_stats;
/// use nalgebra::{DMatrix, DVector};
/// let x = DMatrix::from_row_slice(3, 2, &[1.0, 0.0, 0.3, 1.0, -1.0, 2.0]);
/// let y = DVector::from_vec(vec![1.0, 0.5, -0.2]);
/// let mu = DVector::from_vec(vec![0.4, -0.1]);
/// let s = LinearSystem::new("t", y.clone(), x.clone()).unwrap().suff_stats();
/// let r = LinearSystem::new("t", &y - &x * &mu, x).unwrap().suff_stats();
/// let mut out = Vec::new();
/// shifted_stats(&[s], &mu, &mut out).unwrap();
/// assert!((out[0].xty.clone() - r.xty).norm() < 1e-12);
/// assert!((out[0].yty - r.yty).abs() < 1e-12);
/// ```
pub fn shifted_stats(
    stats: &[SuffStats],
    mu: &DVector<f64>,
    out: &mut Vec<SuffStats>,
) -> Result<()> {
    out.truncate(stats.len());
    for (i, s) in stats.iter().enumerate() {
        if s.p() != mu.len() {
            return Err(DpmmError::DimensionMismatch {
                trajectory: format!("{i}"),
                field: "coefficient mean".into(),
                expected: s.p(),
                got: mu.len(),
            });
        }
        if i == out.len() {
            out.push(s.clone());
        }
        let o = &mut out[i];
        o.xtx.copy_from(&s.xtx);
        o.xty.copy_from(&s.xty);
        o.xty.gemv(-1.0, &s.xtx, mu, 1.0);
        o.yty = s.rss(mu);
        o.n = s.n;
    }
    Ok(())
}

/// The residual statistics ([`shifted_stats`]) into `out` and the assignment
/// engine's factors of them.
pub fn reshift(
    stats: &[SuffStats],
    mu: &DVector<f64>,
    out: &mut Vec<SuffStats>,
) -> Result<LinearShared> {
    shifted_stats(stats, mu, out)?;
    LinearShared::new(out)
}

/// The conditional of one coordinate of the shared mean, `mu_j | beta_.j`:
/// prior `N(m0, s)`, children `beta_kj ~ N(mu_j, v_kj)` given as
/// `(beta_kj, v_kj)` pairs (registry rule `Normal x NormalMeanHetero`).
/// A child with `v_kj = +inf` (a flat coefficient) carries no information.
///
/// ```
/// use dpmm_core::dist::{Normal, Univariate};
/// use dpmm_core::dsl::means::mean_law;
/// let law = mean_law(&Normal::new(0.0, 1.0)?, [(1.0, 1.0), (3.0, 3.0)])?;
/// assert!((law.mean().unwrap() - 2.0 / (7.0 / 3.0)).abs() < 1e-12);
/// # Ok::<(), dpmm_core::DpmmError>(())
/// ```
pub fn mean_law(prior: &Normal, children: impl IntoIterator<Item = (f64, f64)>) -> Result<Normal> {
    let mut s = PrecisionStats {
        precision: 0.0,
        weighted_sum: 0.0,
    };
    for (b, v) in children {
        if v.is_infinite() {
            continue;
        }
        if v.is_nan() || v <= 0.0 {
            return Err(DpmmError::invalid(
                "prior variance of a coefficient",
                v,
                "must be > 0",
            ));
        }
        s.precision += 1.0 / v;
        s.weighted_sum += b / v;
    }
    <Normal as Conjugate<NormalMeanHetero>>::posterior(prior, &s)
}

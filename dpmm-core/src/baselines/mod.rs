//! The paper's comparison methods (Section 5.1.1), all told the true number
//! of clusters `K`:
//!
//! - [`sparse_em`]: EM for a mixture of linear models `Y_i ~ N(X_i beta_k, sigma2 I)`
//!   whose M-step is a Lasso (coordinate descent on the responsibility-weighted
//!   sufficient statistics), several restarts, the best penalised likelihood kept.
//! - [`trc()`]: "trajectory reconstruction and clustering": a Lasso fit of each
//!   trajectory alone, then k-means (k-means++ seeding, restarts) on the coefficients.
//! - [`kmeans_raw`]: k-means on the raw trajectories, resampled to a common length.
//!
//! Everything is deterministic from a seed (restart `r` uses
//! [`derive_seed`](crate::chain::seed::derive_seed)`(seed, [r])`), works on
//! [`SuffStats`], and returns typed errors for bad
//! settings (`K = 0`, `K > m`, negative penalties).

pub mod em;
pub mod kmeans;
pub mod lasso;
pub mod trc;

pub use em::{EmConfig, EmFit, sparse_em};
pub use kmeans::{KMeansFit, kmeans, kmeans_raw, resample};
pub use lasso::{LassoConfig, lasso};
pub use trc::{TrcConfig, TrcFit, trc};

use crate::data::SuffStats;
use crate::error::{DpmmError, Result};
use nalgebra::DVector;

pub(crate) fn check_k(k: usize, m: usize) -> Result<()> {
    if k == 0 || k > m {
        return Err(DpmmError::Config(format!(
            "number of clusters K = {k} must be in 1..={m} (the number of trajectories)"
        )));
    }
    Ok(())
}

/// Lasso coefficients of each cluster of a hard partition, fit on the pooled
/// statistics of its members (how a partition from any method becomes a set
/// of controllers for the test RMSE). Clusters with no member get zeros.
pub fn cluster_coefficients(
    stats: &[SuffStats],
    labels: &[usize],
    k: usize,
    config: &LassoConfig,
) -> Result<Vec<DVector<f64>>> {
    if stats.len() != labels.len() || stats.is_empty() {
        return Err(DpmmError::DimensionMismatch {
            trajectory: "-".into(),
            field: "labels".into(),
            expected: stats.len(),
            got: labels.len(),
        });
    }
    let p = stats[0].p();
    let mut pooled = vec![SuffStats::zeros(p); k];
    for (s, &l) in stats.iter().zip(labels) {
        if l >= k {
            return Err(DpmmError::Config(format!("label {l} >= K = {k}")));
        }
        pooled[l].add(s);
    }
    pooled
        .iter()
        .map(|s| {
            if s.is_empty() {
                Ok(DVector::zeros(p))
            } else {
                lasso(&s.xtx, &s.xty, config, None)
            }
        })
        .collect()
}

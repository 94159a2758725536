//! TRC, "trajectory reconstruction and clustering" (paper Section 5.1.1):
//! fit a controller to each trajectory alone (Lasso on its sufficient
//! statistics), then cluster the coefficient vectors with k-means. A
//! cluster's controller is the mean of its members' coefficients (the
//! k-means centre).

use super::check_k;
use super::kmeans::kmeans;
use super::lasso::{LassoConfig, lasso};
use crate::data::SuffStats;
use crate::error::Result;
use nalgebra::DVector;

/// Settings of TRC.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct TrcConfig {
    /// Number of clusters (the true `K`).
    pub k: usize,
    /// Per-trajectory Lasso settings.
    pub lasso: LassoConfig,
    /// k-means restarts.
    pub restarts: usize,
    /// Seed.
    pub seed: u64,
}

/// Result of TRC.
#[derive(Debug, Clone, PartialEq)]
pub struct TrcFit {
    /// Per-trajectory coefficients.
    pub coefficients: Vec<DVector<f64>>,
    /// Cluster of each trajectory.
    pub labels: Vec<usize>,
    /// Each cluster's controller (mean of its members' coefficients).
    pub centers: Vec<DVector<f64>>,
}

/// Run TRC on per-trajectory statistics.
pub fn trc(stats: &[SuffStats], config: &TrcConfig) -> Result<TrcFit> {
    check_k(config.k, stats.len())?;
    let coefficients = stats
        .iter()
        .map(|s| lasso(&s.xtx, &s.xty, &config.lasso, None))
        .collect::<Result<Vec<_>>>()?;
    let pts: Vec<Vec<f64>> = coefficients
        .iter()
        .map(|b| b.iter().copied().collect())
        .collect();
    let fit = kmeans(&pts, config.k, config.restarts, config.seed)?;
    Ok(TrcFit {
        coefficients,
        labels: fit.labels,
        centers: fit.centers.into_iter().map(DVector::from_vec).collect(),
    })
}

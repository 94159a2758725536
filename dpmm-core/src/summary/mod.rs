//! Summaries of draws (MATH.md section 7): co-clustering matrix, posterior of
//! K, a point clustering (SALSO over all partitions, without an `n x n`
//! matrix; or, searching the draws, Dahl's least-squares draw, Binder or
//! variation of information loss), adjusted Rand index, test RMSE, per-cluster coefficients
//! and their recovery of known coefficients, and split R-hat and ESS for
//! scalar chains.
//!
//! Everything works on plain values ([`Draw`]s, label vectors, `f64` slices),
//! so it serves any [`Model`](crate::model::Model).
//!
//! ```
//! use dpmm_core::summary::{adjusted_rand_index, coclustering, dahl, posterior_k};
//! let draws = vec![vec![0, 0, 1, 1], vec![0, 0, 1, 1], vec![0, 0, 0, 1]];
//! let p = coclustering(&draws).unwrap();
//! assert!((p[(1, 2)] - 1.0 / 3.0).abs() < 1e-12);
//! assert_eq!(posterior_k(&draws).unwrap()[&2], 1.0);
//! let point = dahl(&draws).unwrap();
//! assert_eq!(adjusted_rand_index(&point.labels, &[1, 1, 0, 0]).unwrap(), 1.0);
//! ```

mod clustering;
mod diagnostics;
mod recovery;
mod salso;

pub use clustering::{
    PointClustering, adjusted_rand_index, binder, canonical, coclustering, dahl, min_vi,
    posterior_k, variation_of_information,
};
pub use diagnostics::{
    ScalarSummary, ess_basic, ess_bulk, mcse_mean, scalar_diagnostics, split_rhat, split_rhat_basic,
};
pub use recovery::{
    ClassRecovery, cluster_coefficients, coefficient_recovery, correlation, hungarian,
    match_by_overlap, test_rmse, test_rmse_rows,
};
pub use salso::{
    SALSO_MAX_CLUSTERS, SalsoEstimate, SalsoLoss, SalsoOptions, SalsoPlan, salso, salso_plan,
    salso_with_progress,
};

use crate::error::{DpmmError, Result};
use crate::model::Draw;

/// Number of distinct labels in a labelling (the number of clusters `K`).
///
/// ```
/// assert_eq!(dpmm_core::summary::n_clusters(&[0, 2, 2, 5]), 3);
/// ```
#[must_use]
pub fn n_clusters(labels: &[usize]) -> usize {
    let Some(&max) = labels.iter().max() else {
        return 0;
    };
    let mut seen = vec![false; max + 1];
    labels
        .iter()
        .filter(|&&l| !std::mem::replace(&mut seen[l], true))
        .count()
}

/// The assignment vectors of mixture draws (an error names the first draw
/// without assignments).
pub fn assignments(draws: &[Draw]) -> Result<Vec<Vec<usize>>> {
    draws
        .iter()
        .enumerate()
        .map(|(s, d)| {
            d.assignments
                .clone()
                .ok_or_else(|| DpmmError::Config(format!("draw {s} has no assignments")))
        })
        .collect()
}

/// The trace of scalar number `index` (in [`Model::scalar_names`](crate::model::Model::scalar_names)
/// order) in each chain, ready for [`split_rhat`] and [`ess_bulk`].
pub fn scalar_traces(chains: &[Vec<Draw>], index: usize) -> Result<Vec<Vec<f64>>> {
    chains
        .iter()
        .enumerate()
        .map(|(c, draws)| {
            draws
                .iter()
                .enumerate()
                .map(|(s, d)| {
                    d.scalars.get(index).copied().ok_or_else(|| {
                        DpmmError::Config(format!(
                            "draw {s} of chain {c} has {} scalars, no index {index}",
                            d.scalars.len()
                        ))
                    })
                })
                .collect()
        })
        .collect()
}

//! Summaries of draws: co-clustering, posterior of K, point clustering, ARI,
//! test RMSE, coefficient recovery, R-hat and ESS.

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

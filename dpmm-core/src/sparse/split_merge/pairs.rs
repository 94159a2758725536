//! The data-only pair selection of the split-merge moves (module docs of
//! `sparse::split_merge`, step 1): each trajectory's nearest others by
//! `d_ij = RSS_i(b_j) / n_i + RSS_j(b_i) / n_j`, the residuals of each
//! under the other's ridge estimate `b = (X'X + eps I)^-1 X'Y`, computed
//! once per data set. It does not depend on the state, so it cancels from
//! the acceptance ratio.

use crate::data::SuffStats;
use nalgebra::DVector;

/// The `r` nearest trajectories of each, nearest first, ties by index.
pub(super) fn nearest(stats: &[SuffStats], r: usize) -> Vec<Vec<usize>> {
    let m = stats.len();
    let p = stats.first().map_or(0, SuffStats::p);
    let r = r.min(m.saturating_sub(1));
    let est: Vec<DVector<f64>> = stats
        .iter()
        .map(|s| {
            let eps = 1e-6 * (s.xtx.trace() / p.max(1) as f64).max(1e-12);
            let a = &s.xtx + nalgebra::DMatrix::identity(p, p) * eps;
            a.cholesky()
                .map_or_else(|| DVector::zeros(p), |c| c.solve(&s.xty))
        })
        .collect();
    let own: Vec<f64> = stats.iter().zip(&est).map(|(s, b)| s.rss(b)).collect();
    let per_row =
        |i: usize, b: &DVector<f64>| (stats[i].rss(b) - own[i]).max(0.0) / stats[i].n.max(1) as f64;
    (0..m)
        .map(|i| {
            let mut d: Vec<(f64, usize)> = (0..m)
                .filter(|&j| j != i)
                .map(|j| (per_row(i, &est[j]) + per_row(j, &est[i]), j))
                .collect();
            d.sort_by(|a, b| a.0.total_cmp(&b.0).then(a.1.cmp(&b.1)));
            d.into_iter().take(r).map(|(_, j)| j).collect()
        })
        .collect()
}

//! The DP partition of a generated mixture's state: a typed view of
//! [`crate::dp::Partition`] (assignments, counts, per-cluster statistics and
//! the generated cluster structs) with the names generated code and users
//! read (`k()`, `labels()`, `clusters()`, ...). The assignment sweep itself is
//! the shared kernel [`crate::sparse::assignment_sweep`], run on
//! [`Partition::dp_mut`], so generated samplers and the hand-written
//! [`crate::sparse::SparseDpmm`] execute the same code.

use crate::data::SuffStats;
use crate::dp;
use crate::error::Result;
use crate::model::Init;

/// The partition of the trajectories into clusters, with each cluster's
/// parameters `C`. Invariants (those of [`dp::Partition`]): `labels()[i] <
/// k()`, every count `> 0`, `stat(k)` is the sum of its members' statistics.
#[derive(Debug, Clone)]
pub struct Partition<C> {
    inner: dp::Partition<C>,
}

impl<C: Clone> Partition<C> {
    /// A partition of `items` as `init` says (labels relabelled `0..K` in
    /// order of first appearance), each cluster's parameters from `make`.
    ///
    /// ```
    /// use dpmm_core::data::SuffStats;
    /// use dpmm_core::dsl::Partition;
    /// use dpmm_core::model::Init;
    /// let items = vec![SuffStats::zeros(2); 4];
    /// let p = Partition::new(&Init::Labels(vec![7, 3, 7, 9]), &items, || 0u8).unwrap();
    /// assert_eq!(p.labels(), &[0, 1, 0, 2]);
    /// assert_eq!(p.counts(), &[2, 1, 1]);
    /// ```
    pub fn new(init: &Init, items: &[SuffStats], mut make: impl FnMut() -> C) -> Result<Self> {
        let labels = init.labels(items.len())?;
        Ok(Self {
            inner: dp::Partition::from_labels(&labels, items, |_, _| make())?,
        })
    }

    /// Recompute every cluster's statistics from `items` (after the data
    /// changed under a fixed partition, as in Geweke's successive-conditional
    /// simulator); labels and parameters are kept. Allocates (not for hot loops).
    pub fn refresh_stats(&mut self, items: &[SuffStats]) -> Result<()>
    where
        C: Send,
    {
        self.inner.rebuild_stats(items)
    }
}

impl<C> Partition<C> {
    /// Number of occupied clusters `K`.
    #[must_use]
    pub fn k(&self) -> usize {
        self.inner.n_clusters()
    }
    /// Number of items `m`.
    #[must_use]
    pub fn m(&self) -> usize {
        self.inner.n_items()
    }
    /// Cluster label of each item.
    #[must_use]
    pub fn labels(&self) -> &[usize] {
        self.inner.labels()
    }
    /// Members per cluster.
    #[must_use]
    pub fn counts(&self) -> &[usize] {
        self.inner.counts()
    }
    /// Statistics of cluster `k` (the sum of its members').
    #[must_use]
    pub fn stat(&self, k: usize) -> &SuffStats {
        self.inner.stats(k)
    }
    /// Statistics of every cluster, in label order.
    pub fn stats(&self) -> impl ExactSizeIterator<Item = &SuffStats> + Clone + '_ {
        (0..self.k()).map(|k| self.inner.stats(k))
    }
    /// Parameters of every cluster, in label order.
    #[must_use]
    pub fn clusters(&self) -> &[C] {
        self.inner.params()
    }
    /// Mutable parameters (for parameter updates).
    pub fn clusters_mut(&mut self) -> &mut [C] {
        self.inner.stats_and_params_mut().1
    }
    /// Parameters and statistics of every cluster, together.
    pub fn clusters_and_stats_mut(&mut self) -> (&mut [C], &[SuffStats]) {
        let (s, c) = self.inner.stats_and_params_mut();
        (c, s)
    }
    /// The underlying [`dp::Partition`], for the shared assignment kernel.
    pub fn dp_mut(&mut self) -> &mut dp::Partition<C> {
        &mut self.inner
    }
    /// The underlying [`dp::Partition`].
    #[must_use]
    pub fn dp(&self) -> &dp::Partition<C> {
        &self.inner
    }

    /// `log` of the Chinese-restaurant-process probability of the cluster
    /// sizes under concentration `alpha` (Antoniak 1974):
    /// `K ln alpha + sum_k ln Gamma(n_k) + ln Gamma(alpha) - ln Gamma(alpha + m)`.
    #[must_use]
    pub fn ln_crp(&self, alpha: f64) -> f64 {
        dp::ln_crp(alpha, self.counts())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn init_and_errors() {
        let items = vec![SuffStats::zeros(2); 4];
        assert!(Partition::new(&Init::Labels(vec![0]), &items, || 0u8).is_err());
        assert_eq!(
            Partition::new(&Init::OneCluster, &items, || 0u8)
                .unwrap()
                .k(),
            1
        );
        assert_eq!(
            Partition::new(&Init::Singletons, &items, || 0u8)
                .unwrap()
                .k(),
            4
        );
    }

    /// Refreshing recomputes the statistics from new items, keeping labels
    /// and parameters.
    #[test]
    fn refresh_recomputes_statistics() {
        let mut a = SuffStats::zeros(1);
        a.n = 2;
        a.yty = 3.0;
        let items = vec![a.clone(), a.clone(), a];
        let mut p = Partition::new(&Init::Labels(vec![0, 1, 1]), &items, || 5u8).unwrap();
        p.clusters_mut()[0] = 7; // item 0's cluster
        // make the labels leave first-appearance order: move item 0 to cluster 1
        // and back into a fresh cluster through the dp partition
        let dp = p.dp_mut();
        let k0 = dp.unassign(0, &items[0]);
        dp.reassign(0, 1, &items[0]);
        let removed = dp.remove_empty();
        assert_eq!((k0, removed), (0, vec![7]));
        let k = dp.push_cluster(9);
        let _ = dp.unassign(0, &items[0]);
        dp.reassign(0, k, &items[0]);
        // labels [1, 0, 0]: not in first-appearance order; item 0 has parameters 9
        assert_eq!(p.labels(), &[1, 0, 0]);
        let before: Vec<u8> = (0..3).map(|i| p.clusters()[p.labels()[i]]).collect();
        let mut b = SuffStats::zeros(1);
        b.n = 1;
        b.yty = 1.0;
        p.refresh_stats(&vec![b; 3]).unwrap();
        let after: Vec<u8> = (0..3).map(|i| p.clusters()[p.labels()[i]]).collect();
        assert_eq!(before, after, "each item keeps its cluster's parameters");
        assert_eq!(after, [9, 5, 5]);
        assert_eq!(p.stat(p.labels()[1]).yty, 2.0);
        assert_eq!(p.stat(p.labels()[0]).n, 1);
        assert!(p.refresh_stats(&[]).is_err());
    }
}

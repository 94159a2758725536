//! The partition of items into clusters: labels, counts, per-cluster
//! sufficient statistics and per-cluster parameters, kept consistent under
//! `unassign` / `reassign` (the bookkeeping of every assignment kernel).
//!
//! Cluster statistics are plain sums of their members' [`SuffStats`]
//! (MATH.md section 2), so they could be all-reduced across shards later
//! (DESIGN.md, "Growing past one machine").
//!
//! Statistics are updated lazily: [`Partition::unassign`] only decrements the
//! count and remembers the item's former cluster; [`Partition::reassign`]
//! moves the item's statistics only if the cluster actually changed. A
//! no-op move (the common case after burn-in) therefore costs `O(1)` instead
//! of `O(p^2)`. [`Partition::check_invariants`] checks the statistics whenever
//! no item is pending.

use crate::data::SuffStats;
use crate::error::{DpmmError, Result};

mod cache;
pub use cache::StatsCache;

/// Label of an item that is currently unassigned (between
/// [`Partition::unassign`] and [`Partition::reassign`]).
pub const UNASSIGNED: usize = usize::MAX;

/// Assignments, counts, per-cluster statistics and per-cluster parameters of
/// type `P`. Clusters are indexed `0..n_clusters()`.
///
/// ```
/// use dpmm_core::data::SuffStats;
/// use dpmm_core::dp::Partition;
/// let items = vec![SuffStats::zeros(2); 3];
/// let mut part = Partition::from_labels(&[7, 7, 3], &items, |_k, _s| 0.0_f64).unwrap();
/// assert_eq!(part.labels(), &[0, 0, 1]);
/// let old = part.unassign(2, &items[2]);
/// assert_eq!(part.count(old), 0);
/// part.reassign(2, 0, &items[2]);
/// part.remove_empty();
/// assert_eq!(part.n_clusters(), 1);
/// assert!(part.check_invariants(&items, 1e-12).is_ok());
/// ```
#[derive(Debug, Clone)]
pub struct Partition<P> {
    labels: Vec<usize>,
    counts: Vec<usize>,
    stats: Vec<SuffStats>,
    params: Vec<P>,
    /// `(item, former cluster)` of the unassigned item, if any; the former
    /// cluster still holds the item's statistics. `UNASSIGNED` as cluster
    /// means the former cluster was removed.
    pending: Option<(usize, usize)>,
    spare_stats: Vec<SuffStats>,
    p: usize,
    /// Whether `stats` is maintained (see [`Partition::from_labels_without_stats`]).
    track: bool,
    /// `Some(items)` while `stats` are exact item-order sums over the
    /// members of these items (cacheable by [`Partition::stash_stats`]).
    exact: Option<cache::ItemsKey>,
}

impl<P> Partition<P> {
    /// Build from arbitrary labels (relabelled `0..K` in order of first
    /// appearance); `make(k, stats_k)` gives the initial parameters of
    /// cluster `k` from its statistics. Errors if `labels` and `items` differ
    /// in length, if there are no items, or if the items disagree on `p`.
    pub fn from_labels<F>(labels: &[usize], items: &[SuffStats], mut make: F) -> Result<Self>
    where
        F: FnMut(usize, &SuffStats) -> P,
    {
        if items.is_empty() {
            return Err(DpmmError::Empty {
                what: "partition: no items".into(),
            });
        }
        if labels.len() != items.len() {
            return Err(DpmmError::DimensionMismatch {
                trajectory: "-".into(),
                field: "labels".into(),
                expected: items.len(),
                got: labels.len(),
            });
        }
        let p = items[0].p();
        let mut map = std::collections::HashMap::new();
        let mut new_labels = Vec::with_capacity(labels.len());
        let mut counts = Vec::new();
        let mut stats: Vec<SuffStats> = Vec::new();
        for (i, (&l, s)) in labels.iter().zip(items).enumerate() {
            if s.p() != p {
                return Err(DpmmError::DimensionMismatch {
                    trajectory: i.to_string(),
                    field: "features".into(),
                    expected: p,
                    got: s.p(),
                });
            }
            let next = map.len();
            let k = *map.entry(l).or_insert(next);
            if k == counts.len() {
                counts.push(0);
                stats.push(SuffStats::zeros(p));
            }
            counts[k] += 1;
            stats[k].add(s);
            new_labels.push(k);
        }
        let params = stats.iter().enumerate().map(|(k, s)| make(k, s)).collect();
        Ok(Self {
            labels: new_labels,
            counts,
            stats,
            params,
            pending: None,
            spare_stats: Vec::new(),
            p,
            track: true,
            exact: Some(cache::ItemsKey::of(items)),
        })
    }

    /// Like [`Partition::from_labels`] but without per-cluster statistics:
    /// `unassign` / `reassign` then cost `O(1)` whatever moves, which is all
    /// an assignment sweep needs when the likelihoods come from elsewhere
    /// (for example [`crate::sparse::assignment_sweep`]). Build the
    /// statistics afterwards with [`Partition::rebuild_stats`] when the
    /// per-cluster updates need them. `make(k)` gives cluster `k`'s
    /// parameters; `p` is the number of features. Errors if `labels` is empty.
    pub fn from_labels_without_stats<F>(labels: &[usize], p: usize, mut make: F) -> Result<Self>
    where
        F: FnMut(usize) -> P,
    {
        if labels.is_empty() {
            return Err(DpmmError::Empty {
                what: "partition: no items".into(),
            });
        }
        let mut map = std::collections::HashMap::new();
        let mut new_labels = Vec::with_capacity(labels.len());
        let mut counts = Vec::new();
        for &l in labels {
            let next = map.len();
            let k = *map.entry(l).or_insert(next);
            if k == counts.len() {
                counts.push(0);
            }
            counts[k] += 1;
            new_labels.push(k);
        }
        let params = (0..counts.len()).map(&mut make).collect();
        Ok(Self {
            labels: new_labels,
            counts,
            stats: Vec::new(),
            params,
            pending: None,
            spare_stats: Vec::new(),
            p,
            track: false,
            exact: None,
        })
    }

    /// Recompute every cluster's statistics from `items` (sums over members
    /// in item order, clusters in parallel: the result does not depend on
    /// the number of threads) and keep them up to date from now on.
    /// `O(m p^2)`; [`Partition::rebuild_stats_cached`] gives the same
    /// statistics reusing those of unchanged clusters. Errors if `items`
    /// does not match, or an item is pending.
    pub fn rebuild_stats(&mut self, items: &[SuffStats]) -> Result<()>
    where
        P: Send,
    {
        use rayon::prelude::*;
        self.check_items(items)?;
        let mut members: Vec<Vec<usize>> = vec![Vec::new(); self.counts.len()];
        for (i, &l) in self.labels.iter().enumerate() {
            members[l].push(i);
        }
        let p = self.p;
        self.stats = members
            .par_iter()
            .map(|mem| {
                let mut s = SuffStats::zeros(p);
                for &i in mem {
                    s.add(&items[i]);
                }
                s
            })
            .collect();
        self.track = true;
        self.exact = Some(cache::ItemsKey::of(items));
        Ok(())
    }

    /// Errors unless `items` has one entry per item, all with `p` features,
    /// and no item is pending.
    fn check_items(&self, items: &[SuffStats]) -> Result<()> {
        if items.len() != self.labels.len() || self.pending.is_some() {
            return Err(DpmmError::DimensionMismatch {
                trajectory: "-".into(),
                field: "partition items (or an item is pending)".into(),
                expected: self.labels.len(),
                got: items.len(),
            });
        }
        if let Some((i, s)) = items.iter().enumerate().find(|(_, s)| s.p() != self.p) {
            return Err(DpmmError::DimensionMismatch {
                trajectory: i.to_string(),
                field: "features".into(),
                expected: self.p,
                got: s.p(),
            });
        }
        Ok(())
    }

    /// Whether per-cluster statistics are maintained.
    #[must_use]
    pub fn tracks_stats(&self) -> bool {
        self.track
    }

    /// Number of items.
    #[must_use]
    pub fn n_items(&self) -> usize {
        self.labels.len()
    }

    /// Number of clusters (including any that are momentarily empty).
    #[must_use]
    pub fn n_clusters(&self) -> usize {
        self.counts.len()
    }

    /// Number of features of the statistics.
    #[must_use]
    pub fn p(&self) -> usize {
        self.p
    }

    /// Label of every item (`UNASSIGNED` for a pending item).
    #[must_use]
    pub fn labels(&self) -> &[usize] {
        &self.labels
    }

    /// Label of item `i`.
    #[must_use]
    pub fn label(&self, i: usize) -> usize {
        self.labels[i]
    }

    /// Member counts of the clusters.
    #[must_use]
    pub fn counts(&self) -> &[usize] {
        &self.counts
    }

    /// Number of members of cluster `k`.
    #[must_use]
    pub fn count(&self, k: usize) -> usize {
        self.counts[k]
    }

    /// Statistics of cluster `k` (sum over its members). While an item is
    /// pending, its former cluster's statistics still include it.
    ///
    /// # Panics
    /// If statistics are not tracked ([`Partition::from_labels_without_stats`]
    /// before [`Partition::rebuild_stats`]).
    #[must_use]
    pub fn stats(&self, k: usize) -> &SuffStats {
        assert!(self.track, "partition statistics are not tracked");
        &self.stats[k]
    }

    /// Parameters of every cluster.
    #[must_use]
    pub fn params(&self) -> &[P] {
        &self.params
    }

    /// Parameters of cluster `k`.
    #[must_use]
    pub fn param(&self, k: usize) -> &P {
        &self.params[k]
    }

    /// Mutable parameters of cluster `k`.
    pub fn param_mut(&mut self, k: usize) -> &mut P {
        &mut self.params[k]
    }

    /// Statistics and mutable parameters of every cluster, for the
    /// per-cluster conditional updates.
    ///
    /// # Panics
    /// If statistics are not tracked (see [`Partition::stats`]).
    pub fn stats_and_params_mut(&mut self) -> (&[SuffStats], &mut [P]) {
        assert!(self.track, "partition statistics are not tracked");
        (&self.stats, &mut self.params)
    }

    /// Take item `i` out of its cluster and return that cluster's index.
    /// `O(1)`: the statistics move only at [`Partition::reassign`].
    ///
    /// # Panics
    /// If another item is already pending, or `i` is already unassigned
    /// (programming errors of the kernel, not data errors).
    pub fn unassign(&mut self, i: usize, _item: &SuffStats) -> usize {
        assert!(self.pending.is_none(), "unassign: another item is pending");
        let k = self.labels[i];
        assert!(k != UNASSIGNED, "unassign: item {i} is not assigned");
        self.counts[k] -= 1;
        self.labels[i] = UNASSIGNED;
        self.pending = Some((i, k));
        k
    }

    /// Put the pending item `i` into cluster `k`, moving its statistics
    /// (`O(p^2)`) only if `k` differs from its former cluster.
    ///
    /// # Panics
    /// If `i` is not the pending item or `k` is out of range.
    pub fn reassign(&mut self, i: usize, k: usize, item: &SuffStats) {
        let (pi, old) = self.pending.take().expect("reassign: no item is pending");
        assert_eq!(pi, i, "reassign: item {i} is not the pending item {pi}");
        assert!(k < self.counts.len(), "reassign: cluster {k} out of range");
        if old != k && self.track {
            // incremental sums differ from item-order sums by round-off
            self.exact = None;
            if old != UNASSIGNED {
                self.stats[old].subtract(item);
            }
            self.stats[k].add(item);
        }
        self.counts[k] += 1;
        self.labels[i] = k;
    }

    /// Open a new, empty cluster with parameters `params`; returns its index
    /// (`n_clusters()` before the call). Reuses the statistics buffer of a
    /// removed cluster, so it does not allocate in steady state.
    pub fn push_cluster(&mut self, params: P) -> usize {
        if self.track {
            let stats = match self.spare_stats.pop() {
                Some(s) => s,
                None => SuffStats::zeros(self.p),
            };
            self.stats.push(stats);
        }
        self.counts.push(0);
        self.params.push(params);
        self.counts.len() - 1
    }

    /// Remove the empty cluster `k` and return its parameters (for reuse).
    /// The last cluster takes index `k` (its members are relabelled, `O(m)`);
    /// every other cluster keeps its index, and all clusters keep their
    /// parameters and statistics.
    ///
    /// # Panics
    /// If cluster `k` is not empty.
    pub fn remove_cluster(&mut self, k: usize) -> P {
        assert_eq!(
            self.counts[k], 0,
            "remove_cluster: cluster {k} is not empty"
        );
        let last = self.counts.len() - 1;
        self.counts.swap_remove(k);
        if self.track {
            let mut s = self.stats.swap_remove(k);
            s.xtx.fill(0.0);
            s.xty.fill(0.0);
            s.yty = 0.0;
            s.n = 0;
            self.spare_stats.push(s);
        }
        let params = self.params.swap_remove(k);
        if k != last {
            for l in &mut self.labels {
                if *l == last {
                    *l = k;
                }
            }
        }
        if let Some((i, old)) = self.pending.as_mut() {
            let _ = i;
            if *old == k {
                *old = UNASSIGNED;
            } else if *old == last {
                *old = k;
            }
        }
        params
    }

    /// Remove every empty cluster (see [`Partition::remove_cluster`]);
    /// returns the removed parameters.
    pub fn remove_empty(&mut self) -> Vec<P> {
        let mut removed = Vec::new();
        let mut k = 0;
        while k < self.counts.len() {
            if self.counts[k] == 0 {
                removed.push(self.remove_cluster(k));
            } else {
                k += 1;
            }
        }
        removed
    }

    /// Consume the partition into its labels and parameters.
    #[must_use]
    pub fn into_parts(self) -> (Vec<usize>, Vec<P>) {
        (self.labels, self.params)
    }

    /// Check that labels, counts and statistics agree with a recomputation
    /// from `items` (statistics to relative tolerance `tol`, when tracked),
    /// and that no item is pending. Used by tests; returns a description of the first problem.
    pub fn check_invariants(
        &self,
        items: &[SuffStats],
        tol: f64,
    ) -> std::result::Result<(), String> {
        if self.pending.is_some() {
            return Err("an item is pending".into());
        }
        if items.len() != self.labels.len() {
            return Err("item count differs".into());
        }
        let k = self.counts.len();
        if (self.track && self.stats.len() != k) || self.params.len() != k {
            return Err("cluster vectors differ in length".into());
        }
        let mut counts = vec![0usize; k];
        let mut stats = vec![SuffStats::zeros(self.p); k];
        for (i, &l) in self.labels.iter().enumerate() {
            if l >= k {
                return Err(format!("item {i} has label {l} >= {k}"));
            }
            counts[l] += 1;
            stats[l].add(&items[i]);
        }
        for c in 0..k {
            if counts[c] != self.counts[c] {
                return Err(format!(
                    "cluster {c}: count {} != {}",
                    self.counts[c], counts[c]
                ));
            }
            if !self.track {
                continue;
            }
            let (a, b) = (&self.stats[c], &stats[c]);
            let scale = 1.0 + b.yty.abs() + b.xtx.amax() + b.xty.amax();
            let diff = (a.yty - b.yty)
                .abs()
                .max((&a.xtx - &b.xtx).amax())
                .max((&a.xty - &b.xty).amax());
            if a.n != b.n || diff > tol * scale {
                return Err(format!("cluster {c}: statistics differ by {diff:e}"));
            }
        }
        Ok(())
    }
}

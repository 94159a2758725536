//! [`StatsCache`]: per-cluster statistics kept across sweeps, keyed by exact
//! membership, so that rebuilding a partition's statistics costs `O(p^2)` per
//! cluster that changed instead of `O(m p^2)`.
//!
//! A cluster statistic is the sum of its members' [`SuffStats`] in item
//! order (MATH.md section 2). In a running chain few items change cluster
//! per sweep, so most clusters of the next sweep have exactly the member list
//! of a cluster of the last one; their sums are reused as they are, and the
//! others are summed from scratch in item order. The result is therefore
//! bit-identical to [`Partition::rebuild_stats`] whatever the cache holds:
//! the cache is a pure accelerator (a stale, empty or foreign cache only
//! costs time).

use super::Partition;
use crate::data::SuffStats;

/// Identifies the item slice a set of statistics was summed from: its
/// address, its length, `p`, and a fingerprint of every item's `(n, Y'Y)`
/// (so that items rewritten in place, as in Geweke's successive-conditional
/// simulator, are not mistaken for the old ones).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub(super) struct ItemsKey {
    addr: usize,
    len: usize,
    p: usize,
    fingerprint: u64,
}

impl ItemsKey {
    /// The key of `items` (`O(m)`, reads two scalars per item).
    pub(super) fn of(items: &[SuffStats]) -> Self {
        // FNV-1a over the bits of (n, yty) of every item
        let mut h: u64 = 0xcbf2_9ce4_8422_2325;
        for s in items {
            for w in [s.n as u64, s.yty.to_bits()] {
                h ^= w;
                h = h.wrapping_mul(0x0100_0000_01b3);
            }
        }
        Self {
            addr: items.as_ptr() as usize,
            len: items.len(),
            p: items.first().map_or(0, SuffStats::p),
            fingerprint: h,
        }
    }
}

/// Per-cluster statistics of a partition, kept for reuse by
/// [`Partition::rebuild_stats_cached`] (stored by [`Partition::stash_stats`]).
///
/// An entry is reused only for a cluster whose member list is exactly the
/// entry's and only for the same items (same slice address, length, `p` and
/// per-item `(n, Y'Y)`), so a cache may be shared by any partitions of the
/// same items, in any order: it can make a rebuild slower, never different.
/// Statistics move between the cache and a partition without copying; the
/// cache also keeps spare buffers so that a rebuild does not allocate in
/// steady state. Contract: items must not be changed in place in a way that
/// keeps every item's `n` and `Y'Y` (call [`StatsCache::clear`] if they are).
///
/// ```
/// use dpmm_core::data::SuffStats;
/// use dpmm_core::dp::Partition;
/// use dpmm_core::dp::partition::StatsCache;
/// let mut items = vec![SuffStats::zeros(2); 4];
/// for (i, s) in items.iter_mut().enumerate() {
///     s.n = 1;
///     s.yty = i as f64;
/// }
/// let mut cache = StatsCache::new();
/// let mut a = Partition::from_labels_without_stats(&[0, 0, 1, 1], 2, |_| ()).unwrap();
/// a.rebuild_stats_cached(&items, &mut cache).unwrap();
/// assert_eq!(cache.last_reused(), 0); // cold cache: both clusters summed
/// a.stash_stats(&mut cache);
/// // item 3 moves: cluster {0, 1} is reused, {2} and {3} are summed
/// let mut b = Partition::from_labels_without_stats(&[0, 0, 1, 2], 2, |_| ()).unwrap();
/// b.rebuild_stats_cached(&items, &mut cache).unwrap();
/// assert_eq!(cache.last_reused(), 1);
/// assert_eq!(b.stats(0).yty, 1.0);
/// assert_eq!(b.stats(2).yty, 3.0);
/// assert!(b.check_invariants(&items, 0.0).is_ok());
/// ```
#[derive(Debug, Clone, Default)]
pub struct StatsCache {
    /// Items of every cached cluster, grouped by cluster, in item order.
    members: Vec<usize>,
    /// Cached cluster `c` has members `members[start[c]..start[c + 1]]`.
    start: Vec<usize>,
    /// `stats[c]`: the sum over cached cluster `c`'s members, in item order
    /// (`None` once taken by a rebuild).
    stats: Vec<Option<SuffStats>>,
    /// The items the cached statistics were summed from.
    key: Option<ItemsKey>,
    /// Zeroed-on-use buffers for clusters that must be summed.
    spare: Vec<SuffStats>,
    /// For a rebuild: the cached cluster reused for each cluster (or `NONE`).
    hit: Vec<usize>,
    /// Counting-sort buffers of a rebuild's member lists.
    order: Vec<usize>,
    offsets: Vec<usize>,
    cursor: Vec<usize>,
    reused: usize,
    /// The items whose `X'X` were last checked, and whether every one is
    /// exactly symmetric (then clusters are summed on lower triangles).
    symmetric: Option<(ItemsKey, bool)>,
}

/// No cached cluster.
const NONE: usize = usize::MAX;

impl StatsCache {
    /// An empty cache (its buffers grow on first use).
    #[must_use]
    pub fn new() -> Self {
        Self::default()
    }

    /// Forget every cached statistic (keeping the buffers).
    pub fn clear(&mut self) {
        for s in self.stats.drain(..).flatten() {
            self.spare.push(s);
        }
        self.members.clear();
        self.start.clear();
        self.key = None;
    }

    /// Number of clusters whose statistics the last
    /// [`Partition::rebuild_stats_cached`] with this cache reused.
    #[must_use]
    pub fn last_reused(&self) -> usize {
        self.reused
    }

    /// Number of clusters of `part` whose statistics this cache would reuse
    /// (cached for the same member list). `O(m)`, no allocation; for
    /// choosing among several caches. Does not check the items.
    #[must_use]
    pub fn matches<P>(&self, part: &Partition<P>) -> usize {
        (0..self.stats.len())
            .filter(|&c| self.target(c, part).is_some())
            .count()
    }

    /// The cluster of `part` with exactly the members of cached cluster `c`
    /// (whose statistics are still present), if any.
    fn target<P>(&self, c: usize, part: &Partition<P>) -> Option<usize> {
        self.stats[c].as_ref()?;
        let mem = &self.members[self.start[c]..self.start[c + 1]];
        let labels = part.labels();
        let &first = mem.first()?;
        let l = *labels.get(first)?;
        let whole = l < part.n_clusters()
            && part.count(l) == mem.len()
            && mem.iter().all(|&i| labels.get(i) == Some(&l));
        whole.then_some(l)
    }

    /// A zeroed buffer for `p` features.
    fn zeroed(&mut self, p: usize) -> SuffStats {
        match self.spare.pop() {
            Some(mut s) if s.p() == p => {
                s.xtx.fill(0.0);
                s.xty.fill(0.0);
                s.yty = 0.0;
                s.n = 0;
                s
            }
            _ => SuffStats::zeros(p),
        }
    }
}

impl<P> Partition<P> {
    /// [`Partition::rebuild_stats`] reusing the statistics that `cache`
    /// holds for clusters with the same member list (filled by
    /// [`Partition::stash_stats`]); the other clusters are summed over their
    /// members in item order (in parallel over clusters). The statistics are
    /// bit-identical to those of [`Partition::rebuild_stats`], at any
    /// thread count. Costs `O(m)` plus `O(p^2)` per member of a cluster that
    /// is not reused. Errors as [`Partition::rebuild_stats`].
    pub fn rebuild_stats_cached(
        &mut self,
        items: &[SuffStats],
        cache: &mut StatsCache,
    ) -> crate::error::Result<()>
    where
        P: Send,
    {
        use rayon::prelude::*;
        self.check_items(items)?;
        let key = ItemsKey::of(items);
        if cache.key != Some(key) {
            cache.clear();
        }
        let k = self.counts.len();
        let p = self.p;
        // this partition's old statistics become spare buffers
        cache.spare.append(&mut self.stats);
        cache.hit.clear();
        cache.hit.resize(k, NONE);
        for c in 0..cache.stats.len() {
            if let Some(l) = cache.target(c, self) {
                cache.hit[l] = c;
            }
        }
        // member lists of this partition, grouped by cluster
        group_by_cluster(
            &self.labels,
            k,
            &mut cache.offsets,
            &mut cache.order,
            &mut cache.cursor,
        );
        let mut reused = 0;
        for l in 0..k {
            let s = match cache.hit[l] {
                NONE => cache.zeroed(p),
                c => {
                    reused += 1;
                    cache.stats[c].take().expect("target checked presence")
                }
            };
            self.stats.push(s);
        }
        // cached clusters that were not reused are spare buffers now
        for s in cache.stats.drain(..).flatten() {
            cache.spare.push(s);
        }
        cache.members.clear();
        cache.start.clear();
        cache.key = None;
        cache.reused = reused;
        let symmetric = match cache.symmetric {
            Some((k, sym)) if k == key => sym,
            _ => {
                let sym = items.par_iter().all(SuffStats::is_exactly_symmetric);
                cache.symmetric = Some((key, sym));
                sym
            }
        };
        let (hit, order, offsets) = (&cache.hit, &cache.order, &cache.offsets);
        self.stats
            .par_iter_mut()
            .enumerate()
            .filter(|(l, _)| hit[*l] == NONE)
            .for_each(|(l, s)| {
                let members = &order[offsets[l]..offsets[l + 1]];
                if symmetric {
                    // the same sums as `add` when every X'X is symmetric, on
                    // half the memory
                    for &i in members {
                        s.add_lower(&items[i]);
                    }
                    s.mirror_lower();
                } else {
                    for &i in members {
                        s.add(&items[i]);
                    }
                }
            });
        self.track = true;
        self.exact = Some(key);
        Ok(())
    }

    /// Move the statistics into `cache` for reuse by a later
    /// [`Partition::rebuild_stats_cached`] (of this or another partition of
    /// the same items); the partition stops tracking statistics (as after
    /// [`Partition::from_labels_without_stats`]). Statistics are cached only
    /// if they are exact item-order sums: built by [`Partition::from_labels`]
    /// or a rebuild, with no item moved since and none pending; otherwise
    /// they become spare buffers. Replaces what `cache` held. `O(m)`.
    pub fn stash_stats(&mut self, cache: &mut StatsCache) {
        cache.clear();
        let key = self.exact.take().filter(|_| self.pending.is_none());
        let stats = std::mem::take(&mut self.stats);
        self.track = false;
        let Some(key) = key else {
            cache.spare.extend(stats);
            return;
        };
        let k = self.counts.len();
        // members grouped by cluster, in item order
        group_by_cluster(
            &self.labels,
            k,
            &mut cache.start,
            &mut cache.members,
            &mut cache.cursor,
        );
        cache.stats.extend(stats.into_iter().map(Some));
        cache.key = Some(key);
        // keep at most about one spare per cached cluster
        let keep = k.max(8);
        cache.spare.truncate(keep);
    }
}

/// Counting sort of items by label: the members of cluster `c` are
/// `members[start[c]..start[c + 1]]`, in item order (`cursor` is scratch).
fn group_by_cluster(
    labels: &[usize],
    k: usize,
    start: &mut Vec<usize>,
    members: &mut Vec<usize>,
    cursor: &mut Vec<usize>,
) {
    start.clear();
    start.resize(k + 1, 0);
    for &l in labels {
        start[l + 1] += 1;
    }
    for c in 0..k {
        start[c + 1] += start[c];
    }
    members.clear();
    members.resize(labels.len(), 0);
    cursor.clear();
    cursor.extend_from_slice(&start[..k]);
    for (i, &l) in labels.iter().enumerate() {
        members[cursor[l]] = i;
        cursor[l] += 1;
    }
}

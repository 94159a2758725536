//! Property tests of the partition bookkeeping: random sequences of
//! unassign / reassign / new cluster / removal keep labels, counts and
//! statistics equal to a recomputation, and removal leaves other clusters'
//! parameters attached to the same members; the membership-keyed
//! [`StatsCache`] gives statistics bit-identical to a full rebuild.

use dpmm_core::data::{LinearSystem, SuffStats};
use dpmm_core::dp::Partition;
use dpmm_core::dp::partition::StatsCache;
use nalgebra::{DMatrix, DVector};
use proptest::prelude::*;

fn items(values: &[f64]) -> Vec<SuffStats> {
    values
        .iter()
        .enumerate()
        .map(|(i, &v)| {
            let y = DVector::from_vec(vec![v, 0.5 * v + 1.0]);
            let x = DMatrix::from_row_slice(2, 2, &[1.0, v, 0.3 * i as f64, -1.0]);
            LinearSystem::new("t", y, x).unwrap().suff_stats()
        })
        .collect()
}

proptest! {
    #[test]
    fn moves_keep_invariants(
        values in proptest::collection::vec(-3.0f64..3.0, 2..12),
        init in proptest::collection::vec(0usize..4, 12),
        moves in proptest::collection::vec((0usize..12, 0usize..6, any::<bool>()), 1..60),
    ) {
        let items = items(&values);
        let m = items.len();
        // Parameter of a cluster = a unique id, so we can track that removal
        // does not disturb other clusters' parameters.
        let mut next_id = 100u32;
        let mut part = Partition::from_labels(&init[..m], &items, |k, _| k as u32).unwrap();
        part.check_invariants(&items, 1e-9).unwrap();
        for (i, target, remove) in moves {
            let i = i % m;
            // id of the cluster of every other item before the move
            let before: Vec<u32> = (0..m).map(|j| *part.param(part.label(j))).collect();
            let old = part.unassign(i, &items[i]);
            let k = if target >= part.n_clusters() {
                next_id += 1;
                part.push_cluster(next_id)
            } else {
                target
            };
            part.reassign(i, k, &items[i]);
            let moved_id = *part.param(k);
            if remove && part.count(old) == 0 {
                let _ = part.remove_cluster(old);
            }
            part.check_invariants(&items, 1e-9).unwrap();
            for (j, &expected) in before.iter().enumerate().take(m) {
                let id = *part.param(part.label(j));
                if j == i {
                    prop_assert_eq!(id, moved_id);
                } else {
                    prop_assert_eq!(id, expected);
                }
            }
        }
        part.remove_empty();
        prop_assert!(part.counts().iter().all(|&c| c > 0));
        part.check_invariants(&items, 1e-9).unwrap();
    }

    /// A partition built without statistics follows the same labels, counts
    /// and parameters as a tracked one under any moves, and
    /// `rebuild_stats` then gives statistics equal to a recomputation.
    #[test]
    fn untracked_partition_matches_tracked(
        values in proptest::collection::vec(-3.0f64..3.0, 2..12),
        init in proptest::collection::vec(0usize..4, 12),
        moves in proptest::collection::vec((0usize..12, 0usize..6), 1..60),
    ) {
        let items = items(&values);
        let m = items.len();
        let mut a = Partition::from_labels(&init[..m], &items, |k, _| k as u32).unwrap();
        let mut b = Partition::from_labels_without_stats(&init[..m], 2, |k| k as u32).unwrap();
        prop_assert!(!b.tracks_stats());
        let mut next_id = 100u32;
        for (i, target) in moves {
            let i = i % m;
            let (oa, ob) = (a.unassign(i, &items[i]), b.unassign(i, &items[i]));
            prop_assert_eq!(oa, ob);
            let k = if target >= a.n_clusters() {
                next_id += 1;
                prop_assert_eq!(a.push_cluster(next_id), b.push_cluster(next_id));
                a.n_clusters() - 1
            } else {
                target
            };
            a.reassign(i, k, &items[i]);
            b.reassign(i, k, &items[i]);
            if a.count(oa) == 0 {
                prop_assert_eq!(a.remove_cluster(oa), b.remove_cluster(ob));
            }
            prop_assert_eq!(a.labels(), b.labels());
            prop_assert_eq!(a.counts(), b.counts());
            prop_assert_eq!(a.params(), b.params());
            b.check_invariants(&items, 1e-9).unwrap();
        }
        b.rebuild_stats(&items).unwrap();
        prop_assert!(b.tracks_stats());
        b.check_invariants(&items, 1e-9).unwrap();
        for k in 0..a.n_clusters() {
            prop_assert!((&a.stats(k).xtx - &b.stats(k).xtx).amax() < 1e-9);
        }
    }
}

/// Every bit of the statistics (`f64::to_bits`, so `-0.0 != 0.0`).
fn bits(s: &SuffStats) -> Vec<u64> {
    s.xtx
        .iter()
        .chain(s.xty.iter())
        .chain(std::iter::once(&s.yty))
        .map(|v| v.to_bits())
        .chain(std::iter::once(s.n as u64))
        .collect()
}

/// Move item `i` of `part` to cluster `target` (a new cluster if out of
/// range), then remove its old cluster if empty and, if `compact`, every
/// empty cluster (reordering clusters).
fn apply_move(
    part: &mut Partition<u32>,
    items: &[SuffStats],
    i: usize,
    target: usize,
    compact: bool,
    next_id: &mut u32,
) {
    let old = part.unassign(i, &items[i]);
    let k = if target >= part.n_clusters() {
        *next_id += 1;
        part.push_cluster(*next_id)
    } else {
        target
    };
    part.reassign(i, k, &items[i]);
    if part.count(old) == 0 {
        let _ = part.remove_cluster(old);
    }
    if compact {
        part.remove_empty();
    }
}

/// Rebuild `part`'s statistics with `cache` and check them bit for bit
/// against a full rebuild of a clone; then stash them in `cache`.
fn check_cached(
    part: &mut Partition<u32>,
    items: &[SuffStats],
    cache: &mut StatsCache,
) -> Result<(), TestCaseError> {
    let mut full = part.clone();
    full.rebuild_stats(items).unwrap();
    part.rebuild_stats_cached(items, cache).unwrap();
    prop_assert!(part.tracks_stats());
    prop_assert_eq!(part.labels(), full.labels());
    for k in 0..part.n_clusters() {
        prop_assert_eq!(bits(part.stats(k)), bits(full.stats(k)), "cluster {}", k);
    }
    part.check_invariants(items, 1e-9).unwrap();
    part.stash_stats(cache);
    prop_assert!(!part.tracks_stats());
    Ok(())
}

/// Items with entries of very different magnitudes, so that sums in another
/// order differ in their last bits.
fn wide_items(values: &[f64]) -> Vec<SuffStats> {
    values
        .iter()
        .enumerate()
        .map(|(i, &v)| {
            let w = v * 10f64.powi((i % 7) as i32 - 3);
            let y = DVector::from_vec(vec![w, 0.1 * v + 1.0 / 3.0, v.sin()]);
            let x = DMatrix::from_row_slice(
                3,
                3,
                &[
                    1.0 / 7.0,
                    w,
                    0.3 * i as f64,
                    -v.cos(),
                    v * v,
                    1e-3 * w,
                    1.0,
                    v.exp(),
                    -w / 3.0,
                ],
            );
            LinearSystem::new("t", y, x).unwrap().suff_stats()
        })
        .collect()
}

proptest! {
    /// Two partitions of the same items evolve under random moves (new
    /// clusters, removals, reordering by `remove_empty`) and share one
    /// cache; at random checkpoints either rebuilds its statistics through
    /// the cache, which must equal a full rebuild bit for bit.
    #[test]
    fn cached_rebuild_is_bit_identical(
        values in proptest::collection::vec(-9.0f64..9.0, 4..24),
        init in proptest::collection::vec(0usize..5, 24),
        ops in proptest::collection::vec((0usize..24, 0usize..7, any::<bool>(), any::<bool>(), 0u8..4), 1..80),
    ) {
        let items = wide_items(&values);
        let m = items.len();
        let mut cache = StatsCache::new();
        let mut next_id = 100u32;
        let mut a = Partition::from_labels_without_stats(&init[..m], 3, |k| k as u32).unwrap();
        let mut b = a.clone();
        for (i, target, which, compact, check) in ops {
            let part = if which { &mut a } else { &mut b };
            apply_move(part, &items, i % m, target, compact, &mut next_id);
            // check at about half the steps (often with nothing changed
            // since the last stash of the same partition)
            if check < 2 {
                check_cached(part, &items, &mut cache)?;
            }
        }
        for part in [&mut a, &mut b] {
            part.remove_empty();
            check_cached(part, &items, &mut cache)?;
            // unchanged partition: every cluster is reused
            let mut again = part.clone();
            again.rebuild_stats_cached(&items, &mut cache).unwrap();
            prop_assert_eq!(cache.last_reused(), part.n_clusters());
            again.stash_stats(&mut cache);
        }
    }
}

/// The cache reuses statistics only when they are exact item-order sums of
/// the same items: not after incremental moves of a tracked partition, and
/// not for items rewritten in place (their `Y'Y` changed).
#[test]
fn cache_reuses_only_exact_sums_of_the_same_items() {
    let values: Vec<f64> = (0..10).map(|i| 0.37 * i as f64 - 1.5).collect();
    let mut items = wide_items(&values);
    let labels = [0, 1, 2, 0, 1, 2, 0, 1, 2, 0];
    let mut cache = StatsCache::new();
    // a partition built with statistics (exact sums) can be stashed
    let mut tracked = Partition::from_labels(&labels, &items, |k, _| k as u32).unwrap();
    assert_eq!(cache.matches(&tracked), 0);
    tracked.stash_stats(&mut cache);
    assert_eq!(cache.matches(&tracked), 3);
    let mut fresh = Partition::from_labels_without_stats(&labels, 3, |k| k as u32).unwrap();
    fresh.rebuild_stats_cached(&items, &mut cache).unwrap();
    assert_eq!(cache.last_reused(), 3);
    fresh.stash_stats(&mut cache);
    // incremental moves make the sums inexact: nothing is cached
    let mut moved = Partition::from_labels(&labels, &items, |k, _| k as u32).unwrap();
    for (i, k) in [(0, 1), (0, 0)] {
        let _ = moved.unassign(i, &items[i]);
        moved.reassign(i, k, &items[i]);
    }
    moved.stash_stats(&mut cache);
    fresh.rebuild_stats_cached(&items, &mut cache).unwrap();
    assert_eq!(cache.last_reused(), 0);
    fresh.stash_stats(&mut cache);
    // items changed in place (same address and length): nothing is reused
    items[3].yty += 1.0;
    let mut full = fresh.clone();
    full.rebuild_stats(&items).unwrap();
    fresh.rebuild_stats_cached(&items, &mut cache).unwrap();
    assert_eq!(cache.last_reused(), 0);
    for k in 0..3 {
        assert_eq!(bits(fresh.stats(k)), bits(full.stats(k)));
    }
    // different items of another shape: a full rebuild, no panic
    let other = wide_items(&values[..10]);
    fresh.stash_stats(&mut cache);
    cache.clear();
    fresh.rebuild_stats_cached(&other, &mut cache).unwrap();
    assert!(fresh.check_invariants(&other, 1e-12).is_ok());
    assert!(fresh.rebuild_stats_cached(&other[..9], &mut cache).is_err());
}

/// The cached rebuild sums only lower triangles when every item's `X'X` is
/// exactly symmetric (as `LinearSystem::suff_stats` gives) and whole
/// matrices otherwise; both equal a full rebuild bit for bit, upper
/// triangles included.
#[test]
fn cached_rebuild_is_bit_identical_with_and_without_symmetry() {
    let values: Vec<f64> = (0..17).map(|i| 0.61 * i as f64 - 4.0).collect();
    let symmetric = wide_items(&values);
    for s in &symmetric {
        assert_eq!(
            bits_of(&s.xtx),
            bits_of(&s.xtx.transpose()),
            "items are symmetric"
        );
    }
    let mut asymmetric = symmetric.clone();
    asymmetric[5].xtx[(0, 2)] += 1e-7;
    let labels: Vec<usize> = (0..17).map(|i| (i * 5) % 4).collect();
    for items in [&symmetric, &asymmetric] {
        let mut full = Partition::from_labels_without_stats(&labels, 3, |k| k as u32).unwrap();
        full.rebuild_stats(items).unwrap();
        let mut cached = full.clone();
        cached
            .rebuild_stats_cached(items, &mut StatsCache::new())
            .unwrap();
        for k in 0..4 {
            assert_eq!(bits(cached.stats(k)), bits(full.stats(k)), "cluster {k}");
        }
    }
}

fn bits_of(m: &DMatrix<f64>) -> Vec<u64> {
    m.iter().map(|v| v.to_bits()).collect()
}

/// Time of a cold cached rebuild (every cluster summed) at m = 5000, p = 71,
/// K = 30, on lower triangles (symmetric items) against whole matrices (one
/// item made asymmetric), alternating, medians:
/// `cargo test --release -p dpmm-core --test dp_partition -- --ignored --nocapture`.
#[test]
#[ignore = "timing"]
fn cold_rebuild_timing() {
    let (data, labels) =
        dpmm_core::sim::synthetic::sparse_linear_mixture(5000, 71, 44, 30, 0.3, 42).unwrap();
    let symmetric = data.stats().to_vec();
    let mut asymmetric = symmetric.clone();
    asymmetric[0].xtx[(0, 1)] += 1e-12;
    let k = labels.iter().max().unwrap() + 1;
    let mut t = [Vec::new(), Vec::new()];
    // one cache per item set, cleared before each rebuild (the symmetry of
    // the items is checked once per item set, as in a chain)
    let mut caches = [StatsCache::new(), StatsCache::new()];
    for rep in 0..20 {
        let items = if rep % 2 == 0 {
            &symmetric
        } else {
            &asymmetric
        };
        let mut part = Partition::from_labels_without_stats(&labels, 71, |c| c as u32).unwrap();
        let cache = &mut caches[rep % 2];
        cache.clear();
        let t0 = std::time::Instant::now();
        part.rebuild_stats_cached(items, cache).unwrap();
        t[rep % 2].push(t0.elapsed().as_secs_f64() * 1e3);
        assert_eq!(part.n_clusters(), k);
    }
    for (name, v) in ["lower triangles", "whole matrices"]
        .iter()
        .zip(t.iter_mut())
    {
        v.sort_by(f64::total_cmp);
        eprintln!(
            "cold rebuild, m = 5000, {name}: median {:.2} ms (min {:.2})",
            v[v.len() / 2],
            v[0]
        );
    }
}

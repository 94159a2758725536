//! Property tests of the partition bookkeeping: random sequences of
//! unassign / reassign / new cluster / removal keep labels, counts and
//! statistics equal to a recomputation, and removal leaves other clusters'
//! parameters attached to the same members.

use dpmm_core::data::{LinearSystem, SuffStats};
use dpmm_core::dp::Partition;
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

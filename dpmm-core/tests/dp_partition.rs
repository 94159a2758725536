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
}

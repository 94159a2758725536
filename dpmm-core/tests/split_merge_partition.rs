//! The partition-enumeration check with the split-merge moves on
//! (`dpmm-core/src/sparse/split_merge.rs`): the tiny case of
//! `sparse_partition_common` (m = 4 trajectories, p = 2 correlated
//! features, `sigma2`, `lambda`, `alpha` fixed, the exact posterior over the
//! 15 partitions by 2-D quadrature), compared with the sampler's partition
//! frequencies cell by cell ([`partition_check`]: batch-means standard
//! errors, max |z| against a Bonferroni t threshold at family-wise false
//! alarm 1e-3).
//!
//! The stationarity check of the move alone: with
//! `SplitMerge::assignment_sweep = false` the partition moves *only* by
//! split-merge (the scales and coefficients are still updated by their Gibbs
//! steps), so a wrong term in the acceptance ratio shows up directly as a
//! wrong partition posterior. Both allocations (sequential and restricted
//! Gibbs) and both proposals of the new scales are checked, and the full
//! sampler with the moves interleaved. Each run also asserts that both
//! splits and merges were accepted many times (the check cannot pass by a
//! chain that never moves). The power test: the same check, on the same
//! chains, must reject a move with a deliberately wrong term
//! ([`SplitMergeDefect`]).

mod sparse_partition_common;

use dpmm_core::sparse::{NewClusterScheme, SparseDpmm, SplitMerge, SplitMergeDefect, SplitScales};
use dpmm_core::testing::partition::{PartitionCheck, partition_check};
use sparse_partition_common::{data, draws, exact_posterior, model};

const SWEEPS: usize = 20_000;
const BATCHES: usize = 50;
const FALSE_ALARM: f64 = 1e-3;

/// The check of `sm` (with `defect`, if any) on the tiny case.
fn run(
    sm: SplitMerge,
    defect: Option<SplitMergeDefect>,
    seed: u64,
) -> (PartitionCheck, SparseDpmm) {
    let (parts, exact) = exact_posterior(&data());
    let mut model = model(NewClusterScheme::ExactAuxiliary { m_aux: 3 }).with_split_merge(sm);
    if let Some(d) = defect {
        model = model.with_split_merge_defect(d);
    }
    let draws = draws(&model, &parts, SWEEPS, seed);
    let check = partition_check(&draws, &exact, BATCHES, FALSE_ALARM).unwrap();
    eprintln!(
        "{sm:?} {defect:?}: {check}\nposterior {exact:?}\nfrequency {:?}\nmoves {:?}",
        check.freq,
        model.split_merge_counts()
    );
    (check, model)
}

/// Moves alone; `neighbours = 1` makes the pair selection non-uniform (the
/// data-based nearest trajectory half of the time), `0` uniform.
fn only_moves(gibbs_scans: usize, neighbours: usize, scales: SplitScales) -> SplitMerge {
    SplitMerge {
        moves_per_sweep: 2,
        gibbs_scans,
        neighbours,
        assignment_sweep: false,
        scales,
    }
}

/// The chain must actually move by split and by merge, and pass.
fn assert_passes(check: &PartitionCheck, model: &SparseDpmm) {
    let counts = model.split_merge_counts().unwrap();
    assert!(
        counts.splits_accepted > 1000 && counts.merges_accepted > 1000,
        "{counts:?}"
    );
    assert!(check.passed(), "{check}");
}

#[test]
fn sequential_allocation_alone_matches_the_partition_posterior() {
    let (check, model) = run(only_moves(0, 1, SplitScales::Conditional), None, 21);
    assert_passes(&check, &model);
}

#[test]
fn restricted_gibbs_alone_matches_the_partition_posterior() {
    let (check, model) = run(only_moves(2, 0, SplitScales::Conditional), None, 22);
    assert_passes(&check, &model);
}

#[test]
fn jitter_scales_alone_match_the_partition_posterior() {
    let (check, model) = run(only_moves(0, 1, SplitScales::Jitter), None, 24);
    assert_passes(&check, &model);
}

#[test]
fn full_sampler_with_moves_matches_the_partition_posterior() {
    let sm = SplitMerge {
        moves_per_sweep: 1,
        ..SplitMerge::default()
    };
    let (check, model) = run(sm, None, 23);
    assert_passes(&check, &model);
}

/// The power of the check: the same chains with a wrong acceptance ratio
/// (the allocation's proposal probability left out; the CRP prior's size
/// terms left out) are rejected, while the correct move passes above.
#[test]
fn a_wrong_acceptance_ratio_is_rejected() {
    for (defect, seed) in [
        (SplitMergeDefect::OmitAllocation, 21),
        (SplitMergeDefect::OmitCrpSizes, 21),
    ] {
        let (check, _) = run(
            only_moves(0, 1, SplitScales::Conditional),
            Some(defect),
            seed,
        );
        assert!(!check.passed(), "{defect:?} not detected: {check}");
    }
}

//! Geweke's joint-distribution test of [`SparseDpmm`] with the split-merge
//! moves on (`dpmm-core/src/sparse/split_merge.rs`), on the joint model of
//! `geweke_sparse.rs` (`sparse_joint_common`) (proper priors `sigma2 ~ InvGamma(3, 2)`, `lambda2 ~
//! Gamma(3, 1)`, `alpha ~ Gamma(2, 2)`; m = 4 trajectories of 5 rows, p = 2
//! correlated features): the full sampler with the moves interleaved, and
//! the checking mode in which the partition moves only by split-merge (so
//! the test sees the move alone, with `sigma2`, `lambda2` and `alpha`
//! varying, which the partition-enumeration test holds fixed). Family-wise
//! false-alarm rate 1% over the 11 test functions, fixed seeds.

mod sparse_joint_common;

use dpmm_core::sparse::{SparseDpmm, SplitMerge};
use sparse_joint_common::{ALPHA_GAMMA, EXACT, SparseJoint, run};

/// The joint model with the sampler under test: the moves `sm` on.
fn joint(sm: SplitMerge) -> SparseJoint<SparseDpmm> {
    SparseJoint::new(
        EXACT,
        ALPHA_GAMMA,
        Box::new(move |m| m.with_split_merge(sm)),
    )
}

#[test]
fn sampler_with_split_merge_passes() {
    let sm = SplitMerge::default();
    let report = run(&joint(sm), 40_000, 31);
    println!("{report}");
    assert!(report.passed(), "{report}");
}

#[test]
fn split_merge_alone_passes() {
    // sequential allocation with non-uniform pairs (the nearest trajectory
    // half of the time), restricted Gibbs with uniform pairs
    for (gibbs_scans, neighbours, seed) in [(0, 1, 32), (2, 0, 33)] {
        let sm = SplitMerge {
            moves_per_sweep: 2,
            gibbs_scans,
            neighbours,
            assignment_sweep: false,
            ..SplitMerge::default()
        };
        let report = run(&joint(sm), 40_000, seed);
        println!("gibbs_scans {gibbs_scans}: {report}");
        assert!(report.passed(), "gibbs_scans {gibbs_scans}: {report}");
    }
}

#[test]
#[ignore = "slow: cargo test --release -p dpmm-core --test split_merge_geweke -- --ignored --nocapture"]
fn long_run() {
    for seed in 40..43 {
        let sm = SplitMerge {
            moves_per_sweep: 2,
            gibbs_scans: 0,
            assignment_sweep: false,
            ..SplitMerge::default()
        };
        let report = run(&joint(sm), 200_000, seed);
        println!("split-merge only, seed {seed}: {report}");
        let report = run(&joint(SplitMerge::default()), 200_000, seed);
        println!("Gibbs + split-merge, seed {seed}: {report}");
    }
}

//! The partition-enumeration check of the slice sampler
//! ([`dpmm_core::slice::SliceDpmm`]) on the tiny case of
//! `sparse_partition_common` (m = 4 trajectories, p = 2 correlated
//! features, `sigma2`, `lambda`, `alpha` fixed; exact posterior over the 15
//! partitions by 2-D quadrature): the exact sampler passes the per-cell
//! check (`partition_check`, 50 batches, family-wise false alarm 1e-3), at
//! 1 and at 3 shards, and two deliberately wrong variants are rejected:
//! the slice indicator dropped (every instantiated component a candidate)
//! and the occupied weights drawn from `Dirichlet(n_k + 1, .., alpha)`.

mod sparse_partition_common;

use dpmm_core::slice::{SliceDefect, SliceDpmm};
use dpmm_core::sparse::NewClusterScheme;
use dpmm_core::testing::partition::{PartitionCheck, partition_check};
use sparse_partition_common::{SIGMA2, config, data, draws_of, exact_posterior};

/// The scheme field is not used by the slice sampler.
const ANY: NewClusterScheme = NewClusterScheme::ExactAuxiliary { m_aux: 1 };

fn run(defect: SliceDefect, shards: usize, sweeps: usize, seed: u64) -> PartitionCheck {
    let (parts, exact) = exact_posterior(&data());
    let model = SliceDpmm::new(data(), config(ANY))
        .unwrap()
        .with_fixed_sigma2(SIGMA2)
        .unwrap()
        .with_shards(shards)
        .with_defect(defect);
    let d = draws_of(&model, |s| &s.sparse.labels, &parts, sweeps, seed);
    let chk = partition_check(&d, &exact, 50, 1e-3).unwrap();
    eprintln!("{defect:?}, {shards} shards: {chk}\nposterior {exact:?}");
    chk
}

#[test]
fn slice_sampler_matches_the_partition_posterior() {
    let chk = run(SliceDefect::None, 1, 20_000, 7);
    assert!(chk.passed(), "{chk}");
}

#[test]
fn slice_sampler_on_three_shards_matches_the_partition_posterior() {
    let chk = run(SliceDefect::None, 3, 20_000, 8);
    assert!(chk.passed(), "{chk}");
}

#[test]
fn dropping_the_slice_indicator_is_detected() {
    let chk = run(SliceDefect::IgnoreSlice, 1, 20_000, 9);
    assert!(!chk.passed(), "{chk}");
}

#[test]
fn off_by_one_weights_are_detected() {
    let chk = run(SliceDefect::WeightsOffByOne, 1, 20_000, 10);
    assert!(!chk.passed(), "{chk}");
}

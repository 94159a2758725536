//! The slice sampler gives the same chain, bit for bit, whatever the number
//! of shards its trajectories are split into: per-trajectory streams from
//! the broadcast seed, rank 0's draws from the chain's generator, and
//! per-cluster sums that are exact integer sums (`dpmm_core::slice::fixed`).
//! 150 trajectories of 4 behaviours (p = 4, 12 rows, `engine_common`),
//! every hyperparameter sampled, started from one cluster (so clusters
//! open from new atoms); 1, 2, 3 and 7 shards (uneven splits) over 60
//! sweeps while `K` moves.

mod engine_common;

use dpmm_core::model::{Init, Model};
use dpmm_core::slice::SliceDpmm;
use dpmm_core::sparse::SparseDpmmConfig;
use engine_common::{Design, mixture};
use rand::SeedableRng;

#[test]
fn one_two_three_and_seven_shards_give_the_same_chain() {
    let (data, _) = mixture(150, 4, 8, 4, 1.0, Design::Full, 3);
    let chains: Vec<_> = [1, 2, 3, 7]
        .iter()
        .map(|&shards| {
            let model = SliceDpmm::new(
                data.clone(),
                SparseDpmmConfig {
                    init: Init::OneCluster,
                    ..SparseDpmmConfig::default()
                },
            )
            .unwrap()
            .with_shards(shards);
            let mut rng = rand::rngs::StdRng::seed_from_u64(11);
            let mut state = model.init(&mut rng).unwrap();
            (0..60)
                .map(|_| {
                    model.sweep(&mut state, &mut rng).unwrap();
                    state.clone()
                })
                .collect::<Vec<_>>()
        })
        .collect();
    for (s, chain) in chains.iter().enumerate().skip(1) {
        for (t, (a, b)) in chains[0].iter().zip(chain).enumerate() {
            assert!(a == b, "chain {s} differs from 1 shard at sweep {t}");
        }
    }
    // the chain moved: clusters opened from one, and K still changes late
    // in the run
    let ks: Vec<usize> = chains[0].iter().map(|s| s.sparse.clusters.len()).collect();
    eprintln!("K per sweep: {ks:?}");
    assert!(ks.iter().max() >= Some(&4), "{ks:?}");
    assert!(ks[20..].windows(2).any(|w| w[0] != w[1]), "{ks:?}");
}

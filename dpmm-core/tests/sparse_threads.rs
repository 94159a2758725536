//! The shared assignment kernel uses rayon only for work that draws no random
//! numbers (the batched likelihood matrix, the auxiliary weights, the Laplace
//! `q0`), so a chain gives bit-identical draws at any thread count. This test
//! runs the same seeded chain (both schemes, fewer rows than features so the
//! low-rank path is taken, and a full-rank dataset for the `p x p` path) in a
//! 1-thread and a 2-thread pool and compares every label and coefficient
//! exactly.

use dpmm_core::model::{Init, Model};
use dpmm_core::sim::synthetic::sparse_linear_mixture;
use dpmm_core::sparse::{NewClusterScheme, SparseDpmm, SparseDpmmConfig, SparseState};
use rand::SeedableRng;

fn chain(threads: usize, scheme: NewClusterScheme, n: usize) -> Vec<SparseState> {
    let (data, _) = sparse_linear_mixture(120, 14, n, 4, 0.3, 11).unwrap();
    let config = SparseDpmmConfig {
        scheme,
        // the paper's scheme never opens a cluster from one (MATH.md section 5)
        init: match scheme {
            NewClusterScheme::PaperLaplace => Init::Singletons,
            _ => Init::OneCluster,
        },
        ..SparseDpmmConfig::default()
    };
    let model = SparseDpmm::new(data, config).unwrap();
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(threads)
        .build()
        .unwrap();
    pool.install(|| {
        let mut rng = rand::rngs::StdRng::seed_from_u64(5);
        let mut state = model.init(&mut rng).unwrap();
        let mut out = Vec::new();
        for _ in 0..15 {
            model.sweep(&mut state, &mut rng).unwrap();
            out.push(state.clone());
        }
        out
    })
}

#[test]
fn draws_are_identical_at_one_and_two_threads() {
    for scheme in [
        NewClusterScheme::ExactAuxiliary { m_aux: 3 },
        NewClusterScheme::PaperLaplace,
    ] {
        for n in [8, 30] {
            let one = chain(1, scheme, n);
            let two = chain(2, scheme, n);
            let k = one.last().unwrap().clusters.len();
            assert!(
                k > 1 && k < 120,
                "{scheme:?} n = {n}: trivial chain (K = {k})"
            );
            // PartialEq on f64 fields: bitwise-equal values (no NaN occurs)
            assert_eq!(one, two, "{scheme:?} n = {n}: draws differ by thread count");
        }
    }
}

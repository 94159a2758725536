//! Criterion benchmarks: one assignment sweep of the sparse DP mixture
//! (`SparseDpmm::assignment_sweep`: Laplace `q0` for the paper scheme, then
//! the shared kernel `dpmm_core::sparse::assignment_sweep` over every
//! trajectory: likelihood matrix, auxiliary weights, categorical draws), with
//! Algorithm 2 + the Laplace marginal and with Algorithm 8 exact
//! (`m_aux = 3`), on synthetic data: p = 71 features, n = 44 rows,
//! K = 30 behaviours, m = 474 and m = 5000 trajectories.
//! Also one full sweep (assignments + every conditional), what the issue's
//! NumPy figures time. One thread: prefix `RAYON_NUM_THREADS=1`.
use criterion::{Criterion, criterion_group, criterion_main};
use dpmm_core::data::Dataset;
use dpmm_core::model::{Init, Model};
use dpmm_core::sim::synthetic::sparse_linear_mixture;
use dpmm_core::sparse::{NewClusterScheme, SparseDpmm, SparseDpmmConfig};
use rand::SeedableRng;

const P: usize = 71;
const N: usize = 44;
const K: usize = 30;

fn simulate(m: usize) -> (Dataset, Vec<usize>) {
    sparse_linear_mixture(m, P, N, K, 0.3, 42).expect("synthetic data")
}

fn bench(c: &mut Criterion) {
    for m in [474, 5000] {
        let (data, labels) = simulate(m);
        let mut g = c.benchmark_group(format!("assignment_sweep_m{m}"));
        g.sample_size(10);
        for (name, scheme) in [
            ("alg2_laplace", NewClusterScheme::PaperLaplace),
            (
                "alg8_exact_m3",
                NewClusterScheme::ExactAuxiliary { m_aux: 3 },
            ),
        ] {
            let config = SparseDpmmConfig {
                scheme,
                init: Init::Labels(labels.clone()),
                ..SparseDpmmConfig::default()
            };
            let model = SparseDpmm::new(data.clone(), config).unwrap();
            let mut rng = rand::rngs::StdRng::seed_from_u64(7);
            let mut state = model.init(&mut rng).unwrap();
            model.sweep(&mut state, &mut rng).unwrap();
            g.bench_function(name, |b| {
                b.iter(|| model.assignment_sweep(&mut state, &mut rng).unwrap())
            });
            g.bench_function(format!("{name}_full_sweep"), |b| {
                b.iter(|| model.sweep(&mut state, &mut rng).unwrap())
            });
            eprintln!("{name} m={m}: K after benchmark = {}", state.clusters.len());
        }
        g.finish();
    }
}

criterion_group!(benches, bench);
criterion_main!(benches);

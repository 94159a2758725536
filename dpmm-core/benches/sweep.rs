//! Criterion benchmarks: one assignment sweep of the sparse DP mixture
//! (`SparseDpmm::assignment_sweep`: Laplace `q0` for the paper scheme, then
//! the shared kernel `dpmm_core::sparse::assignment_sweep` over every
//! trajectory: likelihood matrix, auxiliary weights, categorical draws), with
//! Algorithm 2 + the Laplace marginal and with Algorithm 8 exact
//! (`m_aux = 3`), on synthetic data: p = 71 features, n = 44 rows,
//! K = 30 behaviours, m = 474 and m = 5000 trajectories.
//! Also one full sweep (assignments + every conditional), what the issue's
//! NumPy figures time. One thread: prefix `RAYON_NUM_THREADS=1`.
//! Group `accelerations`: the full sweep at m = 474 with every
//! acceleration on (the default), with the screen off, and with every
//! acceleration off (`SweepOptions::reference`), for both schemes.
use criterion::{Criterion, criterion_group, criterion_main};
use dpmm_core::data::Dataset;
use dpmm_core::engine::SweepOptions;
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

/// The full sweep with the accelerations switched off one layer at a time.
fn accelerations(c: &mut Criterion) {
    let m = 474;
    let (data, labels) = simulate(m);
    let mut g = c.benchmark_group(format!("accelerations_m{m}"));
    g.sample_size(10);
    let screen_off = SweepOptions {
        screen: false,
        refs: false,
        lazy_own: false,
        ..SweepOptions::default()
    };
    for (scheme_name, scheme) in [
        ("alg2_laplace", NewClusterScheme::PaperLaplace),
        (
            "alg8_exact_m3",
            NewClusterScheme::ExactAuxiliary { m_aux: 3 },
        ),
    ] {
        for (options_name, options) in [
            ("default", SweepOptions::default()),
            ("screen_off", screen_off),
            ("reference", SweepOptions::reference()),
        ] {
            let config = SparseDpmmConfig {
                scheme,
                init: Init::Labels(labels.clone()),
                ..SparseDpmmConfig::default()
            };
            let model = SparseDpmm::new(data.clone(), config)
                .unwrap()
                .with_sweep_options(options);
            let mut rng = rand::rngs::StdRng::seed_from_u64(7);
            let mut state = model.init(&mut rng).unwrap();
            model.sweep(&mut state, &mut rng).unwrap();
            g.bench_function(format!("{scheme_name}_{options_name}"), |b| {
                b.iter(|| model.sweep(&mut state, &mut rng).unwrap())
            });
        }
    }
    g.finish();
}

criterion_group!(benches, bench, accelerations);
criterion_main!(benches);

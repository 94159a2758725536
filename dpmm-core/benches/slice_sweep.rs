//! Criterion benchmarks: one full sweep of the slice sampler
//! (`dpmm_core::slice::SliceDpmm`, in-process shards) on the data of the
//! `sweep` bench (p = 71 features, n = 44 rows, K = 30 behaviours, m = 474
//! and m = 5000, started from the true labels), at 1 and 2 shards, beside
//! the Gibbs sampler's full sweep (exact scheme, `m_aux = 3`) on the same
//! data. One thread: prefix `RAYON_NUM_THREADS=1`.
use criterion::{Criterion, criterion_group, criterion_main};
use dpmm_core::model::{Init, Model};
use dpmm_core::sim::synthetic::sparse_linear_mixture;
use dpmm_core::slice::SliceDpmm;
use dpmm_core::sparse::{SparseDpmm, SparseDpmmConfig};
use rand::SeedableRng;

fn bench(c: &mut Criterion) {
    for m in [474, 5000] {
        let (data, labels) = sparse_linear_mixture(m, 71, 44, 30, 0.3, 42).expect("synthetic data");
        let config = SparseDpmmConfig {
            init: Init::Labels(labels),
            ..SparseDpmmConfig::default()
        };
        let mut g = c.benchmark_group(format!("slice_full_sweep_m{m}"));
        g.sample_size(10);
        for shards in [1, 2] {
            let model = SliceDpmm::new(data.clone(), config.clone())
                .unwrap()
                .with_shards(shards);
            let mut rng = rand::rngs::StdRng::seed_from_u64(7);
            let mut state = model.init(&mut rng).unwrap();
            model.sweep(&mut state, &mut rng).unwrap();
            g.bench_function(format!("slice_{shards}_shards"), |b| {
                b.iter(|| model.sweep(&mut state, &mut rng).unwrap())
            });
            eprintln!("slice m={m}: K = {}", state.sparse.clusters.len());
        }
        let gibbs = SparseDpmm::new(data.clone(), config.clone()).unwrap();
        let mut rng = rand::rngs::StdRng::seed_from_u64(7);
        let mut state = gibbs.init(&mut rng).unwrap();
        gibbs.sweep(&mut state, &mut rng).unwrap();
        g.bench_function("gibbs_exact_m3", |b| {
            b.iter(|| gibbs.sweep(&mut state, &mut rng).unwrap())
        });
        g.finish();
    }
}

criterion_group!(benches, bench);
criterion_main!(benches);

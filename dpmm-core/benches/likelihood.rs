//! Criterion benchmarks: the Gaussian log-likelihood of one trajectory from
//! its sufficient statistics (`O(p^2)`, MATH.md section 2) against the same
//! value from the raw rows (`O(n p)`), at the two shapes of the paper's
//! experiments: robot features (p = 12, n = 400) and pedestrian-like
//! (p = 71, n = 44); and the engine's likelihood matrix (every trajectory
//! against K = 30 clusters, p = 71, n = 44) from the row-tiled factors and
//! from the packed statistics (`LinearShared::prepare_packed`), at
//! m = 64, 474 and 5000.
use criterion::{Criterion, criterion_group, criterion_main};
use dpmm_core::data::LinearSystem;
use dpmm_core::engine::LinearShared;
use dpmm_core::sim::synthetic::sparse_linear_mixture;
use nalgebra::{DMatrix, DVector};
use rand::SeedableRng;
use rand_distr::{Distribution, StandardNormal};
use std::hint::black_box;

fn system(p: usize, n: usize) -> (LinearSystem, DVector<f64>) {
    let mut rng = rand::rngs::StdRng::seed_from_u64(1);
    let x = DMatrix::from_fn(n, p, |_, _| StandardNormal.sample(&mut rng));
    let beta = DVector::from_fn(p, |_, _| StandardNormal.sample(&mut rng));
    let y = &x * &beta
        + DVector::from_fn(n, |_, _| {
            let z: f64 = StandardNormal.sample(&mut rng);
            z
        });
    (LinearSystem::new("t", y, x).unwrap(), beta * 0.9)
}

fn bench(c: &mut Criterion) {
    for (p, n) in [(12, 400), (71, 44)] {
        let (sys, beta) = system(p, n);
        let stats = sys.suff_stats();
        let mut g = c.benchmark_group(format!("ln_likelihood_p{p}_n{n}"));
        g.bench_function("from_suffstats", |b| {
            b.iter(|| black_box(&stats).ln_likelihood(black_box(&beta), 0.7))
        });
        g.bench_function("from_rows", |b| {
            b.iter(|| black_box(&sys).ln_likelihood_rows(black_box(&beta), 0.7))
        });
        g.finish();
    }
}

/// The likelihood matrix `ll[i, k] = log N(Y_i | X_i b_k, s2_k I)` for
/// K = 30 clusters (a row stride of 40), tiled and packed.
fn likelihood_matrix(c: &mut Criterion) {
    let (p, k, stride) = (71, 30, 40);
    let betas: Vec<f64> = (0..p * k).map(|v| ((v * 7) % 13) as f64 / 60.0).collect();
    let noise = vec![0.3; k];
    let cols: Vec<usize> = (0..k).collect();
    for m in [64, 474, 5000] {
        let (data, _) = sparse_linear_mixture(m, p, 44, k, 0.3, 42).expect("synthetic data");
        let tiled = LinearShared::from_dataset(&data).unwrap();
        let packed = LinearShared::from_dataset(&data).unwrap();
        packed.prepare_packed(data.stats()).unwrap();
        let mut out = vec![0.0; m * stride];
        let mut g = c.benchmark_group(format!("likelihood_matrix_m{m}_k{k}"));
        g.sample_size(20);
        for (name, sh) in [("tiled", &tiled), ("packed", &packed)] {
            g.bench_function(name, |b| {
                b.iter(|| sh.ln_likelihood_matrix(&betas, &noise, &cols, 0, &mut out, stride))
            });
        }
        g.finish();
    }
}

criterion_group!(benches, bench, likelihood_matrix);
criterion_main!(benches);

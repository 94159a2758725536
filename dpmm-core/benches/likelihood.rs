//! Criterion benchmarks: the Gaussian log-likelihood of one trajectory from
//! its sufficient statistics (`O(p^2)`, MATH.md section 2) against the same
//! value from the raw rows (`O(n p)`), at the two shapes of the paper's
//! experiments: robot features (p = 12, n = 400) and pedestrian-like
//! (p = 71, n = 44).
use criterion::{Criterion, criterion_group, criterion_main};
use dpmm_core::data::LinearSystem;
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

criterion_group!(benches, bench);
criterion_main!(benches);

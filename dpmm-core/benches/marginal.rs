//! Criterion benchmarks of the marginal plug-ins (issue 2, "Benchmarks"):
//! the Laplace marginal with and without its cached eigen-decomposition
//! (p = 12 with 400 rows, p = 71 with 44 rows), and the exact auxiliary
//! Gaussian weight at p = 71, n = 44 (the per-auxiliary cost of an Algorithm 8
//! sweep: a sweep over m = 474 trajectories with m_aux = 3 makes 1422 of them).
use criterion::{Criterion, criterion_group, criterion_main};
use dpmm_core::data::{LinearSystem, SuffStats};
use dpmm_core::marginal::{
    AuxiliaryScales, BaseParams, GaussianWorkspace, LaplaceMarginal, Marginal,
};
use dpmm_core::sim::synthetic::sparse_linear_mixture;
use nalgebra::{DMatrix, DVector};
use rand::SeedableRng;
use rand::rngs::StdRng;
use rand_distr::{Distribution, StandardNormal};
use std::hint::black_box;

fn stats(n: usize, p: usize, seed: u64) -> SuffStats {
    let mut rng = StdRng::seed_from_u64(seed);
    let mut z = || -> f64 { StandardNormal.sample(&mut rng) };
    let mut x = DMatrix::zeros(n, p);
    for i in 0..n {
        let common = z();
        for j in 0..p {
            x[(i, j)] = 0.7 * common + z();
        }
    }
    let y = DVector::from_fn(n, |i, _| x[(i, 0)] - 0.5 * x[(i, 1)] + 0.3 * z());
    LinearSystem::new("bench", y, x).unwrap().suff_stats()
}

fn bench(c: &mut Criterion) {
    let params = BaseParams {
        sigma2: 0.5,
        lambda2: 2.0,
    };
    let (data, _) = sparse_linear_mixture(474, 71, 44, 30, 0.3, 42).unwrap();
    let all = data.stats();
    let caches: Vec<_> = all
        .iter()
        .map(|s| LaplaceMarginal.prepare(s).unwrap())
        .collect();
    // sigma2 near the noise variance of the data, lambda2 from the prior's scale
    let sweep_params = BaseParams {
        sigma2: 0.09,
        lambda2: 1.0,
    };
    c.bench_function("ln_marginal_cached over 474 trajectories p=71 n=44", |b| {
        b.iter(|| {
            all.iter()
                .zip(&caches)
                .map(|(s, c)| {
                    LaplaceMarginal
                        .ln_marginal(black_box(s), c, &sweep_params)
                        .unwrap()
                })
                .sum::<f64>()
        })
    });
    for (p, n) in [(12, 400), (71, 44)] {
        let s = stats(n, p, 1);
        let cache = LaplaceMarginal.prepare(&s).unwrap();
        c.bench_function(&format!("laplace_cached_p{p}_n{n}"), |b| {
            b.iter(|| {
                LaplaceMarginal
                    .ln_marginal(black_box(&s), &cache, &params)
                    .unwrap()
            })
        });
        c.bench_function(&format!("laplace_uncached_p{p}_n{n}"), |b| {
            b.iter(|| {
                let cache = LaplaceMarginal.prepare(black_box(&s)).unwrap();
                LaplaceMarginal.ln_marginal(&s, &cache, &params).unwrap()
            })
        });
    }
    let (p, n) = (71, 44);
    let s = stats(n, p, 2);
    let aux = AuxiliaryScales { p };
    let mut ws = GaussianWorkspace::new(p);
    let mut rng = StdRng::seed_from_u64(3);
    let mut tau2 = DVector::zeros(p);
    aux.draw_scales(&params, &mut rng, &mut tau2);
    c.bench_function("auxiliary_weight_p71_n44", |b| {
        b.iter(|| {
            aux.ln_weight(black_box(&s), black_box(&tau2), &params, &mut ws)
                .unwrap()
        })
    });
    let mut beta = DVector::zeros(p);
    c.bench_function("auxiliary_complete_into_p71_n44", |b| {
        b.iter(|| {
            aux.complete_into(&s, &tau2, &params, &mut ws, &mut rng, &mut beta)
                .unwrap();
            black_box(beta[0])
        })
    });
    c.bench_function("auxiliary_draw_scales_p71", |b| {
        b.iter(|| {
            aux.draw_scales(&params, &mut rng, &mut tau2);
            black_box(tau2[0])
        })
    });
}

criterion_group!(benches, bench);
criterion_main!(benches);

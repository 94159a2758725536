//! The tiny case shared by the partition-enumeration tests of the sparse
//! sampler (`sparse_exact_partition.rs`, `split_merge_partition.rs`): m = 4
//! trajectories, p = 2 strongly correlated features, `sigma2`, `lambda` and
//! `alpha` fixed; each cluster's marginal under the Laplace prior by 2-D
//! quadrature, the exact posterior over the 15 partitions, and a chain's
//! partition draws.
#![allow(dead_code)]

use dpmm_core::data::{Dataset, LinearSystem, SuffStats};
use dpmm_core::model::{Init, Model};
use dpmm_core::sparse::{AlphaPrior, LambdaPrior, NewClusterScheme, SparseDpmm, SparseDpmmConfig};
use dpmm_core::testing::partition::{blocks, canonical, ln_crp, normalise, set_partitions};
use nalgebra::{DMatrix, DVector};
use rand::SeedableRng;

pub const SIGMA2: f64 = 0.5;
pub const LAMBDA: f64 = 1.5;
pub const ALPHA: f64 = 1.0;

/// Four short trajectories on strongly correlated features (x2 ~ 0.9 x1),
/// two generated from beta = (1, 0), two from beta = (0, -0.8).
pub fn data() -> Dataset {
    let betas = [[1.0, 0.0], [1.0, 0.0], [0.0, -0.8], [0.0, -0.8]];
    let noise = [0.31, -0.52, 0.12, 0.44, -0.27, 0.05, -0.38, 0.21];
    let systems = betas
        .iter()
        .enumerate()
        .map(|(i, b)| {
            let n = 6;
            let x = DMatrix::from_fn(n, 2, |r, c| {
                let u = ((r * 5 + i * 3) % 7) as f64 / 3.0 - 1.0;
                if c == 0 {
                    u
                } else {
                    0.9 * u + 0.15 * (((r + i) % 3) as f64 - 1.0)
                }
            });
            let y = DVector::from_fn(n, |r, _| {
                x[(r, 0)] * b[0] + x[(r, 1)] * b[1] + noise[(r + 2 * i) % 8] * SIGMA2.sqrt()
            });
            LinearSystem::new(&format!("t{i}"), y, x).unwrap()
        })
        .collect();
    Dataset::from_systems(systems).unwrap()
}

/// `log integral N(Y | X b, s2 I) prod_j lambda/(2 sigma) exp(-lambda |b_j| / sigma) db`
/// by the trapezoid rule on a grid with 0 as a node on each axis (the
/// integrand is smooth on each quadrant, so the rule stays O(h^2)), over a
/// box of the least-squares estimate +- 9 standard deviations joined to 0.
pub fn ln_marginal_quadrature(s: &SuffStats, s2: f64, lambda: f64) -> f64 {
    let sigma = s2.sqrt();
    let ainv = (&s.xtx + DMatrix::identity(2, 2) * 1e-9)
        .try_inverse()
        .unwrap();
    let bhat = &ainv * &s.xty;
    let nodes = |j: usize| {
        let sd = (s2 * ainv[(j, j)]).sqrt().min(20.0 * sigma / lambda);
        let lo = bhat[j].min(0.0) - 9.0 * sd;
        let hi = bhat[j].max(0.0) + 9.0 * sd;
        let h = (hi - lo) / 1200.0;
        let (a, b) = ((lo / h).floor() as i64, (hi / h).ceil() as i64);
        ((a..=b).map(|t| t as f64 * h).collect::<Vec<_>>(), h)
    };
    let (g0, h0) = nodes(0);
    let (g1, h1) = nodes(1);
    let n = s.n as f64;
    let c = 2.0 * (lambda / (2.0 * sigma)).ln() - 0.5 * n * (2.0 * std::f64::consts::PI * s2).ln();
    let f = |b0: f64, b1: f64| {
        let quad =
            s.xtx[(0, 0)] * b0 * b0 + 2.0 * s.xtx[(0, 1)] * b0 * b1 + s.xtx[(1, 1)] * b1 * b1;
        let rss = s.yty - 2.0 * (b0 * s.xty[0] + b1 * s.xty[1]) + quad;
        -rss / (2.0 * s2) - lambda * (b0.abs() + b1.abs()) / sigma
    };
    let mut max = f64::NEG_INFINITY;
    for &a in &g0 {
        for &b in &g1 {
            max = max.max(f(a, b));
        }
    }
    let mut sum = 0.0;
    for (ia, &a) in g0.iter().enumerate() {
        let wa = if ia == 0 || ia == g0.len() - 1 {
            0.5
        } else {
            1.0
        };
        for (ib, &b) in g1.iter().enumerate() {
            let wb = if ib == 0 || ib == g1.len() - 1 {
                0.5
            } else {
                1.0
            };
            sum += wa * wb * (f(a, b) - max).exp();
        }
    }
    c + max + (sum * h0 * h1).ln()
}

pub fn exact_posterior(d: &Dataset) -> (Vec<Vec<usize>>, Vec<f64>) {
    let parts = set_partitions(d.len());
    let ln_w: Vec<f64> = parts
        .iter()
        .map(|c| {
            let mut lw = ln_crp(c, ALPHA);
            for b in blocks(c) {
                let mut s = SuffStats::zeros(2);
                for i in b {
                    s.add(&d.stats()[i]);
                }
                lw += ln_marginal_quadrature(&s, SIGMA2, LAMBDA);
            }
            lw
        })
        .collect();
    (parts, normalise(&ln_w))
}

/// The settings of the tiny case (`lambda`, `alpha` fixed, one cluster at
/// the start) with the given new-cluster scheme.
pub fn config(scheme: NewClusterScheme) -> SparseDpmmConfig {
    SparseDpmmConfig {
        lambda: LambdaPrior::Fixed(LAMBDA),
        alpha: AlphaPrior::Fixed(ALPHA),
        scheme,
        init: Init::OneCluster,
        ..SparseDpmmConfig::default()
    }
}

/// The sampler of the tiny case (`sigma2`, `lambda`, `alpha` fixed, one
/// cluster at the start) with the given new-cluster scheme.
pub fn model(scheme: NewClusterScheme) -> SparseDpmm {
    SparseDpmm::new(data(), config(scheme))
        .unwrap()
        .with_fixed_sigma2(SIGMA2)
        .unwrap()
}

/// `sweeps` partition draws (indices into `parts`) after 200 sweeps of
/// burn-in, asserting a finite log joint at every draw.
pub fn draws(model: &SparseDpmm, parts: &[Vec<usize>], sweeps: usize, seed: u64) -> Vec<usize> {
    draws_of(model, |s| &s.labels, parts, sweeps, seed)
}

/// [`draws`] for any sampler of the tiny case, `labels` reading the
/// partition from its state.
pub fn draws_of<M: Model>(
    model: &M,
    labels: impl Fn(&M::State) -> &[usize],
    parts: &[Vec<usize>],
    sweeps: usize,
    seed: u64,
) -> Vec<usize> {
    let mut rng = rand::rngs::StdRng::seed_from_u64(seed);
    let mut state = model.init(&mut rng).unwrap();
    for _ in 0..200 {
        model.sweep(&mut state, &mut rng).unwrap();
    }
    (0..sweeps)
        .map(|_| {
            model.sweep(&mut state, &mut rng).unwrap();
            assert!(model.log_joint(&state).is_finite());
            let c = canonical(labels(&state));
            parts.iter().position(|q| *q == c).unwrap()
        })
        .collect()
}

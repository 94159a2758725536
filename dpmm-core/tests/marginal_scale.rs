//! How far below the exact marginal the paper's Laplace marginal sits at the
//! scales of the paper (issue 2: "about 7 nats" on robot features, "about 400
//! nats" on 71 correlated features with 44 rows). The "truth" is the exact
//! Gaussian scale-mixture identity `q0 = E_{tau2 ~ prior}[N(Y | 0, s2 (I + X D X'))]`
//! by Monte Carlo over many `tau2` draws (`MonteCarloMarginal::estimate_scale_mixture`),
//! reported with its standard error.
//!
//! Slow (seconds): run with
//! `cargo test --release -p dpmm-core --test marginal_scale -- --ignored --nocapture`.

mod marginal_common;
use marginal_common::*;

use dpmm_core::data::LinearSystem;
use dpmm_core::marginal::{BaseParams, LaplaceMarginal, Marginal, MonteCarloMarginal};
use nalgebra::{DMatrix, DVector};

/// A potential-field feature of a 2-D state: a Gaussian bump of width `w` at
/// `c`, or the distance to `c`. Returns the gradient.
#[derive(Clone, Copy)]
enum Feature {
    Bump([f64; 2], f64),
    Distance([f64; 2]),
}

impl Feature {
    fn grad(self, x: [f64; 2]) -> [f64; 2] {
        match self {
            Feature::Bump(c, w) => {
                let (dx, dy) = (x[0] - c[0], x[1] - c[1]);
                let phi = (-(dx * dx + dy * dy) / (2.0 * w * w)).exp();
                [-dx / (w * w) * phi, -dy / (w * w) * phi]
            }
            Feature::Distance(c) => {
                let (dx, dy) = (x[0] - c[0], x[1] - c[1]);
                let r = (dx * dx + dy * dy).sqrt().max(1e-9);
                [dx / r, dy / r]
            }
        }
    }
}

/// Simulate `steps` steps of `dx = -J' beta dt + sigma dW` and return the
/// linear system of MATH.md section 1 (`2 * steps` rows).
fn walk(
    features: &[Feature],
    beta: &DVector<f64>,
    steps: usize,
    dt: f64,
    sigma: f64,
    seed: u64,
) -> LinearSystem {
    let p = features.len();
    let mut r = rng(seed);
    let mut x = [1.8, -1.5];
    let n = 2 * steps;
    let mut xm = DMatrix::zeros(n, p);
    let mut y = DVector::zeros(n);
    for t in 0..steps {
        let mut drift = [0.0, 0.0];
        for (k, f) in features.iter().enumerate() {
            let g = f.grad(x);
            for d in 0..2 {
                xm[(2 * t + d, k)] = -dt.sqrt() * g[d];
                drift[d] -= g[d] * beta[k];
            }
        }
        for d in 0..2 {
            let step = drift[d] * dt + sigma * dt.sqrt() * normal(&mut r);
            y[2 * t + d] = step / dt.sqrt();
            x[d] += step;
        }
    }
    LinearSystem::new("walk", y, xm).unwrap()
}

fn report(name: &str, sys: &LinearSystem, sigma2: f64, lambda2s: &[f64], draws: usize) {
    let stats = sys.suff_stats();
    let cache = LaplaceMarginal.prepare(&stats).unwrap();
    for &lambda2 in lambda2s {
        let params = BaseParams { sigma2, lambda2 };
        let lap = LaplaceMarginal
            .ln_marginal(&stats, &cache, &params)
            .unwrap();
        let truth = MonteCarloMarginal { draws, seed: 1 }
            .estimate_scale_mixture(&stats, &params)
            .unwrap();
        let gap = truth.ln_value - lap;
        eprintln!(
            "{name}: n {}, p {}, rank {}, sigma2 {sigma2}, lambda2 {lambda2}: truth {:.3} +- {:.3}, laplace {:.3}, laplace below truth by {:.2} nats",
            stats.n,
            stats.p(),
            cache.rank(),
            truth.ln_value,
            truth.std_error,
            lap,
            gap
        );
        assert!(
            gap > 5.0 * truth.std_error,
            "{name}: laplace not below the truth"
        );
    }
}

#[test]
#[ignore = "slow: run with cargo test --release -p dpmm-core --test marginal_scale -- --ignored --nocapture"]
fn laplace_gap_on_robot_features_p12() {
    // 3 x 3 grid of Gaussian attractors and distances to 3 landmarks (p = 12).
    let mut feats = Vec::new();
    for i in 0..3 {
        for j in 0..3 {
            feats.push(Feature::Bump(
                [-2.0 + 2.0 * i as f64, -2.0 + 2.0 * j as f64],
                1.0,
            ));
        }
    }
    for c in [[-2.0, 2.0], [2.0, 2.0], [0.0, -2.5]] {
        feats.push(Feature::Distance(c));
    }
    let mut beta = DVector::zeros(12);
    beta[9] = 1.0; // goal: landmark 0
    beta[4] = 1.5; // repelled by the centre bump
    let sys = walk(&feats, &beta, 200, 0.05, 0.3, 5);
    report("robot p=12", &sys, 0.09, &[0.1, 1.0, 10.0], 200_000);
}

#[test]
#[ignore = "slow: run with cargo test --release -p dpmm-core --test marginal_scale -- --ignored --nocapture"]
fn laplace_gap_on_71_correlated_features_44_rows() {
    // Pedestrian-like: 8 x 8 grid of Gaussian bumps and 7 distances, 22 steps.
    let mut feats = Vec::new();
    for i in 0..8 {
        for j in 0..8 {
            feats.push(Feature::Bump(
                [-3.0 + 6.0 * i as f64 / 7.0, -3.0 + 6.0 * j as f64 / 7.0],
                1.2,
            ));
        }
    }
    for k in 0..7 {
        let a = k as f64 * 0.9;
        feats.push(Feature::Distance([3.0 * a.cos(), 3.0 * a.sin()]));
    }
    let mut beta = DVector::zeros(71);
    beta[64] = 1.0;
    beta[20] = 2.0;
    beta[43] = -1.0;
    let sys = walk(&feats, &beta, 22, 0.1, 0.3, 6);
    report("field p=71", &sys, 0.09, &[0.1, 1.0, 10.0], 100_000);
    // A generic equicorrelated Gaussian design of the same shape (correlation
    // 0.5 between columns), with a sparse, moderate beta.
    let mut r = rng(7);
    let x = DMatrix::from_fn(44, 71, |_, _| normal(&mut r));
    let common = DVector::from_fn(44, |_, _| normal(&mut r));
    let x = DMatrix::from_fn(44, 71, |i, j| x[(i, j)] + common[i]);
    let mut beta = DVector::zeros(71);
    beta[3] = 1.0;
    beta[30] = -0.5;
    beta[60] = 0.8;
    let y = &x * &beta + DVector::from_fn(44, |_, _| 0.3 * normal(&mut r));
    let sys = LinearSystem::new("equicorrelated", y, x).unwrap();
    report(
        "equicorrelated p=71",
        &sys,
        0.09,
        &[0.1, 1.0, 10.0],
        100_000,
    );
}

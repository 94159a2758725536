//! Sparse EM for a finite mixture of linear models (the paper's "EM" baseline).
//!
//! Model: `Y_i ~ sum_k pi_k N(X_i beta_k, sigma2 I)`, with the conditional
//! Laplace prior of paper Eq. 3 on each `beta_k` turned into a penalty, so EM
//! maximises the penalised log-likelihood
//!
//! ```text
//! L = sum_i log sum_k pi_k N(Y_i | X_i beta_k, sigma2 I) - sum_k (lambda / sigma) ||beta_k||_1.
//! ```
//!
//! E-step: `r_ik ∝ pi_k N(Y_i | X_i beta_k, sigma2 I)` (log-sum-exp).
//! M-step: `pi_k = sum_i r_ik / m`; `beta_k` minimises
//! `1/2 sum_i r_ik ||Y_i - X_i beta||^2 + lambda sigma ||beta||_1`, a Lasso on
//! the weighted statistics `(sum_i r_ik X_i'X_i, sum_i r_ik X_i'Y_i)` (coordinate
//! descent, warm-started); `sigma2 = sum_ik r_ik RSS_ik / N`. Each restart
//! starts from `K` distinct random trajectories' own Lasso fits; the restart
//! with the largest `L` is kept.

use super::check_k;
use super::lasso::{LassoConfig, lasso};
use crate::chain::seed::derive_seed;
use crate::data::SuffStats;
use crate::error::{DpmmError, Result, non_negative};
use nalgebra::{DMatrix, DVector};
use rand::SeedableRng;
use rand::rngs::StdRng;
use rand::seq::SliceRandom;

/// Settings of the sparse EM.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct EmConfig {
    /// Number of clusters (the true `K`).
    pub k: usize,
    /// Laplace rate `lambda` of the penalty `(lambda / sigma) ||beta||_1`.
    pub lambda: f64,
    /// Number of restarts.
    pub restarts: usize,
    /// Maximum EM iterations per restart.
    pub max_iter: usize,
    /// Stop when `L` changes by less than `tol * (1 + |L|)`.
    pub tol: f64,
    /// Seed.
    pub seed: u64,
}

impl EmConfig {
    /// Defaults for `k` clusters: `lambda = 1`, 10 restarts, 200 iterations, `tol = 1e-9`.
    #[must_use]
    pub fn new(k: usize, seed: u64) -> Self {
        Self {
            k,
            lambda: 1.0,
            restarts: 10,
            max_iter: 200,
            tol: 1e-9,
            seed,
        }
    }
}

/// Result of the sparse EM (the best restart).
#[derive(Debug, Clone, PartialEq)]
pub struct EmFit {
    /// Responsibilities `r_ik` (`m x K`, rows sum to one).
    pub responsibilities: DMatrix<f64>,
    /// Most responsible cluster of each trajectory.
    pub labels: Vec<usize>,
    /// Coefficients of each cluster.
    pub betas: Vec<DVector<f64>>,
    /// Mixing weights.
    pub weights: Vec<f64>,
    /// Noise variance.
    pub sigma2: f64,
    /// Penalised log-likelihood `L`.
    pub objective: f64,
}

impl EmFit {
    /// The paper's EM correspondence matrix (footnote 1):
    /// `P_ij = sum_k r_ik r_jk`, the probability that `i` and `j` share a cluster.
    #[must_use]
    pub fn coclustering(&self) -> DMatrix<f64> {
        &self.responsibilities * self.responsibilities.transpose()
    }
}

/// Run the sparse EM on per-trajectory statistics.
pub fn sparse_em(stats: &[SuffStats], config: &EmConfig) -> Result<EmFit> {
    let m = stats.len();
    check_k(config.k, m)?;
    non_negative("lambda", config.lambda)?;
    let mut best: Option<EmFit> = None;
    for r in 0..config.restarts.max(1) {
        let mut rng = StdRng::seed_from_u64(derive_seed(config.seed, &[r as u64]));
        let fit = one_run(stats, config, &mut rng)?;
        if best.as_ref().is_none_or(|b| fit.objective > b.objective) {
            best = Some(fit);
        }
    }
    best.ok_or_else(|| DpmmError::Config("sparse EM: no restart".into()))
}

fn one_run(stats: &[SuffStats], config: &EmConfig, rng: &mut StdRng) -> Result<EmFit> {
    let (m, k, p) = (stats.len(), config.k, stats[0].p());
    let n_total: usize = stats.iter().map(|s| s.n).sum();
    let mut order: Vec<usize> = (0..m).collect();
    order.shuffle(rng);
    let init = LassoConfig {
        l1: 1e-3,
        ..LassoConfig::default()
    };
    let mut betas = order[..k]
        .iter()
        .map(|&i| lasso(&stats[i].xtx, &stats[i].xty, &init, None))
        .collect::<Result<Vec<_>>>()?;
    let mut sigma2 = stats
        .iter()
        .map(|s| betas.iter().map(|b| s.rss(b)).fold(f64::INFINITY, f64::min))
        .sum::<f64>()
        / n_total as f64;
    sigma2 = sigma2.max(1e-12);
    let mut weights = vec![1.0 / k as f64; k];
    let mut resp = DMatrix::zeros(m, k);
    let mut rss = DMatrix::zeros(m, k);
    let mut last = f64::NEG_INFINITY;
    let mut objective = last;
    for _ in 0..config.max_iter {
        // E-step.
        let mut loglik = 0.0;
        for i in 0..m {
            let n = stats[i].n as f64;
            let mut lw = vec![0.0; k];
            for c in 0..k {
                rss[(i, c)] = stats[i].rss(&betas[c]);
                lw[c] = weights[c].max(1e-300).ln()
                    - 0.5 * n * (2.0 * std::f64::consts::PI * sigma2).ln()
                    - rss[(i, c)] / (2.0 * sigma2);
            }
            let mx = lw.iter().copied().fold(f64::NEG_INFINITY, f64::max);
            let s: f64 = lw.iter().map(|v| (v - mx).exp()).sum();
            loglik += mx + s.ln();
            for c in 0..k {
                resp[(i, c)] = (lw[c] - mx).exp() / s;
            }
        }
        let penalty: f64 =
            betas.iter().map(|b| b.lp_norm(1)).sum::<f64>() * config.lambda / sigma2.sqrt();
        objective = loglik - penalty;
        if !objective.is_finite() {
            return Err(DpmmError::Numerical {
                context: "sparse EM log-likelihood".into(),
            });
        }
        if (objective - last).abs() <= config.tol * (1.0 + objective.abs()) {
            break;
        }
        last = objective;
        // M-step.
        let sigma = sigma2.sqrt();
        for c in 0..k {
            let mut a = DMatrix::zeros(p, p);
            let mut b = DVector::zeros(p);
            let mut w = 0.0;
            for i in 0..m {
                let r = resp[(i, c)];
                if r > 1e-12 {
                    a += &stats[i].xtx * r;
                    b += &stats[i].xty * r;
                    w += r;
                }
            }
            weights[c] = w / m as f64;
            if w > 1e-12 {
                let cfg = LassoConfig {
                    l1: config.lambda * sigma,
                    ..LassoConfig::default()
                };
                betas[c] = lasso(&a, &b, &cfg, Some(&betas[c]))?;
            }
        }
        let mut ss = 0.0;
        for i in 0..m {
            for c in 0..k {
                ss += resp[(i, c)] * stats[i].rss(&betas[c]);
            }
        }
        sigma2 = (ss / n_total as f64).max(1e-12);
    }
    let labels = (0..m)
        .map(|i| {
            (0..k)
                .max_by(|&a, &b| resp[(i, a)].total_cmp(&resp[(i, b)]))
                .unwrap_or(0)
        })
        .collect();
    Ok(EmFit {
        responsibilities: resp,
        labels,
        betas,
        weights,
        sigma2,
        objective,
    })
}

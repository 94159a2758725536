//! The partition-enumeration check of [`SparseDpmm`] with a noise variance
//! per cluster ([`SparseDpmm::with_cluster_noise`]) on the tiny case of
//! `sparse_partition_common` (m = 4 trajectories, p = 2 correlated
//! features, `lambda` and `alpha` fixed), with `sigma2_k ~ InvGamma(3, 1)`
//! per cluster.
//!
//! The exact posterior over the 15 partitions needs each block's marginal
//! with `beta`, `tau2` and `sigma2_k` integrated out. Given the scales `D`,
//! `Y | sigma2, D ~ N(0, sigma2 (I + X D X'))` and the inverse-gamma
//! integral is closed form:
//!
//! ```text
//! m(Y | D) = Gamma(a + N/2) / Gamma(a) b^a (2 pi)^(-N/2) det(I + X D X')^(-1/2)
//!            (b + Y'(I + X D X')^-1 Y / 2)^-(a + N/2)
//! ```
//!
//! (the determinant and quadratic form from `GaussianWorkspace::factor`);
//! the two scales are then integrated against their exponential prior by
//! the trapezoid rule in `ln tau2`, where the integrand is smooth and decays
//! on both sides (so the rule converges geometrically: halving the step
//! changes nothing beyond 1e-9 nats, tested).

mod sparse_partition_common;

use dpmm_core::data::{Dataset, SuffStats};
use dpmm_core::marginal::GaussianWorkspace;
use dpmm_core::model::Init;
use dpmm_core::sparse::{AlphaPrior, LambdaPrior, NewClusterScheme, SparseDpmm, SparseDpmmConfig};
use dpmm_core::testing::partition::{blocks, ln_crp, normalise, partition_check, set_partitions};
use nalgebra::DVector;
use sparse_partition_common::{ALPHA, LAMBDA, data, draws};
use statrs::function::gamma::ln_gamma;

/// Shape and scale of each cluster's `sigma2_k ~ InvGamma`.
const A: f64 = 3.0;
const B: f64 = 1.0;

/// `ln m(Y | D)` of the module formula.
fn ln_marginal_given_scales(s: &SuffStats, d: &DVector<f64>, ws: &mut GaussianWorkspace) -> f64 {
    let f = ws.factor(s, d).unwrap();
    let half_n = 0.5 * s.n as f64;
    ln_gamma(A + half_n) - ln_gamma(A) + A * B.ln()
        - half_n * (2.0 * std::f64::consts::PI).ln()
        - 0.5 * f.ln_det
        - (A + half_n) * (B + 0.5 * f.resid).ln()
}

/// `ln integral m(Y | D) prod_j Exp(tau2_j; lambda2 / 2) dtau2` by the
/// trapezoid rule in `u_j = ln tau2_j` on `[-30, 5]` with step `h`.
fn ln_block_marginal(s: &SuffStats, h: f64) -> f64 {
    let rate = LAMBDA * LAMBDA / 2.0;
    let nodes: Vec<f64> = (0..)
        .map(|t| -30.0 + t as f64 * h)
        .take_while(|&u| u <= 5.0 + 1e-12)
        .collect();
    // ln of the prior density in u: ln(rate) + u - rate e^u
    let ln_prior: Vec<f64> = nodes
        .iter()
        .map(|&u| rate.ln() + u - rate * u.exp())
        .collect();
    let mut ws = GaussianWorkspace::new(2);
    let mut terms = Vec::with_capacity(nodes.len() * nodes.len());
    for (a, &u0) in nodes.iter().enumerate() {
        for (b, &u1) in nodes.iter().enumerate() {
            let d = DVector::from_vec(vec![u0.exp(), u1.exp()]);
            terms.push(ln_marginal_given_scales(s, &d, &mut ws) + ln_prior[a] + ln_prior[b]);
        }
    }
    let max = terms.iter().copied().fold(f64::NEG_INFINITY, f64::max);
    max + (terms.iter().map(|t| (t - max).exp()).sum::<f64>() * h * h).ln()
}

fn block_stats(d: &Dataset, members: &[usize]) -> SuffStats {
    let mut s = SuffStats::zeros(2);
    for &i in members {
        s.add(&d.stats()[i]);
    }
    s
}

fn exact_posterior(d: &Dataset) -> (Vec<Vec<usize>>, Vec<f64>) {
    let parts = set_partitions(d.len());
    let ln_w: Vec<f64> = parts
        .iter()
        .map(|c| {
            ln_crp(c, ALPHA)
                + blocks(c)
                    .iter()
                    .map(|b| ln_block_marginal(&block_stats(d, b), 0.1))
                    .sum::<f64>()
        })
        .collect();
    (parts, normalise(&ln_w))
}

fn model(m_aux: usize) -> SparseDpmm {
    let config = SparseDpmmConfig {
        lambda: LambdaPrior::Fixed(LAMBDA),
        alpha: AlphaPrior::Fixed(ALPHA),
        scheme: NewClusterScheme::ExactAuxiliary { m_aux },
        init: Init::OneCluster,
        ..SparseDpmmConfig::default()
    };
    SparseDpmm::new(data(), config)
        .unwrap()
        .with_cluster_noise(A, B)
        .unwrap()
}

/// The oracle's rule has converged: halving the step moves no block's
/// marginal by more than 1e-9 nats.
#[test]
fn the_block_marginals_have_converged() {
    let d = data();
    for members in [vec![0], vec![0, 1], vec![1, 2, 3], vec![0, 1, 2, 3]] {
        let s = block_stats(&d, &members);
        let (coarse, fine) = (ln_block_marginal(&s, 0.1), ln_block_marginal(&s, 0.05));
        assert!(
            (coarse - fine).abs() < 1e-9,
            "{members:?}: {coarse} vs {fine}"
        );
    }
}

#[test]
fn per_cluster_noise_matches_the_partition_posterior() {
    let d = data();
    let (parts, exact) = exact_posterior(&d);
    for (m_aux, seed) in [(3, 11), (1, 12)] {
        let draws = draws(&model(m_aux), &parts, 20_000, seed);
        let chk = partition_check(&draws, &exact, 50, 1e-3).unwrap();
        eprintln!("per-cluster noise, m_aux {m_aux}: {chk}\nposterior {exact:?}");
        assert!(chk.passed(), "m_aux {m_aux}: {chk}");
    }
}

/// Power: the posterior of the model with one global `sigma2` fixed at the
/// prior mean of the per-cluster ones (0.5) is a different law, and the
/// per-cluster chain's draws are rejected against it.
#[test]
fn the_check_tells_the_per_cluster_model_from_a_global_noise() {
    let d = data();
    let (parts, _) = exact_posterior(&d);
    let (_, global) = sparse_partition_common::exact_posterior(&d);
    let draws = draws(&model(3), &parts, 20_000, 11);
    let chk = partition_check(&draws, &global, 50, 1e-3).unwrap();
    eprintln!("per-cluster draws against the global-noise posterior: {chk}");
    assert!(!chk.passed(), "{chk}");
}

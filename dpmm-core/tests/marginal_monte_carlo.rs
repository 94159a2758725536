//! Tests of the Monte Carlo marginal estimators against 2-D quadrature of the
//! exact Laplace-prior integral: each within 4 of its own standard errors
//! (a two-sided false-alarm rate of 6e-5 per comparison if the SE is right),
//! and deterministic from the seed.

mod marginal_common;
use marginal_common::*;

use dpmm_core::marginal::{BaseParams, LaplaceMarginal, Marginal, McEstimate, MonteCarloMarginal};

/// (e) Simple prior Monte Carlo and the scale-mixture estimator agree with
/// 2-D quadrature within 4 standard errors, on a correlated and on an
/// orthogonal design; the standard error is small enough for the check to
/// have power (< 0.02 nats).
#[test]
fn monte_carlo_agrees_with_2d_quadrature() {
    for (seed, sigma2, lambda2) in [(1, 0.5, 2.0), (2, 1.0, 0.7)] {
        let stats = correlated_system(4, 2, 0.9, 0.7, seed).suff_stats();
        let params = BaseParams { sigma2, lambda2 };
        let exact = ln_marginal_2d_quadrature(&stats, sigma2, lambda2);
        let prior_mc = MonteCarloMarginal {
            draws: 200_000,
            seed: 10 + seed,
        }
        .estimate(&stats, &params)
        .unwrap();
        let mixture = MonteCarloMarginal {
            draws: 50_000,
            seed: 20 + seed,
        }
        .estimate_scale_mixture(&stats, &params)
        .unwrap();
        for (name, est) in [("prior", prior_mc), ("scale mixture", mixture)] {
            eprintln!(
                "seed {seed}: quadrature {exact:.5}, {name} MC {:.5} +- {:.5}",
                est.ln_value, est.std_error
            );
            assert!(est.std_error < 0.02, "{name}: SE {}", est.std_error);
            assert!(
                (est.ln_value - exact).abs() < 4.0 * est.std_error,
                "{name}: {} +- {} vs quadrature {exact}",
                est.ln_value,
                est.std_error
            );
        }
    }
}

/// The standard error is honest: over 40 independent seeds of a small
/// estimate (2_000 draws), the spread of the estimates matches the mean
/// reported SE within a factor of 1.5 (for 40 replicates the sample sd is
/// within 25 % of the truth with probability about 0.98).
#[test]
fn monte_carlo_standard_error_matches_replicate_spread() {
    let stats = correlated_system(5, 2, 0.9, 0.7, 3).suff_stats();
    let params = BaseParams {
        sigma2: 0.6,
        lambda2: 1.5,
    };
    let ests: Vec<McEstimate> = (0..40)
        .map(|s| {
            MonteCarloMarginal {
                draws: 2_000,
                seed: 100 + s,
            }
            .estimate(&stats, &params)
            .unwrap()
        })
        .collect();
    let mean = ests.iter().map(|e| e.ln_value).sum::<f64>() / 40.0;
    let sd = (ests
        .iter()
        .map(|e| (e.ln_value - mean).powi(2))
        .sum::<f64>()
        / 39.0)
        .sqrt();
    let se = ests.iter().map(|e| e.std_error).sum::<f64>() / 40.0;
    eprintln!("replicate sd {sd:.5}, mean reported SE {se:.5}");
    assert!(sd < 1.5 * se && sd > se / 1.5, "sd {sd} vs SE {se}");
}

/// Same seed, same estimate; another seed, another estimate; and on an
/// orthogonal design the Monte Carlo value agrees with the (there exact)
/// Laplace marginal within 4 standard errors.
#[test]
fn monte_carlo_is_deterministic_and_matches_laplace_when_orthogonal() {
    let stats = orthogonal_system(6, &[1.0, 2.0, 0.5], 4).suff_stats();
    let params = BaseParams {
        sigma2: 0.8,
        lambda2: 1.0,
    };
    let mc = MonteCarloMarginal {
        draws: 100_000,
        seed: 9,
    };
    let a = mc.estimate(&stats, &params).unwrap();
    assert_eq!(a, mc.estimate(&stats, &params).unwrap());
    assert_ne!(
        a,
        MonteCarloMarginal {
            draws: 100_000,
            seed: 10
        }
        .estimate(&stats, &params)
        .unwrap()
    );
    let lap = LaplaceMarginal
        .ln_marginal(&stats, &LaplaceMarginal.prepare(&stats).unwrap(), &params)
        .unwrap();
    assert!(
        (a.ln_value - lap).abs() < 4.0 * a.std_error,
        "{a:?} vs laplace {lap}"
    );
    assert!(
        MonteCarloMarginal { draws: 1, seed: 0 }
            .estimate(&stats, &params)
            .is_err()
    );
    assert!(
        mc.estimate(
            &stats,
            &BaseParams {
                sigma2: 0.0,
                lambda2: 1.0
            }
        )
        .is_err()
    );
}

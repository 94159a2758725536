//! Geweke's joint-distribution test on every variant of the paper's model
//! (issue 3), each declared with `dpmm::model!` and tested through the generic
//! adapter `dpmm::testing::geweke::Generated`: lambda fixed, alpha fixed, no
//! sparsity (ridge; Algorithm 2 with the conjugate marginal and Algorithm 8),
//! a noise variance per cluster, and a prior that differs per lag block. All
//! use proper priors (InvGamma noise) so the joint law exists.
//!
//! Every test: 4 trajectories x 3 rows (p = 2, or p = 3 for the lag blocks),
//! 40 000 marginal-conditional draws and 2 successive-conditional chains of
//! 40 000 (batch means, 40 batches), family-wise false-alarm rate alpha =
//! 0.01 by Bonferroni over the T test functions (threshold 3.29 for T = 10,
//! 3.23 for T = 8). About 3 s each in release (each successive step rebuilds
//! the sampler for the new responses). Fixed seeds: deterministic.
//! `cargo test --release --test macro_geweke_variants -- --nocapture` prints
//! each report.

mod macro_common;

use macro_common::{designs, run};

const N: usize = 40_000;

dpmm::model! {
    /// lambda fixed (a hyper), alpha ~ Gamma.
    pub model FixedLambda {
        hyper lambda2: f64 = 2.0, a0: f64 = 3.0, b0: f64 = 2.0;
        data y, x;
        sigma2 ~ InvGamma(a0, b0);
        alpha ~ Gamma(2.0, 2.0);
        c[i] ~ DirichletProcess(alpha) {
            tau2[j] ~ Exponential(lambda2 / 2);
            beta[j] ~ Normal(0, sigma2 * tau2[j]);
        }
        y[i] ~ Normal(x[i] * beta[c[i]], sigma2);
        new_cluster = ExactAuxiliary(2);
    }
}

dpmm::model! {
    /// alpha fixed, lambda2 ~ Gamma.
    pub model FixedAlpha {
        hyper alpha: f64 = 0.8, a0: f64 = 3.0, b0: f64 = 2.0;
        data y, x;
        sigma2 ~ InvGamma(a0, b0);
        lambda2 ~ Gamma(2.0, 1.0);
        c[i] ~ DirichletProcess(alpha) {
            tau2[j] ~ Exponential(lambda2 / 2);
            beta[j] ~ Normal(0, sigma2 * tau2[j]);
        }
        y[i] ~ Normal(x[i] * beta[c[i]], sigma2);
        new_cluster = ExactAuxiliary(3);
    }
}

dpmm::model! {
    /// No sparsity: ridge prior, conjugate Gaussian marginal (Algorithm 2).
    pub model Ridge {
        hyper v: f64 = 2.0, a0: f64 = 3.0, b0: f64 = 2.0;
        data y, x;
        sigma2 ~ InvGamma(a0, b0);
        alpha ~ Gamma(2.0, 2.0);
        c[i] ~ DirichletProcess(alpha) {
            beta[j] ~ Normal(0, sigma2 * v);
        }
        y[i] ~ Normal(x[i] * beta[c[i]], sigma2);
    }
}

dpmm::model! {
    /// Ridge prior, not scaled by the noise, Algorithm 8.
    pub model RidgeUnscaledA8 {
        hyper v: f64 = 2.0, a0: f64 = 3.0, b0: f64 = 2.0;
        data y, x;
        sigma2 ~ InvGamma(a0, b0);
        c[i] ~ DirichletProcess(1.0) {
            beta[j] ~ Normal(0, v);
        }
        y[i] ~ Normal(x[i] * beta[c[i]], sigma2);
        new_cluster = ExactAuxiliary(2);
    }
}

dpmm::model! {
    /// A noise variance per cluster.
    pub model PerClusterNoise {
        hyper a0: f64 = 3.0, b0: f64 = 2.0;
        data y, x;
        lambda2 ~ Gamma(2.0, 1.0);
        alpha ~ Gamma(2.0, 2.0);
        c[i] ~ DirichletProcess(alpha) {
            sigma2 ~ InvGamma(a0, b0);
            tau2[j] ~ Exponential(lambda2 / 2);
            beta[j] ~ Normal(0, sigma2 * tau2[j]);
        }
        y[i] ~ Normal(x[i] * beta[c[i]], sigma2[c[i]]);
        new_cluster = ExactAuxiliary(2);
    }
}

dpmm::model! {
    /// A prior per lag block: the rate of scale j is `lambda2 * w[j] / 2`
    /// (the autoregressive example's variant).
    pub model LagBlocks {
        hyper a0: f64 = 3.0, b0: f64 = 2.0, w[j]: f64 = 1.0;
        data y, x;
        sigma2 ~ InvGamma(a0, b0);
        lambda2 ~ Gamma(2.0, 1.0);
        alpha ~ Gamma(2.0, 2.0);
        c[i] ~ DirichletProcess(alpha) {
            tau2[j] ~ Exponential(lambda2 * w[j] / 2);
            beta[j] ~ Normal(0, sigma2 * tau2[j]);
        }
        y[i] ~ Normal(x[i] * beta[c[i]], sigma2);
        new_cluster = ExactAuxiliary(2);
    }
}

#[test]
fn geweke_fixed_lambda() {
    let m = FixedLambda::new(&designs(5, 4, 3, 2, 0.0), FixedLambdaSettings::default()).unwrap();
    let r = run(m, N, 10);
    assert!(r.passed(), "{r}");
}

#[test]
fn geweke_fixed_alpha() {
    let m = FixedAlpha::new(&designs(6, 4, 3, 2, 0.0), FixedAlphaSettings::default()).unwrap();
    let r = run(m, N, 11);
    assert!(r.passed(), "{r}");
}

#[test]
fn geweke_ridge_conjugate_marginal() {
    let m = Ridge::new(&designs(7, 4, 3, 2, 0.0), RidgeSettings::default()).unwrap();
    let r = run(m, N, 12);
    assert!(r.passed(), "{r}");
}

#[test]
fn geweke_ridge_unscaled_algorithm8() {
    let m = RidgeUnscaledA8::new(
        &designs(8, 4, 3, 2, 0.0),
        RidgeUnscaledA8Settings::default(),
    )
    .unwrap();
    let r = run(m, N, 13);
    assert!(r.passed(), "{r}");
}

#[test]
fn geweke_per_cluster_noise() {
    let m = PerClusterNoise::new(
        &designs(9, 4, 3, 2, 0.0),
        PerClusterNoiseSettings::default(),
    )
    .unwrap();
    let r = run(m, N, 14);
    assert!(r.passed(), "{r}");
}

/// p = 3 with weights `w = (1, 1, 4)`: the third feature is a second lag
/// block shrunk 4x harder.
#[test]
fn geweke_per_lag_block_prior() {
    let settings = LagBlocksSettings {
        w: vec![1.0, 1.0, 4.0],
        ..LagBlocksSettings::default()
    };
    let m = LagBlocks::new(&designs(10, 4, 3, 3, 0.0), settings).unwrap();
    let r = run(m, N, 15);
    assert!(r.passed(), "{r}");
}

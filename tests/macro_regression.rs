//! The non-mixture model: a plain Bayesian Lasso regression declared with
//! `dpmm::model!` (Park & Casella 2008; MATH.md section 4 with K = 1).

use dpmm::model::Model;
use dpmm::{Dataset, LinearSystem};
use nalgebra::{DMatrix, DVector};
use rand::SeedableRng;
use rand::rngs::StdRng;

dpmm::model! {
    /// Bayesian Lasso regression.
    pub model BayesLasso {
        hyper a: f64 = 1.0, b: f64 = 0.1;
        data y, x;
        sigma2 ~ Jeffreys;
        lambda2 ~ Gamma(a, b);
        tau2[j] ~ Exponential(lambda2 / 2);
        beta[j] ~ Normal(0, sigma2 * tau2[j]);
        y ~ Normal(x * beta, sigma2);
    }
}

fn data(seed: u64) -> (Dataset, DVector<f64>) {
    use rand::RngExt;
    let mut rng = StdRng::seed_from_u64(seed);
    let (n, p) = (200, 4);
    let truth = DVector::from_vec(vec![2.0, 0.0, -1.0, 0.0]);
    let x = DMatrix::from_fn(n, p, |_, _| rng.random::<f64>() * 2.0 - 1.0);
    let noise = DVector::from_fn(n, |_, _| 0.3 * (rng.random::<f64>() - 0.5));
    let y = &x * &truth + noise;
    let sys = LinearSystem::new("t0", y, x).unwrap();
    (Dataset::from_systems(vec![sys]).unwrap(), truth)
}

#[test]
fn regression_recovers_coefficients() {
    let (d, truth) = data(1);
    let m = BayesLasso::new(&d, BayesLassoSettings::default()).unwrap();
    let mut rng = StdRng::seed_from_u64(2);
    let mut s = m.init(&mut rng).unwrap();
    let mut mean = DVector::zeros(4);
    for it in 0..600 {
        m.sweep(&mut s, &mut rng).unwrap();
        if it >= 100 {
            mean += &s.beta / 500.0;
        }
    }
    assert!((mean - truth).norm() < 0.05);
    assert_eq!(BayesLasso::PLAN.len(), 4);
}

/// The allocation-free `update_beta` (workspace path) draws from the law that
/// `conditional_beta` returns through the registry rule: 20 000 draws, each
/// coordinate's mean within 5 standard errors (sd from the law's covariance)
/// and its variance within 5 standard errors (`var * sqrt(2 / n)`).
#[test]
fn update_beta_draws_from_conditional_beta() {
    let (d, _) = data(3);
    let m = BayesLasso::new(&d, BayesLassoSettings::default()).unwrap();
    let mut rng = StdRng::seed_from_u64(4);
    let mut s = m.init(&mut rng).unwrap();
    for _ in 0..20 {
        m.sweep(&mut s, &mut rng).unwrap();
    }
    // make the prior matter: a large sigma2 and small scales
    s.sigma2 = 0.5;
    s.tau2 = DVector::from_vec(vec![0.001, 0.01, 0.002, 0.05]);
    let law = m.conditional_beta(&s).unwrap();
    let cov = law.covariance();
    let n = 20_000;
    let (mut m1, mut m2) = (DVector::zeros(4), DVector::zeros(4));
    for _ in 0..n {
        m.update_beta(&mut s, &mut rng).unwrap();
        m1 += &s.beta;
        m2 += s.beta.component_mul(&s.beta);
    }
    m1 /= n as f64;
    m2 /= n as f64;
    for j in 0..4 {
        let v = m2[j] - m1[j] * m1[j];
        let se = (cov[(j, j)] / n as f64).sqrt();
        assert!((m1[j] - law.mean()[j]).abs() < 5.0 * se, "mean {j}");
        assert!(
            (v - cov[(j, j)]).abs() < 5.0 * cov[(j, j)] * (2.0 / n as f64).sqrt(),
            "var {j}: {v} vs {}",
            cov[(j, j)]
        );
    }
}

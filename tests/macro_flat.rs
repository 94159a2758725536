//! lambda fixed to 0 (the paper's Table 2): the Laplace prior
//! `lambda / (2 sigma) exp(-lambda |beta_j| / sigma)` becomes flat, the scales
//! `tau2_j ~ Exponential(lambda2 / 2)` are fixed at `+inf`, and a new cluster's
//! prior predictive is 0, so no trajectory can open one: clusters only merge.

use dpmm::model::Model;
use dpmm::{Dataset, LinearSystem};
use nalgebra::{DMatrix, DVector};
use rand::rngs::StdRng;
use rand::{RngExt, SeedableRng};

dpmm::model! {
    /// The paper's model with lambda fixed (0 by default: flat coefficient prior).
    pub model FlatLambda {
        hyper lambda2: f64 = 0.0;
        data y, x;
        sigma2 ~ Jeffreys;
        c[i] ~ DirichletProcess(1.0) {
            tau2[j] ~ Exponential(lambda2 / 2);
            beta[j] ~ Normal(0, sigma2 * tau2[j]);
        }
        y[i] ~ Normal(x[i] * beta[c[i]], sigma2);
        new_cluster = ExactAuxiliary(3);
    }
}

dpmm::model! {
    /// The regression with lambda fixed: ordinary least squares under 1/sigma2.
    pub model FlatLasso {
        hyper lambda2: f64 = 0.0;
        data y, x;
        sigma2 ~ Jeffreys;
        tau2[j] ~ Exponential(lambda2 / 2);
        beta[j] ~ Normal(0, sigma2 * tau2[j]);
        y ~ Normal(x * beta, sigma2);
    }
}

fn data(seed: u64, m: usize, n: usize) -> Dataset {
    let mut rng = StdRng::seed_from_u64(seed);
    let b = [[2.0, 0.0], [0.0, -2.0]];
    let systems = (0..m)
        .map(|i| {
            let x = DMatrix::from_fn(n, 2, |_, _| rng.random::<f64>() * 2.0 - 1.0);
            let e = DVector::from_fn(n, |_, _| 0.2 * (rng.random::<f64>() - 0.5));
            let y = &x * DVector::from_vec(b[i % 2].to_vec()) + e;
            LinearSystem::new(&format!("t{i}"), y, x).unwrap()
        })
        .collect();
    Dataset::from_systems(systems).unwrap()
}

/// From one cluster per trajectory, K never increases, and the chain still
/// merges the trajectories of each behaviour.
#[test]
fn flat_prior_never_opens_a_cluster() {
    let d = data(1, 8, 20);
    let m = FlatLambda::new(&d, FlatLambdaSettings::default()).unwrap();
    let mut rng = StdRng::seed_from_u64(2);
    let mut s = m.init(&mut rng).unwrap();
    assert_eq!(s.c.k(), 8);
    assert!(
        s.c.clusters()
            .iter()
            .all(|c| c.tau2.iter().all(|t| t.is_infinite()))
    );
    let mut k = s.c.k();
    for _ in 0..200 {
        m.sweep(&mut s, &mut rng).unwrap();
        assert!(s.c.k() <= k, "a cluster was opened");
        k = s.c.k();
    }
    assert!(k < 8, "no merge in 200 sweeps (K = {k})");
    assert!(m.log_joint(&s).is_finite());
    // scales have no conditional; the prior cannot be simulated
    assert!(m.conditional_tau2(&s, 0, 0).is_err());
    let e = m.sample_prior(&mut rng).unwrap_err().to_string();
    assert!(e.contains("sigma2") || e.contains("tau2"), "{e}");
}

/// With a flat prior the coefficient conditional is the least-squares one:
/// mean `(X'X)^-1 X'Y`, covariance `sigma2 (X'X)^-1`, and the sigma2
/// conditional has shape `N / 2` (no `K p` term: the coefficients' prior does
/// not involve sigma2). These fail if the flat coordinates kept any prior
/// precision or were counted in the shape.
#[test]
fn flat_prior_conditionals_are_least_squares() {
    let d = data(3, 1, 30);
    let m = FlatLasso::new(&d, FlatLassoSettings::default()).unwrap();
    let mut rng = StdRng::seed_from_u64(4);
    let mut s = m.init(&mut rng).unwrap();
    m.sweep(&mut s, &mut rng).unwrap();
    let st = &d.stats()[0];
    let ols = st.xtx.clone().cholesky().unwrap().solve(&st.xty);
    let law = m.conditional_beta(&s).unwrap();
    assert!((law.mean() - &ols).norm() < 1e-9, "{} vs {ols}", law.mean());
    let cov = st.xtx.clone().try_inverse().unwrap() * s.sigma2;
    assert!((law.covariance() - cov).norm() < 1e-9);
    let sg = m.conditional_sigma2(&s).unwrap();
    assert_eq!(sg.shape(), 30.0 / 2.0);
    assert!((sg.scale() - st.rss(&s.beta) / 2.0).abs() < 1e-9);
    assert!(FlatLasso::new(&d, FlatLassoSettings { lambda2: -1.0 }).is_err());
}

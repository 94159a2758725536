//! The paper's sparse DP mixture (MATH.md section 3) and its variants,
//! declared with `dpmm::model!`, run on simulated clustered regressions.

use dpmm::model::Model;
use dpmm::{Dataset, LinearSystem};
use nalgebra::{DMatrix, DVector};
use rand::rngs::StdRng;
use rand::{RngExt, SeedableRng};

dpmm::model! {
    /// The paper's model with the exact new-cluster scheme.
    pub model SparseControllers {
        hyper a: f64 = 1.0, b: f64 = 0.1, a_alpha: f64 = 1.0, b_alpha: f64 = 1.0;
        data y, x;
        sigma2 ~ Jeffreys;
        lambda2 ~ Gamma(a, b);
        alpha ~ Gamma(a_alpha, b_alpha);
        c[i] ~ DirichletProcess(alpha) {
            tau2[j] ~ Exponential(lambda2 / 2);
            beta[j] ~ Normal(0, sigma2 * tau2[j]);
        }
        y[i] ~ Normal(x[i] * beta[c[i]], sigma2);
        new_cluster = ExactAuxiliary(3);
    }
}

/// `m` trajectories from `k` behaviours with well-separated coefficients.
pub fn clustered(seed: u64, m: usize, n: usize) -> (Dataset, Vec<usize>) {
    let mut rng = StdRng::seed_from_u64(seed);
    let betas = [
        DVector::from_vec(vec![3.0, 0.0, 0.0]),
        DVector::from_vec(vec![0.0, -3.0, 0.0]),
        DVector::from_vec(vec![0.0, 0.0, 3.0]),
    ];
    let mut systems = Vec::new();
    let mut labels = Vec::new();
    for i in 0..m {
        let k = i % 3;
        let x = DMatrix::from_fn(n, 3, |_, _| rng.random::<f64>() * 2.0 - 1.0);
        let e = DVector::from_fn(n, |_, _| 0.2 * (rng.random::<f64>() - 0.5));
        let y = &x * &betas[k] + e;
        systems.push(LinearSystem::new(&format!("t{i}"), y, x).unwrap());
        labels.push(k);
    }
    (Dataset::from_systems(systems).unwrap(), labels)
}

/// Fraction of pairs on which two labelings agree about "same cluster".
pub fn pair_agreement(a: &[usize], b: &[usize]) -> f64 {
    let (mut agree, mut total) = (0, 0);
    for i in 0..a.len() {
        for j in (i + 1)..a.len() {
            total += 1;
            if (a[i] == a[j]) == (b[i] == b[j]) {
                agree += 1;
            }
        }
    }
    agree as f64 / total as f64
}

#[test]
fn paper_model_exact_recovers_three_behaviours() {
    let (d, truth) = clustered(11, 18, 30);
    let model = SparseControllers::new(&d, SparseControllersSettings::default()).unwrap();
    let mut rng = StdRng::seed_from_u64(5);
    let mut s = model.init(&mut rng).unwrap();
    for _ in 0..60 {
        model.sweep(&mut s, &mut rng).unwrap();
    }
    assert_eq!(s.c.k(), 3, "K = {}", s.c.k());
    assert_eq!(pair_agreement(s.c.labels(), &truth), 1.0);
    assert!(model.log_joint(&s).is_finite());
}

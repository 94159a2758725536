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

dpmm::model! {
    /// Variant: lambda fixed (the paper's Tables 1-2 use lambda = 0.01), alpha fixed.
    pub model FixedLambda {
        hyper lambda2: f64 = 0.0001, alpha: f64 = 1.0;
        data y, x;
        sigma2 ~ Jeffreys;
        c[i] ~ DirichletProcess(alpha) {
            tau2[j] ~ Exponential(lambda2 / 2);
            beta[j] ~ Normal(0, sigma2 * tau2[j]);
        }
        y[i] ~ Normal(x[i] * beta[c[i]], sigma2);
        new_cluster = ExactAuxiliary(2);
    }
}

dpmm::model! {
    /// Variant: no sparsity (ridge prior), conjugate Gaussian marginal, proper InvGamma noise.
    pub model Ridge {
        hyper v: f64 = 10.0, a0: f64 = 2.0, b0: f64 = 0.1;
        data y, x;
        sigma2 ~ InvGamma(a0, b0);
        alpha ~ Gamma(1.0, 1.0);
        c[i] ~ DirichletProcess(alpha) {
            beta[j] ~ Normal(0, sigma2 * v);
        }
        y[i] ~ Normal(x[i] * beta[c[i]], sigma2);
    }
}

dpmm::model! {
    /// Variant: a noise variance per cluster (proper prior, so new clusters can draw it).
    pub model PerClusterNoise {
        hyper a0: f64 = 2.0, b0: f64 = 0.05;
        data y, x;
        lambda2 ~ Gamma(1.0, 0.1);
        c[i] ~ DirichletProcess(1.0) {
            sigma2 ~ InvGamma(a0, b0);
            tau2[j] ~ Exponential(lambda2 / 2);
            beta[j] ~ Normal(0, sigma2 * tau2[j]);
        }
        y[i] ~ Normal(x[i] * beta[c[i]], sigma2[c[i]]);
        new_cluster = ExactAuxiliary(3);
    }
}

dpmm::model! {
    /// Variant: the paper's own sampler (Algorithm 2 with the Appendix-A Laplace marginal).
    pub model PaperLaplace {
        hyper a: f64 = 1.0, b: f64 = 0.1;
        data y, x;
        sigma2 ~ Jeffreys;
        lambda2 ~ Gamma(a, b);
        c[i] ~ DirichletProcess(1.0) {
            tau2[j] ~ Exponential(lambda2 / 2);
            beta[j] ~ Normal(0, sigma2 * tau2[j]);
        }
        y[i] ~ Normal(x[i] * beta[c[i]], sigma2);
        new_cluster = LaplaceMarginal;
    }
}

fn run<M: Model>(model: &M, sweeps: usize, seed: u64) -> M::State {
    let mut rng = StdRng::seed_from_u64(seed);
    let mut s = model.init(&mut rng).unwrap();
    for _ in 0..sweeps {
        model.sweep(&mut s, &mut rng).unwrap();
    }
    s
}

#[test]
fn variants_recover_three_behaviours() {
    let (d, truth) = clustered(11, 18, 30);
    let m = FixedLambda::new(&d, FixedLambdaSettings::default()).unwrap();
    let s = run(&m, 60, 6);
    assert_eq!(pair_agreement(s.c.labels(), &truth), 1.0, "fixed lambda");
    let m = Ridge::new(&d, RidgeSettings::default()).unwrap();
    let s = run(&m, 60, 7);
    assert_eq!(pair_agreement(s.c.labels(), &truth), 1.0, "ridge");
    let m = PerClusterNoise::new(&d, PerClusterNoiseSettings::default()).unwrap();
    let s = run(&m, 60, 8);
    assert_eq!(
        pair_agreement(s.c.labels(), &truth),
        1.0,
        "per-cluster noise"
    );
    // every cluster's noise variance is near the truth (uniform(-0.1, 0.1) noise: var 0.0033)
    for cl in s.c.clusters() {
        assert!(
            (cl.sigma2 - 0.2f64.powi(2) / 12.0).abs() < 0.002,
            "sigma2 = {}",
            cl.sigma2
        );
    }
}

#[test]
fn initial_partitions() {
    let (d, truth) = clustered(3, 9, 20);
    let mut set = SparseControllersSettings {
        init: dpmm::model::Init::OneCluster,
        ..Default::default()
    };
    let m = SparseControllers::new(&d, set.clone()).unwrap();
    let mut rng = StdRng::seed_from_u64(1);
    assert_eq!(m.init(&mut rng).unwrap().c.k(), 1);
    set.init = dpmm::model::Init::Labels(truth.clone());
    let m = SparseControllers::new(&d, set).unwrap();
    let s = m.init(&mut rng).unwrap();
    assert_eq!(s.c.k(), 3);
    assert_eq!(pair_agreement(s.c.labels(), &truth), 1.0);
    let m = SparseControllers::new(&d, SparseControllersSettings::default()).unwrap();
    assert_eq!(m.init(&mut rng).unwrap().c.k(), 9);
}

/// The generated conditionals have the corrected closed forms of MATH.md
/// section 4: these would fail with the paper's `(N - 1 + K p)/2` shape, a rate
/// without the `1/2`, or a wrong inverse-Gaussian mean.
#[test]
fn generated_conditionals_match_math_md() {
    let (d, _) = clustered(2, 6, 10);
    let set = SparseControllersSettings::default();
    let m = SparseControllers::new(&d, set.clone()).unwrap();
    let s = run(&m, 3, 9);
    let (k, p, n_rows) = (s.c.k(), 3usize, d.total_rows());
    let sg = m.conditional_sigma2(&s).unwrap();
    assert_eq!(sg.shape(), (n_rows + k * p) as f64 / 2.0);
    let mut ss = 0.0;
    for (cl, st) in s.c.clusters().iter().zip(s.c.stats()) {
        ss += st.rss(&cl.beta);
        for j in 0..p {
            ss += cl.beta[j] * cl.beta[j] / cl.tau2[j];
        }
    }
    assert!((sg.scale() - ss / 2.0).abs() < 1e-9 * ss);
    let lg = m.conditional_lambda2(&s).unwrap();
    let sum_tau: f64 = s.c.clusters().iter().map(|c| c.tau2.sum()).sum();
    assert_eq!(lg.shape(), set.a + (k * p) as f64);
    assert!((lg.rate() - (set.b + sum_tau / 2.0)).abs() < 1e-12);
    let tg = m.conditional_tau2(&s, 0, 1).unwrap().inverse_gaussian();
    let b = s.c.clusters()[0].beta[1];
    assert!((tg.mu() - (s.lambda2 * s.sigma2 / (b * b)).sqrt()).abs() < 1e-9 * tg.mu());
    assert!((tg.shape() - s.lambda2).abs() < 1e-12);
    // a proper prior adds (a0, b0)
    let r = Ridge::new(&d, RidgeSettings::default()).unwrap();
    let rs = run(&r, 3, 10);
    let g = r.conditional_sigma2(&rs).unwrap();
    assert_eq!(g.shape(), 2.0 + (n_rows + rs.c.k() * p) as f64 / 2.0);
}

#[test]
fn plans_name_the_rules() {
    let names: Vec<&str> = SparseControllers::PLAN.iter().map(|s| s.variable).collect();
    assert_eq!(names, ["c", "beta", "tau2", "sigma2", "lambda2", "alpha"]);
    assert!(SparseControllers::PLAN[0].update.contains("Algorithm 8"));
    assert!(PaperLaplace::PLAN[0].update.contains("Laplace"));
    assert!(Ridge::PLAN[0].update.contains("Gaussian marginal"));
    let r: Vec<&str> = Ridge::PLAN.iter().map(|s| s.variable).collect();
    assert_eq!(r, ["c", "beta", "sigma2", "alpha"]);
}

/// The paper's own sampler (Algorithm 2 with the Appendix-A marginal, from
/// `dpmm_core::marginal::LaplaceMarginal`) on an orthogonal-ish design, where
/// the approximation is close: it finds the behaviours too.
#[test]
fn paper_laplace_runs() {
    let (d, truth) = clustered(11, 18, 30);
    let m = PaperLaplace::new(&d, PaperLaplaceSettings::default()).unwrap();
    let s = run(&m, 60, 12);
    assert!(pair_agreement(s.c.labels(), &truth) > 0.9);
}

/// Time per sweep of the generated paper model (exact scheme, m_aux = 3) at the
/// issue's benchmark size: m = 474 trajectories, n = 44 rows, p = 71, K = 30.
#[test]
#[ignore = "slow: run with cargo test --release --test macro_mixture -- --ignored sweep_timing --nocapture"]
fn sweep_timing() {
    let mut rng = StdRng::seed_from_u64(21);
    let (m, n, p, k) = (474, 44, 71, 30);
    let betas: Vec<DVector<f64>> = (0..k)
        .map(|c| {
            DVector::from_fn(p, |j, _| {
                if j % k == c || (j + 7) % k == c {
                    2.0
                } else {
                    0.0
                }
            })
        })
        .collect();
    let mut systems = Vec::new();
    let mut labels = Vec::new();
    for i in 0..m {
        let x = DMatrix::from_fn(n, p, |_, _| rng.random::<f64>() * 2.0 - 1.0);
        let e = DVector::from_fn(n, |_, _| 0.2 * (rng.random::<f64>() - 0.5));
        systems.push(LinearSystem::new(&format!("t{i}"), &x * &betas[i % k] + e, x).unwrap());
        labels.push(i % k);
    }
    let d = Dataset::from_systems(systems).unwrap();
    let model = SparseControllers::new(
        &d,
        SparseControllersSettings {
            init: dpmm::model::Init::Labels(labels),
            ..Default::default()
        },
    )
    .unwrap();
    let mut s = model.init(&mut rng).unwrap();
    model.sweep(&mut s, &mut rng).unwrap();
    let t = std::time::Instant::now();
    let sweeps = 10;
    for _ in 0..sweeps {
        model.sweep(&mut s, &mut rng).unwrap();
    }
    let ms = t.elapsed().as_secs_f64() * 1e3 / sweeps as f64;
    println!(
        "generated paper model, exact m_aux = 3: {ms:.1} ms per sweep, K = {}",
        s.c.k()
    );
    assert!(ms.is_finite());
}

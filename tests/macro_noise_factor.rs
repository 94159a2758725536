//! A per-cluster factor of a shared noise variance: `sigma2 * v[c[i]]` in the
//! likelihood with `v ~ InvGamma(3, 2)` inside the DP block, so cluster `k`'s
//! noise is `sigma2 v_k` while the coefficient prior keeps `sigma2` alone
//! (`beta[j] ~ Normal(0, sigma2 * tau2[j])`, the paper's Lasso scales).
//! Checks:
//! - the plan: `v` by the registry rule `InvGamma x NormalVariance`;
//! - exactness of the new conditionals: for `v_k`, `sigma2` (whose residuals
//!   are now divided by `v_k`) and `beta_k` (whose likelihood noise is
//!   `sigma2 v_k`, prior `sigma2 tau2`), the log-density difference of the
//!   conditional at two points equals `log_joint`'s (the conditional is the
//!   joint up to a constant);
//! - Geweke's joint-distribution test (10 000 marginal draws and 2 chains of
//!   10 000, family-wise false-alarm rate 0.01 by Bonferroni over the test
//!   functions, which include `mean ln v[c_i]`; about 1 s in release). Its
//!   power on this model was checked by hand: the `v` conditional with the
//!   residuals not divided by `sigma2` is rejected at max |z| 10.4 (on `K`).

mod macro_common;

use dpmm::dist::Dist;
use dpmm::model::Model;
use macro_common::{designs, run};
use nalgebra::DVector;
use rand::SeedableRng;
use rand::rngs::StdRng;

dpmm::model! {
    /// A DP mixture of sparse linear controllers whose noise variance is a
    /// shared `sigma2` times a per-cluster factor `v`.
    pub model NoiseFactorMixture {
        data y, x;
        sigma2 ~ InvGamma(3.0, 2.0);
        lambda2 ~ Gamma(2.0, 1.0);
        c[i] ~ DirichletProcess(1.0) {
            v ~ InvGamma(3.0, 2.0);
            tau2[j] ~ Exponential(lambda2 / 2);
            beta[j] ~ Normal(0, sigma2 * tau2[j]);
        }
        y[i] ~ Normal(x[i] * beta[c[i]], sigma2 * v[c[i]]);
        new_cluster = ExactAuxiliary(2);
    }
}

#[test]
fn plan_names_the_factor_rule() {
    let steps: Vec<(&str, &str)> = NoiseFactorMixture::PLAN
        .iter()
        .map(|s| (s.variable, s.update))
        .collect();
    let ig =
        <dpmm::dist::InvGamma as dpmm::conjugate::Conjugate<dpmm::conjugate::NormalVariance>>::NAME;
    assert!(
        steps.iter().any(|(v, u)| *v == "v" && *u == ig),
        "{steps:?}"
    );
}

/// A state after a few sweeps on data drawn from the prior.
fn warm_state() -> (NoiseFactorMixture, <NoiseFactorMixture as Model>::State) {
    let base = NoiseFactorMixture::new(
        &designs(5, 6, 5, 2, 0.0),
        NoiseFactorMixtureSettings::default(),
    )
    .unwrap();
    let mut rng = StdRng::seed_from_u64(11);
    let truth = base.sample_prior(&mut rng).unwrap();
    let data = base.sample_data(&truth, &mut rng).unwrap();
    let model = base.with_data(&data).unwrap();
    let mut state = model.init(&mut rng).unwrap();
    for _ in 0..20 {
        model.sweep(&mut state, &mut rng).unwrap();
    }
    (model, state)
}

#[track_caller]
fn same(joint: f64, cond: f64, what: &str) {
    assert!(
        (joint - cond).abs() < 1e-9 * (1.0 + joint.abs()),
        "{what}: joint {joint} vs conditional {cond}"
    );
}

#[test]
fn factor_conditional_is_the_joint_up_to_a_constant() {
    let (model, state) = warm_state();
    assert!(state.c.k() >= 1);
    for k in 0..state.c.k() {
        let law = model.conditional_v(&state, k).unwrap();
        let (x1, x2) = (0.3, 2.5);
        let (mut s1, mut s2) = (state.clone(), state.clone());
        s1.c.clusters_mut()[k].v = x1;
        s2.c.clusters_mut()[k].v = x2;
        let joint = model.log_joint(&s1) - model.log_joint(&s2);
        same(joint, law.ln_pdf(&x1) - law.ln_pdf(&x2), &format!("v[{k}]"));
    }
}

#[test]
fn shared_noise_conditional_is_the_joint_up_to_a_constant() {
    let (model, state) = warm_state();
    let law = model.conditional_sigma2(&state).unwrap();
    let (x1, x2) = (0.2, 1.9);
    let (mut s1, mut s2) = (state.clone(), state.clone());
    s1.sigma2 = x1;
    s2.sigma2 = x2;
    let joint = model.log_joint(&s1) - model.log_joint(&s2);
    same(joint, law.ln_pdf(&x1) - law.ln_pdf(&x2), "sigma2");
}

#[test]
fn coefficient_conditional_is_the_joint_up_to_a_constant() {
    let (model, state) = warm_state();
    for k in 0..state.c.k() {
        let law = model.conditional_beta(&state, k).unwrap();
        let b1 = DVector::from_vec(vec![0.4, -1.1]);
        let b2 = DVector::from_vec(vec![-0.7, 0.25]);
        let (mut s1, mut s2) = (state.clone(), state.clone());
        s1.c.clusters_mut()[k].beta = b1.clone();
        s2.c.clusters_mut()[k].beta = b2.clone();
        let joint = model.log_joint(&s1) - model.log_joint(&s2);
        same(
            joint,
            law.ln_pdf(&b1) - law.ln_pdf(&b2),
            &format!("beta[{k}]"),
        );
    }
}

/// 5 trajectories x 4 rows, p = 2.
#[test]
fn geweke_noise_factor_mixture() {
    let m = NoiseFactorMixture::new(
        &designs(3, 5, 4, 2, 0.0),
        NoiseFactorMixtureSettings::default(),
    )
    .unwrap();
    let r = run(m, 10_000, 31);
    assert!(r.passed(), "{r}");
}

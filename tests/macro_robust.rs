//! The trajectory plate: a robust (Student-t) DP mixture of linear
//! controllers written as its scale mixture, `w[i] ~ Gamma(nu / 2, nu / 2)`
//! with `y[i] ~ Normal(x[i] * beta[c[i]], sigma2 / w[i])`, and the degrees of
//! freedom `nu ~ Gamma(2, 0.1)` updated by slice sampling (no conjugate
//! rule). Checks:
//! - the plan: `w` by the registry rule `Gamma x NormalPrecision`, `nu` by
//!   "slice (no conjugate rule)";
//! - exactness of the pieces: every conditional's log-density differences
//!   equal `log_joint`'s (the conditional is the joint up to a constant), for
//!   `w[i]` (conjugate) and `nu` (its log full conditional from its Markov
//!   blanket);
//! - Geweke's joint-distribution test (2 000 marginal draws and 2 chains of
//!   2 000 per model, family-wise false-alarm rate 0.01 by Bonferroni over the
//!   test functions), for the model with a slice-sampled `nu` and with a
//!   fixed `nu`.

mod macro_common;

use dpmm::dist::{Dist, Univariate};
use dpmm::model::Model;
use macro_common::{designs, run};
use rand::SeedableRng;
use rand::rngs::StdRng;

dpmm::model! {
    /// A robust DP mixture of linear controllers: Student-t noise with
    /// unknown degrees of freedom, as a per-trajectory Gamma precision.
    pub model RobustMixture {
        hyper a0: f64 = 3.0, b0: f64 = 2.0;
        data y, x;
        sigma2 ~ InvGamma(a0, b0);
        nu ~ Gamma(2.0, 0.1);
        alpha ~ Gamma(2.0, 2.0);
        w[i] ~ Gamma(nu / 2, nu / 2);
        c[i] ~ DirichletProcess(alpha) {
            beta[j] ~ Normal(0, sigma2 * 2.0);
        }
        y[i] ~ Normal(x[i] * beta[c[i]], sigma2 / w[i]);
        new_cluster = ExactAuxiliary(2);
    }
}

dpmm::model! {
    /// Student-t noise with fixed degrees of freedom and a per-cluster noise
    /// variance; the Gaussian new-cluster marginal on the weighted statistics.
    pub model RobustFixedNu {
        hyper nu: f64 = 4.0;
        data y, x;
        w[i] ~ Gamma(nu / 2, nu / 2);
        c[i] ~ DirichletProcess(1.0) {
            sigma2 ~ InvGamma(3.0, 2.0);
            beta[j] ~ Normal(0, sigma2);
        }
        y[i] ~ Normal(x[i] * beta[c[i]], sigma2[c[i]] / w[i]);
        new_cluster = ExactAuxiliary(2);
    }
}

#[test]
fn plan_names_the_weight_rule_and_the_slice_fallback() {
    let steps: Vec<(&str, &str)> = RobustMixture::PLAN
        .iter()
        .map(|s| (s.variable, s.update))
        .collect();
    assert!(
        steps
            .iter()
            .any(|(v, u)| *v == "w" && *u == "Gamma-Normal (precision)"),
        "{steps:?}"
    );
    assert!(
        steps
            .iter()
            .any(|(v, u)| *v == "nu" && u.starts_with("slice (no conjugate rule)")),
        "{steps:?}"
    );
}

/// A state after a few sweeps on data drawn from the prior.
fn warm_state() -> (RobustMixture, <RobustMixture as Model>::State) {
    let base =
        RobustMixture::new(&designs(5, 5, 4, 2, 0.0), RobustMixtureSettings::default()).unwrap();
    let mut rng = StdRng::seed_from_u64(9);
    let truth = base.sample_prior(&mut rng).unwrap();
    let data = base.sample_data(&truth, &mut rng).unwrap();
    let model = base.with_data(&data).unwrap();
    let mut state = model.init(&mut rng).unwrap();
    for _ in 0..20 {
        model.sweep(&mut state, &mut rng).unwrap();
    }
    (model, state)
}

#[test]
fn weight_conditional_is_the_joint_up_to_a_constant() {
    let (model, state) = warm_state();
    for i in 0..state.w.len() {
        let law = model.conditional_w(&state, i).unwrap();
        let (x1, x2) = (0.4, 1.7);
        let mut s1 = state.clone();
        let mut s2 = state.clone();
        s1.w[i] = x1;
        s2.w[i] = x2;
        // log_joint reads the weighted statistics: rebuild them
        dpmm::testing::geweke::GenerativeModel::refresh(&model, &mut s1).unwrap();
        dpmm::testing::geweke::GenerativeModel::refresh(&model, &mut s2).unwrap();
        let joint = model.log_joint(&s1) - model.log_joint(&s2);
        let cond = law.ln_pdf(&x1) - law.ln_pdf(&x2);
        assert!(
            (joint - cond).abs() < 1e-9 * (1.0 + joint.abs()),
            "w[{i}]: joint {joint} vs conditional {cond}"
        );
        assert!(law.mean().unwrap() > 0.0);
    }
}

#[test]
fn slice_node_conditional_is_the_joint_up_to_a_constant() {
    let (model, state) = warm_state();
    for (x1, x2) in [(0.7, 3.0), (5.0, 40.0)] {
        let mut s1 = state.clone();
        let mut s2 = state.clone();
        s1.nu = x1;
        s2.nu = x2;
        let joint = model.log_joint(&s1) - model.log_joint(&s2);
        let cond = model.ln_conditional_nu(&state, x1) - model.ln_conditional_nu(&state, x2);
        assert!(
            (joint - cond).abs() < 1e-9 * (1.0 + joint.abs()),
            "nu: joint {joint} vs conditional {cond}"
        );
    }
    assert_eq!(model.ln_conditional_nu(&state, -1.0), f64::NEG_INFINITY);
}

/// Robust mixture with slice-sampled nu, 4 trajectories x 3 rows, p = 2.
#[test]
fn geweke_robust_mixture_with_slice_sampled_nu() {
    let m =
        RobustMixture::new(&designs(2, 4, 3, 2, 0.0), RobustMixtureSettings::default()).unwrap();
    let r = run(m, 2_000, 21);
    assert!(r.passed(), "{r}");
}

/// Fixed nu, per-cluster noise, 4 trajectories x 3 rows, p = 2.
#[test]
fn geweke_robust_mixture_fixed_nu_per_cluster_noise() {
    let m =
        RobustFixedNu::new(&designs(3, 4, 3, 2, 0.0), RobustFixedNuSettings::default()).unwrap();
    let r = run(m, 2_000, 22);
    assert!(r.passed(), "{r}");
}

//! A coefficient mean shared across clusters with a per-cluster noise factor
//! (one of issue #16's required examples), in its natural spelling:
//! `mu[j] ~ Normal(0, 1)` outside the DP block, `beta[j] ~ Normal(mu[j],
//! sigma2 * tau2[j])` and `v ~ InvGamma(3, 2)` inside it, and `sigma2 *
//! v[c[i]]` in the likelihood.
//!
//! Route (exact; `dpmm::dsl::means`): the engine's clusters have zero-mean
//! coefficients, so each cluster keeps its deviation `b_k = beta_k - mu` and
//! every coefficient, scale, noise and assignment update runs on the
//! statistics of the residual responses `Y_i - X_i mu`; `mu` is drawn from
//! `Normal x NormalMeanHetero` given every cluster's `beta`, then the
//! residual statistics are rebuilt.
//!
//! Checks: the plan; for `mu_j`, `beta_k`, `tau2_kj`, `v_k` and `sigma2`, the
//! conditional's log-density difference between two points equals
//! `log_joint`'s (the conditional is the joint up to a constant); Geweke's
//! joint-distribution test (20 000 marginal draws, 2 chains of 20 000,
//! family-wise alpha 0.01 by Bonferroni over the test functions, which
//! include the mean and mean square of `mu`; about 2 s in release). Its
//! power was checked by hand: the `mu` conditional with every cluster's prior
//! variance doubled is rejected at max |z| 19.4 (on the mean square of `mu`).
//! A second model without scales or a noise factor (and a prior mean 0.5)
//! runs the collapsed Gaussian new-cluster scheme on the residual statistics,
//! also under Geweke.

mod macro_common;

use dpmm::dist::Dist;
use dpmm::model::Model;
use dpmm::testing::geweke::GenerativeModel;
use macro_common::{designs, run};
use nalgebra::DVector;
use rand::SeedableRng;
use rand::rngs::StdRng;

dpmm::model! {
    /// Sparse controllers around a mean shared by every cluster, each
    /// cluster with its own factor of a shared noise variance.
    pub model SharedMeanMixture {
        data y, x;
        sigma2 ~ InvGamma(3.0, 2.0);
        lambda2 ~ Gamma(2.0, 1.0);
        mu[j] ~ Normal(0, 1.0);
        c[i] ~ DirichletProcess(1.0) {
            v ~ InvGamma(3.0, 2.0);
            tau2[j] ~ Exponential(lambda2 / 2);
            beta[j] ~ Normal(mu[j], sigma2 * tau2[j]);
        }
        y[i] ~ Normal(x[i] * beta[c[i]], sigma2 * v[c[i]]);
        new_cluster = ExactAuxiliary(2);
    }
}

dpmm::model! {
    /// A shared mean with no scales and a shared noise: the new-cluster
    /// probability is the conjugate Gaussian marginal of the residuals.
    pub model SharedMeanGaussian {
        data y, x;
        sigma2 ~ InvGamma(3.0, 2.0);
        mu[j] ~ Normal(0.5, 1.0);
        c[i] ~ DirichletProcess(1.0) {
            beta[j] ~ Normal(mu[j], sigma2 * 2.0);
        }
        y[i] ~ Normal(x[i] * beta[c[i]], sigma2);
    }
}

type State = <SharedMeanMixture as Model>::State;

#[test]
fn plan_names_the_shared_mean_rule() {
    let steps: Vec<(&str, &str)> = SharedMeanMixture::PLAN
        .iter()
        .map(|s| (s.variable, s.update))
        .collect();
    let rule =
        <dpmm::dist::Normal as dpmm::conjugate::Conjugate<dpmm::conjugate::NormalMeanHetero>>::NAME;
    assert!(
        steps.iter().any(|(v, u)| *v == "mu" && *u == rule),
        "{steps:?}"
    );
    assert!(steps.iter().any(|(v, _)| *v == "v"), "{steps:?}");
}

/// A state after a few sweeps on data drawn from the prior.
fn warm_state() -> (SharedMeanMixture, State) {
    let base = SharedMeanMixture::new(
        &designs(5, 6, 5, 2, 0.0),
        SharedMeanMixtureSettings::default(),
    )
    .unwrap();
    let mut rng = StdRng::seed_from_u64(12);
    let truth = base.sample_prior(&mut rng).unwrap();
    let data = base.sample_data(&truth, &mut rng).unwrap();
    let model = base.with_data(&data).unwrap();
    let mut state = model.init(&mut rng).unwrap();
    for _ in 0..20 {
        model.sweep(&mut state, &mut rng).unwrap();
    }
    assert!(state.mu.iter().any(|m| *m != 0.0));
    (model, state)
}

/// `log_joint(set(x1)) - log_joint(set(x2))` (caches rebuilt after the edit).
fn joint_diff(model: &SharedMeanMixture, state: &State, set: impl Fn(&mut State, bool)) -> f64 {
    let (mut s1, mut s2) = (state.clone(), state.clone());
    set(&mut s1, true);
    set(&mut s2, false);
    model.refresh(&mut s1).unwrap();
    model.refresh(&mut s2).unwrap();
    model.log_joint(&s1) - model.log_joint(&s2)
}

#[track_caller]
fn same(joint: f64, cond: f64, what: &str) {
    assert!(
        (joint - cond).abs() < 1e-8 * (1.0 + joint.abs()),
        "{what}: joint {joint} vs conditional {cond}"
    );
}

#[test]
fn mean_conditional_is_the_joint_up_to_a_constant() {
    let (model, state) = warm_state();
    for j in 0..2 {
        let law = model.conditional_mu(&state, j).unwrap();
        let (x1, x2) = (-0.8, 1.3);
        let joint = joint_diff(&model, &state, |s, first| {
            s.mu[j] = if first { x1 } else { x2 }
        });
        same(
            joint,
            law.ln_pdf(&x1) - law.ln_pdf(&x2),
            &format!("mu[{j}]"),
        );
    }
}

#[test]
fn coefficient_conditional_is_the_joint_up_to_a_constant() {
    let (model, state) = warm_state();
    let b1 = DVector::from_vec(vec![0.4, -1.1]);
    let b2 = DVector::from_vec(vec![-0.7, 0.25]);
    for k in 0..state.c.k() {
        let law = model.conditional_beta(&state, k).unwrap();
        let joint = joint_diff(&model, &state, |s, first| {
            s.c.clusters_mut()[k].beta = if first { b1.clone() } else { b2.clone() };
        });
        same(
            joint,
            law.ln_pdf(&b1) - law.ln_pdf(&b2),
            &format!("beta[{k}]"),
        );
    }
}

#[test]
fn scale_factor_and_noise_conditionals_are_the_joint_up_to_a_constant() {
    let (model, state) = warm_state();
    let (x1, x2) = (0.3, 2.1);
    for k in 0..state.c.k() {
        let law = model.conditional_tau2(&state, k, 1).unwrap();
        let joint = joint_diff(&model, &state, |s, first| {
            s.c.clusters_mut()[k].tau2[1] = if first { x1 } else { x2 };
        });
        same(
            joint,
            law.ln_pdf(&x1) - law.ln_pdf(&x2),
            &format!("tau2[{k}]"),
        );
        let law = model.conditional_v(&state, k).unwrap();
        let joint = joint_diff(&model, &state, |s, first| {
            s.c.clusters_mut()[k].v = if first { x1 } else { x2 };
        });
        same(joint, law.ln_pdf(&x1) - law.ln_pdf(&x2), &format!("v[{k}]"));
    }
    let law = model.conditional_sigma2(&state).unwrap();
    let joint = joint_diff(&model, &state, |s, first| {
        s.sigma2 = if first { x1 } else { x2 }
    });
    same(joint, law.ln_pdf(&x1) - law.ln_pdf(&x2), "sigma2");
}

/// 5 trajectories x 4 rows, p = 2.
#[test]
fn geweke_shared_mean_mixture() {
    let m = SharedMeanMixture::new(
        &designs(3, 5, 4, 2, 0.0),
        SharedMeanMixtureSettings::default(),
    )
    .unwrap();
    let r = run(m, 20_000, 33);
    assert!(r.passed(), "{r}");
}

/// The collapsed Gaussian new-cluster scheme on the residual statistics.
#[test]
fn geweke_shared_mean_gaussian_marginal() {
    assert!(
        SharedMeanGaussian::PLAN
            .iter()
            .any(|s| s.variable == "c" && s.update.contains("conjugate Gaussian marginal"))
    );
    let m = SharedMeanGaussian::new(
        &designs(4, 5, 4, 2, 0.0),
        SharedMeanGaussianSettings::default(),
    )
    .unwrap();
    let r = run(m, 20_000, 36);
    assert!(r.passed(), "{r}");
}

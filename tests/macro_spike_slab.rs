//! Spike-and-slab regression and DP mixture with a continuous spike (George
//! & McCulloch 1993), in the spelling a statistician writes:
//! `pi ~ Beta(1, 1); g[j] ~ Bernoulli(pi);`
//! `beta[j] ~ Normal(0, sigma2 * (g[j] * 10.0 + (1 - g[j]) * 0.01))`. Both
//! components are Gaussian, so the chain is exact without point masses.
//!
//! Checks: the plan; for `g_j`, `pi`, `beta` and `sigma2`, the conditional's
//! log-probability difference between two values equals `log_joint`'s (the
//! conditional is the joint up to a constant); Geweke's joint-distribution
//! test (20 000 marginal draws, 2 chains of 20 000, family-wise alpha 0.01
//! by Bonferroni over the test functions, which include `pi` and the mean of
//! `g`; well under 1 s in release). Its power was checked by hand: the
//! indicator conditional with `pi` replaced by 0.5 is rejected at max |z|
//! 4.4; in the mixture, a new cluster's indicators drawn from
//! `Bernoulli(0.5)` instead of `Bernoulli(pi)` are rejected at max |z| 6.7.
//! The mixture's indicators are per cluster (in the DP block), `pi` shared;
//! its joint-ratio checks cover `g_kj`, `beta_k`, `pi` and `sigma2`. The
//! successive regression chain mixes slowly between spike and slab (`mean ln
//! |beta|^2` has a 7x larger standard error than its marginal estimate).

mod macro_common;

use dpmm::dist::Dist;
use dpmm::model::Model;
use dpmm::testing::geweke::GenerativeModel;
use macro_common::{designs, run};
use nalgebra::DVector;
use rand::SeedableRng;
use rand::rngs::StdRng;

dpmm::model! {
    /// Spike-and-slab linear regression with a continuous spike.
    pub model SpikeSlab {
        data y, x;
        sigma2 ~ InvGamma(3.0, 2.0);
        pi ~ Beta(1.0, 1.0);
        g[j] ~ Bernoulli(pi);
        beta[j] ~ Normal(0, sigma2 * (g[j] * 10.0 + (1 - g[j]) * 0.01));
        y ~ Normal(x * beta, sigma2);
    }
}

dpmm::model! {
    /// A DP mixture of spike-and-slab controllers: each cluster has its own
    /// indicators, all share the inclusion probability.
    pub model SpikeSlabMixture {
        data y, x;
        sigma2 ~ InvGamma(3.0, 2.0);
        pi ~ Beta(1.0, 1.0);
        c[i] ~ DirichletProcess(1.0) {
            g[j] ~ Bernoulli(pi);
            beta[j] ~ Normal(0, sigma2 * (g[j] * 10.0 + (1 - g[j]) * 0.01));
        }
        y[i] ~ Normal(x[i] * beta[c[i]], sigma2);
        new_cluster = ExactAuxiliary(2);
    }
}

type State = <SpikeSlab as Model>::State;

#[test]
fn plan_names_the_indicator_and_inclusion_rules() {
    let steps: Vec<(&str, &str)> = SpikeSlab::PLAN
        .iter()
        .map(|s| (s.variable, s.update))
        .collect();
    let bb = <dpmm::dist::Beta as dpmm::conjugate::Conjugate<dpmm::conjugate::Binomial>>::NAME;
    assert!(
        steps.iter().any(|(v, u)| *v == "pi" && *u == bb),
        "{steps:?}"
    );
    assert!(
        steps
            .iter()
            .any(|(v, u)| *v == "g" && u.starts_with("spike-and-slab indicator")),
        "{steps:?}"
    );
}

fn warm_state() -> (SpikeSlab, State) {
    let base = SpikeSlab::new(&designs(5, 4, 5, 3, 0.0), SpikeSlabSettings::default()).unwrap();
    let mut rng = StdRng::seed_from_u64(13);
    let truth = base.sample_prior(&mut rng).unwrap();
    let data = base.sample_data(&truth, &mut rng).unwrap();
    let model = base.with_data(&data).unwrap();
    let mut state = model.init(&mut rng).unwrap();
    for _ in 0..20 {
        model.sweep(&mut state, &mut rng).unwrap();
    }
    (model, state)
}

fn joint_diff(model: &SpikeSlab, state: &State, set: impl Fn(&mut State, bool)) -> f64 {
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
fn conditionals_are_the_joint_up_to_a_constant() {
    let (model, state) = warm_state();
    for j in 0..3 {
        let law = model.conditional_g(&state, j).unwrap();
        let joint = joint_diff(&model, &state, |s, first| s.g[j] = first);
        same(
            joint,
            law.ln_pdf(&true) - law.ln_pdf(&false),
            &format!("g[{j}]"),
        );
    }
    let law = model.conditional_pi(&state).unwrap();
    let joint = joint_diff(&model, &state, |s, first| {
        s.pi = if first { 0.2 } else { 0.7 }
    });
    same(joint, law.ln_pdf(&0.2) - law.ln_pdf(&0.7), "pi");
    let law = model.conditional_beta(&state).unwrap();
    let b1 = DVector::from_vec(vec![0.4, -1.1, 0.05]);
    let b2 = DVector::from_vec(vec![-0.7, 0.25, 2.0]);
    let joint = joint_diff(&model, &state, |s, first| {
        s.beta = if first { b1.clone() } else { b2.clone() }
    });
    same(joint, law.ln_pdf(&b1) - law.ln_pdf(&b2), "beta");
    let law = model.conditional_sigma2(&state).unwrap();
    let joint = joint_diff(&model, &state, |s, first| {
        s.sigma2 = if first { 0.3 } else { 1.7 }
    });
    same(joint, law.ln_pdf(&0.3) - law.ln_pdf(&1.7), "sigma2");
}

/// 4 trajectories x 4 rows, p = 3.
#[test]
fn geweke_spike_slab_regression() {
    let m = SpikeSlab::new(&designs(3, 4, 4, 3, 0.0), SpikeSlabSettings::default()).unwrap();
    let r = run(m, 20_000, 34);
    assert!(r.passed(), "{r}");
}

#[test]
fn mixture_conditionals_are_the_joint_up_to_a_constant() {
    let base = SpikeSlabMixture::new(
        &designs(6, 6, 5, 3, 0.0),
        SpikeSlabMixtureSettings::default(),
    )
    .unwrap();
    let mut rng = StdRng::seed_from_u64(14);
    let truth = base.sample_prior(&mut rng).unwrap();
    let data = base.sample_data(&truth, &mut rng).unwrap();
    let model = base.with_data(&data).unwrap();
    let mut state = model.init(&mut rng).unwrap();
    for _ in 0..20 {
        model.sweep(&mut state, &mut rng).unwrap();
    }
    let diff = |set: &dyn Fn(&mut <SpikeSlabMixture as Model>::State, bool)| {
        let (mut s1, mut s2) = (state.clone(), state.clone());
        set(&mut s1, true);
        set(&mut s2, false);
        model.refresh(&mut s1).unwrap();
        model.refresh(&mut s2).unwrap();
        model.log_joint(&s1) - model.log_joint(&s2)
    };
    for k in 0..state.c.k() {
        for j in 0..3 {
            let law = model.conditional_g(&state, k, j).unwrap();
            let joint = diff(&|s, first| s.c.clusters_mut()[k].g[j] = first);
            same(
                joint,
                law.ln_pdf(&true) - law.ln_pdf(&false),
                &format!("g[{k}][{j}]"),
            );
        }
        let law = model.conditional_beta(&state, k).unwrap();
        let b1 = DVector::from_vec(vec![0.4, -1.1, 0.05]);
        let b2 = DVector::from_vec(vec![-0.7, 0.25, 2.0]);
        let joint = diff(&|s, first| {
            s.c.clusters_mut()[k].beta = if first { b1.clone() } else { b2.clone() }
        });
        same(
            joint,
            law.ln_pdf(&b1) - law.ln_pdf(&b2),
            &format!("beta[{k}]"),
        );
    }
    let law = model.conditional_pi(&state).unwrap();
    let joint = diff(&|s, first| s.pi = if first { 0.2 } else { 0.7 });
    same(joint, law.ln_pdf(&0.2) - law.ln_pdf(&0.7), "pi");
    let law = model.conditional_sigma2(&state).unwrap();
    let joint = diff(&|s, first| s.sigma2 = if first { 0.3 } else { 1.7 });
    same(joint, law.ln_pdf(&0.3) - law.ln_pdf(&1.7), "sigma2");
}

/// 5 trajectories x 4 rows, p = 2.
#[test]
fn geweke_spike_slab_mixture() {
    let m = SpikeSlabMixture::new(
        &designs(3, 5, 4, 2, 0.0),
        SpikeSlabMixtureSettings::default(),
    )
    .unwrap();
    let r = run(m, 20_000, 35);
    assert!(r.passed(), "{r}");
}

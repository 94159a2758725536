//! A ridge regression with a learned scale, written as a statistician would:
//! `v ~ InvGamma(3, 2); beta[j] ~ Normal(0, sigma2 * v)` (no mixture). The
//! scale is a variance factor of every coefficient and is updated by the
//! registry rule `InvGamma x NormalVariance`. Checks: the plan, the
//! conditional of `v` (and of `sigma2`, whose shape counts the coefficients)
//! against `log_joint` differences, and Geweke's joint-distribution test
//! (5 000 marginal draws and 2 chains of 5 000, family-wise false-alarm rate
//! 0.01 by Bonferroni over the test functions).

mod macro_common;

use dpmm::dist::Dist;
use dpmm::model::Model;
use macro_common::{designs, run};
use rand::SeedableRng;
use rand::rngs::StdRng;

dpmm::model! {
    /// Ridge regression with a learned scale.
    pub model LearnedRidge {
        data y, x;
        sigma2 ~ InvGamma(3.0, 2.0);
        v ~ InvGamma(3.0, 2.0);
        beta[j] ~ Normal(0, sigma2 * v);
        y ~ Normal(x * beta, sigma2);
    }
}

#[test]
fn plan_has_the_scale_rule() {
    let steps: Vec<(&str, &str)> = LearnedRidge::PLAN
        .iter()
        .map(|s| (s.variable, s.update))
        .collect();
    assert_eq!(steps[0].0, "beta");
    assert!(
        steps
            .iter()
            .any(|(v, u)| *v == "v" && *u == "InvGamma-Normal (variance)"),
        "{steps:?}"
    );
}

#[test]
fn scale_and_noise_conditionals_are_the_joint_up_to_a_constant() {
    let base =
        LearnedRidge::new(&designs(4, 2, 5, 3, 0.0), LearnedRidgeSettings::default()).unwrap();
    let mut rng = StdRng::seed_from_u64(5);
    let truth = base.sample_prior(&mut rng).unwrap();
    let model = base
        .with_data(&base.sample_data(&truth, &mut rng).unwrap())
        .unwrap();
    let mut state = model.init(&mut rng).unwrap();
    for _ in 0..10 {
        model.sweep(&mut state, &mut rng).unwrap();
    }
    let law = model.conditional_v(&state).unwrap();
    let set_v = |x: f64| {
        let mut s = state.clone();
        s.v = x;
        // the coefficient prior reads a cached vector of `v`: refresh it
        dpmm::testing::geweke::GenerativeModel::refresh(&model, &mut s).unwrap();
        s
    };
    let (a, b) = (set_v(0.3), set_v(2.5));
    let joint = model.log_joint(&a) - model.log_joint(&b);
    let cond = law.ln_pdf(&0.3) - law.ln_pdf(&2.5);
    assert!(
        (joint - cond).abs() < 1e-9 * (1.0 + joint.abs()),
        "{joint} vs {cond}"
    );
    let law = model.conditional_sigma2(&state).unwrap();
    let mut a = state.clone();
    let mut b = state.clone();
    a.sigma2 = 0.4;
    b.sigma2 = 1.9;
    let joint = model.log_joint(&a) - model.log_joint(&b);
    let cond = law.ln_pdf(&0.4) - law.ln_pdf(&1.9);
    assert!(
        (joint - cond).abs() < 1e-9 * (1.0 + joint.abs()),
        "{joint} vs {cond}"
    );
}

/// 2 trajectories x 4 rows, p = 2.
#[test]
fn geweke_learned_ridge() {
    let m = LearnedRidge::new(&designs(6, 2, 4, 2, 0.0), LearnedRidgeSettings::default()).unwrap();
    let r = run(m, 5_000, 31);
    assert!(r.passed(), "{r}");
}

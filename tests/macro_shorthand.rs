//! Shorthand distributions that expand to scale mixtures:
//! `y[i] ~ StudentT(nu, mean, s2)` (Student-t noise as Gamma weights per
//! trajectory) and `beta[j] ~ Laplace(0, b2)` (a Laplace prior as
//! exponential scales, the Bayesian Lasso when `b2 = sigma2 / lambda2`).
//! Checks:
//! - `PLAN` names the expansion next to the variable it introduced;
//! - each shorthand is exactly its expansion: a model written with the
//!   shorthand and one written out by hand give the same chain, draw for
//!   draw, from the same seed;
//! - the laws are the claimed ones (Monte Carlo on prior and data draws):
//!   `beta_j sqrt(lambda2 / sigma2)` is standard Laplace, `P(|z| > q) =
//!   exp(-q)`, and the noise `(y - x beta) / sqrt(sigma2)` is Student-t with
//!   5 degrees of freedom, `P(|t| > 2.015048) = 0.1` and `P(|t| > 4.032143) =
//!   0.01`; tolerances 4.5 binomial standard errors (false-alarm rate about
//!   1e-5 per comparison);
//! - Geweke's joint-distribution test of both shorthand models (2 000
//!   marginal draws and 2 chains of 2 000 each, family-wise false-alarm rate
//!   0.01 by Bonferroni over the test functions).

mod macro_common;

use dpmm::model::Model;
use macro_common::{designs, run};
use rand::SeedableRng;
use rand::rngs::StdRng;

dpmm::model! {
    /// A robust DP mixture of linear controllers, Student-t noise spelled as
    /// such, unknown degrees of freedom.
    pub model StudentTMixture {
        data y, x;
        sigma2 ~ InvGamma(3.0, 2.0);
        nu ~ Gamma(2.0, 0.1);
        c[i] ~ DirichletProcess(1.0) {
            beta[j] ~ Normal(0, sigma2 * 2.0);
        }
        y[i] ~ StudentT(nu, x[i] * beta[c[i]], sigma2);
        new_cluster = ExactAuxiliary(2);
    }
}

dpmm::model! {
    /// `StudentTMixture` written out by hand.
    pub model StudentTByHand {
        data y, x;
        sigma2 ~ InvGamma(3.0, 2.0);
        nu ~ Gamma(2.0, 0.1);
        w_y[i] ~ Gamma(nu / 2, nu / 2);
        c[i] ~ DirichletProcess(1.0) {
            beta[j] ~ Normal(0, sigma2 * 2.0);
        }
        y[i] ~ Normal(x[i] * beta[c[i]], sigma2 / w_y[i]);
        new_cluster = ExactAuxiliary(2);
    }
}

dpmm::model! {
    /// Student-t noise with 5 degrees of freedom (for the law check).
    pub model StudentTFive {
        hyper nu: f64 = 5.0;
        data y, x;
        sigma2 ~ InvGamma(3.0, 2.0);
        c[i] ~ DirichletProcess(1.0) {
            beta[j] ~ Normal(0, sigma2);
        }
        y[i] ~ StudentT(nu, x[i] * beta[c[i]], sigma2);
        new_cluster = ExactAuxiliary(2);
    }
}

dpmm::model! {
    /// The Bayesian Lasso (Park & Casella 2008) spelled with its Laplace
    /// prior, `beta_j | sigma2 ~ Laplace(0, sqrt(sigma2 / lambda2))`.
    pub model LaplaceLasso {
        data y, x;
        sigma2 ~ InvGamma(3.0, 2.0);
        lambda2 ~ Gamma(2.0, 1.0);
        beta[j] ~ Laplace(0, sigma2 / lambda2);
        y ~ Normal(x * beta, sigma2);
    }
}

dpmm::model! {
    /// The paper's sparse mixture with its Laplace prior spelled as such.
    pub model LaplaceMixture {
        data y, x;
        sigma2 ~ InvGamma(3.0, 2.0);
        lambda2 ~ Gamma(2.0, 1.0);
        alpha ~ Gamma(2.0, 2.0);
        c[i] ~ DirichletProcess(alpha) {
            beta[j] ~ Laplace(0, sigma2 / lambda2);
        }
        y[i] ~ Normal(x[i] * beta[c[i]], sigma2);
        new_cluster = ExactAuxiliary(2);
    }
}

dpmm::model! {
    /// `LaplaceMixture` written out by hand (the paper's spelling).
    pub model LaplaceByHand {
        data y, x;
        sigma2 ~ InvGamma(3.0, 2.0);
        lambda2 ~ Gamma(2.0, 1.0);
        alpha ~ Gamma(2.0, 2.0);
        c[i] ~ DirichletProcess(alpha) {
            tau2_beta[j] ~ Exponential(lambda2 / 2);
            beta[j] ~ Normal(0, sigma2 * tau2_beta[j]);
        }
        y[i] ~ Normal(x[i] * beta[c[i]], sigma2);
        new_cluster = ExactAuxiliary(2);
    }
}

fn plan(steps: &[dpmm::model::PlanStep]) -> Vec<(&str, &str)> {
    steps.iter().map(|s| (s.variable, s.update)).collect()
}

#[test]
fn plan_shows_the_expansions() {
    let t = plan(StudentTMixture::PLAN);
    assert!(
        t.iter().any(|(v, u)| v.starts_with(
            "w_y (from `y[i] ~ StudentT(nu, x[i] * beta[c[i]], sigma2)` => `w_y[i] ~ Gamma(nu / 2, nu / 2); y[i] ~ Normal(x[i] * beta[c[i]], sigma2 / w_y[i])`"
        ) && *u == "Gamma-Normal (precision)"),
        "{t:?}"
    );
    assert!(
        t.iter()
            .any(|(v, u)| *v == "nu" && u.starts_with("slice (no conjugate rule)")),
        "{t:?}"
    );
    let l = plan(LaplaceLasso::PLAN);
    assert!(
        l.iter().any(|(v, _)| *v
            == "tau2_beta (from `beta[j] ~ Laplace(0, sigma2 / lambda2)` => `tau2_beta[j] ~ Exponential(lambda2 / 2); beta[j] ~ Normal(0, sigma2 * tau2_beta[j])`)"),
        "{l:?}"
    );
    // the same rules as the hand-written spellings, in the same order
    let strip =
        |s: &[(&str, &str)]| -> Vec<String> { s.iter().map(|(_, u)| u.to_string()).collect() };
    assert_eq!(strip(&t), strip(&plan(StudentTByHand::PLAN)));
    assert_eq!(
        strip(&plan(LaplaceMixture::PLAN)),
        strip(&plan(LaplaceByHand::PLAN))
    );
}

/// Data drawn from `model`'s own prior (seeded).
fn simulated<M: dpmm::testing::geweke::GenerativeModel>(model: &M, seed: u64) -> dpmm::Dataset {
    let mut rng = StdRng::seed_from_u64(seed);
    let truth = model.sample_prior(&mut rng).unwrap();
    model.sample_data(&truth, &mut rng).unwrap()
}

/// Twenty sweeps of two models from the same seed give the same records.
fn same_chain<A: Model, B: Model>(a: &A, b: &B) {
    let (mut ra, mut rb) = (StdRng::seed_from_u64(3), StdRng::seed_from_u64(3));
    let mut sa = a.init(&mut ra).unwrap();
    let mut sb = b.init(&mut rb).unwrap();
    for sweep in 0..20 {
        a.sweep(&mut sa, &mut ra).unwrap();
        b.sweep(&mut sb, &mut rb).unwrap();
        assert_eq!(a.record(&sa), b.record(&sb), "sweep {sweep}");
    }
    assert_eq!(a.scalar_names(), b.scalar_names());
}

#[test]
fn student_t_is_its_expansion() {
    let hand =
        StudentTByHand::new(&designs(5, 6, 4, 2, 0.0), StudentTByHandSettings::default()).unwrap();
    let data = simulated(&hand, 11);
    let short = StudentTMixture::new(&data, StudentTMixtureSettings::default()).unwrap();
    same_chain(&short, &hand.with_data(&data).unwrap());
}

#[test]
fn laplace_is_its_expansion() {
    let hand =
        LaplaceByHand::new(&designs(6, 6, 4, 3, 0.0), LaplaceByHandSettings::default()).unwrap();
    let data = simulated(&hand, 12);
    let short = LaplaceMixture::new(&data, LaplaceMixtureSettings::default()).unwrap();
    same_chain(&short, &hand.with_data(&data).unwrap());
}

/// `|count / n - p| <= 4.5 sqrt(p (1 - p) / n)`.
fn check_tail(count: usize, n: usize, p: f64, what: &str) {
    let f = count as f64 / n as f64;
    let se = (p * (1.0 - p) / n as f64).sqrt();
    assert!((f - p).abs() <= 4.5 * se, "{what}: {f} vs {p} (se {se})");
}

#[test]
fn laplace_prior_is_laplace() {
    let model =
        LaplaceLasso::new(&designs(7, 1, 3, 4, 0.0), LaplaceLassoSettings::default()).unwrap();
    let mut rng = StdRng::seed_from_u64(13);
    let (mut n, mut over1, mut over3) = (0, 0, 0);
    for _ in 0..5_000 {
        let s = model.sample_prior(&mut rng).unwrap();
        for b in s.beta.iter() {
            let z = (b * (s.lambda2 / s.sigma2).sqrt()).abs();
            n += 1;
            over1 += usize::from(z > 1.0);
            over3 += usize::from(z > 3.0);
        }
    }
    check_tail(over1, n, (-1.0f64).exp(), "P(|z| > 1)");
    check_tail(over3, n, (-3.0f64).exp(), "P(|z| > 3)");
}

#[test]
fn student_t_noise_is_student_t() {
    let model =
        StudentTFive::new(&designs(8, 4, 2, 2, 0.0), StudentTFiveSettings::default()).unwrap();
    let mut rng = StdRng::seed_from_u64(14);
    let (mut n, mut over10, mut over1) = (0, 0, 0);
    for _ in 0..6_000 {
        let s = model.sample_prior(&mut rng).unwrap();
        let data = model.sample_data(&s, &mut rng).unwrap();
        for (i, sys) in data.systems().iter().enumerate() {
            let beta = &s.c.clusters()[s.c.labels()[i]].beta;
            // one row per trajectory: rows of a trajectory share its weight
            let e = sys.y()[0] - (sys.x().row(0) * beta)[0];
            let t = (e / s.sigma2.sqrt()).abs();
            n += 1;
            over10 += usize::from(t > 2.015_048);
            over1 += usize::from(t > 4.032_143);
        }
    }
    check_tail(over10, n, 0.1, "P(|t_5| > 2.015)");
    check_tail(over1, n, 0.01, "P(|t_5| > 4.032)");
}

/// Student-t mixture with slice-sampled nu, 4 trajectories x 3 rows, p = 2.
#[test]
fn geweke_student_t_mixture() {
    let m = StudentTMixture::new(
        &designs(2, 4, 3, 2, 0.0),
        StudentTMixtureSettings::default(),
    )
    .unwrap();
    let r = run(m, 2_000, 31);
    assert!(r.passed(), "{r}");
}

/// Bayesian Lasso spelled with its Laplace prior, 2 trajectories x 4 rows,
/// p = 3.
#[test]
fn geweke_laplace_lasso() {
    let m = LaplaceLasso::new(&designs(4, 2, 4, 3, 0.0), LaplaceLassoSettings::default()).unwrap();
    let r = run(m, 2_000, 32);
    assert!(r.passed(), "{r}");
}

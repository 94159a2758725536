//! Geweke's (2004) joint-distribution test on generated samplers, through the
//! generic adapter `dpmm::testing::geweke::Generated` (no hand-written
//! simulator): the non-mixture Bayesian Lasso, the paper's sparse DP mixture
//! with the exact scheme (proper priors: InvGamma noise, Gamma lambda2, Gamma
//! alpha), and the detection of a deliberately wrong sigma2 conditional (the
//! paper's shape with the -1).
//!
//! Every test: `n` marginal-conditional draws and 2 successive-conditional
//! chains of `n` (batch means, 40 batches), family-wise false-alarm rate
//! alpha = 0.01 by Bonferroni over the model's test functions (threshold
//! `Phi^-1(1 - 0.01 / (2 T))`: 3.29 for T = 10). Fixed seeds: deterministic.
//! Run with `cargo test --release --test macro_geweke -- --nocapture` to see
//! the reports.
//!
//! Power, measured by the ignored `detection_curve` (10 seeds per size; "n"
//! is n marginal draws and 2 chains of n; 4 trajectories x 3 rows, p = 2):
//!
//! | n | sigma2 shape with the -1: rejected, mean max abs z | Laplace scheme, correlated designs |
//! |---|---|---|
//! | 500 | 5/10, 3.3 | 10/10, 7.2 |
//! | 1 000 | 8/10, 4.0 | 10/10, 10.8 |
//! | 2 000 | 10/10, 5.4 | 10/10, 14.5 |
//! | 5 000 | 10/10, 8.4 | 10/10, 22.7 |
//! | 20 000 | 10/10, 16.6 | 10/10, 45.2 |
//!
//! So the wrong sigma2 shape is caught from about 1 000-2 000 draws (well
//! under a second); the Laplace scheme (the new-cluster weight is a lower
//! bound, so K is too small: 1.56 against 1.98 at n = 20 000) from 500.

mod macro_common;

use dpmm::Dataset;
use dpmm::model::{Draw, Model, PlanStep};
use dpmm::testing::geweke::GenerativeModel;
use macro_common::{designs, run};
use rand::Rng;

dpmm::model! {
    /// Bayesian Lasso regression with proper priors.
    pub model ProperLasso {
        hyper a0: f64 = 4.0, b0: f64 = 3.0, a: f64 = 4.0, b: f64 = 2.0;
        data y, x;
        sigma2 ~ InvGamma(a0, b0);
        lambda2 ~ Gamma(a, b);
        tau2[j] ~ Exponential(lambda2 / 2);
        beta[j] ~ Normal(0, sigma2 * tau2[j]);
        y ~ Normal(x * beta, sigma2);
    }
}

dpmm::model! {
    /// The paper's model (MATH.md section 3) with proper priors, exact scheme.
    pub model PaperProper {
        hyper a0: f64 = 3.0, b0: f64 = 2.0, a: f64 = 2.0, b: f64 = 1.0;
        data y, x;
        sigma2 ~ InvGamma(a0, b0);
        lambda2 ~ Gamma(a, b);
        alpha ~ Gamma(2.0, 2.0);
        c[i] ~ DirichletProcess(alpha) {
            tau2[j] ~ Exponential(lambda2 / 2);
            beta[j] ~ Normal(0, sigma2 * tau2[j]);
        }
        y[i] ~ Normal(x[i] * beta[c[i]], sigma2);
        new_cluster = ExactAuxiliary(2);
    }
}

/// Bayesian Lasso, 1 trajectory of 6 rows, p = 2: 20 000 draws, T = 6.
#[test]
fn geweke_lasso_regression() {
    let m = ProperLasso::new(&designs(1, 1, 6, 2, 0.0), ProperLassoSettings::default()).unwrap();
    let r = run(m, 20_000, 3);
    assert!(r.passed(), "{r}");
}

/// The paper's mixture, 4 trajectories x 3 rows, p = 2: 50 000 draws, T = 10.
#[test]
fn geweke_paper_model_exact_scheme() {
    let m = PaperProper::new(&designs(2, 4, 3, 2, 0.0), PaperProperSettings::default()).unwrap();
    let r = run(m, 50_000, 4);
    assert!(r.passed(), "{r}");
}

/// A Jeffreys noise variance is improper: `sample_prior` says so by name.
#[test]
fn improper_prior_is_a_named_error() {
    dpmm::model! {
        model Jeff {
            data y, x;
            sigma2 ~ Jeffreys;
            beta[j] ~ Normal(0, sigma2 * 10.0);
            y ~ Normal(x * beta, sigma2);
        }
    }
    let m = Jeff::new(&designs(1, 1, 4, 2, 0.0), JeffSettings::default()).unwrap();
    let mut rng = <rand::rngs::StdRng as rand::SeedableRng>::seed_from_u64(1);
    let e = m.sample_prior(&mut rng).unwrap_err().to_string();
    assert!(e.contains("`sigma2`") && e.contains("Jeffreys"), "{e}");
}

/// The generated sampler with its sigma2 update replaced by the paper's
/// printed conditional, shape `(N - 1 + K p)/2 + a0` (MATH.md section 4,
/// erratum): every other update is the generated method.
struct PaperShape(PaperProper);

impl Model for PaperShape {
    type State = PaperProperState;
    fn init<R: Rng + ?Sized>(&self, rng: &mut R) -> dpmm::Result<PaperProperState> {
        self.0.init(rng)
    }
    fn sweep<R: Rng + ?Sized>(&self, s: &mut PaperProperState, rng: &mut R) -> dpmm::Result<()> {
        let m = &self.0;
        m.update_c(s, rng)?;
        for k in 0..s.c.k() {
            m.update_beta(s, k, rng)?;
            m.update_tau2(s, k, rng)?;
        }
        let law = m.conditional_sigma2(s)?;
        let wrong = dpmm::dist::InvGamma::new(law.shape() - 0.5, law.scale())?;
        s.sigma2 = dpmm::dist::Dist::draw(&wrong, rng);
        m.update_lambda2(s, rng)?;
        m.update_alpha(s, rng)
    }
    fn log_joint(&self, s: &PaperProperState) -> f64 {
        self.0.log_joint(s)
    }
    fn scalar_names(&self) -> Vec<String> {
        self.0.scalar_names()
    }
    fn record(&self, s: &PaperProperState) -> Draw {
        self.0.record(s)
    }
    fn plan(&self) -> &[PlanStep] {
        self.0.plan()
    }
}

impl GenerativeModel for PaperShape {
    fn sample_prior<R: Rng + ?Sized>(&self, rng: &mut R) -> dpmm::Result<PaperProperState> {
        self.0.sample_prior(rng)
    }
    fn sample_data<R: Rng + ?Sized>(
        &self,
        s: &PaperProperState,
        rng: &mut R,
    ) -> dpmm::Result<Dataset> {
        self.0.sample_data(s, rng)
    }
    fn with_data(&self, data: &Dataset) -> dpmm::Result<Self> {
        Ok(Self(self.0.with_data(data)?))
    }
    fn refresh(&self, s: &mut PaperProperState) -> dpmm::Result<()> {
        GenerativeModel::refresh(&self.0, s)
    }
    fn test_names(&self) -> Vec<String> {
        GenerativeModel::test_names(&self.0)
    }
    fn test_functions(&self, s: &PaperProperState, d: &Dataset) -> Vec<f64> {
        GenerativeModel::test_functions(&self.0, s, d)
    }
}

/// The paper's sigma2 shape (with the -1) is rejected: 20 000 draws, same
/// designs and seed as the passing test above.
#[test]
fn geweke_detects_the_papers_sigma2_shape() {
    let m = PaperProper::new(&designs(2, 4, 3, 2, 0.0), PaperProperSettings::default()).unwrap();
    let r = run(PaperShape(m), 20_000, 4);
    assert!(!r.passed(), "{r}");
}

/// How many draws each bug needs to be detected: 10 seeds per size, the
/// paper's sigma2 shape on independent designs and the Laplace scheme on
/// correlated ones (prints rejections and mean max |z|; run with `cargo test
/// --release --test macro_geweke -- --ignored detection_curve --nocapture`).
#[test]
#[ignore = "slow: run with cargo test --release -- --ignored detection_curve"]
fn detection_curve() {
    let summary = |label: &str, n: usize, zs: &[(bool, f64)]| {
        let rejected = zs.iter().filter(|z| !z.0).count();
        let mean = zs.iter().map(|z| z.1).sum::<f64>() / zs.len() as f64;
        println!("{label} n = {n}: rejected {rejected}/10, mean max |z| {mean:.2}");
    };
    for n in [500, 1_000, 2_000, 5_000, 10_000, 20_000] {
        let shape: Vec<(bool, f64)> = (0..10)
            .map(|seed| {
                let d = designs(2, 4, 3, 2, 0.0);
                let m = PaperProper::new(&d, PaperProperSettings::default()).unwrap();
                let r = run(PaperShape(m), n, 100 + seed);
                (r.passed(), r.max_abs_z())
            })
            .collect();
        let laplace: Vec<(bool, f64)> = (0..10)
            .map(|seed| {
                let d = designs(2, 4, 3, 2, 0.8);
                let m = PaperLaplace::new(&d, PaperLaplaceSettings::default()).unwrap();
                let r = run(m, n, 200 + seed);
                (r.passed(), r.max_abs_z())
            })
            .collect();
        summary("sigma2 shape - 1/2:", n, &shape);
        summary("Laplace scheme:    ", n, &laplace);
    }
}

dpmm::model! {
    /// The paper's own sampler: Algorithm 2 with the Appendix-A Laplace
    /// marginal (a lower bound of q0 unless X'X is diagonal, MATH.md section 5).
    pub model PaperLaplace {
        hyper a0: f64 = 3.0, b0: f64 = 2.0, a: f64 = 2.0, b: f64 = 1.0;
        data y, x;
        sigma2 ~ InvGamma(a0, b0);
        lambda2 ~ Gamma(a, b);
        alpha ~ Gamma(2.0, 2.0);
        c[i] ~ DirichletProcess(alpha) {
            tau2[j] ~ Exponential(lambda2 / 2);
            beta[j] ~ Normal(0, sigma2 * tau2[j]);
        }
        y[i] ~ Normal(x[i] * beta[c[i]], sigma2);
        new_cluster = LaplaceMarginal;
    }
}

/// The paper's Laplace scheme on correlated designs (feature 1 = 0.8 x0 +
/// 0.2 noise) is rejected at 20 000 draws; the exact scheme on the same
/// designs passes at 50 000.
#[test]
fn geweke_detects_the_laplace_scheme() {
    let d = designs(2, 4, 3, 2, 0.8);
    let exact = PaperProper::new(&d, PaperProperSettings::default()).unwrap();
    let r = run(exact, 50_000, 5);
    assert!(r.passed(), "{r}");
    let laplace = PaperLaplace::new(&d, PaperLaplaceSettings::default()).unwrap();
    let r = run(laplace, 20_000, 5);
    assert!(!r.passed(), "{r}");
}

//! Geweke's (2004) joint-distribution test of a whole Gibbs sampler.
//!
//! J. Geweke, "Getting it right: joint distribution tests of posterior
//! simulators", JASA 99 (2004), 799-804. Two simulators of the joint law
//! `p(theta, y)` of parameters and data are compared:
//!
//! - the *marginal-conditional* simulator draws `theta ~ p(theta)` and
//!   `y ~ p(y | theta)` independently, `M` times;
//! - the *successive-conditional* simulator alternates one sweep of the
//!   sampler under test, `theta ~ K(theta, . | y)`, with a fresh
//!   `y ~ p(y | theta)`, `N` times.
//!
//! If the sampler leaves `p(theta | y)` invariant, both have the stationary
//! law `p(theta, y)`, so every test function `g(theta, y)` has the same mean
//! under both. For each `g` the z-score is
//! `(mean_MC - mean_SC) / sqrt(se_MC^2 + se_SC^2)`, with `se_MC` the iid
//! standard error and `se_SC` from batch means of the successive chain
//! (Flegal & Jones 2010, "Batch means and spectral variance estimators in
//! MCMC", Ann. Statist. 38). The verdict rejects when any `|z|` exceeds the
//! Bonferroni threshold `Phi^-1(1 - alpha / (2 T))` for `T` test functions,
//! so the family-wise false-alarm rate is at most `alpha` (asymptotically).
//!
//! The priors must be proper (MATH.md section 8): replace a Jeffreys prior by
//! an inverse gamma and fix or bound anything improper.
//!
//! # Power, measured
//! (Tests `geweke_conjugate` and `geweke_sparse`; "n draws" means n
//! marginal draws and two successive chains of n/2.)
//! - Normal mean and variance, 5 observations, variance shape off by 1/2:
//!   rejected in 8/10 seeds at n = 1 000, 10/10 from n = 5 000 (mean max
//!   `|z|` 7.6); the exact sampler passed 69/70 runs (nominal 99%).
//! - [`SparseDpmm`](crate::sparse::SparseDpmm), 4 trajectories x 5 rows,
//!   `p = 2`, the paper's sigma2 shape `(N - 1 + K p)/2`: rejected 6/10 at
//!   n = 2 000 and 10/10 from n = 5 000 (mean max `|z|` 5.5; 13.2 at 40 000);
//!   the exact scheme passes at 40 000 and 200 000.
//! - Standard errors matter: with iid standard errors for the successive
//!   chain instead of batch means, the *correct* sparse sampler is rejected
//!   (max `|z|` 5.4 at n = 40 000).
//!
//! ```
//! use dpmm_core::testing::geweke::{GewekeConfig, geweke_test};
//! # use dpmm_core::testing::geweke::doc_example::NormalMean;
//! // NormalMean: mu ~ N(0, 1), y_j | mu ~ N(mu, 1), j = 1..3, with its exact Gibbs step.
//! let report = geweke_test(&NormalMean, &GewekeConfig::new().marginal(4000).successive(4000).seed(1)).unwrap();
//! assert!(report.passed(), "{report}");
//! ```

use crate::chain::{splitmix64, stream};
use crate::error::{DpmmError, Result};
use crate::model::Model;
use rand::Rng;
use rayon::prelude::*;
use statrs::distribution::{ContinuousCDF, Normal};

/// A model that can simulate its own parameters and data, for Geweke's test
/// and for simulation-based calibration ([`super::sbc`]).
///
/// It is a separate object from the sampler so it can be implemented for any
/// sampler type, in any crate: [`JointModel::sampler`] builds the sampler under
/// test for given data.
pub trait JointModel: Sync {
    /// The sampler under test.
    type Sampler: Model;
    /// A data set (for example the response vectors; fixed designs live in `self`).
    type Data: Clone + Send;

    /// Draw `(theta, y)` from the joint prior: `theta ~ p(theta)`,
    /// `y ~ p(y | theta)`.
    fn sample_prior<R: Rng + ?Sized>(
        &self,
        rng: &mut R,
    ) -> Result<(<Self::Sampler as Model>::State, Self::Data)>;

    /// Draw `y ~ p(y | theta)`.
    fn sample_data<R: Rng + ?Sized>(
        &self,
        state: &<Self::Sampler as Model>::State,
        rng: &mut R,
    ) -> Result<Self::Data>;

    /// The sampler targeting `p(theta | y)` for data `y`.
    fn sampler(&self, data: &Self::Data) -> Result<Self::Sampler>;

    /// Names of the test functions.
    fn test_names(&self) -> Vec<String>;

    /// Values of the test functions `g(theta, y)`, in [`JointModel::test_names`]
    /// order. They must have finite variance under the prior (for example
    /// parameters and their squares when their fourth moments exist, or
    /// logs of scale parameters).
    fn test_functions(
        &self,
        state: &<Self::Sampler as Model>::State,
        data: &Self::Data,
    ) -> Vec<f64>;
}

/// Settings of [`geweke_test`].
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct GewekeConfig {
    /// Draws of the marginal-conditional simulator.
    pub marginal: usize,
    /// Kept draws of each successive-conditional chain.
    pub successive: usize,
    /// Successive-conditional chains run in parallel (their draws are pooled).
    pub chains: usize,
    /// Discarded initial steps of each successive chain (it starts from a
    /// prior draw, so it is stationary from the start; burn-in is optional).
    pub burn_in: usize,
    /// Keep every `thin`-th step of the successive chains.
    pub thin: usize,
    /// Batches per successive chain for the batch-means standard error.
    pub batches: usize,
    /// Family-wise false-alarm rate (Bonferroni over the test functions).
    pub alpha: f64,
    /// Master seed.
    pub seed: u64,
}

impl Default for GewekeConfig {
    /// 10 000 marginal draws, 2 successive chains of 10 000, no burn-in or
    /// thinning, 40 batches, alpha = 0.01, seed 0.
    fn default() -> Self {
        Self {
            marginal: 10_000,
            successive: 10_000,
            chains: 2,
            burn_in: 0,
            thin: 1,
            batches: 40,
            alpha: 0.01,
            seed: 0,
        }
    }
}

impl GewekeConfig {
    /// The defaults.
    #[must_use]
    pub fn new() -> Self {
        Self::default()
    }
    /// Set the number of marginal-conditional draws.
    #[must_use]
    pub fn marginal(mut self, n: usize) -> Self {
        self.marginal = n;
        self
    }
    /// Set the kept draws per successive-conditional chain.
    #[must_use]
    pub fn successive(mut self, n: usize) -> Self {
        self.successive = n;
        self
    }
    /// Set the number of successive-conditional chains.
    #[must_use]
    pub fn chains(mut self, n: usize) -> Self {
        self.chains = n;
        self
    }
    /// Set the burn-in of each successive chain.
    #[must_use]
    pub fn burn_in(mut self, n: usize) -> Self {
        self.burn_in = n;
        self
    }
    /// Set the thinning of the successive chains.
    #[must_use]
    pub fn thin(mut self, n: usize) -> Self {
        self.thin = n;
        self
    }
    /// Set the number of batches per successive chain.
    #[must_use]
    pub fn batches(mut self, n: usize) -> Self {
        self.batches = n;
        self
    }
    /// Set the family-wise false-alarm rate.
    #[must_use]
    pub fn alpha(mut self, a: f64) -> Self {
        self.alpha = a;
        self
    }
    /// Set the seed.
    #[must_use]
    pub fn seed(mut self, s: u64) -> Self {
        self.seed = s;
        self
    }

    fn validate(&self) -> Result<()> {
        if self.marginal < 2 || self.chains == 0 || self.thin == 0 {
            return Err(DpmmError::Config(
                "Geweke test needs >= 2 marginal draws, >= 1 chain and thin >= 1".into(),
            ));
        }
        if self.batches < 2 || self.successive < 2 * self.batches {
            return Err(DpmmError::Config(format!(
                "Geweke test needs >= 2 batches of >= 2 draws ({} draws, {} batches)",
                self.successive, self.batches
            )));
        }
        if !(self.alpha > 0.0 && self.alpha < 1.0) {
            return Err(DpmmError::invalid("alpha", self.alpha, "must be in (0, 1)"));
        }
        Ok(())
    }
}

/// One test function's comparison.
#[derive(Debug, Clone, PartialEq)]
pub struct GewekeStat {
    /// Name of the test function.
    pub name: String,
    /// Mean under the marginal-conditional simulator.
    pub mean_marginal: f64,
    /// Its standard error (iid).
    pub se_marginal: f64,
    /// Mean under the successive-conditional simulator.
    pub mean_successive: f64,
    /// Its standard error (batch means).
    pub se_successive: f64,
    /// `(mean_marginal - mean_successive) / sqrt(se_marginal^2 + se_successive^2)`.
    pub z: f64,
    /// Two-sided p-value `2 (1 - Phi(|z|))`, not adjusted.
    pub p_value: f64,
}

/// Result of [`geweke_test`].
#[derive(Debug, Clone, PartialEq)]
pub struct GewekeReport {
    /// One entry per test function.
    pub stats: Vec<GewekeStat>,
    /// Family-wise false-alarm rate.
    pub alpha: f64,
    /// Bonferroni threshold on `|z|`: `Phi^-1(1 - alpha / (2 T))`.
    pub threshold: f64,
    /// Settings used.
    pub config: GewekeConfig,
}

impl GewekeReport {
    /// Whether every `|z|` is below the threshold (the sampler is not
    /// rejected at family-wise level `alpha`).
    #[must_use]
    pub fn passed(&self) -> bool {
        self.stats.iter().all(|s| s.z.abs() < self.threshold)
    }
    /// The largest `|z|`.
    #[must_use]
    pub fn max_abs_z(&self) -> f64 {
        self.stats.iter().map(|s| s.z.abs()).fold(0.0, f64::max)
    }
    /// Bonferroni-adjusted p-value of the whole test: `min(1, T min_t p_t)`.
    #[must_use]
    pub fn p_value(&self) -> f64 {
        let t = self.stats.len() as f64;
        let min = self.stats.iter().map(|s| s.p_value).fold(1.0, f64::min);
        (t * min).min(1.0)
    }
}

impl std::fmt::Display for GewekeReport {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        writeln!(
            f,
            "Geweke joint-distribution test: {} (max |z| {:.2}, threshold {:.2} at family-wise alpha {}, adjusted p {:.3e})",
            if self.passed() { "passed" } else { "REJECTED" },
            self.max_abs_z(),
            self.threshold,
            self.alpha,
            self.p_value()
        )?;
        writeln!(
            f,
            "  marginal draws {}, successive {} x {} (thin {})",
            self.config.marginal, self.config.chains, self.config.successive, self.config.thin
        )?;
        for s in &self.stats {
            writeln!(
                f,
                "  {:<16} MC {:>12.5} ± {:<10.5} SC {:>12.5} ± {:<10.5} z {:>7.2}",
                s.name, s.mean_marginal, s.se_marginal, s.mean_successive, s.se_successive, s.z
            )?;
        }
        Ok(())
    }
}

/// The values of `T` test functions over many draws, as running sums.
fn check_values(names: usize, values: &[f64], context: &str) -> Result<()> {
    if values.len() != names {
        return Err(DpmmError::DimensionMismatch {
            trajectory: "-".into(),
            field: format!("test functions ({context})"),
            expected: names,
            got: values.len(),
        });
    }
    if let Some((i, v)) = values.iter().enumerate().find(|(_, v)| !v.is_finite()) {
        return Err(DpmmError::Numerical {
            context: format!("test function {i} = {v} ({context})"),
        });
    }
    Ok(())
}

/// Draws of the marginal-conditional simulator (parallel, one stream per draw).
pub fn marginal_draws<J: JointModel>(model: &J, n: usize, seed: u64) -> Result<Vec<Vec<f64>>> {
    let t = model.test_names().len();
    let mc_seed = splitmix64(seed ^ 0x4D41_5247_494E_414C); // "MARGINAL"
    (0..n)
        .into_par_iter()
        .map(|i| {
            let mut rng = stream(mc_seed, 0, i);
            let (theta, y) = model.sample_prior(&mut rng)?;
            let g = model.test_functions(&theta, &y);
            check_values(t, &g, &format!("marginal draw {i}"))?;
            Ok(g)
        })
        .collect()
}

/// Kept draws of one successive-conditional chain (`chain` selects its stream).
pub fn successive_draws<J: JointModel>(
    model: &J,
    config: &GewekeConfig,
    chain: usize,
) -> Result<Vec<Vec<f64>>> {
    let t = model.test_names().len();
    let (mut theta, mut y) = model.sample_prior(&mut stream(config.seed, chain, 0))?;
    let steps = config.burn_in + config.successive * config.thin;
    let mut out = Vec::with_capacity(config.successive);
    for step in 1..=steps {
        let mut rng = stream(config.seed, chain, step);
        let sampler = model.sampler(&y)?;
        sampler.sweep(&mut theta, &mut rng)?;
        y = model.sample_data(&theta, &mut rng)?;
        if step > config.burn_in && (step - config.burn_in) % config.thin == 0 {
            let g = model.test_functions(&theta, &y);
            check_values(t, &g, &format!("successive chain {chain}, step {step}"))?;
            out.push(g);
        }
    }
    Ok(out)
}

fn mean_var(xs: impl Iterator<Item = f64> + Clone) -> (f64, f64) {
    let n = xs.clone().count() as f64;
    let m = xs.clone().sum::<f64>() / n;
    let v = xs.map(|x| (x - m).powi(2)).sum::<f64>() / (n - 1.0);
    (m, v)
}

/// Mean and its batch-means variance for one chain of one test function.
fn batch_means(x: &[f64], batches: usize) -> (f64, f64) {
    let size = x.len() / batches;
    let used = &x[..size * batches];
    let means: Vec<f64> = used
        .chunks(size)
        .map(|b| b.iter().sum::<f64>() / size as f64)
        .collect();
    let (m, v) = mean_var(means.iter().copied());
    (m, v / batches as f64)
}

/// Compare the two simulators from their draws (rows: draws; columns: test
/// functions). Exposed so a user can run the simulators themselves.
pub fn compare(
    names: &[String],
    marginal: &[Vec<f64>],
    successive: &[Vec<Vec<f64>>],
    config: &GewekeConfig,
) -> Result<GewekeReport> {
    let t = names.len();
    if t == 0 {
        return Err(DpmmError::Empty {
            what: "no test functions".into(),
        });
    }
    let normal = Normal::standard();
    let threshold = normal.inverse_cdf(1.0 - config.alpha / (2.0 * t as f64));
    let mut stats = Vec::with_capacity(t);
    for (j, name) in names.iter().enumerate() {
        let (mm, vm) = mean_var(marginal.iter().map(|g| g[j]));
        let se_m = (vm / marginal.len() as f64).sqrt();
        let per_chain: Vec<(f64, f64)> = successive
            .iter()
            .map(|c| {
                let x: Vec<f64> = c.iter().map(|g| g[j]).collect();
                batch_means(&x, config.batches)
            })
            .collect();
        let c = per_chain.len() as f64;
        let ms = per_chain.iter().map(|p| p.0).sum::<f64>() / c;
        let se_s = (per_chain.iter().map(|p| p.1).sum::<f64>() / (c * c)).sqrt();
        let se = (se_m * se_m + se_s * se_s).sqrt();
        let z = if se > 0.0 {
            (mm - ms) / se
        } else if mm == ms {
            0.0
        } else {
            f64::INFINITY
        };
        stats.push(GewekeStat {
            name: name.clone(),
            mean_marginal: mm,
            se_marginal: se_m,
            mean_successive: ms,
            se_successive: se_s,
            z,
            p_value: 2.0 * (1.0 - normal.cdf(z.abs())),
        });
    }
    Ok(GewekeReport {
        stats,
        alpha: config.alpha,
        threshold,
        config: *config,
    })
}

/// Run Geweke's joint-distribution test of `model`'s sampler (see the module
/// doc). Deterministic for a given seed, whatever the thread count.
pub fn geweke_test<J: JointModel>(model: &J, config: &GewekeConfig) -> Result<GewekeReport> {
    config.validate()?;
    let names = model.test_names();
    let (marginal, successive) = rayon::join(
        || marginal_draws(model, config.marginal, config.seed),
        || {
            (0..config.chains)
                .into_par_iter()
                .map(|c| successive_draws(model, config, c))
                .collect::<Result<Vec<_>>>()
        },
    );
    compare(&names, &marginal?, &successive?, config)
}

/// First and second moments of a vector of scalars, `[x_1..x_k, x_1^2..x_k^2]`,
/// the usual test functions (with names from [`moment_names`]).
#[must_use]
pub fn moments(x: &[f64]) -> Vec<f64> {
    x.iter().copied().chain(x.iter().map(|v| v * v)).collect()
}

/// Names matching [`moments`]: `[n_1..n_k, n_1^2..n_k^2]`.
#[must_use]
pub fn moment_names(names: &[&str]) -> Vec<String> {
    names
        .iter()
        .map(|n| n.to_string())
        .chain(names.iter().map(|n| format!("{n}^2")))
        .collect()
}

#[doc(hidden)]
/// A conjugate toy model for the doctests of this module.
pub mod doc_example {
    use super::JointModel;
    use crate::model::{Draw, Model, PlanStep};
    use rand::Rng;
    use rand_distr::{Distribution, StandardNormal};

    /// `mu ~ N(0, 1)`, `y_j | mu ~ N(mu, 1)` for `j = 1..3`.
    #[derive(Debug, Clone, Copy)]
    pub struct NormalMean;

    /// The sampler for given data: exact draw of `mu | y ~ N(sum y / 4, 1/4)`.
    #[derive(Debug, Clone)]
    pub struct NormalMeanSampler(pub Vec<f64>);

    impl Model for NormalMeanSampler {
        type State = f64;
        fn init<R: Rng + ?Sized>(&self, _: &mut R) -> crate::Result<f64> {
            Ok(0.0)
        }
        fn sweep<R: Rng + ?Sized>(&self, mu: &mut f64, rng: &mut R) -> crate::Result<()> {
            let z: f64 = StandardNormal.sample(rng);
            *mu = self.0.iter().sum::<f64>() / 4.0 + 0.5 * z;
            Ok(())
        }
        fn log_joint(&self, mu: &f64) -> f64 {
            -0.5 * mu * mu - 0.5 * self.0.iter().map(|y| (y - mu).powi(2)).sum::<f64>()
        }
        fn scalar_names(&self) -> Vec<String> {
            vec!["mu".into()]
        }
        fn record(&self, mu: &f64) -> Draw {
            Draw {
                scalars: vec![*mu],
                ..Draw::default()
            }
        }
        fn plan(&self) -> &[PlanStep] {
            &[]
        }
    }

    impl JointModel for NormalMean {
        type Sampler = NormalMeanSampler;
        type Data = Vec<f64>;
        fn sample_prior<R: Rng + ?Sized>(&self, rng: &mut R) -> crate::Result<(f64, Vec<f64>)> {
            let mu: f64 = StandardNormal.sample(rng);
            Ok((mu, self.sample_data(&mu, rng)?))
        }
        fn sample_data<R: Rng + ?Sized>(&self, mu: &f64, rng: &mut R) -> crate::Result<Vec<f64>> {
            Ok((0..3)
                .map(|_| {
                    let z: f64 = StandardNormal.sample(rng);
                    mu + z
                })
                .collect())
        }
        fn sampler(&self, data: &Vec<f64>) -> crate::Result<NormalMeanSampler> {
            Ok(NormalMeanSampler(data.clone()))
        }
        fn test_names(&self) -> Vec<String> {
            super::moment_names(&["mu"])
        }
        fn test_functions(&self, mu: &f64, _: &Vec<f64>) -> Vec<f64> {
            super::moments(&[*mu])
        }
    }
}

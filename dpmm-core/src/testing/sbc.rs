//! Simulation-based calibration (Talts, Betancourt, Simpson, Vehtari &
//! Gelman 2018, "Validating Bayesian inference algorithms with
//! simulation-based calibration", arXiv:1804.06788).
//!
//! Repeat `R` times: draw `(theta*, y) ~ p(theta, y)` with
//! [`JointModel::sample_prior`]; run the sampler on `y` from its own
//! [`Model::init`] for `burn_in` sweeps, then keep `L` draws, one every
//! `thin` sweeps; record the rank of `g(theta*, y)` among the `L` values
//! `g(theta_l, y)` for each test function `g`. If the sampler draws from
//! `p(theta | y)` (and thinning has made its draws close to independent), each
//! rank is uniform on `{0, ..., L}`: `theta*` and the `theta_l` are
//! exchangeable given `y`. Ties (discrete quantities such as `K`) are broken
//! uniformly at random, which keeps the rank uniform.
//!
//! Uniformity is tested per test function with Pearson's chi-square on the
//! ranks grouped into `B` equal bins (`B` divides `L + 1`), `B - 1` degrees of
//! freedom; the verdict rejects when any p-value is below `alpha / T`
//! (Bonferroni), so the family-wise false-alarm rate is at most `alpha` (for
//! independent draws; positive autocorrelation left after thinning makes ranks
//! pile up at the ends and can cause false alarms, so thin generously).
//!
//! ```
//! use dpmm_core::testing::sbc::{SbcConfig, sbc};
//! # use dpmm_core::testing::geweke::doc_example::NormalMean;
//! let cfg = SbcConfig::new().replicates(400).draws(19).bins(5).seed(3);
//! let report = sbc(&NormalMean, &cfg).unwrap();
//! assert!(report.passed(), "{report}");
//! ```

use super::geweke::JointModel;
use crate::chain::{splitmix64, stream};
use crate::error::{DpmmError, Result};
use crate::model::Model;
use rand::RngExt;
use rayon::prelude::*;
use statrs::distribution::{ChiSquared, ContinuousCDF};

/// Settings of [`sbc`].
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SbcConfig {
    /// Number of simulated data sets `R`.
    pub replicates: usize,
    /// Posterior draws per data set `L` (ranks run over `0..=L`).
    pub draws: usize,
    /// Sweeps discarded after [`Model::init`].
    pub burn_in: usize,
    /// Keep one sweep in `thin`.
    pub thin: usize,
    /// Bins of the chi-square test (must divide `L + 1`).
    pub bins: usize,
    /// Family-wise false-alarm rate (Bonferroni over test functions).
    pub alpha: f64,
    /// Master seed.
    pub seed: u64,
}

impl Default for SbcConfig {
    /// 1000 replicates, 99 draws, 100 burn-in sweeps, thin 5, 20 bins,
    /// alpha = 0.01, seed 0.
    fn default() -> Self {
        Self {
            replicates: 1000,
            draws: 99,
            burn_in: 100,
            thin: 5,
            bins: 20,
            alpha: 0.01,
            seed: 0,
        }
    }
}

impl SbcConfig {
    /// The defaults.
    #[must_use]
    pub fn new() -> Self {
        Self::default()
    }
    /// Set the number of replicates.
    #[must_use]
    pub fn replicates(mut self, n: usize) -> Self {
        self.replicates = n;
        self
    }
    /// Set the number of posterior draws per replicate.
    #[must_use]
    pub fn draws(mut self, n: usize) -> Self {
        self.draws = n;
        self
    }
    /// Set the burn-in.
    #[must_use]
    pub fn burn_in(mut self, n: usize) -> Self {
        self.burn_in = n;
        self
    }
    /// Set the thinning.
    #[must_use]
    pub fn thin(mut self, n: usize) -> Self {
        self.thin = n;
        self
    }
    /// Set the number of bins.
    #[must_use]
    pub fn bins(mut self, n: usize) -> Self {
        self.bins = n;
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
        if self.replicates == 0 || self.draws == 0 || self.thin == 0 {
            return Err(DpmmError::Config(
                "SBC needs replicates, draws and thin >= 1".into(),
            ));
        }
        if self.bins < 2 || !(self.draws + 1).is_multiple_of(self.bins) {
            return Err(DpmmError::Config(format!(
                "SBC bins ({}) must be >= 2 and divide draws + 1 ({})",
                self.bins,
                self.draws + 1
            )));
        }
        if !(self.alpha > 0.0 && self.alpha < 1.0) {
            return Err(DpmmError::invalid("alpha", self.alpha, "must be in (0, 1)"));
        }
        Ok(())
    }
}

/// Rank histogram and uniformity test of one test function.
#[derive(Debug, Clone, PartialEq)]
pub struct SbcStat {
    /// Name of the test function.
    pub name: String,
    /// Counts of ranks per bin.
    pub counts: Vec<usize>,
    /// Pearson's chi-square statistic.
    pub chi2: f64,
    /// Its p-value (`B - 1` degrees of freedom), not adjusted.
    pub p_value: f64,
}

/// Result of [`sbc`].
#[derive(Debug, Clone, PartialEq)]
pub struct SbcReport {
    /// One entry per test function.
    pub stats: Vec<SbcStat>,
    /// The ranks, `ranks[r][t]` for replicate `r` and test function `t`.
    pub ranks: Vec<Vec<usize>>,
    /// Settings used.
    pub config: SbcConfig,
}

impl SbcReport {
    /// Whether no p-value is below `alpha / T`.
    #[must_use]
    pub fn passed(&self) -> bool {
        let t = self.stats.len() as f64;
        self.stats
            .iter()
            .all(|s| s.p_value >= self.config.alpha / t)
    }
    /// Bonferroni-adjusted p-value `min(1, T min_t p_t)`.
    #[must_use]
    pub fn p_value(&self) -> f64 {
        let t = self.stats.len() as f64;
        (t * self.stats.iter().map(|s| s.p_value).fold(1.0, f64::min)).min(1.0)
    }
}

impl std::fmt::Display for SbcReport {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        writeln!(
            f,
            "SBC: {} (adjusted p {:.3e}, family-wise alpha {}; {} replicates, {} draws, thin {})",
            if self.passed() { "passed" } else { "REJECTED" },
            self.p_value(),
            self.config.alpha,
            self.config.replicates,
            self.config.draws,
            self.config.thin
        )?;
        for s in &self.stats {
            writeln!(
                f,
                "  {:<16} chi2 {:>8.2} p {:.3e} counts {:?}",
                s.name, s.chi2, s.p_value, s.counts
            )?;
        }
        Ok(())
    }
}

/// The ranks of one replicate.
fn replicate<J: JointModel>(model: &J, config: &SbcConfig, r: usize) -> Result<Vec<usize>> {
    let seed = splitmix64(config.seed ^ 0x5342_4353_4243_5342);
    let mut rng = stream(seed, r, 0);
    let (truth, y) = model.sample_prior(&mut rng)?;
    let g_true = model.test_functions(&truth, &y);
    let t = g_true.len();
    let sampler = model.sampler(&y)?;
    let mut state = sampler.init(&mut rng)?;
    let mut less = vec![0usize; t];
    let mut ties = vec![0usize; t];
    let sweeps = config.burn_in + config.draws * config.thin;
    for s in 1..=sweeps {
        sampler.sweep(&mut state, &mut stream(seed, r, s))?;
        if s > config.burn_in && (s - config.burn_in).is_multiple_of(config.thin) {
            let g = model.test_functions(&state, &y);
            if g.len() != t {
                return Err(DpmmError::DimensionMismatch {
                    trajectory: "-".into(),
                    field: format!("test functions of replicate {r}"),
                    expected: t,
                    got: g.len(),
                });
            }
            for j in 0..t {
                if !g[j].is_finite() {
                    return Err(DpmmError::Numerical {
                        context: format!("SBC replicate {r}, sweep {s}: test function {j}"),
                    });
                }
                if g[j] < g_true[j] {
                    less[j] += 1;
                } else if g[j] == g_true[j] {
                    ties[j] += 1;
                }
            }
        }
    }
    let mut tie_rng = stream(seed, r, sweeps + 1);
    Ok(less
        .iter()
        .zip(&ties)
        .map(|(&l, &e)| l + tie_rng.random_range(0..=e))
        .collect())
}

/// Chi-square uniformity test of ranks in `0..=draws` grouped into `bins`.
pub fn rank_uniformity(
    ranks: &[usize],
    draws: usize,
    bins: usize,
) -> Result<(Vec<usize>, f64, f64)> {
    if bins < 2 || !(draws + 1).is_multiple_of(bins) || ranks.is_empty() {
        return Err(DpmmError::Config(format!(
            "rank uniformity needs ranks and bins ({bins}) dividing draws + 1 ({})",
            draws + 1
        )));
    }
    let width = (draws + 1) / bins;
    let mut counts = vec![0usize; bins];
    for &r in ranks {
        if r > draws {
            return Err(DpmmError::Config(format!("rank {r} above {draws}")));
        }
        counts[r / width] += 1;
    }
    let expected = ranks.len() as f64 / bins as f64;
    let chi2: f64 = counts
        .iter()
        .map(|&c| (c as f64 - expected).powi(2) / expected)
        .sum();
    let dist = ChiSquared::new((bins - 1) as f64)
        .map_err(|_| DpmmError::Config("chi-square degrees of freedom".into()))?;
    Ok((counts, chi2, 1.0 - dist.cdf(chi2)))
}

/// Run simulation-based calibration of `model`'s sampler (see the module
/// doc). Replicates run in parallel; results do not depend on the thread count.
pub fn sbc<J: JointModel>(model: &J, config: &SbcConfig) -> Result<SbcReport> {
    config.validate()?;
    let names = model.test_names();
    let ranks: Vec<Vec<usize>> = (0..config.replicates)
        .into_par_iter()
        .map(|r| replicate(model, config, r))
        .collect::<Result<_>>()?;
    if let Some((r, v)) = ranks
        .iter()
        .enumerate()
        .find(|(_, v)| v.len() != names.len())
    {
        return Err(DpmmError::DimensionMismatch {
            trajectory: "-".into(),
            field: format!("test functions of replicate {r}"),
            expected: names.len(),
            got: v.len(),
        });
    }
    let mut stats = Vec::with_capacity(names.len());
    for (j, name) in names.iter().enumerate() {
        let col: Vec<usize> = ranks.iter().map(|r| r[j]).collect();
        let (counts, chi2, p_value) = rank_uniformity(&col, config.draws, config.bins)?;
        stats.push(SbcStat {
            name: name.clone(),
            counts,
            chi2,
            p_value,
        });
    }
    Ok(SbcReport {
        stats,
        ranks,
        config: *config,
    })
}

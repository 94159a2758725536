//! Monte Carlo estimate of the marginal under the Laplace prior, with its
//! standard error (for tests).
//!
//! Two unbiased estimators of `q0 = E[N(Y | X beta, sigma2 I)]` under the
//! prior `beta_j ~ Laplace(0, sigma / lambda)` iid (paper Eq. 3):
//! - [`MonteCarloMarginal::estimate`]: simple Monte Carlo over prior draws of
//!   `beta` (MATH.md section 8);
//! - [`MonteCarloMarginal::estimate_scale_mixture`]: the Gaussian scale-mixture
//!   identity `q0 = E_{tau2}[N(Y | 0, sigma2 (I + X D X'))]`,
//!   `tau2_j ~ Exponential(lambda2 / 2)` (MATH.md sections 3 and 6), with
//!   `beta` integrated exactly given `tau2`: a Rao-Blackwellised estimator with
//!   much smaller variance, usable as "the truth" at `p` in the tens.
//!
//! Both average in log space (log-sum-exp) and report the delta-method
//! standard error of the log estimate, `sd(w) / (mean(w) sqrt(N))` with `w`
//! the likelihood ratios to the largest term. Deterministic given the seed.

use super::{AuxiliaryScales, BaseParams, GaussianWorkspace};
use crate::data::SuffStats;
use crate::error::{DpmmError, Result, positive};
use nalgebra::DVector;
use rand::rngs::StdRng;
use rand::{RngExt, SeedableRng};
use rand_distr::{Distribution, Exp1};

/// A Monte Carlo estimate of `log q0` with the standard error of the estimate
/// (on the log scale, by the delta method).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct McEstimate {
    /// Estimated `log q0`.
    pub ln_value: f64,
    /// Standard error of `ln_value`.
    pub std_error: f64,
}

impl McEstimate {
    /// Log-mean-exp of `ln_w` with the delta-method standard error.
    /// `ln_w` must hold at least 2 values, none NaN.
    pub fn from_ln_weights(ln_w: &[f64]) -> Result<Self> {
        if ln_w.len() < 2 {
            return Err(DpmmError::invalid(
                "Monte Carlo draws",
                ln_w.len() as f64,
                "need at least 2",
            ));
        }
        let max = ln_w.iter().copied().fold(f64::NEG_INFINITY, f64::max);
        if !max.is_finite() || ln_w.iter().any(|v| v.is_nan()) {
            return Err(DpmmError::Numerical {
                context: "Monte Carlo marginal: log weights".into(),
            });
        }
        let n = ln_w.len() as f64;
        let mean = ln_w.iter().map(|l| (l - max).exp()).sum::<f64>() / n;
        let var = ln_w
            .iter()
            .map(|l| ((l - max).exp() - mean).powi(2))
            .sum::<f64>()
            / (n - 1.0);
        Ok(Self {
            ln_value: max + mean.ln(),
            std_error: var.sqrt() / (mean * n.sqrt()),
        })
    }
}

/// `log E_{beta ~ Laplace prior}[N(Y | X beta, sigma2 I)]` by simple Monte Carlo.
///
/// The prior is `beta_j ~ Laplace(0, sigma / lambda)` iid, `lambda = sqrt(lambda2)`
/// (paper Eq. 3). Each draw costs `O(p^2)` (the likelihood from [`SuffStats`]).
/// Simple Monte Carlo is only efficient when the likelihood is not much more
/// concentrated than the prior (small `n`, small `p`); check `std_error`.
///
/// ```
/// use dpmm_core::marginal::{BaseParams, MonteCarloMarginal};
/// use dpmm_core::data::LinearSystem;
/// use nalgebra::{DMatrix, DVector};
/// let s = LinearSystem::new("t", DVector::from_vec(vec![0.3]),
///                           DMatrix::from_row_slice(1, 1, &[1.0])).unwrap().suff_stats();
/// let mc = MonteCarloMarginal { draws: 10_000, seed: 7 };
/// let est = mc.estimate(&s, &BaseParams { sigma2: 1.0, lambda2: 1.0 }).unwrap();
/// assert!(est.std_error < 0.05);
/// assert_eq!(est, mc.estimate(&s, &BaseParams { sigma2: 1.0, lambda2: 1.0 }).unwrap());
/// ```
#[derive(Debug, Clone, Copy)]
pub struct MonteCarloMarginal {
    /// Number of prior draws.
    pub draws: usize,
    /// Seed of the estimator's own RNG.
    pub seed: u64,
}

impl MonteCarloMarginal {
    /// The estimate under the Laplace prior at `params`.
    pub fn estimate(&self, stats: &SuffStats, params: &BaseParams) -> Result<McEstimate> {
        let s2 = positive("sigma2", params.sigma2)?;
        let lambda2 = positive("lambda2", params.lambda2)?;
        let scale = (s2 / lambda2).sqrt();
        let mut rng = StdRng::seed_from_u64(self.seed);
        let mut beta = DVector::zeros(stats.p());
        let mut ln_w = Vec::with_capacity(self.draws);
        for _ in 0..self.draws {
            for b in beta.iter_mut() {
                let e: f64 = Exp1.sample(&mut rng);
                *b = if rng.random::<bool>() {
                    scale * e
                } else {
                    -scale * e
                };
            }
            ln_w.push(stats.ln_likelihood(&beta, s2));
        }
        McEstimate::from_ln_weights(&ln_w)
    }

    /// The same `log q0` through the scale-mixture identity: average over
    /// `tau2_j ~ Exponential(rate lambda2 / 2)` of the exact Gaussian marginal
    /// [`super::gaussian::ln_marginal_diag`]. Each draw costs `O(p^3/3)`; the
    /// variance is far smaller than [`MonteCarloMarginal::estimate`]'s because
    /// `beta` is integrated exactly.
    pub fn estimate_scale_mixture(
        &self,
        stats: &SuffStats,
        params: &BaseParams,
    ) -> Result<McEstimate> {
        positive("sigma2", params.sigma2)?;
        positive("lambda2", params.lambda2)?;
        let p = stats.p();
        let aux = AuxiliaryScales { p };
        let mut ws = GaussianWorkspace::new(p);
        let mut rng = StdRng::seed_from_u64(self.seed);
        let mut tau2 = DVector::zeros(p);
        let mut ln_w = Vec::with_capacity(self.draws);
        for _ in 0..self.draws {
            aux.draw_scales(params, &mut rng, &mut tau2);
            ln_w.push(aux.ln_weight(stats, &tau2, params, &mut ws)?);
        }
        McEstimate::from_ln_weights(&ln_w)
    }
}

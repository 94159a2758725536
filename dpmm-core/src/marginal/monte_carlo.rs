//! Monte Carlo estimate of the marginal under the Laplace prior, with its
//! standard error (for tests).
//!
//! SKELETON: body by the module owner.

use super::BaseParams;
use crate::data::SuffStats;
use crate::error::Result;

/// A Monte Carlo estimate of `log q0` with the standard error of the estimate
/// (on the log scale, by the delta method).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct McEstimate {
    /// Estimated `log q0`.
    pub ln_value: f64,
    /// Standard error of `ln_value`.
    pub std_error: f64,
}

/// `log E_{beta ~ Laplace prior}[N(Y | X beta, sigma2 I)]` by simple Monte Carlo.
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
        let _ = (stats, params);
        todo!()
    }
}

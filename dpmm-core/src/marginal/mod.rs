//! Marginal plug-ins: what a trajectory is worth to a cluster that does not
//! exist yet (the conjugacy-breaking piece of the model).
//!
//! All plug-ins work on [`SuffStats`], so they serve any linear representation.
//! - [`LaplaceMarginal`]: the paper's Appendix A closed form, in log space.
//!   Exact only for orthogonal designs; a lower bound otherwise (MATH.md section 5).
//! - [`gaussian`]: exact marginal under a Gaussian prior `N(0, sigma2 diag(v))`
//!   with `beta` integrated out (MATH.md section 6), and [`RidgeMarginal`].
//! - [`AuxiliaryScales`]: the exact auxiliary-scale scheme for Algorithm 8.
//! - [`MonteCarloMarginal`]: Monte Carlo estimators with their standard errors, for tests.
//! - [`special`]: the scaled complementary error function `erfcx` and its log.

pub mod auxiliary;
mod chol;
pub mod gaussian;
pub mod laplace;
pub mod monte_carlo;
pub mod special;

pub use auxiliary::AuxiliaryScales;
pub use gaussian::{GaussianFactor, GaussianWorkspace, RidgeMarginal};
pub use laplace::{LaplaceCache, LaplaceMarginal};
pub use monte_carlo::{McEstimate, MonteCarloMarginal};

use crate::data::SuffStats;
use crate::error::Result;

/// The current values of the base measure's hyperparameters.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct BaseParams {
    /// Noise variance `sigma2`.
    pub sigma2: f64,
    /// Laplace rate squared `lambda2` (ignored by plug-ins that do not use it).
    pub lambda2: f64,
}

/// The log marginal `log q0 = log integral N(Y | X beta, sigma2 I) G0(d beta)`
/// of one trajectory under the base measure.
pub trait Marginal: Send + Sync {
    /// Per-trajectory cache (for example an eigen-decomposition of `X'X`),
    /// computed once by [`Marginal::prepare`] and reused every sweep.
    type Cache: Send + Sync;
    /// A short name for plans and reports (for example `"laplace"`).
    fn name(&self) -> &'static str;
    /// Precompute what does not depend on the hyperparameters.
    fn prepare(&self, stats: &SuffStats) -> Result<Self::Cache>;
    /// `log q0` at the given hyperparameters.
    fn ln_marginal(
        &self,
        stats: &SuffStats,
        cache: &Self::Cache,
        params: &BaseParams,
    ) -> Result<f64>;
}

//! Exact marginal and posterior under a Gaussian prior `beta ~ N(0, sigma2 diag(v))`
//! (MATH.md section 6), from sufficient statistics only.
//!
//! SKELETON: body by the module owner.

use super::{BaseParams, Marginal};
use crate::data::SuffStats;
use crate::dist::MvNormalPrecision;
use crate::error::Result;
use nalgebra::DVector;

/// Reusable scratch space (a `p x p` matrix and vectors) so the hot loop does
/// not allocate.
#[derive(Debug, Clone)]
pub struct GaussianWorkspace {
    _private: (),
}

impl GaussianWorkspace {
    /// Scratch for `p` features.
    #[must_use]
    pub fn new(p: usize) -> Self {
        let _ = p;
        todo!()
    }
}

/// `log N(Y | 0, sigma2 (I + X D X'))`, `D = diag(prior_var)`:
/// `-n/2 log(2 pi sigma2) - 1/2 log det(I + D^1/2 X'X D^1/2) - (Y'Y - (X'Y)'(D^-1 + X'X)^-1 X'Y) / (2 sigma2)`.
pub fn ln_marginal_diag(
    stats: &SuffStats,
    sigma2: f64,
    prior_var: &DVector<f64>,
    ws: &mut GaussianWorkspace,
) -> Result<f64> {
    let _ = (stats, sigma2, prior_var, ws);
    todo!()
}

/// Posterior of `beta` given the statistics, `sigma2`, and `D = diag(prior_var)`:
/// `N(A^-1 X'Y, sigma2 A^-1)`, `A = X'X + D^-1`.
pub fn posterior_diag(
    stats: &SuffStats,
    sigma2: f64,
    prior_var: &DVector<f64>,
) -> Result<MvNormalPrecision> {
    let _ = (stats, sigma2, prior_var);
    todo!()
}

/// Conjugate ridge prior `beta ~ N(0, sigma2 * prior_var * I)` (no sparsity);
/// its marginal is closed form and exact.
#[derive(Debug, Clone, Copy)]
pub struct RidgeMarginal {
    /// Prior variance factor `v` (`beta ~ N(0, sigma2 v I)`).
    pub prior_var: f64,
}

impl Marginal for RidgeMarginal {
    type Cache = ();
    fn name(&self) -> &'static str {
        "ridge"
    }
    fn prepare(&self, _stats: &SuffStats) -> Result<()> {
        Ok(())
    }
    fn ln_marginal(&self, stats: &SuffStats, _cache: &(), params: &BaseParams) -> Result<f64> {
        let _ = (stats, params);
        todo!()
    }
}

//! The paper's Laplace marginal (Appendix A), in log space.
//!
//! SKELETON: body by the module owner.

use super::{BaseParams, Marginal};
use crate::data::SuffStats;
use crate::error::Result;

/// The paper's closed-form "marginal" under the Laplace prior (Appendix A,
/// MATH.md section 5). Exact only when `X'X` is diagonal; otherwise a lower bound.
#[derive(Debug, Clone, Copy, Default)]
pub struct LaplaceMarginal;

/// Cached eigen-decomposition of `X'X` for one trajectory.
#[derive(Debug, Clone)]
pub struct LaplaceCache {
    _private: (),
}

impl Marginal for LaplaceMarginal {
    type Cache = LaplaceCache;
    fn name(&self) -> &'static str {
        "laplace"
    }
    fn prepare(&self, stats: &SuffStats) -> Result<LaplaceCache> {
        let _ = stats;
        todo!()
    }
    fn ln_marginal(
        &self,
        stats: &SuffStats,
        cache: &LaplaceCache,
        params: &BaseParams,
    ) -> Result<f64> {
        let _ = (stats, cache, params);
        todo!()
    }
}

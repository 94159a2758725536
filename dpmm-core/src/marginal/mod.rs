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

    /// [`Marginal::ln_marginal`] of every trajectory into `out` (`out[i]`
    /// from `stats[i]` and `caches[i]`), in parallel over trajectories: each
    /// value is that of one call, whatever the number of threads. Errors on
    /// mismatched lengths, or with the error of the first trajectory (in
    /// index order) that fails.
    ///
    /// ```
    /// use dpmm_core::data::LinearSystem;
    /// use dpmm_core::marginal::{BaseParams, LaplaceMarginal, Marginal};
    /// use nalgebra::{DMatrix, DVector};
    /// let stats: Vec<_> = (0..3)
    ///     .map(|i| {
    ///         let x = DMatrix::from_fn(4, 2, |r, c| (r + c + i) as f64);
    ///         LinearSystem::new("t", DVector::from_element(4, 1.0), x).unwrap().suff_stats()
    ///     })
    ///     .collect();
    /// let caches: Vec<_> = stats.iter().map(|s| LaplaceMarginal.prepare(s).unwrap()).collect();
    /// let params = BaseParams { sigma2: 0.5, lambda2: 2.0 };
    /// let mut out = Vec::new();
    /// LaplaceMarginal.ln_marginals(&stats, &caches, &params, &mut out).unwrap();
    /// assert_eq!(out[2], LaplaceMarginal.ln_marginal(&stats[2], &caches[2], &params).unwrap());
    /// ```
    fn ln_marginals(
        &self,
        stats: &[SuffStats],
        caches: &[Self::Cache],
        params: &BaseParams,
        out: &mut Vec<f64>,
    ) -> Result<()> {
        use rayon::prelude::*;
        if stats.len() != caches.len() {
            return Err(crate::error::DpmmError::DimensionMismatch {
                trajectory: "-".into(),
                field: format!("{} marginal: caches", self.name()),
                expected: stats.len(),
                got: caches.len(),
            });
        }
        out.clear();
        out.resize(stats.len(), 0.0);
        let all = out
            .par_iter_mut()
            .zip(stats.par_iter().zip(caches.par_iter()))
            .try_for_each(|(o, (s, c))| {
                *o = self.ln_marginal(s, c, params)?;
                Ok(())
            });
        if all.is_err() {
            // report the first failure in index order, whichever thread met one
            for (s, c) in stats.iter().zip(caches) {
                self.ln_marginal(s, c, params)?;
            }
        }
        all
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::error::DpmmError;

    /// A plug-in whose value is `n` and which fails for `n` in `bad`.
    struct Failing {
        bad: Vec<usize>,
    }

    impl Marginal for Failing {
        type Cache = ();
        fn name(&self) -> &'static str {
            "failing"
        }
        fn prepare(&self, _stats: &SuffStats) -> Result<()> {
            Ok(())
        }
        fn ln_marginal(&self, stats: &SuffStats, _c: &(), _p: &BaseParams) -> Result<f64> {
            if self.bad.contains(&stats.n) {
                return Err(DpmmError::Numerical {
                    context: format!("item with n = {}", stats.n),
                });
            }
            Ok(stats.n as f64)
        }
    }

    /// The batch gives each item's own value, and of several failures it
    /// reports the first in index order, at any thread count.
    #[test]
    fn batch_values_and_first_error() {
        let stats: Vec<SuffStats> = (0..200)
            .map(|n| {
                let mut s = SuffStats::zeros(1);
                s.n = n;
                s
            })
            .collect();
        let caches = vec![(); 200];
        let params = BaseParams {
            sigma2: 1.0,
            lambda2: 1.0,
        };
        let mut out = Vec::new();
        Failing { bad: vec![] }
            .ln_marginals(&stats, &caches, &params, &mut out)
            .unwrap();
        assert!(out.iter().enumerate().all(|(i, &v)| v == i as f64));
        let err = Failing {
            bad: vec![190, 37, 120],
        }
        .ln_marginals(&stats, &caches, &params, &mut out)
        .unwrap_err();
        assert!(err.to_string().contains("n = 37"), "{err}");
        assert!(
            Failing { bad: vec![] }
                .ln_marginals(&stats, &caches[..3], &params, &mut out)
                .is_err()
        );
    }
}

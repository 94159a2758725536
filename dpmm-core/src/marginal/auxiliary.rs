//! The exact auxiliary-scale scheme (MATH.md section 6) for Neal's Algorithm 8
//! under the Laplace prior: auxiliary components carry scales `tau2` drawn
//! from their prior, and `beta` is integrated out exactly given `tau2`.
//!
//! Per trajectory `i` and auxiliary component `j`:
//! 1. [`AuxiliaryScales::draw_scales`]: `tau2_jl ~ Exponential(rate lambda2 / 2)`,
//!    `l = 1..p` (Eq. 5 of the paper). When `i` is alone in its cluster, that
//!    cluster's current `tau2` is used as the first auxiliary instead (Neal 2000,
//!    Algorithm 8), and it is weighted the same way as the fresh ones.
//! 2. [`AuxiliaryScales::ln_weight`]: `log N(Y_i | 0, sigma2 (I + X_i D X_i'))`,
//!    `D = diag(tau2_j)`, the marginal with `beta` integrated out
//!    ([`super::gaussian::ln_marginal_diag`]); the sampler adds `ln(alpha / m_aux)`.
//! 3. [`AuxiliaryScales::complete`]: if auxiliary `j` wins, draw its `beta` from
//!    the Gaussian posterior `N(A^-1 X_i'Y_i, sigma2 A^-1)`, `A = X_i'X_i + D^-1`.
//!
//! Together these sample `c_i` and the auxiliary `beta` jointly given the
//! auxiliary scales, a valid Gibbs block on Algorithm 8's extended space, so
//! the chain targets the exact posterior (MATH.md section 6).

use super::{BaseParams, GaussianWorkspace};
use crate::data::SuffStats;
use crate::error::{DpmmError, Result, positive};
use nalgebra::DVector;
use rand::Rng;
use rand_distr::{Distribution, Exp1};

/// The auxiliary-scale plug-in for `p` features.
///
/// ```
/// use dpmm_core::marginal::{AuxiliaryScales, BaseParams, GaussianWorkspace};
/// use dpmm_core::data::LinearSystem;
/// use nalgebra::{DMatrix, DVector};
/// use rand::SeedableRng;
/// let s = LinearSystem::new("t", DVector::from_vec(vec![0.8, -0.1, 0.4]),
///     DMatrix::from_row_slice(3, 2, &[1.0, 0.2, 0.0, 1.0, 0.5, 0.5])).unwrap().suff_stats();
/// let aux = AuxiliaryScales { p: 2 };
/// let params = BaseParams { sigma2: 0.5, lambda2: 2.0 };
/// let mut rng = rand::rngs::StdRng::seed_from_u64(1);
/// let mut tau2 = DVector::zeros(2);
/// let mut ws = GaussianWorkspace::new(2);
/// aux.draw_scales(&params, &mut rng, &mut tau2);
/// let w = aux.ln_weight(&s, &tau2, &params, &mut ws).unwrap();
/// assert!(w.is_finite());
/// let beta = aux.complete(&s, &tau2, &params, &mut rng).unwrap();
/// assert_eq!(beta.len(), 2);
/// ```
#[derive(Debug, Clone, Copy)]
pub struct AuxiliaryScales {
    /// Number of features.
    pub p: usize,
}

impl AuxiliaryScales {
    /// Draw auxiliary scales `tau2_j ~ Exponential(rate lambda2 / 2)` into `out`
    /// (paper Eq. 5; mean `2 / lambda2`). No allocation.
    ///
    /// `out` is resized only if its length differs from `p`. An invalid
    /// `lambda2` (not finite and `> 0`) fills `out` with NaN, which the next
    /// [`AuxiliaryScales::ln_weight`] reports as a typed error.
    pub fn draw_scales<R: Rng + ?Sized>(
        &self,
        params: &BaseParams,
        rng: &mut R,
        out: &mut DVector<f64>,
    ) {
        if out.len() != self.p {
            *out = DVector::zeros(self.p);
        }
        let mean = if params.lambda2.is_finite() && params.lambda2 > 0.0 {
            2.0 / params.lambda2
        } else {
            f64::NAN
        };
        for t in out.iter_mut() {
            let e: f64 = Exp1.sample(rng);
            *t = mean * e;
        }
    }

    /// Log weight of an auxiliary component with scales `tau2`: the Gaussian
    /// marginal with `beta` integrated out (see [`super::gaussian::ln_marginal_diag`]).
    /// `O(p^3/3)`, no allocation.
    pub fn ln_weight(
        &self,
        stats: &SuffStats,
        tau2: &DVector<f64>,
        params: &BaseParams,
        ws: &mut GaussianWorkspace,
    ) -> Result<f64> {
        self.check(stats, ws)?;
        super::gaussian::ln_marginal_diag(stats, params.sigma2, tau2, ws)
    }

    /// Draw `beta` from its Gaussian posterior given one trajectory and `tau2`
    /// (after the auxiliary component wins): `N(A^-1 X'Y, sigma2 A^-1)`,
    /// `A = X'X + diag(tau2)^-1` (MATH.md sections 4 and 6). Allocates the
    /// result and a workspace; see [`AuxiliaryScales::complete_into`] for the
    /// allocation-free form.
    pub fn complete<R: Rng + ?Sized>(
        &self,
        stats: &SuffStats,
        tau2: &DVector<f64>,
        params: &BaseParams,
        rng: &mut R,
    ) -> Result<DVector<f64>> {
        let mut ws = GaussianWorkspace::new(self.p);
        let mut beta = DVector::zeros(self.p);
        self.complete_into(stats, tau2, params, &mut ws, rng, &mut beta)?;
        Ok(beta)
    }

    /// [`AuxiliaryScales::complete`] into `out` with caller scratch: no allocation.
    /// Refactors `I + D^1/2 X'X D^1/2` (so `ws` need not hold this component's
    /// factor), then draws `beta = D^1/2 L^-T (L^-1 D^1/2 X'Y + sqrt(sigma2) z)`.
    pub fn complete_into<R: Rng + ?Sized>(
        &self,
        stats: &SuffStats,
        tau2: &DVector<f64>,
        params: &BaseParams,
        ws: &mut GaussianWorkspace,
        rng: &mut R,
        out: &mut DVector<f64>,
    ) -> Result<()> {
        self.check(stats, ws)?;
        positive("sigma2", params.sigma2)?;
        ws.factor(stats, tau2)?;
        ws.draw_posterior_into(params.sigma2, rng, out)
    }

    fn check(&self, stats: &SuffStats, ws: &GaussianWorkspace) -> Result<()> {
        for (field, got) in [("statistics", stats.p()), ("workspace", ws.p())] {
            if got != self.p {
                return Err(DpmmError::DimensionMismatch {
                    trajectory: "-".into(),
                    field: format!("auxiliary scales: {field} features"),
                    expected: self.p,
                    got,
                });
            }
        }
        Ok(())
    }
}

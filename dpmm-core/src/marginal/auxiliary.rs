//! The exact auxiliary-scale scheme (MATH.md section 6) for Neal's Algorithm 8
//! under the Laplace prior: auxiliary components carry scales `tau2` drawn
//! from their prior, and `beta` is integrated out exactly given `tau2`.
//!
//! SKELETON: body by the module owner.

use super::{BaseParams, GaussianWorkspace};
use crate::data::SuffStats;
use crate::error::Result;
use nalgebra::DVector;
use rand::Rng;

/// The auxiliary-scale plug-in for `p` features.
#[derive(Debug, Clone, Copy)]
pub struct AuxiliaryScales {
    /// Number of features.
    pub p: usize,
}

impl AuxiliaryScales {
    /// Draw auxiliary scales `tau2_j ~ Exponential(rate lambda2 / 2)` into `out`.
    pub fn draw_scales<R: Rng + ?Sized>(
        &self,
        params: &BaseParams,
        rng: &mut R,
        out: &mut DVector<f64>,
    ) {
        let _ = (params, rng, out);
        todo!()
    }
    /// Log weight of an auxiliary component with scales `tau2`: the Gaussian
    /// marginal with `beta` integrated out (see [`super::gaussian::ln_marginal_diag`]).
    pub fn ln_weight(
        &self,
        stats: &SuffStats,
        tau2: &DVector<f64>,
        params: &BaseParams,
        ws: &mut GaussianWorkspace,
    ) -> Result<f64> {
        let _ = (stats, tau2, params, ws);
        todo!()
    }
    /// Draw `beta` from its Gaussian posterior given one trajectory and `tau2`
    /// (after the auxiliary component wins).
    pub fn complete<R: Rng + ?Sized>(
        &self,
        stats: &SuffStats,
        tau2: &DVector<f64>,
        params: &BaseParams,
        rng: &mut R,
    ) -> Result<DVector<f64>> {
        let _ = (stats, tau2, params, rng);
        todo!()
    }
}

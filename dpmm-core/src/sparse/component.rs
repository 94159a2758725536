//! The sparse mixture as the assignment kernels see it
//! ([`Component`], [`CollapsedNew`], [`AuxiliaryNew`] of [`crate::dp`]), for
//! one sweep at fixed `sigma2` and `lambda2`.
//!
//! - Existing clusters: `log N(Y_i | X_i beta_k, sigma2 I)` from the
//!   statistics, for all `k` at once: with a cached factor `R_i` (`r x p`,
//!   `R_i'R_i = X_i'X_i`, `r = rank <= min(n_i, p)`), `beta_k'X_i'X_i beta_k =
//!   ||R_i beta_k||^2`, one matrix product `R_i B` for the `K` coefficient
//!   vectors (`O(r p K)` instead of `O(p^2 K)`).
//! - Algorithm 8 (exact, MATH.md section 6): auxiliary = scales `tau2 ~ prior`,
//!   weight = the Gaussian marginal with `beta` integrated out given `tau2`,
//!   and on selection `beta` is drawn from its Gaussian posterior with the
//!   Cholesky factor already computed for the weight. A singleton's own
//!   `tau2` is offered as the first auxiliary and weighted the same way.
//! - Algorithm 2 (the paper): `q0_i` from the Laplace marginal (precomputed
//!   once per sweep), and a new cluster gets `tau2` from the prior and `beta`
//!   from its Gaussian conditional (approximate, MATH.md errata 2 and 4).

use super::ClusterParams;
use super::gauss::GaussFactor;
use crate::data::SuffStats;
use crate::dp::{AuxiliaryNew, CollapsedNew, Component};
use crate::error::Result;
use nalgebra::{DMatrix, DMatrixView, DMatrixViewMut, DVector};
use rand::{Rng, RngExt};

/// An auxiliary component: scales drawn from their prior, and the factor of
/// `X_i'X_i + diag(tau2)^-1` computed when it was weighed.
#[derive(Debug, Clone)]
pub struct AuxScales {
    pub(crate) tau2: DVector<f64>,
    factor: GaussFactor,
}

/// Per-sweep view of the sparse model for the kernels.
pub(crate) struct SparseComponent<'a> {
    pub(crate) stats: &'a [SuffStats],
    pub(crate) lowrank: &'a [Option<DMatrix<f64>>],
    /// Laplace `log q0_i` at the current hyperparameters (Algorithm 2 only).
    pub(crate) q0: &'a [f64],
    pub(crate) sigma2: f64,
    /// `lambda2 = 0` means a flat prior: no cluster can be opened.
    pub(crate) lambda2: f64,
    pub(crate) ln_2pi_s2: f64,
    pub(crate) p: usize,
    pub(crate) factor: GaussFactor,
    pub(crate) bpack: Vec<f64>,
    pub(crate) tbuf: Vec<f64>,
}

impl<'a> SparseComponent<'a> {
    pub(crate) fn new(
        stats: &'a [SuffStats],
        lowrank: &'a [Option<DMatrix<f64>>],
        q0: &'a [f64],
        sigma2: f64,
        lambda2: f64,
    ) -> Self {
        let p = stats[0].p();
        Self {
            stats,
            lowrank,
            q0,
            sigma2,
            lambda2,
            ln_2pi_s2: (2.0 * std::f64::consts::PI * sigma2).ln(),
            p,
            factor: GaussFactor::new(p),
            bpack: Vec::new(),
            tbuf: Vec::new(),
        }
    }

    fn draw_prior_scales<R: Rng + ?Sized>(&self, rng: &mut R, out: &mut DVector<f64>) {
        if self.lambda2 == 0.0 {
            out.fill(f64::INFINITY);
            return;
        }
        // tau2 ~ Exponential(rate lambda2 / 2) by inversion; 1 - u in (0, 1].
        let scale = 2.0 / self.lambda2;
        for t in out.iter_mut() {
            let u: f64 = rng.random::<f64>();
            *t = (-(1.0 - u).ln() * scale).max(f64::MIN_POSITIVE);
        }
    }
}

impl Component for SparseComponent<'_> {
    type Params = ClusterParams;

    fn new_params(&self) -> ClusterParams {
        ClusterParams {
            beta: DVector::zeros(self.p),
            tau2: DVector::from_element(self.p, 1.0),
        }
    }

    fn ln_likelihood(&mut self, item: usize, params: &ClusterParams) -> f64 {
        let s = &self.stats[item];
        -0.5 * s.n as f64 * self.ln_2pi_s2 - s.rss(&params.beta) / (2.0 * self.sigma2)
    }

    fn ln_likelihoods(&mut self, item: usize, params: &[ClusterParams], out: &mut [f64]) {
        let (p, k) = (self.p, params.len());
        let s = &self.stats[item];
        // factor with R'R = X'X (rank r < p), or X'X itself (then quad = b'(X'X b))
        let (fac, low) = match &self.lowrank[item] {
            Some(r_i) => (r_i, true),
            None => (&s.xtx, false),
        };
        let r = fac.nrows();
        if k == 0 {
            return;
        }
        if self.bpack.len() < p * k {
            self.bpack.resize(p * k, 0.0);
        }
        if self.tbuf.len() < r * k {
            self.tbuf.resize(r * k, 0.0);
        }
        for (c, prm) in params.iter().enumerate() {
            self.bpack[c * p..(c + 1) * p].copy_from_slice(prm.beta.as_slice());
        }
        let b = DMatrixView::from_slice(&self.bpack[..p * k], p, k);
        let mut t = DMatrixViewMut::from_slice(&mut self.tbuf[..r * k], r, k);
        t.gemm(1.0, fac, &b, 0.0);
        let norm = -0.5 * s.n as f64 * self.ln_2pi_s2;
        let xty = s.xty.as_slice();
        for (c, o) in out.iter_mut().enumerate().take(k) {
            let tc = &self.tbuf[c * r..(c + 1) * r];
            let quad: f64 = if low {
                tc.iter().map(|v| v * v).sum()
            } else {
                tc.iter()
                    .zip(&self.bpack[c * p..(c + 1) * p])
                    .map(|(a, b)| a * b)
                    .sum()
            };
            let lin: f64 = self.bpack[c * p..(c + 1) * p]
                .iter()
                .zip(xty)
                .map(|(a, b)| a * b)
                .sum();
            let rss = (s.yty - 2.0 * lin + quad).max(0.0);
            *o = norm - rss / (2.0 * self.sigma2);
        }
    }
}

impl CollapsedNew for SparseComponent<'_> {
    fn ln_marginal(&mut self, item: usize) -> Result<f64> {
        if self.lambda2 == 0.0 {
            return Ok(f64::NEG_INFINITY);
        }
        Ok(self.q0[item])
    }

    fn draw_new<R: Rng + ?Sized>(
        &mut self,
        item: usize,
        rng: &mut R,
        out: &mut ClusterParams,
    ) -> Result<()> {
        self.draw_prior_scales(rng, &mut out.tau2);
        self.factor.factor(&self.stats[item], &out.tau2)?;
        self.factor.draw_beta(self.sigma2, rng, &mut out.beta);
        Ok(())
    }
}

impl AuxiliaryNew for SparseComponent<'_> {
    type Aux = AuxScales;

    fn new_aux(&self) -> AuxScales {
        AuxScales {
            tau2: DVector::from_element(self.p, 1.0),
            factor: GaussFactor::new(self.p),
        }
    }

    fn draw_aux<R: Rng + ?Sized>(&mut self, rng: &mut R, out: &mut AuxScales) {
        self.draw_prior_scales(rng, &mut out.tau2);
    }

    fn aux_from_params(&self, params: &ClusterParams, out: &mut AuxScales) {
        out.tau2.copy_from(&params.tau2);
    }

    fn ln_aux_weight(&mut self, item: usize, aux: &mut AuxScales) -> Result<f64> {
        if self.lambda2 == 0.0 {
            return Ok(f64::NEG_INFINITY);
        }
        let s = &self.stats[item];
        aux.factor.factor(s, &aux.tau2)?;
        Ok(aux.factor.ln_marginal(s, self.sigma2))
    }

    fn complete<R: Rng + ?Sized>(
        &mut self,
        _item: usize,
        aux: &AuxScales,
        rng: &mut R,
        out: &mut ClusterParams,
    ) -> Result<()> {
        // the kernel calls `complete` right after weighing, for the same item
        out.tau2.copy_from(&aux.tau2);
        aux.factor.draw_beta(self.sigma2, rng, &mut out.beta);
        Ok(())
    }
}

//! The component abstraction of the textbook kernels ([`super::kernels`]):
//! three small traits a test implements for any cluster family, conjugate or
//! not.
//!
//! - [`Component`]: the likelihood of one item under one cluster's parameters.
//! - [`CollapsedNew`]: what Neal's (2000) Algorithm 2 needs for a new cluster:
//!   the marginal `q0_i = integral F(y_i | phi) G0(d phi)` and a draw from the
//!   posterior of `phi` given `y_i` alone (exact for conjugate models, or the
//!   paper's approximation via [`crate::marginal::Marginal`]).
//! - [`AuxiliaryNew`]: what Neal's Algorithm 8 needs: draw an auxiliary
//!   component from the prior, weigh it, and turn a chosen one into cluster
//!   parameters. The auxiliary may be only *part* of the parameters, with the
//!   rest integrated out (the partially collapsed scheme of MATH.md section 6:
//!   auxiliary = `tau2`, `beta` integrated out, then drawn when chosen).
//!
//! Items are referred to by index; the implementor holds the data (and any
//! per-item caches and hyperparameters of the current sweep). Methods that
//! need scratch space take `&mut self`, so implementors keep their
//! workspaces inside and the hot loop does not allocate.

use crate::error::Result;
use rand::Rng;

/// A mixture component family: the likelihood of item `i` given a cluster's
/// parameters.
pub trait Component {
    /// Parameters of one cluster (for example `beta` and `tau2`).
    type Params;

    /// A placeholder value used to open a cluster before its parameters are
    /// drawn into it (kernels recycle removed clusters' values, so this is
    /// called only until the pool fills).
    fn new_params(&self) -> Self::Params;

    /// `log F(y_i | params)`.
    fn ln_likelihood(&mut self, item: usize, params: &Self::Params) -> f64;

    /// `log F(y_i | params_k)` for every cluster, into `out` (same length as
    /// `params`). The default loops over [`Component::ln_likelihood`];
    /// implementors may batch (for example one matrix product for all `k`).
    fn ln_likelihoods(&mut self, item: usize, params: &[Self::Params], out: &mut [f64]) {
        for (o, p) in out.iter_mut().zip(params) {
            *o = self.ln_likelihood(item, p);
        }
    }
}

/// New-cluster ingredients of Neal's (2000) Algorithm 2.
pub trait CollapsedNew: Component {
    /// `log q0_i`, the marginal of item `i` under the base measure (exact for
    /// conjugate models; for the paper's Laplace prior, the Appendix-A
    /// approximation, MATH.md section 5).
    fn ln_marginal(&mut self, item: usize) -> Result<f64>;

    /// Draw the parameters of a new cluster holding only item `i` into `out`
    /// (the posterior given `y_i`, or an approximation of it).
    fn draw_new<R: Rng + ?Sized>(
        &mut self,
        item: usize,
        rng: &mut R,
        out: &mut Self::Params,
    ) -> Result<()>;
}

/// New-cluster ingredients of Neal's (2000) Algorithm 8.
///
/// For the plain algorithm, `Aux = Params`: [`AuxiliaryNew::draw_aux`] draws
/// from `G0`, [`AuxiliaryNew::ln_aux_weight`] is the likelihood, and
/// [`AuxiliaryNew::complete`] copies. For a partially collapsed scheme, `Aux`
/// is the part drawn from the prior and the weight integrates the rest out;
/// then the singleton's own cluster, offered back as the first auxiliary via
/// [`AuxiliaryNew::aux_from_params`], is weighted by the same integrated
/// weight (MATH.md section 6, "the easy mistake"), and is re-completed when
/// chosen.
pub trait AuxiliaryNew: Component {
    /// The auxiliary variable (drawn from its prior).
    type Aux;

    /// A placeholder auxiliary value (for preallocated buffers).
    fn new_aux(&self) -> Self::Aux;

    /// Draw an auxiliary from its prior into `out`.
    fn draw_aux<R: Rng + ?Sized>(&mut self, rng: &mut R, out: &mut Self::Aux);

    /// The auxiliary that corresponds to an existing cluster's parameters
    /// (used when item `i` is a singleton: its cluster becomes the first
    /// auxiliary, Neal 2000, Algorithm 8).
    fn aux_from_params(&self, params: &Self::Params, out: &mut Self::Aux);

    /// Log weight of item `i` joining an auxiliary component (without the
    /// `alpha / m_aux` factor, which the kernel adds). The auxiliary is
    /// mutable so an implementor may cache in it what
    /// [`AuxiliaryNew::complete`] needs (for example a Cholesky factor); the
    /// kernel calls `complete` only for the item just weighed.
    fn ln_aux_weight(&mut self, item: usize, aux: &mut Self::Aux) -> Result<f64>;

    /// Parameters of the new cluster made from the chosen auxiliary, given
    /// item `i` (a copy, or a draw of the integrated-out part), into `out`.
    fn complete<R: Rng + ?Sized>(
        &mut self,
        item: usize,
        aux: &mut Self::Aux,
        rng: &mut R,
        out: &mut Self::Params,
    ) -> Result<()>;
}

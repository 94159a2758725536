//! The Bayesian-Lasso conditionals (MATH.md section 4, paper Eqs. 11-14 with
//! the sigma2 shape corrected), and Escobar & West's concentration update.
//!
//! SKELETON: signatures fixed by the integrator; bodies by the module owner.

use crate::data::SuffStats;
use crate::dist::{Gamma, InvGamma, MvNormalPrecision, ReciprocalInverseGaussian};
use crate::error::Result;
use nalgebra::DVector;
use rand::Rng;

/// Prior on the noise variance `sigma2`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Sigma2Prior {
    /// The improper `1 / sigma2` prior of the paper (Eq. 8).
    Jeffreys,
    /// A proper `InvGamma(shape, scale)` prior.
    InvGamma {
        /// Shape `a0`.
        shape: f64,
        /// Scale `b0`.
        scale: f64,
    },
}

/// `beta_k | rest ~ N(A^-1 X'Y, sigma2 A^-1)`, `A = X'X + diag(tau2)^-1`
/// (paper Eq. 11). `stats` are the cluster's statistics.
pub fn beta_conditional(
    stats: &SuffStats,
    tau2: &DVector<f64>,
    sigma2: f64,
) -> Result<MvNormalPrecision> {
    let _ = (stats, tau2, sigma2);
    todo!()
}

/// `tau2_jk | rest`: `1/tau2 ~ InverseGaussian(sqrt(lambda2 sigma2 / beta_jk^2), lambda2)`
/// (paper Eq. 12); returned as the law of `tau2` itself.
pub fn tau2_conditional(
    beta_j: f64,
    sigma2: f64,
    lambda2: f64,
) -> Result<ReciprocalInverseGaussian> {
    let _ = (beta_j, sigma2, lambda2);
    todo!()
}

/// `sigma2 | rest ~ InvGamma((N + n_coef)/2 [+ a0], ss/2 [+ b0])` where `N` is
/// the total number of rows, `n_coef = K p` the number of coefficients with a
/// `sigma2`-scaled prior, and `ss = sum_k RSS_k + sum_k beta_k' D_k^-1 beta_k`
/// (MATH.md section 4, correcting the paper's Eq. 13 shape).
pub fn sigma2_conditional(
    prior: Sigma2Prior,
    n_rows: usize,
    n_coef: usize,
    ss: f64,
) -> Result<InvGamma> {
    let _ = (prior, n_rows, n_coef, ss);
    todo!()
}

/// `lambda2 | rest ~ Gamma(a + n_scales, b + sum_tau2 / 2)` (paper Eq. 14),
/// `n_scales = K p`.
pub fn lambda2_conditional(a: f64, b: f64, n_scales: usize, sum_tau2: f64) -> Result<Gamma> {
    let _ = (a, b, n_scales, sum_tau2);
    todo!()
}

/// One Escobar & West (1995) update of the DP concentration `alpha` with a
/// `Gamma(a, b)` prior, given `k` occupied clusters among `m` items.
pub fn escobar_west<R: Rng + ?Sized>(
    alpha: f64,
    k: usize,
    m: usize,
    a: f64,
    b: f64,
    rng: &mut R,
) -> Result<f64> {
    let _ = (alpha, k, m, a, b, rng);
    todo!()
}

//! The normal-inverse-gamma law of a pair `(mu, sigma2)`: the conjugate prior
//! and posterior of a normal mean and variance (Gelman et al., BDA3, section 3.3).

use super::{Dist, InvGamma, Normal};
use crate::error::{DpmmError, Result, positive};
use rand::Rng;

/// `sigma2 ~ InvGamma(shape, scale)`, `mu | sigma2 ~ N(mean, sigma2 / kappa)`.
///
/// # Density function
/// `f(mu, sigma2) = InvGamma(sigma2 | a, b) N(mu | m, sigma2 / kappa)`.
/// Draws are `(mu, sigma2)` pairs.
///
/// ```
/// use dpmm_core::dist::{Dist, NormalInvGamma, Univariate};
/// let nig = NormalInvGamma::new(0.0, 2.0, 3.0, 4.0).unwrap();
/// assert_eq!(nig.sigma2_marginal().mean(), Some(2.0));
/// assert_eq!(nig.mean_given(2.0).unwrap().variance(), Some(1.0));
/// assert!(nig.ln_pdf(&(0.1, 1.5)).is_finite());
/// ```
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct NormalInvGamma {
    mean: f64,
    kappa: f64,
    sigma2: InvGamma,
}

impl NormalInvGamma {
    /// New NIG(mean, kappa, shape, scale); `mean` finite, the others finite
    /// and > 0 (the error names the parameter).
    pub fn new(mean: f64, kappa: f64, shape: f64, scale: f64) -> Result<Self> {
        if !mean.is_finite() {
            return Err(DpmmError::invalid("mean", mean, "must be finite"));
        }
        Ok(Self {
            mean,
            kappa: positive("kappa", kappa)?,
            sigma2: InvGamma::new(shape, scale)?,
        })
    }
    /// Location `m` of `mu`.
    #[must_use]
    pub fn location(&self) -> f64 {
        self.mean
    }
    /// Precision multiplier `kappa` (`Var(mu | sigma2) = sigma2 / kappa`).
    #[must_use]
    pub fn kappa(&self) -> f64 {
        self.kappa
    }
    /// The marginal law of `sigma2`, `InvGamma(shape, scale)`.
    #[must_use]
    pub fn sigma2_marginal(&self) -> InvGamma {
        self.sigma2
    }
    /// The conditional law of `mu` given `sigma2`, `N(m, sigma2 / kappa)`.
    pub fn mean_given(&self, sigma2: f64) -> Result<Normal> {
        Normal::new(self.mean, positive("sigma2", sigma2)? / self.kappa)
    }
}

impl Dist for NormalInvGamma {
    type Value = (f64, f64);
    fn draw<R: Rng + ?Sized>(&self, rng: &mut R) -> (f64, f64) {
        let s2 = self.sigma2.draw(rng);
        let z: f64 = rand_distr::Distribution::sample(&rand_distr::StandardNormal, rng);
        (self.mean + (s2 / self.kappa).sqrt() * z, s2)
    }
    fn ln_pdf(&self, x: &(f64, f64)) -> f64 {
        let (mu, s2) = *x;
        if s2.is_nan() || s2 <= 0.0 {
            return f64::NEG_INFINITY;
        }
        let v = s2 / self.kappa;
        let d = mu - self.mean;
        self.sigma2.ln_pdf(&s2) - 0.5 * (2.0 * std::f64::consts::PI * v).ln() - d * d / (2.0 * v)
    }
}

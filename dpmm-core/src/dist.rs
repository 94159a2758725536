//! Distribution values: things one can draw from and evaluate.
//!
//! Every conditional rule in [`crate::conjugate`] returns one of these, so a
//! test can check a conditional's density, CDF or moments without running a
//! sampler. Parameterisations follow MATH.md: `Gamma(shape, rate)`,
//! `InvGamma(shape, scale)`, `InverseGaussian(mean, shape)` (Wald).
//!
//! SKELETON: signatures fixed by the integrator; bodies to be written by the
//! owner of this module (conjugate/dist work). Other modules may call these.

use crate::error::Result;
use nalgebra::{Cholesky, DVector, Dyn};
use rand::Rng;

/// A distribution value: draw and log density.
pub trait Dist {
    /// The type of a draw.
    type Value;
    /// One draw.
    fn draw<R: Rng + ?Sized>(&self, rng: &mut R) -> Self::Value;
    /// Log density (with respect to Lebesgue or counting measure) at `x`.
    fn ln_pdf(&self, x: &Self::Value) -> f64;
}

/// A univariate distribution with a CDF and (where finite) moments.
pub trait Univariate: Dist<Value = f64> {
    /// Cumulative distribution function.
    fn cdf(&self, x: f64) -> f64;
    /// Mean, if finite.
    fn mean(&self) -> Option<f64>;
    /// Variance, if finite.
    fn variance(&self) -> Option<f64>;
}

/// Gamma distribution with `shape` and `rate`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Gamma {
    shape: f64,
    rate: f64,
}

impl Gamma {
    /// New Gamma(shape, rate); both must be finite and > 0.
    pub fn new(shape: f64, rate: f64) -> Result<Self> {
        let _ = (shape, rate);
        todo!()
    }
    /// Shape.
    #[must_use]
    pub fn shape(&self) -> f64 {
        self.shape
    }
    /// Rate.
    #[must_use]
    pub fn rate(&self) -> f64 {
        self.rate
    }
}

/// Inverse-gamma distribution with `shape` and `scale`: density
/// `b^a / Gamma(a) x^(-a-1) exp(-b / x)`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct InvGamma {
    shape: f64,
    scale: f64,
}

impl InvGamma {
    /// New InvGamma(shape, scale); both must be finite and > 0.
    pub fn new(shape: f64, scale: f64) -> Result<Self> {
        let _ = (shape, scale);
        todo!()
    }
    /// Shape.
    #[must_use]
    pub fn shape(&self) -> f64 {
        self.shape
    }
    /// Scale.
    #[must_use]
    pub fn scale(&self) -> f64 {
        self.scale
    }
}

/// Exponential distribution with `rate`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Exponential {
    rate: f64,
}

impl Exponential {
    /// New Exponential(rate); rate must be finite and > 0.
    pub fn new(rate: f64) -> Result<Self> {
        let _ = rate;
        todo!()
    }
    /// Rate.
    #[must_use]
    pub fn rate(&self) -> f64 {
        self.rate
    }
}

/// Inverse Gaussian (Wald) with `mean` and `shape`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct InverseGaussian {
    mean: f64,
    shape: f64,
}

impl InverseGaussian {
    /// New InverseGaussian(mean, shape); both finite and > 0.
    pub fn new(mean: f64, shape: f64) -> Result<Self> {
        let _ = (mean, shape);
        todo!()
    }
}

/// The law of `1 / W` for `W ~ InverseGaussian(mean, shape)`: the Bayesian-Lasso
/// conditional of `tau2` (MATH.md section 4 gives the one of `1 / tau2`).
/// Draws return `tau2` directly.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ReciprocalInverseGaussian {
    inner: InverseGaussian,
}

impl ReciprocalInverseGaussian {
    /// The law of `1/W`, `W ~ InverseGaussian(mean, shape)`.
    pub fn new(mean: f64, shape: f64) -> Result<Self> {
        Ok(Self {
            inner: InverseGaussian::new(mean, shape)?,
        })
    }
    /// The distribution of the reciprocal.
    #[must_use]
    pub fn inverse_gaussian(&self) -> InverseGaussian {
        self.inner
    }
}

/// Multivariate normal given by its mean and a Cholesky factor `L L' = A` of
/// its scaled precision: covariance `scale * A^-1`. This is the form of the
/// `beta` conditional (MATH.md section 4): draw `mean + sqrt(scale) L^-T z`.
#[derive(Debug, Clone)]
pub struct MvNormalPrecision {
    mean: DVector<f64>,
    chol: Cholesky<f64, Dyn>,
    scale: f64,
}

impl MvNormalPrecision {
    /// Build from mean, Cholesky factor of the precision matrix `A`, and the
    /// scale `s2` (covariance `s2 A^-1`).
    pub fn new(mean: DVector<f64>, chol: Cholesky<f64, Dyn>, scale: f64) -> Result<Self> {
        let _ = (&mean, &chol, scale);
        todo!()
    }
    /// The mean.
    #[must_use]
    pub fn mean(&self) -> &DVector<f64> {
        &self.mean
    }
    /// Cholesky factor of the precision `A` (covariance is `scale * A^-1`).
    #[must_use]
    pub fn precision_cholesky(&self) -> &Cholesky<f64, Dyn> {
        &self.chol
    }
    /// The scale `s2`.
    #[must_use]
    pub fn scale(&self) -> f64 {
        self.scale
    }
    /// Draw into `out` without allocating (`out.len()` must equal the dimension).
    pub fn draw_into<R: Rng + ?Sized>(&self, rng: &mut R, out: &mut DVector<f64>) {
        let _ = (rng, out);
        todo!()
    }
}

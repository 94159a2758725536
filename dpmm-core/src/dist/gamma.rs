//! The gamma family: [`Gamma`] (shape, rate), [`InvGamma`] (shape, scale) and
//! [`Exponential`] (rate).

use super::{Dist, Univariate};
use crate::error::{Result, positive};
use rand::Rng;
use rand_distr::Distribution;
use statrs::function::gamma::{gamma_lr, gamma_ur, ln_gamma};

/// Gamma distribution with `shape` `a` and `rate` `b`.
///
/// # Density function
/// `f(x) = b^a / Gamma(a) x^(a-1) exp(-b x)`, `x > 0`; mean `a / b`,
/// variance `a / b^2`; CDF the regularised lower incomplete gamma
/// function `P(a, b x)`.
///
/// ```
/// use dpmm_core::dist::{Gamma, Univariate};
/// let g = Gamma::new(3.0, 2.0).unwrap();
/// assert_eq!(g.mean(), Some(1.5));
/// assert_eq!(g.variance(), Some(0.75));
/// assert!(Gamma::new(0.0, 1.0).is_err());
/// ```
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Gamma {
    shape: f64,
    rate: f64,
}

impl Gamma {
    /// New Gamma(shape, rate); both must be finite and > 0, else
    /// [`InvalidParameter`](crate::error::DpmmError::InvalidParameter)
    /// naming `shape` or `rate`.
    pub fn new(shape: f64, rate: f64) -> Result<Self> {
        Ok(Self {
            shape: positive("shape", shape)?,
            rate: positive("rate", rate)?,
        })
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

/// One standard `Gamma(shape, 1)` variate (Marsaglia & Tsang, via `rand_distr`).
pub(crate) fn standard_gamma<R: Rng + ?Sized>(shape: f64, rng: &mut R) -> f64 {
    // `shape` is validated finite and > 0 by every caller's constructor, so
    // `rand_distr` cannot reject it; the fallback keeps this panic-free.
    match rand_distr::Gamma::new(shape, 1.0) {
        Ok(g) => g.sample(rng),
        Err(_) => f64::NAN,
    }
}

impl Dist for Gamma {
    type Value = f64;
    fn draw<R: Rng + ?Sized>(&self, rng: &mut R) -> f64 {
        standard_gamma(self.shape, rng) / self.rate
    }
    fn ln_pdf(&self, x: &f64) -> f64 {
        let (a, b, x) = (self.shape, self.rate, *x);
        if x < 0.0 || x.is_nan() {
            return f64::NEG_INFINITY;
        }
        if x == 0.0 {
            return match a.partial_cmp(&1.0) {
                Some(std::cmp::Ordering::Less) => f64::INFINITY,
                Some(std::cmp::Ordering::Equal) => b.ln(),
                _ => f64::NEG_INFINITY,
            };
        }
        a * b.ln() - ln_gamma(a) + (a - 1.0) * x.ln() - b * x
    }
}

impl Univariate for Gamma {
    fn cdf(&self, x: f64) -> f64 {
        if x <= 0.0 {
            0.0
        } else if x == f64::INFINITY {
            1.0
        } else {
            gamma_lr(self.shape, self.rate * x)
        }
    }
    fn mean(&self) -> Option<f64> {
        Some(self.shape / self.rate)
    }
    fn variance(&self) -> Option<f64> {
        Some(self.shape / (self.rate * self.rate))
    }
}

/// Inverse-gamma distribution with `shape` `a` and `scale` `b`: the law of
/// `1 / G` for `G ~ Gamma(a, rate b)`.
///
/// # Density function
/// `f(x) = b^a / Gamma(a) x^(-a-1) exp(-b / x)`, `x > 0`; mean `b / (a - 1)`
/// for `a > 1`; variance `b^2 / ((a-1)^2 (a-2))` for `a > 2`; CDF the
/// regularised upper incomplete gamma function `Q(a, b / x)`.
///
/// ```
/// use dpmm_core::dist::{InvGamma, Univariate};
/// let ig = InvGamma::new(3.0, 4.0).unwrap();
/// assert_eq!(ig.mean(), Some(2.0));
/// assert_eq!(ig.variance(), Some(4.0));
/// assert_eq!(InvGamma::new(1.0, 1.0).unwrap().mean(), None);
/// ```
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct InvGamma {
    shape: f64,
    scale: f64,
}

impl InvGamma {
    /// New InvGamma(shape, scale); both must be finite and > 0, else
    /// [`InvalidParameter`](crate::error::DpmmError::InvalidParameter)
    /// naming `shape` or `scale`.
    pub fn new(shape: f64, scale: f64) -> Result<Self> {
        Ok(Self {
            shape: positive("shape", shape)?,
            scale: positive("scale", scale)?,
        })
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

impl Dist for InvGamma {
    type Value = f64;
    fn draw<R: Rng + ?Sized>(&self, rng: &mut R) -> f64 {
        self.scale / standard_gamma(self.shape, rng)
    }
    fn ln_pdf(&self, x: &f64) -> f64 {
        let (a, b, x) = (self.shape, self.scale, *x);
        if x <= 0.0 || x.is_nan() {
            return f64::NEG_INFINITY;
        }
        a * b.ln() - ln_gamma(a) - (a + 1.0) * x.ln() - b / x
    }
}

impl Univariate for InvGamma {
    fn cdf(&self, x: f64) -> f64 {
        if x <= 0.0 {
            0.0
        } else if x == f64::INFINITY {
            1.0
        } else {
            gamma_ur(self.shape, self.scale / x)
        }
    }
    fn mean(&self) -> Option<f64> {
        (self.shape > 1.0).then(|| self.scale / (self.shape - 1.0))
    }
    fn variance(&self) -> Option<f64> {
        (self.shape > 2.0).then(|| {
            let am1 = self.shape - 1.0;
            self.scale * self.scale / (am1 * am1 * (self.shape - 2.0))
        })
    }
}

/// Exponential distribution with `rate` `r`: density `r exp(-r x)`, `x >= 0`;
/// mean `1 / r`, variance `1 / r^2`. In the Bayesian Lasso the scales have
/// `tau2 ~ Exponential(lambda2 / 2)` (paper Eq. 5).
///
/// ```
/// use dpmm_core::dist::{Exponential, Univariate};
/// let e = Exponential::new(0.5).unwrap();
/// assert_eq!(e.mean(), Some(2.0));
/// assert!((e.cdf(2.0) - (1.0 - (-1.0f64).exp())).abs() < 1e-15);
/// ```
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Exponential {
    rate: f64,
}

impl Exponential {
    /// New Exponential(rate); rate must be finite and > 0, else
    /// [`InvalidParameter`](crate::error::DpmmError::InvalidParameter) naming `rate`.
    pub fn new(rate: f64) -> Result<Self> {
        Ok(Self {
            rate: positive("rate", rate)?,
        })
    }
    /// Rate.
    #[must_use]
    pub fn rate(&self) -> f64 {
        self.rate
    }
}

impl Dist for Exponential {
    type Value = f64;
    fn draw<R: Rng + ?Sized>(&self, rng: &mut R) -> f64 {
        let e: f64 = rand_distr::Exp1.sample(rng);
        e / self.rate
    }
    fn ln_pdf(&self, x: &f64) -> f64 {
        if *x < 0.0 || x.is_nan() {
            f64::NEG_INFINITY
        } else {
            self.rate.ln() - self.rate * x
        }
    }
}

impl Univariate for Exponential {
    fn cdf(&self, x: f64) -> f64 {
        if x <= 0.0 {
            0.0
        } else {
            -(-self.rate * x).exp_m1()
        }
    }
    fn mean(&self) -> Option<f64> {
        Some(1.0 / self.rate)
    }
    fn variance(&self) -> Option<f64> {
        Some(1.0 / (self.rate * self.rate))
    }
}

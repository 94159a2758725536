//! The inverse Gaussian (Wald) law and the law of its reciprocal, which is the
//! Bayesian-Lasso conditional of a scale `tau2` (paper Eq. 12, MATH.md section 4).

use super::{Dist, Univariate, ln_std_normal_cdf, std_normal_cdf};
use crate::error::{DpmmError, Result, positive};
use rand::{Rng, RngExt};
use rand_distr::{Distribution, StandardNormal};

/// Inverse Gaussian (Wald) with `mean` `mu` and `shape` `lambda`.
///
/// # Density function
/// `f(x) = sqrt(lambda / (2 pi x^3)) exp(-lambda (x - mu)^2 / (2 mu^2 x))`,
/// `x > 0`; mean `mu`, variance `mu^3 / lambda`; CDF
/// `Phi(sqrt(lambda/x) (x/mu - 1)) + exp(2 lambda / mu) Phi(-sqrt(lambda/x) (x/mu + 1))`
/// (Chhikara & Folks 1989, Eq. 2.3; the second term is evaluated in log space).
///
/// `mean = +inf` is accepted: it is the limit `mu -> inf`, the Levy law with
/// density `sqrt(lambda / (2 pi x^3)) exp(-lambda / (2x))`, i.e. `1 / X ~
/// Gamma(1/2, rate lambda / 2)`. It arises in the Bayesian Lasso when a
/// coefficient is exactly zero.
///
/// # Sampling
/// Michael, Schucany & Haas (1976), written as
/// `x = mu / (1 + r + sqrt(r (r + 2)))`, `r = mu v^2 / (2 lambda)`, `v ~ N(0,1)`,
/// then `x` with probability `mu / (mu + x)` else `mu^2 / x`. This is the same
/// algorithm as `rand_distr::InverseGaussian`, rearranged so that it does not
/// cancel catastrophically when `mu / lambda` is large (at `mu / lambda =
/// 1e10`, 89% of `rand_distr`'s draws are `<= 0`; in the Bayesian Lasso
/// `mu / lambda = sigma / (lambda |beta_j|)` reaches that as a coefficient shrinks).
///
/// ```
/// use dpmm_core::dist::{InverseGaussian, Univariate};
/// let w = InverseGaussian::new(2.0, 4.0).unwrap();
/// assert_eq!(w.mean(), Some(2.0));
/// assert_eq!(w.variance(), Some(2.0));
/// assert!(InverseGaussian::new(-1.0, 1.0).is_err());
/// ```
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct InverseGaussian {
    mean: f64,
    shape: f64,
}

impl InverseGaussian {
    /// New InverseGaussian(mean, shape); `shape` finite and > 0, `mean` > 0
    /// (finite, or `+inf` for the Levy limit). Otherwise
    /// [`InvalidParameter`](crate::error::DpmmError::InvalidParameter)
    /// naming `mean` or `shape`.
    pub fn new(mean: f64, shape: f64) -> Result<Self> {
        if mean.is_nan() || mean <= 0.0 {
            return Err(DpmmError::invalid(
                "mean",
                mean,
                "must be > 0 (finite, or +inf for the Levy limit)",
            ));
        }
        Ok(Self {
            mean,
            shape: positive("shape", shape)?,
        })
    }
    /// The mean `mu` (may be `+inf`).
    #[must_use]
    pub fn mu(&self) -> f64 {
        self.mean
    }
    /// The shape `lambda`.
    #[must_use]
    pub fn shape(&self) -> f64 {
        self.shape
    }
    /// Survival function `P(X > x)`, computed directly (not as `1 - cdf`).
    #[must_use]
    pub fn sf(&self, x: f64) -> f64 {
        if x <= 0.0 {
            return 1.0;
        }
        if x == f64::INFINITY {
            return 0.0;
        }
        let (a, b) = self.cdf_args(x);
        let s = std_normal_cdf(-a) - self.second_term(b);
        s.clamp(0.0, 1.0)
    }
    /// The arguments `sqrt(lambda/x) (x/mu -+ 1)` of the two normal CDFs.
    fn cdf_args(&self, x: f64) -> (f64, f64) {
        let s = (self.shape / x).sqrt();
        let r = x / self.mean;
        (s * (r - 1.0), s * (r + 1.0))
    }
    /// `exp(2 lambda / mu) Phi(-b)`, in log space so it neither overflows nor underflows early.
    fn second_term(&self, b: f64) -> f64 {
        (2.0 * self.shape / self.mean + ln_std_normal_cdf(-b)).exp()
    }
}

impl Dist for InverseGaussian {
    type Value = f64;
    fn draw<R: Rng + ?Sized>(&self, rng: &mut R) -> f64 {
        let (mu, lambda) = (self.mean, self.shape);
        let v: f64 = StandardNormal.sample(rng);
        let y = v * v;
        let r = mu * y / (2.0 * lambda);
        if !r.is_finite() {
            // Levy limit (or mu so large that r overflows): x = lambda / v^2,
            // accepted with probability mu / (mu + x) -> 1.
            return lambda / y;
        }
        let x = mu / (1.0 + r + (r * (r + 2.0)).sqrt());
        let u: f64 = rng.random();
        if u * (mu + x) <= mu {
            x
        } else {
            mu * (1.0 + r + (r * (r + 2.0)).sqrt())
        }
    }
    fn ln_pdf(&self, x: &f64) -> f64 {
        let x = *x;
        if x <= 0.0 || x.is_nan() {
            return f64::NEG_INFINITY;
        }
        let d = x / self.mean - 1.0;
        0.5 * (self.shape / (2.0 * std::f64::consts::PI * x * x * x)).ln()
            - self.shape * d * d / (2.0 * x)
    }
}

impl Univariate for InverseGaussian {
    fn cdf(&self, x: f64) -> f64 {
        if x <= 0.0 {
            return 0.0;
        }
        if x == f64::INFINITY {
            return 1.0;
        }
        let (a, b) = self.cdf_args(x);
        (std_normal_cdf(a) + self.second_term(b)).clamp(0.0, 1.0)
    }
    fn mean(&self) -> Option<f64> {
        self.mean.is_finite().then_some(self.mean)
    }
    fn variance(&self) -> Option<f64> {
        self.mean
            .is_finite()
            .then(|| self.mean * self.mean * self.mean / self.shape)
    }
}

/// The law of `1 / W` for `W ~ InverseGaussian(mean, shape)`: the Bayesian-Lasso
/// conditional of `tau2` (MATH.md section 4 gives the one of `1 / tau2`).
/// Draws return `tau2` directly.
///
/// # Density function
/// With `f_W` the inverse Gaussian density, `f(t) = f_W(1/t) / t^2` (the
/// Jacobian of `t = 1/w`); CDF `P(1/W <= t) = P(W >= 1/t)`, the inverse
/// Gaussian survival function at `1/t`; mean `1/mu + 1/lambda`, variance
/// `1/(mu lambda) + 2/lambda^2` (Chhikara & Folks 1989, section 2.4).
///
/// ```
/// use dpmm_core::dist::{ReciprocalInverseGaussian, Univariate};
/// let t = ReciprocalInverseGaussian::new(2.0, 4.0).unwrap();
/// assert_eq!(t.mean(), Some(0.75));
/// assert_eq!(t.variance(), Some(0.25));
/// ```
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ReciprocalInverseGaussian {
    inner: InverseGaussian,
}

impl ReciprocalInverseGaussian {
    /// The law of `1/W`, `W ~ InverseGaussian(mean, shape)` (see
    /// [`InverseGaussian::new`] for the domain).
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

    /// In place, each `values[j]` (a mean `mu_j`) becomes a draw `1 / W_j`,
    /// `W_j ~ InverseGaussian(mu_j, shape)`, for `j = 0, 1, ...` in turn:
    /// the same random numbers, consumed in the same order, and
    /// bit-identical values as `ReciprocalInverseGaussian::new(mu_j,
    /// shape)?.draw(rng)` one after the other (the algorithm of
    /// [`InverseGaussian`]). The random numbers of a chunk of draws are
    /// taken first and the arithmetic (a square root and two divisions per
    /// draw) runs afterwards, independent across draws, so that it
    /// pipelines instead of waiting on each draw in turn. No allocation.
    /// Every mean must be `> 0` (finite or `+inf`) and `shape` finite and
    /// `> 0`: the caller validates (debug-asserted).
    pub(crate) fn draw_in_place<R: Rng + ?Sized>(values: &mut [f64], shape: f64, rng: &mut R) {
        const CHUNK: usize = 32;
        debug_assert!(shape.is_finite() && shape > 0.0);
        let lambda = shape;
        for chunk in values.chunks_mut(CHUNK) {
            let mut mu = [0.0f64; CHUNK];
            // u[j] < 0: the draw was the Levy limit, already final in chunk[j]
            let mut u = [0.0f64; CHUNK];
            for ((o, m), uj) in chunk.iter_mut().zip(mu.iter_mut()).zip(u.iter_mut()) {
                *m = *o;
                debug_assert!(*m > 0.0);
                let v: f64 = StandardNormal.sample(rng);
                let y = v * v;
                let r = *m * y / (2.0 * lambda);
                if r.is_finite() {
                    *o = r;
                    *uj = rng.random();
                } else {
                    *o = 1.0 / (lambda / y);
                    *uj = -1.0;
                }
            }
            for ((o, &m), &uj) in chunk.iter_mut().zip(mu.iter()).zip(u.iter()) {
                if uj >= 0.0 {
                    let r = *o;
                    let d = 1.0 + r + (r * (r + 2.0)).sqrt();
                    let x = m / d;
                    let w = if uj * (m + x) <= m { x } else { m * d };
                    *o = 1.0 / w;
                }
            }
        }
    }
}

impl Dist for ReciprocalInverseGaussian {
    type Value = f64;
    fn draw<R: Rng + ?Sized>(&self, rng: &mut R) -> f64 {
        1.0 / self.inner.draw(rng)
    }
    fn ln_pdf(&self, t: &f64) -> f64 {
        let t = *t;
        if t <= 0.0 || t.is_nan() {
            return f64::NEG_INFINITY;
        }
        self.inner.ln_pdf(&(1.0 / t)) - 2.0 * t.ln()
    }
}

impl Univariate for ReciprocalInverseGaussian {
    fn cdf(&self, t: f64) -> f64 {
        if t <= 0.0 {
            0.0
        } else {
            self.inner.sf(1.0 / t)
        }
    }
    fn mean(&self) -> Option<f64> {
        Some(1.0 / self.inner.mean + 1.0 / self.inner.shape)
    }
    fn variance(&self) -> Option<f64> {
        let (mu, l) = (self.inner.mean, self.inner.shape);
        Some(1.0 / (mu * l) + 2.0 / (l * l))
    }
}

//! The common conjugate families (Gelman et al., *Bayesian Data Analysis*,
//! 3rd ed., 2013, chapters 2-3: "BDA3").

use super::Conjugate;
use super::likelihoods::{
    Binomial, BinomialStats, Categorical, ExponentialRate, ExponentialStats, NormalMean,
    NormalMeanHetero, NormalMeanStats, NormalMeanVariance, NormalPrecision, NormalSample,
    NormalVariance, PoissonRate, PoissonStats, PrecisionStats, SquaresStats,
};
use crate::dist::{Beta, Dirichlet, Gamma, InvGamma, Normal, NormalInvGamma};
use crate::error::{DpmmError, Result, non_negative, positive};
use nalgebra::DVector;

/// The Gaussian prior of a mean whose variance is a multiple of the data's:
/// `theta | v ~ N(mean, v / kappa)` with the observation variance `v` given
/// in [`NormalMeanStats::variance`] (BDA3 section 3.3, the conditional of the
/// mean under a normal-inverse-gamma prior).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ScaledNormal {
    /// Prior location `m0`.
    pub mean: f64,
    /// Prior pseudo-count `kappa0 > 0` (`Var(theta) = v / kappa0`).
    pub kappa: f64,
}

fn check_normal_mean_stats(s: &NormalMeanStats) -> Result<f64> {
    if !s.sum.is_finite() {
        return Err(DpmmError::invalid("sum", s.sum, "must be finite"));
    }
    positive("variance", s.variance)
}

/// Normal mean, known variance: prior `N(m0, v0)`, data `x_i ~ N(theta, v)`:
/// `theta | x ~ N(v_n (m0 / v0 + sum x / v), v_n)`, `1 / v_n = 1 / v0 + n / v`
/// (BDA3 Eq. 2.12).
impl Conjugate<NormalMean> for Normal {
    type Posterior = Normal;
    const NAME: &'static str = "Normal-Normal (known variance)";
    const CITATION: &'static str = "Gelman et al., BDA3, section 2.5, Eq. 2.12";
    fn posterior(&self, s: &NormalMeanStats) -> Result<Normal> {
        let v = check_normal_mean_stats(s)?;
        let prec = 1.0 / self.var() + s.n as f64 / v;
        let vn = 1.0 / prec;
        Normal::new(vn * (self.mu() / self.var() + s.sum / v), vn)
    }
}

/// Normal mean, known unequal variances: prior `N(m0, v0)`, data `x_k ~
/// N(theta, v_k)`: `theta | x ~ N(v_n (m0 / v0 + sum x_k / v_k), v_n)`, `1 /
/// v_n = 1 / v0 + sum 1 / v_k` (BDA3 Eq. 2.12 with a precision per
/// observation; the update of a coefficient mean shared across clusters).
///
/// ```
/// use dpmm_core::conjugate::{Conjugate, NormalMeanHetero, PrecisionStats};
/// use dpmm_core::dist::{Normal, Univariate};
/// // x = (1, 3) with variances (1, 3) under N(0, 1): precision 1 + 1 + 1/3
/// let s = PrecisionStats { precision: 1.0 + 1.0 / 3.0, weighted_sum: 1.0 + 1.0 };
/// let post = Conjugate::<NormalMeanHetero>::posterior(&Normal::new(0.0, 1.0)?, &s)?;
/// assert!((post.mean().unwrap() - 2.0 / (7.0 / 3.0)).abs() < 1e-12);
/// # Ok::<(), dpmm_core::DpmmError>(())
/// ```
impl Conjugate<NormalMeanHetero> for Normal {
    type Posterior = Normal;
    const NAME: &'static str = "Normal-Normal (known unequal variances)";
    const CITATION: &'static str =
        "Gelman et al., BDA3, section 2.5, Eq. 2.12 (one precision per observation)";
    fn posterior(&self, s: &PrecisionStats) -> Result<Normal> {
        let extra = non_negative("precision", s.precision)?;
        if !s.weighted_sum.is_finite() {
            return Err(DpmmError::invalid(
                "weighted_sum",
                s.weighted_sum,
                "must be finite",
            ));
        }
        let prec = 1.0 / self.var() + extra;
        let vn = 1.0 / prec;
        Normal::new(vn * (self.mu() / self.var() + s.weighted_sum), vn)
    }
}

/// Normal mean, variance scaled by the data's: prior `N(m0, v / kappa0)`,
/// data `x_i ~ N(theta, v)`: `theta | x ~ N((kappa0 m0 + sum x) / (kappa0 + n),
/// v / (kappa0 + n))` (BDA3 section 3.3).
impl Conjugate<NormalMean> for ScaledNormal {
    type Posterior = Normal;
    const NAME: &'static str = "Normal-Normal (variance scaled by a parameter)";
    const CITATION: &'static str = "Gelman et al., BDA3, section 3.3";
    fn posterior(&self, s: &NormalMeanStats) -> Result<Normal> {
        let v = check_normal_mean_stats(s)?;
        let kappa = positive("kappa", self.kappa)?;
        if !self.mean.is_finite() {
            return Err(DpmmError::invalid("mean", self.mean, "must be finite"));
        }
        let kn = kappa + s.n as f64;
        Normal::new((kappa * self.mean + s.sum) / kn, v / kn)
    }
}

/// Normal mean and variance: prior `NIG(m0, k0, a0, b0)`, data `x_i ~ N(mu,
/// sigma2)`: `NIG(mn, kn, an, bn)` with `kn = k0 + n`, `mn = (k0 m0 + n xbar) /
/// kn`, `an = a0 + n/2`, `bn = b0 + S/2 + k0 n (xbar - m0)^2 / (2 kn)`, `S =
/// sum (x - xbar)^2` (BDA3 section 3.3, Eqs. for the conjugate prior).
impl Conjugate<NormalMeanVariance> for NormalInvGamma {
    type Posterior = NormalInvGamma;
    const NAME: &'static str = "Normal-inverse-gamma (mean and variance)";
    const CITATION: &'static str = "Gelman et al., BDA3, section 3.3";
    fn posterior(&self, s: &NormalSample) -> Result<NormalInvGamma> {
        if !s.sum.is_finite() {
            return Err(DpmmError::invalid("sum", s.sum, "must be finite"));
        }
        non_negative("sum_sq", s.sum_sq)?;
        let (k0, m0) = (self.kappa(), self.location());
        let ig = self.sigma2_marginal();
        let n = s.n as f64;
        let kn = k0 + n;
        let (xbar, centred) = if s.n == 0 {
            (0.0, 0.0)
        } else {
            let xbar = s.sum / n;
            (xbar, (s.sum_sq - n * xbar * xbar).max(0.0))
        };
        let mn = (k0 * m0 + s.sum) / kn;
        let d = xbar - m0;
        let bn = ig.scale() + 0.5 * centred + k0 * n * d * d / (2.0 * kn);
        NormalInvGamma::new(mn, kn, ig.shape() + 0.5 * n, bn)
    }
}

/// Normal variance, known means: prior `InvGamma(a0, b0)`, data
/// `z_i ~ N(0, c_i sigma2)`: `sigma2 | z ~ InvGamma(a0 + n/2, b0 + ss/2)`
/// (BDA3 section 2.6).
impl Conjugate<NormalVariance> for InvGamma {
    type Posterior = InvGamma;
    const NAME: &'static str = "InvGamma-Normal (variance)";
    const CITATION: &'static str = "Gelman et al., BDA3, section 2.6";
    fn posterior(&self, s: &SquaresStats) -> Result<InvGamma> {
        let ss = non_negative("ss", s.ss)?;
        InvGamma::new(self.shape() + 0.5 * s.n as f64, self.scale() + 0.5 * ss)
    }
}

/// Normal precision, known means: prior `Gamma(a, b)`, data `z_i ~ N(0, c_i /
/// tau)`: `tau | z ~ Gamma(a + n/2, b + ss/2)` (BDA3 section 2.6).
impl Conjugate<NormalPrecision> for Gamma {
    type Posterior = Gamma;
    const NAME: &'static str = "Gamma-Normal (precision)";
    const CITATION: &'static str = "Gelman et al., BDA3, section 2.6";
    fn posterior(&self, s: &SquaresStats) -> Result<Gamma> {
        let ss = non_negative("ss", s.ss)?;
        Gamma::new(self.shape() + 0.5 * s.n as f64, self.rate() + 0.5 * ss)
    }
}

/// Exponential rate with a known factor in the link: prior `Gamma(a, b)`,
/// data `x_i ~ Exponential(c theta)`: `theta | x ~ Gamma(a + n, b + c sum x)`.
/// With `c = 1/2` this is the Bayesian-Lasso `lambda2` update (paper Eq. 14).
impl Conjugate<ExponentialRate> for Gamma {
    type Posterior = Gamma;
    const NAME: &'static str = "Gamma-Exponential (rate, scaled link)";
    const CITATION: &'static str = "Gelman et al., BDA3, section 2.6; paper Eq. 14 with c = 1/2";
    fn posterior(&self, s: &ExponentialStats) -> Result<Gamma> {
        let sum = non_negative("sum", s.sum)?;
        let c = positive("factor", s.factor)?;
        Gamma::new(self.shape() + s.n as f64, self.rate() + c * sum)
    }
}

/// Poisson rate with exposures: prior `Gamma(a, b)`, data `y_i ~ Poisson(e_i
/// theta)`: `theta | y ~ Gamma(a + sum y, b + sum e)` (BDA3 section 2.6).
impl Conjugate<PoissonRate> for Gamma {
    type Posterior = Gamma;
    const NAME: &'static str = "Gamma-Poisson (rate)";
    const CITATION: &'static str = "Gelman et al., BDA3, section 2.6";
    fn posterior(&self, s: &PoissonStats) -> Result<Gamma> {
        let e = non_negative("exposure", s.exposure)?;
        Gamma::new(self.shape() + s.count as f64, self.rate() + e)
    }
}

/// Beta-Binomial: prior `Beta(a, b)`, `y` successes in `t` trials:
/// `p | y ~ Beta(a + y, b + t - y)` (BDA3 section 2.4).
impl Conjugate<Binomial> for Beta {
    type Posterior = Beta;
    const NAME: &'static str = "Beta-Binomial";
    const CITATION: &'static str = "Gelman et al., BDA3, section 2.4";
    fn posterior(&self, s: &BinomialStats) -> Result<Beta> {
        if s.successes > s.trials {
            return Err(DpmmError::invalid(
                "successes",
                s.successes as f64,
                &format!("exceeds trials = {}", s.trials),
            ));
        }
        Beta::new(
            self.alpha() + s.successes as f64,
            self.beta() + (s.trials - s.successes) as f64,
        )
    }
}

/// Dirichlet-Categorical: prior `Dirichlet(alpha)`, category counts `n_k`:
/// `pi | c ~ Dirichlet(alpha + n)` (BDA3 section 3.4).
impl Conjugate<Categorical> for Dirichlet {
    type Posterior = Dirichlet;
    const NAME: &'static str = "Dirichlet-Categorical";
    const CITATION: &'static str = "Gelman et al., BDA3, section 3.4";
    fn posterior(&self, counts: &Vec<usize>) -> Result<Dirichlet> {
        let k = self.alpha().len();
        if counts.len() != k {
            return Err(DpmmError::DimensionMismatch {
                trajectory: "-".into(),
                field: "category counts".into(),
                expected: k,
                got: counts.len(),
            });
        }
        let alpha = DVector::from_iterator(
            k,
            self.alpha().iter().zip(counts).map(|(a, &n)| a + n as f64),
        );
        Dirichlet::new(alpha)
    }
}

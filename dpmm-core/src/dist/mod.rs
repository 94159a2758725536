//! Distribution values: things one can draw from and evaluate.
//!
//! Every conditional rule in [`crate::conjugate`] returns one of these, so a
//! test can check a conditional's density, CDF or moments without running a
//! sampler. Parameterisations follow MATH.md: `Gamma(shape, rate)`,
//! `InvGamma(shape, scale)`, `Exponential(rate)`, `InverseGaussian(mean, shape)`
//! (Wald), `Normal(mean, variance)`.
//!
//! Constructors validate their parameters and return
//! [`DpmmError::InvalidParameter`](crate::error::DpmmError::InvalidParameter)
//! naming the bad one; once built, a value never produces NaN from `draw`.
//! Special functions come from `statrs` (incomplete gamma and beta, `erfc`,
//! `ln_gamma`), variates from `rand_distr`, except where noted (the inverse
//! Gaussian sampler, which `rand_distr` evaluates in a form that loses all
//! precision when `mean / shape` is large, as it becomes in the Bayesian Lasso
//! when a coefficient shrinks towards zero).
//!
//! | type | parameters | `Value` |
//! |---|---|---|
//! | [`Gamma`] | shape, rate | `f64` |
//! | [`InvGamma`] | shape, scale | `f64` |
//! | [`Exponential`] | rate | `f64` |
//! | [`InverseGaussian`] | mean, shape | `f64` |
//! | [`ReciprocalInverseGaussian`] | mean, shape of `1 / X` | `f64` |
//! | [`Normal`] | mean, variance | `f64` |
//! | [`Beta`] | alpha, beta | `f64` |
//! | [`Dirichlet`] | concentrations | `DVector<f64>` |
//! | [`MvNormalPrecision`] | mean, Cholesky of precision, scale | `DVector<f64>` |
//! | [`NormalInvGamma`] | location, kappa, shape, scale | `(mu, sigma2)` |
//!
//! ```
//! use dpmm_core::dist::{Dist, Gamma, Univariate};
//! use rand::SeedableRng;
//! let g = Gamma::new(2.0, 4.0).unwrap();
//! assert_eq!(g.mean(), Some(0.5));
//! let mut rng = rand::rngs::StdRng::seed_from_u64(1);
//! let x = g.draw(&mut rng);
//! assert!(x > 0.0 && g.ln_pdf(&x).is_finite());
//! assert!((g.cdf(0.5) - 0.593994150290162).abs() < 1e-12);
//! ```

mod bernoulli;
mod beta;
mod gamma;
mod inverse_gaussian;
mod normal;
mod normal_inv_gamma;

pub use bernoulli::Bernoulli;
pub use beta::{Beta, Dirichlet};
pub use gamma::{Exponential, Gamma, InvGamma};
pub use inverse_gaussian::{InverseGaussian, ReciprocalInverseGaussian};
pub use normal::{MvNormalPrecision, Normal};
pub use normal_inv_gamma::NormalInvGamma;

use rand::Rng;

/// A distribution value: draw and log density.
pub trait Dist {
    /// The type of a draw.
    type Value;
    /// One draw.
    fn draw<R: Rng + ?Sized>(&self, rng: &mut R) -> Self::Value;
    /// Log density (with respect to Lebesgue or counting measure) at `x`;
    /// `-inf` outside the support.
    fn ln_pdf(&self, x: &Self::Value) -> f64;
}

/// A univariate distribution with a CDF and (where finite) moments.
pub trait Univariate: Dist<Value = f64> {
    /// Cumulative distribution function `P(X <= x)`.
    fn cdf(&self, x: f64) -> f64;
    /// Mean, if finite.
    fn mean(&self) -> Option<f64>;
    /// Variance, if finite.
    fn variance(&self) -> Option<f64>;
}

/// `ln erfc(x)`, accurate also where `erfc` underflows (`x` beyond about 26):
/// there the asymptotic series `erfc(x) ~ exp(-x^2) / (x sqrt(pi)) *
/// (1 - 1/(2x^2) + 3/(2x^2)^2 - 15/(2x^2)^3 + ...)` (Abramowitz & Stegun
/// 7.1.23), whose truncation error at `x >= 20` is below `1e-13` relative.
pub(crate) fn ln_erfc(x: f64) -> f64 {
    if x < 20.0 {
        statrs::function::erf::erfc(x).ln()
    } else {
        let t = 1.0 / (2.0 * x * x);
        let mut term = 1.0;
        let mut sum = 1.0;
        for k in 1..=6 {
            term *= -((2 * k - 1) as f64) * t;
            sum += term;
        }
        -x * x - x.ln() - 0.5 * std::f64::consts::PI.ln() + sum.ln()
    }
}

/// Standard normal CDF `Phi(x) = erfc(-x / sqrt 2) / 2`.
pub(crate) fn std_normal_cdf(x: f64) -> f64 {
    0.5 * statrs::function::erf::erfc(-x / std::f64::consts::SQRT_2)
}

/// `ln Phi(x)` via [`ln_erfc`], accurate in the far lower tail.
pub(crate) fn ln_std_normal_cdf(x: f64) -> f64 {
    ln_erfc(-x / std::f64::consts::SQRT_2) - std::f64::consts::LN_2
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn ln_erfc_is_continuous_at_the_switch() {
        let below = statrs::function::erf::erfc(19.999_999).ln();
        let above = ln_erfc(20.0);
        // d/dx ln erfc(x) ~ -2x, so a 1e-6 step moves it by 4e-5.
        assert!((below - above).abs() < 1e-4, "{below} vs {above}");
        // Far tail stays finite where erfc itself underflows.
        assert!(statrs::function::erf::erfc(40.0) == 0.0);
        assert!(ln_erfc(40.0).is_finite());
        let exact = -1600.0 - 40f64.ln() - 0.5 * std::f64::consts::PI.ln();
        assert!((ln_erfc(40.0) - exact).abs() < 1e-3);
    }

    #[test]
    fn std_normal_cdf_values() {
        assert!((std_normal_cdf(0.0) - 0.5).abs() < 1e-15);
        let d = std_normal_cdf(1.959_963_984_540_054) - 0.975;
        // statrs' erfc is accurate to about 1e-12 absolute here.
        assert!(d.abs() < 1e-11, "{d}");
        assert!((ln_std_normal_cdf(-1.0) - std_normal_cdf(-1.0).ln()).abs() < 1e-12);
    }
}

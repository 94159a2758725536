//! Scalar draws and log densities used by generated samplers, with the
//! parameterisations of MATH.md: `Gamma(shape, rate)`, `InvGamma(shape, scale)`,
//! `InverseGaussian(mean, shape)` (Wald), `Exponential(rate)`.
//!
//! These are thin, allocation-free wrappers over `rand_distr` that validate their
//! parameters and return a typed [`DpmmError`] naming the variable instead of
//! panicking or returning NaN.

use crate::error::{DpmmError, Result};
use rand::Rng;
use rand::RngExt;
use rand_distr::Distribution;

fn check(name: &str, what: &str, v: f64) -> Result<f64> {
    if v.is_finite() && v > 0.0 {
        Ok(v)
    } else {
        Err(DpmmError::invalid(
            name,
            v,
            &format!("{what} must be finite and > 0"),
        ))
    }
}

/// One draw from `Gamma(shape, rate)` (density `b^a x^(a-1) e^(-b x) / Gamma(a)`).
/// `name` is the variable being updated, for the error message.
pub fn gamma<R: Rng + ?Sized>(name: &str, shape: f64, rate: f64, rng: &mut R) -> Result<f64> {
    let shape = check(name, "gamma shape", shape)?;
    let rate = check(name, "gamma rate", rate)?;
    let d = rand_distr::Gamma::new(shape, 1.0 / rate)
        .map_err(|_| DpmmError::invalid(name, shape, "invalid gamma parameters"))?;
    let x = d.sample(rng);
    // A gamma draw can underflow to 0 for tiny shapes; keep it strictly positive.
    Ok(x.max(f64::MIN_POSITIVE))
}

/// One draw from `InvGamma(shape, scale)`: `1 / Gamma(shape, rate = scale)`.
pub fn inv_gamma<R: Rng + ?Sized>(name: &str, shape: f64, scale: f64, rng: &mut R) -> Result<f64> {
    let g = gamma(name, shape, scale, rng)?;
    Ok(1.0 / g)
}

/// One draw of `tau2 = 1 / W`, `W ~ InverseGaussian(mean, shape)`: the
/// Bayesian-Lasso conditional of a scale (paper Eq. 12, MATH.md section 4).
/// A coefficient of exactly zero gives an infinite mean; the limit law of `W` is
/// then `Gamma(1/2, rate = shape / 2)` (the GIG with `a = 0`), drawn instead.
pub fn recip_inverse_gaussian<R: Rng + ?Sized>(
    name: &str,
    mean: f64,
    shape: f64,
    rng: &mut R,
) -> Result<f64> {
    let shape = check(name, "inverse-Gaussian shape", shape)?;
    let w = if mean.is_infinite() && mean > 0.0 {
        // p(w) ∝ w^(-3/2) exp(-shape / (2 w)) as mean -> inf: 1/w ~ Gamma(1/2, shape/2)
        return gamma(name, 0.5, shape / 2.0, rng);
    } else {
        let mean = check(name, "inverse-Gaussian mean", mean)?;
        rand_distr::InverseGaussian::new(mean, shape)
            .map_err(|_| DpmmError::invalid(name, mean, "invalid inverse-Gaussian parameters"))?
            .sample(rng)
    };
    check(name, "inverse-Gaussian draw", w).map(|w| 1.0 / w)
}

/// One draw from `Exponential(rate)`.
pub fn exponential<R: Rng + ?Sized>(name: &str, rate: f64, rng: &mut R) -> Result<f64> {
    let rate = check(name, "exponential rate", rate)?;
    let e: f64 = rand_distr::Exp1.sample(rng);
    Ok((e / rate).max(f64::MIN_POSITIVE))
}

/// One Escobar & West (1995) update of a DP concentration `alpha` with a
/// `Gamma(a, b)` (shape, rate) prior, given `k` occupied clusters among `m`
/// items (MATH.md section 4): `eta ~ Beta(alpha + 1, m)`, then a two-component
/// gamma mixture with odds `(a + k - 1) / (m (b - ln eta))`.
pub fn escobar_west<R: Rng + ?Sized>(
    alpha: f64,
    k: usize,
    m: usize,
    a: f64,
    b: f64,
    rng: &mut R,
) -> Result<f64> {
    check("alpha", "concentration", alpha)?;
    if m == 0 || k == 0 {
        return gamma("alpha", a, b, rng);
    }
    let eta = rand_distr::Beta::new(alpha + 1.0, m as f64)
        .map_err(|_| DpmmError::invalid("alpha", alpha, "invalid Beta(alpha + 1, m)"))?
        .sample(rng)
        .max(f64::MIN_POSITIVE);
    let rate = b - eta.ln();
    let (k, m) = (k as f64, m as f64);
    let odds = (a + k - 1.0) / (m * rate);
    let w = odds / (1.0 + odds);
    let u: f64 = rng.random();
    let shape = if u < w { a + k } else { a + k - 1.0 };
    gamma("alpha", shape, rate, rng)
}

/// Log density of `Gamma(shape, rate)` at `x > 0`.
#[must_use]
pub fn ln_gamma_pdf(x: f64, shape: f64, rate: f64) -> f64 {
    shape * rate.ln() - ln_gamma_fn(shape) + (shape - 1.0) * x.ln() - rate * x
}

/// Log density of `InvGamma(shape, scale)` at `x > 0`.
#[must_use]
pub fn ln_inv_gamma_pdf(x: f64, shape: f64, scale: f64) -> f64 {
    shape * scale.ln() - ln_gamma_fn(shape) - (shape + 1.0) * x.ln() - scale / x
}

/// Log density of `Exponential(rate)` at `x >= 0`.
#[must_use]
pub fn ln_exponential_pdf(x: f64, rate: f64) -> f64 {
    rate.ln() - rate * x
}

/// Log density of `N(0, var)` at `x`.
#[must_use]
pub fn ln_normal0_pdf(x: f64, var: f64) -> f64 {
    -0.5 * (2.0 * std::f64::consts::PI * var).ln() - x * x / (2.0 * var)
}

/// `ln Gamma(x)` (statrs).
#[must_use]
pub fn ln_gamma_fn(x: f64) -> f64 {
    statrs::function::gamma::ln_gamma(x)
}

/// Draw an index with probability proportional to `exp(ln_w[k])`, stably
/// (subtracting the maximum). Returns `None` if no weight is finite.
pub fn categorical_ln<R: Rng + ?Sized>(ln_w: &[f64], rng: &mut R) -> Option<usize> {
    let max = ln_w
        .iter()
        .copied()
        .filter(|w| w.is_finite())
        .fold(f64::NEG_INFINITY, f64::max);
    if !max.is_finite() {
        return None;
    }
    let total: f64 = ln_w.iter().map(|w| (w - max).exp()).sum();
    let mut u: f64 = rng.random::<f64>() * total;
    let mut last = None;
    for (k, w) in ln_w.iter().enumerate() {
        let e = (w - max).exp();
        if e > 0.0 {
            last = Some(k);
        }
        if u < e {
            return Some(k);
        }
        u -= e;
    }
    last
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::SeedableRng;
    use rand::rngs::StdRng;

    /// Mean and variance of 20k draws against the exact moments, within 5
    /// standard errors (the SE of a sample mean is sd/sqrt(n)).
    fn moments(draws: &[f64]) -> (f64, f64) {
        let n = draws.len() as f64;
        let m = draws.iter().sum::<f64>() / n;
        let v = draws.iter().map(|x| (x - m).powi(2)).sum::<f64>() / (n - 1.0);
        (m, v)
    }

    #[test]
    fn gamma_rate_parameterisation() {
        let mut rng = StdRng::seed_from_u64(1);
        let (a, b) = (3.0, 2.0);
        let d: Vec<f64> = (0..20_000)
            .map(|_| gamma("x", a, b, &mut rng).unwrap())
            .collect();
        let (m, _) = moments(&d);
        let se = (a / (b * b) / 20_000.0).sqrt();
        assert!((m - a / b).abs() < 5.0 * se, "mean {m}");
    }

    #[test]
    fn inv_gamma_scale_parameterisation() {
        let mut rng = StdRng::seed_from_u64(2);
        let (a, s) = (6.0, 3.0);
        let d: Vec<f64> = (0..20_000)
            .map(|_| inv_gamma("x", a, s, &mut rng).unwrap())
            .collect();
        let (m, _) = moments(&d);
        let mean = s / (a - 1.0);
        let var = s * s / ((a - 1.0).powi(2) * (a - 2.0));
        assert!((m - mean).abs() < 5.0 * (var / 20_000.0).sqrt(), "mean {m}");
    }

    #[test]
    fn recip_inverse_gaussian_mean() {
        // E[1/W] for W ~ IG(mu, lam) is 1/mu + 1/lam.
        let mut rng = StdRng::seed_from_u64(3);
        let (mu, lam) = (0.7, 2.0);
        let d: Vec<f64> = (0..20_000)
            .map(|_| recip_inverse_gaussian("t", mu, lam, &mut rng).unwrap())
            .collect();
        let (m, v) = moments(&d);
        assert!(
            (m - (1.0 / mu + 1.0 / lam)).abs() < 5.0 * (v / 20_000.0).sqrt(),
            "mean {m}"
        );
    }

    #[test]
    fn escobar_west_keeps_the_prior() {
        // With alpha ~ prior and k drawn from the CRP given alpha, the update
        // leaves the Gamma(a, b) prior invariant: check the mean after one step.
        let mut rng = StdRng::seed_from_u64(4);
        let (a, b, m) = (2.0, 1.0, 10usize);
        let n = 20_000;
        let mut sum = 0.0;
        for _ in 0..n {
            let alpha = gamma("alpha", a, b, &mut rng).unwrap();
            let mut k = 0;
            for i in 0..m {
                let u: f64 = rng.random();
                if u < alpha / (alpha + i as f64) {
                    k += 1;
                }
            }
            sum += escobar_west(alpha, k, m, a, b, &mut rng).unwrap();
        }
        let mean = sum / n as f64;
        let se = (a / (b * b) / n as f64).sqrt();
        assert!((mean - a / b).abs() < 5.0 * se, "mean {mean}");
    }

    #[test]
    fn bad_parameters_are_errors() {
        let mut rng = StdRng::seed_from_u64(5);
        assert!(gamma("lambda2", -1.0, 1.0, &mut rng).is_err());
        assert!(inv_gamma("sigma2", 1.0, f64::NAN, &mut rng).is_err());
        assert!(categorical_ln(&[f64::NEG_INFINITY], &mut rng).is_none());
    }
}

/// The law `Gamma(shape, rate)`, as a conditional returns it.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct GammaLaw {
    /// Shape.
    pub shape: f64,
    /// Rate.
    pub rate: f64,
}

impl GammaLaw {
    /// One draw (`name` names the variable in errors).
    pub fn draw<R: Rng + ?Sized>(&self, name: &str, rng: &mut R) -> Result<f64> {
        gamma(name, self.shape, self.rate, rng)
    }
    /// Log density.
    #[must_use]
    pub fn ln_pdf(&self, x: f64) -> f64 {
        ln_gamma_pdf(x, self.shape, self.rate)
    }
    /// Mean `shape / rate`.
    #[must_use]
    pub fn mean(&self) -> f64 {
        self.shape / self.rate
    }
}

/// The law `InvGamma(shape, scale)`, as a conditional returns it.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct InvGammaLaw {
    /// Shape.
    pub shape: f64,
    /// Scale.
    pub scale: f64,
}

impl InvGammaLaw {
    /// One draw.
    pub fn draw<R: Rng + ?Sized>(&self, name: &str, rng: &mut R) -> Result<f64> {
        inv_gamma(name, self.shape, self.scale, rng)
    }
    /// Log density.
    #[must_use]
    pub fn ln_pdf(&self, x: f64) -> f64 {
        ln_inv_gamma_pdf(x, self.shape, self.scale)
    }
    /// Mean `scale / (shape - 1)` (for `shape > 1`).
    #[must_use]
    pub fn mean(&self) -> Option<f64> {
        (self.shape > 1.0).then(|| self.scale / (self.shape - 1.0))
    }
}

/// The law of `1 / W`, `W ~ InverseGaussian(mean, shape)`: the conditional of a
/// Bayesian-Lasso scale `tau2` (paper Eq. 12).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct RecipInvGaussianLaw {
    /// Mean of `W = 1 / tau2`.
    pub mean: f64,
    /// Shape of `W`.
    pub shape: f64,
}

impl RecipInvGaussianLaw {
    /// One draw of `tau2`.
    pub fn draw<R: Rng + ?Sized>(&self, name: &str, rng: &mut R) -> Result<f64> {
        recip_inverse_gaussian(name, self.mean, self.shape, rng)
    }
    /// Mean of `tau2`: `1 / mean + 1 / shape`.
    #[must_use]
    pub fn mean_tau2(&self) -> f64 {
        1.0 / self.mean + 1.0 / self.shape
    }
}

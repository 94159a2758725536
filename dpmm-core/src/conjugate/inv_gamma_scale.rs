//! The inverse-gamma scale of inverse-gamma children: the rule behind the
//! half-Cauchy's augmentation (Makalic & Schmidt 2016).
//!
//! Children `x_i ~ InvGamma(a_i, c_i / theta)` (known `a_i`, `c_i > 0`)
//! observe `theta` through `p(x_i | theta) ∝ theta^(-a_i) exp(-(c_i / x_i) /
//! theta)`, so a prior `theta ~ InvGamma(a, b)` gives
//!
//! ```text
//! theta | x ~ InvGamma(a + sum_i a_i, b + sum_i c_i / x_i)
//! ```
//!
//! With `lambda_j^2 | nu_j ~ InvGamma(1/2, 1 / nu_j)` and `nu_j ~
//! InvGamma(1/2, 1)`, `lambda_j` is half-Cauchy (Makalic & Schmidt 2016,
//! Eq. 2), and `nu_j | lambda_j^2 ~ InvGamma(1, 1 + 1 / lambda_j^2)`.

use super::{Conjugate, Jeffreys, Likelihood};
use crate::dist::InvGamma;
use crate::error::{DpmmError, Result};

/// A prior `P` (`InvGamma` or `Jeffreys`) on a parameter that divides its
/// children's inverse-gamma scales. A wrapper, so that `InvGamma::posterior`
/// and `Jeffreys::posterior` keep one rule each (`NormalVariance`) and method
/// calls on them stay unambiguous.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ScaleDivisor<P>(pub P);

/// `x_i ~ InvGamma(a_i, c_i / theta)`, `theta` the parameter (it divides the
/// children's scale).
#[derive(Debug, Clone, Copy, Default)]
pub struct InvGammaScale;

/// `sum_i a_i` and `sum_i c_i / x_i` of [`InvGammaScale`] children.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct InvGammaScaleStats {
    /// `sum_i a_i` (the children's shapes).
    pub shape_sum: f64,
    /// `sum_i c_i / x_i`.
    pub inv_sum: f64,
}

impl Likelihood for InvGammaScale {
    type Stats = InvGammaScaleStats;
}

fn checked(s: &InvGammaScaleStats) -> Result<(f64, f64)> {
    for (name, v) in [("shape_sum", s.shape_sum), ("inv_sum", s.inv_sum)] {
        if !(v.is_finite() && v >= 0.0) {
            return Err(DpmmError::invalid(name, v, "must be finite and >= 0"));
        }
    }
    Ok((s.shape_sum, s.inv_sum))
}

/// `InvGamma(a, b)` prior: `InvGamma(a + sum a_i, b + sum c_i / x_i)`.
///
/// ```
/// use dpmm_core::conjugate::Conjugate;
/// use dpmm_core::conjugate::inv_gamma_scale::{InvGammaScaleStats, ScaleDivisor};
/// use dpmm_core::dist::InvGamma;
/// let prior = ScaleDivisor(InvGamma::new(0.5, 1.0).unwrap());
/// let post = prior.posterior(&InvGammaScaleStats { shape_sum: 0.5, inv_sum: 4.0 }).unwrap();
/// assert_eq!((post.shape(), post.scale()), (1.0, 5.0));
/// ```
impl Conjugate<InvGammaScale> for ScaleDivisor<InvGamma> {
    type Posterior = InvGamma;
    const NAME: &'static str = "InvGamma-InvGamma (scale)";
    const CITATION: &'static str = "Makalic & Schmidt (2016), IEEE SPL 23(1), Eq. 2";
    fn posterior(&self, s: &InvGammaScaleStats) -> Result<InvGamma> {
        let (a, c) = checked(s)?;
        InvGamma::new(self.0.shape() + a, self.0.scale() + c)
    }
}

/// The improper `1 / theta`: `InvGamma(sum a_i, sum c_i / x_i)` (proper once
/// both sums are positive).
impl Conjugate<InvGammaScale> for ScaleDivisor<Jeffreys> {
    type Posterior = InvGamma;
    const NAME: &'static str = "Jeffreys-InvGamma (scale)";
    const CITATION: &'static str = "Makalic & Schmidt (2016), IEEE SPL 23(1), Eq. 2";
    fn posterior(&self, s: &InvGammaScaleStats) -> Result<InvGamma> {
        let (a, c) = checked(s)?;
        InvGamma::new(a, c)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::dist::Dist;
    use rand::SeedableRng;

    /// Monte Carlo: draw `theta` from its prior and `x | theta` from the
    /// child, then `theta' | x` from the rule; `theta'` must follow the prior
    /// again (the rule is the exact conditional iff the joint law of
    /// `(theta', x)` is the prior's). Checked on the tail probabilities
    /// `P(theta > q)` at three prior quantiles, 20 000 draws, tolerance 4.5
    /// binomial standard errors (false-alarm rate about 1e-5 each).
    #[test]
    fn rule_preserves_the_prior() {
        let mut rng = rand::rngs::StdRng::seed_from_u64(5);
        let prior = InvGamma::new(0.5, 1.0).unwrap();
        let (a_c, c_c) = (0.5, 1.0);
        let n = 20_000;
        // prior quantiles of InvGamma(1/2, 1): 1 / theta ~ Gamma(1/2, 1), so
        // P(theta > q) = P(Gamma(1/2, 1) < 1 / q) = erf(sqrt(1 / q))
        let qs = [0.5, 2.0, 20.0];
        let want: Vec<f64> = qs.iter().map(|q: &f64| erf((1.0 / q).sqrt())).collect();
        let mut counts = [0usize; 3];
        for _ in 0..n {
            let theta = prior.draw(&mut rng);
            let x = InvGamma::new(a_c, c_c / theta).unwrap().draw(&mut rng);
            let post = <ScaleDivisor<InvGamma> as Conjugate<InvGammaScale>>::posterior(
                &ScaleDivisor(prior),
                &InvGammaScaleStats {
                    shape_sum: a_c,
                    inv_sum: c_c / x,
                },
            )
            .unwrap();
            let t2 = post.draw(&mut rng);
            for (k, q) in qs.iter().enumerate() {
                counts[k] += usize::from(t2 > *q);
            }
        }
        for k in 0..3 {
            let f = counts[k] as f64 / n as f64;
            let se = (want[k] * (1.0 - want[k]) / n as f64).sqrt();
            assert!(
                (f - want[k]).abs() < 4.5 * se,
                "q {}: {f} vs {}",
                qs[k],
                want[k]
            );
        }
    }

    fn erf(x: f64) -> f64 {
        statrs::function::erf::erf(x)
    }

    /// The half-Cauchy augmentation: `x ~ InvGamma(1/2, 1 / nu)`, `nu ~
    /// InvGamma(1/2, 1 / A^2)` gives `sqrt(x) ~ HalfCauchy(A)`, `P(sqrt(x) >
    /// q) = 1 - (2 / pi) atan(q / A)`; 20 000 draws, 4.5 standard errors.
    #[test]
    fn augmentation_is_half_cauchy() {
        let mut rng = rand::rngs::StdRng::seed_from_u64(6);
        let a = 2.0;
        let n = 20_000;
        let qs = [0.5, 2.0, 10.0];
        let mut counts = [0usize; 3];
        for _ in 0..n {
            let nu = InvGamma::new(0.5, 1.0 / (a * a)).unwrap().draw(&mut rng);
            let x: f64 = InvGamma::new(0.5, 1.0 / nu).unwrap().draw(&mut rng);
            for (k, q) in qs.iter().enumerate() {
                counts[k] += usize::from(x.sqrt() > *q);
            }
        }
        for (k, q) in qs.iter().enumerate() {
            let p = 1.0 - 2.0 / std::f64::consts::PI * (q / a).atan();
            let f = counts[k] as f64 / n as f64;
            let se = (p * (1.0 - p) / n as f64).sqrt();
            assert!((f - p).abs() < 4.5 * se, "q {q}: {f} vs {p}");
        }
    }

    #[test]
    fn rejects_bad_statistics() {
        let prior = InvGamma::new(1.0, 1.0).unwrap();
        for s in [
            InvGammaScaleStats {
                shape_sum: -1.0,
                inv_sum: 1.0,
            },
            InvGammaScaleStats {
                shape_sum: 1.0,
                inv_sum: f64::NAN,
            },
        ] {
            assert!(ScaleDivisor(prior).posterior(&s).is_err());
        }
        let j = <ScaleDivisor<Jeffreys> as Conjugate<InvGammaScale>>::posterior(
            &ScaleDivisor(Jeffreys),
            &InvGammaScaleStats {
                shape_sum: 1.5,
                inv_sum: 2.0,
            },
        )
        .unwrap();
        assert_eq!((j.shape(), j.scale()), (1.5, 2.0));
    }
}

//! The two proposals of a new cluster's scales `tau2` in a split (module
//! docs of `sparse::split_merge`, "The new cluster's scales"), and the
//! densities their acceptance ratios need: the Lasso prior of the scales
//! `G`, the log-normal / prior mixture `q` of [`SplitScales::Jitter`], the
//! Laplace prior of a coefficient and the Gaussian allocation prior of
//! [`SplitScales::Conditional`].

use super::alloc::log_add;
use nalgebra::DVector;
use rand::{Rng, RngExt};
use rand_distr::{Distribution, Exp1, StandardNormal};

/// Weight `w` of the log-normal part of the proposal of a new cluster's
/// scales `q(t | t_anchor)` ([`SplitScales::Jitter`]).
pub const SCALE_JITTER_WEIGHT: f64 = 0.5;
/// Standard deviation `s` of `ln t` around `ln t_anchor` in that part.
pub const SCALE_JITTER_SD: f64 = 0.5;

/// How a split proposes the scales `tau2` of the cluster it creates.
///
/// ```
/// use dpmm_core::sparse::{SplitMerge, SplitScales};
/// assert_eq!(SplitMerge::default().scales, SplitScales::Conditional);
/// ```
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum SplitScales {
    /// The new cluster's coefficients `u` are drawn from their Gaussian
    /// posterior under the allocation prior `beta ~ N(0, sigma2 t_h I)`,
    /// `t_h = pi / (2 lambda2)` (the Gaussian closest to the Laplace prior),
    /// and its scales from their exact conditional given `u`; the scales
    /// then cancel from the acceptance ratio, which is the Gaussian
    /// marginal times the importance weight `prod_j Laplace(u_j) /
    /// N(u_j | 0, sigma2 t_h)` (the default).
    #[default]
    Conditional,
    /// The new cluster's scales are drawn near the split cluster's (all `p`
    /// log-normal, weight [`SCALE_JITTER_WEIGHT`], sd [`SCALE_JITTER_SD`])
    /// or from their prior; the allocation uses the scales of each side.
    /// Kept for comparison (README "Mixing").
    Jitter,
}

/// `ln G(t)`: iid `Exponential(rate lambda2 / 2)`.
pub(super) fn ln_prior_scales(t: &[f64], lambda2: f64) -> f64 {
    let r = 0.5 * lambda2;
    t.iter().map(|&x| r.ln() - r * x).sum()
}

/// `ln q(t | anchor)` of [`SplitScales::Jitter`].
pub(super) fn ln_q_jitter(t: &[f64], anchor: &[f64], lambda2: f64) -> f64 {
    let s = SCALE_JITTER_SD;
    let ln_norm = -(s * (2.0 * std::f64::consts::PI).sqrt()).ln();
    let ln_near: f64 = t
        .iter()
        .zip(anchor)
        .map(|(&x, &a)| {
            let z = (x.ln() - a.ln()) / s;
            ln_norm - x.ln() - 0.5 * z * z
        })
        .sum();
    log_add(
        SCALE_JITTER_WEIGHT.ln() + ln_near,
        (1.0 - SCALE_JITTER_WEIGHT).ln() + ln_prior_scales(t, lambda2),
    )
}

/// A draw from `q(. | anchor)` of [`SplitScales::Jitter`].
pub(super) fn draw_jitter<R: Rng + ?Sized>(
    anchor: &[f64],
    lambda2: f64,
    rng: &mut R,
) -> DVector<f64> {
    let near = rng.random::<f64>() < SCALE_JITTER_WEIGHT;
    DVector::from_iterator(
        anchor.len(),
        anchor.iter().map(|&a| {
            let t = if near {
                let z: f64 = StandardNormal.sample(rng);
                a * (SCALE_JITTER_SD * z).exp()
            } else {
                let e: f64 = Exp1.sample(rng);
                e * 2.0 / lambda2
            };
            t.clamp(f64::MIN_POSITIVE, f64::MAX)
        }),
    )
}

/// The allocation prior scale `t_h = pi / (2 lambda2)` of
/// [`SplitScales::Conditional`]: `N(0, sigma2 t_h)` has the variance that
/// minimises its Kullback-Leibler divergence to the coefficient's Laplace
/// prior `Laplace(0, sigma / lambda)`.
pub(super) fn allocation_scale(lambda2: f64) -> f64 {
    std::f64::consts::PI / (2.0 * lambda2)
}

/// `sum_j [ln Laplace(u_j | 0, sigma / lambda) - ln N(u_j | 0, sigma2 t_h)]`:
/// the importance weight of [`SplitScales::Conditional`] (module docs).
pub(super) fn ln_laplace_over_gauss(u: &[f64], sigma2: f64, lambda2: f64, t_h: f64) -> f64 {
    let (sigma, lambda) = (sigma2.sqrt(), lambda2.sqrt());
    let ln_lap0 = (lambda / (2.0 * sigma)).ln();
    let v = sigma2 * t_h;
    let ln_gauss0 = -0.5 * (2.0 * std::f64::consts::PI * v).ln();
    u.iter()
        .map(|&x| (ln_lap0 - lambda * x.abs() / sigma) - (ln_gauss0 - x * x / (2.0 * v)))
        .sum()
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The weight is a ratio of two normalised densities: its mean under the
    /// Gaussian is 1 (trapezoid rule on a wide grid).
    #[test]
    fn laplace_over_gauss_is_a_density_ratio() {
        let (sigma2, lambda2) = (0.3, 2.0);
        let t_h = allocation_scale(lambda2);
        let sd = (sigma2 * t_h).sqrt();
        let h = 1e-4;
        let mut mean = 0.0;
        let mut x = -12.0 * sd;
        while x < 12.0 * sd {
            let g = (-(x * x) / (2.0 * sd * sd)).exp() / (sd * (2.0 * std::f64::consts::PI).sqrt());
            mean += h * g * ln_laplace_over_gauss(&[x], sigma2, lambda2, t_h).exp();
            x += h;
        }
        assert!((mean - 1.0).abs() < 1e-3, "{mean}");
    }

    /// The jitter proposal's density integrates to one in one dimension.
    #[test]
    fn jitter_density_is_normalised() {
        let lambda2 = 1.7;
        let h = 1e-4;
        let mut total = 0.0;
        let mut x: f64 = h / 2.0;
        while x < 40.0 {
            total += h * ln_q_jitter(&[x], &[0.8], lambda2).exp();
            x += h;
        }
        assert!((total - 1.0).abs() < 2e-3, "{total}");
    }
}

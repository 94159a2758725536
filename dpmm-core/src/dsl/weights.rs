//! Per-trajectory precision weights of a generated model: a latent `w[i]` on
//! the trajectory plate that divides the likelihood variance,
//! `y[i] ~ Normal(x[i] * beta[c[i]], sigma2 / w[i])` (with `w[i] ~ Gamma(nu / 2,
//! nu / 2)` the Student-t noise as a scale mixture; Andrews & Mallows 1974,
//! Geweke 1993).
//!
//! Given the weights, trajectory `i`'s likelihood is the linear-Gaussian one
//! of its sufficient statistics scaled by `w_i` (`w_i X'X`, `w_i X'Y`,
//! `w_i Y'Y`, rows `n_i` unchanged) times `w_i^(n_i / 2)`: so the coefficient,
//! noise and assignment updates run unchanged on [`weighted_stats`] (the
//! factor `w_i^(n_i / 2)` is the same for every cluster and cancels in the
//! assignment probabilities), and [`ln_weight_jacobian`] restores it in
//! `log_joint`. A weight itself is updated through the registry rule
//! `P x NormalPrecision` ([`draw_weights`]), so a user's own prior type with
//! its own `impl Conjugate<NormalPrecision>` is used as it is.

use crate::conjugate::{Conjugate, NormalPrecision, SquaresStats};
use crate::data::SuffStats;
use crate::dist::Dist;
use crate::error::{DpmmError, Result};
use crate::sparse::LinearShared;
use rand::Rng;

/// Write `w_i * stats_i` into `out` (reusing its allocations; `n` kept).
///
/// Errors: lengths differ, or a weight is not finite and `> 0`.
///
/// ```
/// use dpmm_core::dsl::weights::weighted_stats;
/// let mut s = dpmm_core::data::SuffStats::zeros(1);
/// s.xtx[(0, 0)] = 2.0;
/// s.yty = 3.0;
/// s.n = 4;
/// let mut out = Vec::new();
/// weighted_stats(&[s], &[0.5], &mut out).unwrap();
/// assert_eq!((out[0].xtx[(0, 0)], out[0].yty, out[0].n), (1.0, 1.5, 4));
/// ```
pub fn weighted_stats(stats: &[SuffStats], w: &[f64], out: &mut Vec<SuffStats>) -> Result<()> {
    if stats.len() != w.len() {
        return Err(DpmmError::DimensionMismatch {
            trajectory: "(weights)".into(),
            field: "per-trajectory weights".into(),
            expected: stats.len(),
            got: w.len(),
        });
    }
    out.truncate(stats.len());
    for (i, (s, &wi)) in stats.iter().zip(w).enumerate() {
        if !(wi.is_finite() && wi > 0.0) {
            return Err(DpmmError::invalid(
                &format!("weight of trajectory {i}"),
                wi,
                "must be finite and > 0",
            ));
        }
        if i < out.len() && out[i].p() == s.p() {
            let o = &mut out[i];
            o.xtx.zip_apply(&s.xtx, |a, b| *a = wi * b);
            o.xty.zip_apply(&s.xty, |a, b| *a = wi * b);
            o.yty = wi * s.yty;
            o.n = s.n;
        } else {
            let mut o = s.clone();
            o.xtx *= wi;
            o.xty *= wi;
            o.yty *= wi;
            if i < out.len() {
                out[i] = o;
            } else {
                out.push(o);
            }
        }
    }
    Ok(())
}

/// The weighted statistics ([`weighted_stats`], into `out`) and the
/// assignment engine's factors of them, rescaled from `base` (the factors of
/// the unweighted `stats`; [`LinearShared::rescaled`], `O(sum_i r_i p)`)
/// instead of factored again (`O(m p^3)`).
///
/// Errors: as [`weighted_stats`], or `base` was not built from `stats`.
///
/// ```
/// use dpmm_core::data::LinearSystem;
/// use dpmm_core::dsl::weights::reweight;
/// use dpmm_core::sparse::LinearShared;
/// use nalgebra::{DMatrix, DVector};
/// let s = LinearSystem::new("t", DVector::from_vec(vec![1.0, 2.0]), DMatrix::identity(2, 2))
///     .unwrap()
///     .suff_stats();
/// let stats = [s];
/// let base = LinearShared::new(&stats).unwrap();
/// let mut out = Vec::new();
/// let shared = reweight(&base, &stats, &[4.0], &mut out).unwrap();
/// assert_eq!(out[0].yty, 20.0);
/// assert!((shared.factor(0)[(0, 0)] - 2.0).abs() < 1e-12);
/// ```
pub fn reweight(
    base: &LinearShared,
    stats: &[SuffStats],
    w: &[f64],
    out: &mut Vec<SuffStats>,
) -> Result<LinearShared> {
    weighted_stats(stats, w, out)?;
    base.check_items(stats)?;
    base.rescaled(w)
}

/// `sum_i (n_i / 2) ln w_i`: the part of the weighted likelihood that the
/// scaled statistics leave out.
///
/// ```
/// use dpmm_core::dsl::weights::ln_weight_jacobian;
/// let mut s = dpmm_core::data::SuffStats::zeros(1);
/// s.n = 2;
/// assert!((ln_weight_jacobian(&[s], &[std::f64::consts::E]) - 1.0).abs() < 1e-12);
/// ```
#[must_use]
pub fn ln_weight_jacobian(stats: &[SuffStats], w: &[f64]) -> f64 {
    stats
        .iter()
        .zip(w)
        .map(|(s, wi)| 0.5 * s.n as f64 * wi.ln())
        .sum()
}

/// `sum_i ln p(w_i)` under the prior law `law` (the same for every
/// trajectory): the weights' term of `log_joint`, and the likelihood of a
/// parameter of their prior in its log full conditional.
///
/// ```
/// use dpmm_core::dist::{Dist, Gamma};
/// use dpmm_core::dsl::weights::ln_prior_sum;
/// let g = Gamma::new(2.0, 2.0).unwrap();
/// assert!((ln_prior_sum(&g, &[1.0, 1.0]) - 2.0 * g.ln_pdf(&1.0)).abs() < 1e-12);
/// ```
#[must_use]
pub fn ln_prior_sum<D: Dist<Value = f64>>(law: &D, w: &[f64]) -> f64 {
    w.iter().map(|x| law.ln_pdf(x)).sum()
}

/// The conditional of one weight through the registry rule `P x
/// NormalPrecision`: trajectory `i` contributes `n_i` normal terms whose
/// squares, divided by the base variance, sum to `ss` (`RSS_i / sigma2`).
///
/// ```
/// use dpmm_core::dist::{Gamma, Univariate};
/// use dpmm_core::dsl::weights::weight_law;
/// let post = weight_law(&Gamma::new(2.0, 2.0).unwrap(), 4, 2.0).unwrap();
/// assert!((post.mean().unwrap() - 4.0 / 3.0).abs() < 1e-12);
/// ```
pub fn weight_law<P: Conjugate<NormalPrecision>>(
    prior: &P,
    n: usize,
    ss: f64,
) -> Result<P::Posterior> {
    prior.posterior(&SquaresStats { n, ss })
}

/// Draw every weight from its conditional: `w_i | rest` by [`weight_law`]
/// with `ss_i = scaled_rss(i)` (`RSS_i(beta_{c_i}) / sigma2_{c_i}` on the
/// trajectory's unweighted statistics). `var` names the weights in errors.
pub fn draw_weights<P, R>(
    var: &str,
    prior: &P,
    stats: &[SuffStats],
    mut scaled_rss: impl FnMut(usize) -> f64,
    w: &mut [f64],
    rng: &mut R,
) -> Result<()>
where
    P: Conjugate<NormalPrecision>,
    P::Posterior: Dist<Value = f64>,
    R: Rng + ?Sized,
{
    for (i, (s, wi)) in stats.iter().zip(w.iter_mut()).enumerate() {
        let ss = scaled_rss(i).max(0.0);
        let law = weight_law(prior, s.n, ss)?;
        *wi = super::draw::positive(&format!("{var}[{i}]"), law.draw(rng))?;
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::data::LinearSystem;
    use crate::dist::{Gamma, Univariate};
    use nalgebra::{DMatrix, DVector};
    use rand::SeedableRng;

    fn stats() -> SuffStats {
        let x = DMatrix::from_row_slice(3, 2, &[1.0, 0.5, -0.3, 2.0, 0.7, 0.1]);
        let y = DVector::from_vec(vec![0.4, -1.0, 2.0]);
        LinearSystem::new("t", y, x).unwrap().suff_stats()
    }

    #[test]
    fn weighted_likelihood_is_scaled_statistics_plus_jacobian() {
        // exact: ln N(y | X b, (s2 / w) I) = weighted-stats likelihood + n/2 ln w
        let s = stats();
        let b = DVector::from_vec(vec![0.3, -0.2]);
        let (s2, w) = (0.7, 2.5);
        let mut out = Vec::new();
        weighted_stats(std::slice::from_ref(&s), &[w], &mut out).unwrap();
        let lhs = s.ln_likelihood(&b, s2 / w);
        let rhs = out[0].ln_likelihood(&b, s2) + ln_weight_jacobian(&out, &[w]);
        assert!((lhs - rhs).abs() < 1e-12, "{lhs} vs {rhs}");
        // reuse of the buffer
        weighted_stats(std::slice::from_ref(&s), &[1.0], &mut out).unwrap();
        assert!((out[0].xtx.clone() - &s.xtx).amax() < 1e-15);
        assert!(weighted_stats(std::slice::from_ref(&s), &[0.0], &mut out).is_err());
        assert!(weighted_stats(std::slice::from_ref(&s), &[], &mut out).is_err());
    }

    /// The rescaled factors give the likelihoods of a fresh factorisation
    /// of the weighted statistics (to 1e-10 relative), and are checked
    /// against them.
    #[test]
    fn reweight_matches_a_fresh_factorisation() {
        let stats: Vec<SuffStats> = (0..5)
            .map(|i| {
                let x = DMatrix::from_fn(4 + i, 3, |r, c| ((r * 3 + c * 5 + i) % 7) as f64 - 3.0);
                let y = DVector::from_fn(4 + i, |r, _| (r as f64 * 0.7 + i as f64).sin());
                LinearSystem::new("t", y, x).unwrap().suff_stats()
            })
            .collect();
        let w = [0.2, 1.0, 3.5, 0.01, 40.0];
        let base = LinearShared::new(&stats).unwrap();
        let mut out = Vec::new();
        let got = reweight(&base, &stats, &w, &mut out).unwrap();
        got.check_items(&out).unwrap();
        let fresh = LinearShared::new(&out).unwrap();
        let betas = [0.3, -0.2, 0.9, -1.0, 0.4, 0.1];
        let (mut a, mut b) = (vec![0.0; 10], vec![0.0; 10]);
        got.ln_likelihood_matrix(&betas, &[0.5, 2.0], &[0, 1], 0, &mut a, 2);
        fresh.ln_likelihood_matrix(&betas, &[0.5, 2.0], &[0, 1], 0, &mut b, 2);
        for (x, y) in a.iter().zip(&b) {
            assert!((x - y).abs() <= 1e-10 * y.abs().max(1.0), "{x} vs {y}");
        }
        // factors of other statistics are refused
        assert!(reweight(&base, &out, &w, &mut Vec::new()).is_err());
    }

    #[test]
    fn weight_draws_follow_the_gamma_conditional() {
        // Monte Carlo: mean of many draws against the posterior mean
        // (a + n/2) / (b + ss/2), tolerance 5 standard errors
        let s = stats();
        let prior = Gamma::new(1.5, 1.5).unwrap();
        let mut rng = rand::rngs::StdRng::seed_from_u64(3);
        let n_draws = 4000;
        let mut w = vec![1.0; 1];
        let mut sum = 0.0;
        for _ in 0..n_draws {
            draw_weights(
                "w",
                &prior,
                std::slice::from_ref(&s),
                |_| 1.2,
                &mut w,
                &mut rng,
            )
            .unwrap();
            sum += w[0];
        }
        let law = weight_law(&prior, 3, 1.2).unwrap();
        let (m, v) = (law.mean().unwrap(), law.variance().unwrap());
        assert!((m - (1.5 + 1.5) / (1.5 + 0.6)).abs() < 1e-12);
        let se = (v / n_draws as f64).sqrt();
        assert!((sum / n_draws as f64 - m).abs() < 5.0 * se);
    }
}

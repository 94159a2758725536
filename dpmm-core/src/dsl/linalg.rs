//! Gaussian coefficient algebra for generated samplers, on sufficient
//! statistics and without allocation: the conditional of a coefficient vector
//! under a diagonal Gaussian prior `beta_j ~ N(0, v_j)` (paper Eq. 11), and
//! the likelihood with the coefficients integrated out (MATH.md section 6).
//!
//! A thin adapter over the sparse sampler's fused factor
//! (`crate::sparse::gauss`), so hand-written and generated samplers share one
//! implementation: with `t_j = v_j / s2` the precision is
//! `(X'X + diag(t)^-1) / s2`, the factor the sparse kernels use. A flat
//! coordinate is `v_j = +inf`. All work happens in a [`LinearWorkspace`]
//! allocated once per chain.

use crate::data::SuffStats;
use crate::error::{DpmmError, Result};
use crate::sparse::gauss::GaussFactor;
use nalgebra::DVector;
use rand::Rng;

/// Scratch space for `p`-dimensional Gaussian computations.
#[derive(Debug, Clone)]
pub struct LinearWorkspace {
    factor: GaussFactor,
    scales: Vec<f64>,
}

impl LinearWorkspace {
    /// Scratch space for `p` coefficients.
    #[must_use]
    pub fn new(p: usize) -> Self {
        Self {
            factor: GaussFactor::new(p),
            scales: vec![1.0; p],
        }
    }

    /// Factor `X'X + diag(v / s2)^-1` for the statistics `stats`.
    fn factor(
        &mut self,
        stats: &SuffStats,
        sigma2: f64,
        prior_var: impl Fn(usize) -> f64,
        context: &str,
    ) -> Result<()> {
        let p = stats.p();
        if self.scales.len() != p {
            return Err(DpmmError::DimensionMismatch {
                trajectory: "-".into(),
                field: format!("{context}: workspace"),
                expected: p,
                got: self.scales.len(),
            });
        }
        for (j, t) in self.scales.iter_mut().enumerate() {
            *t = prior_var(j) / sigma2;
        }
        self.factor
            .factor(stats, &self.scales)
            .map_err(|e| match e {
                DpmmError::NotPositiveDefinite { jitter, .. } => DpmmError::NotPositiveDefinite {
                    context: context.to_string(),
                    jitter,
                },
                e => e,
            })
    }
}

fn finite_or(context: &str, out: &DVector<f64>) -> Result<()> {
    if out.iter().all(|v| v.is_finite()) {
        Ok(())
    } else {
        Err(DpmmError::Numerical {
            context: context.into(),
        })
    }
}

/// Draw `beta ~ N(P^-1 X'Y / s2, P^-1)` with `P = X'X / s2 + diag(1 / v)` into
/// `out`: the conditional of the coefficients of `N(Y | X beta, s2 I)` under the
/// prior `beta_j ~ N(0, v_j)`, `v_j = prior_var(j)` (paper Eq. 11 when
/// `v = s2 tau2`; MATH.md section 4).
pub fn draw_gaussian_coefficients<R: Rng + ?Sized>(
    ws: &mut LinearWorkspace,
    stats: &SuffStats,
    sigma2: f64,
    prior_var: impl Fn(usize) -> f64,
    rng: &mut R,
    out: &mut DVector<f64>,
) -> Result<()> {
    ws.factor(stats, sigma2, prior_var, "coefficient conditional")?;
    ws.factor.draw_beta(sigma2, rng, out);
    finite_or("coefficient conditional", out)
}

/// Mean `P^-1 X'Y / s2` of the coefficient conditional, written into `out`
/// (for tests and point summaries).
pub fn gaussian_coefficients_mean(
    ws: &mut LinearWorkspace,
    stats: &SuffStats,
    sigma2: f64,
    prior_var: impl Fn(usize) -> f64,
    out: &mut DVector<f64>,
) -> Result<()> {
    ws.factor(stats, sigma2, prior_var, "coefficient conditional")?;
    ws.factor.mean_beta(out);
    finite_or("coefficient conditional", out)
}

/// `log N(Y | 0, s2 I + X V X')`, `V = diag(v)`: the likelihood of the data with
/// the coefficients integrated out under `beta_j ~ N(0, v_j)` (MATH.md section 6):
/// `-n/2 log(2 pi s2) - 1/2 log det(I + V^1/2 X'X V^1/2 / s2) - (Y'Y - b' M^-1 b) / (2 s2)`,
/// `M = X'X + s2 V^-1`, `b = X'Y`. `O(p^3)` from the statistics; no `n x n` matrix.
pub fn ln_integrated_likelihood(
    ws: &mut LinearWorkspace,
    stats: &SuffStats,
    sigma2: f64,
    prior_var: impl Fn(usize) -> f64,
) -> Result<f64> {
    ws.factor(stats, sigma2, prior_var, "integrated likelihood")?;
    let v = ws.factor.ln_marginal(stats, sigma2);
    if v.is_finite() {
        Ok(v)
    } else {
        Err(DpmmError::Numerical {
            context: "integrated likelihood".into(),
        })
    }
}
#[cfg(test)]
mod tests {
    use super::*;
    use crate::data::LinearSystem;
    use nalgebra::DMatrix;
    use rand::SeedableRng;
    use rand::rngs::StdRng;

    fn system() -> SuffStats {
        let x =
            DMatrix::from_row_slice(5, 2, &[1.0, 0.2, -0.5, 1.0, 0.3, 0.3, 2.0, -1.0, 0.1, 0.7]);
        let y = DVector::from_vec(vec![0.5, -0.2, 1.1, 0.3, -0.7]);
        LinearSystem::new("t", y, x).unwrap().suff_stats()
    }

    /// The integrated likelihood equals the dense `n x n` Gaussian density.
    #[test]
    fn integrated_likelihood_matches_dense_formula() {
        let x =
            DMatrix::from_row_slice(5, 2, &[1.0, 0.2, -0.5, 1.0, 0.3, 0.3, 2.0, -1.0, 0.1, 0.7]);
        let y = DVector::from_vec(vec![0.5, -0.2, 1.1, 0.3, -0.7]);
        let s = system();
        let (s2, v) = (0.4, DVector::from_vec(vec![0.8, 2.5]));
        let cov = DMatrix::identity(5, 5) * s2 + &x * DMatrix::from_diagonal(&v) * x.transpose();
        let chol = cov.clone().cholesky().unwrap();
        let quad = y.dot(&chol.solve(&y));
        let dense =
            -2.5 * (2.0 * std::f64::consts::PI).ln() - 0.5 * chol.ln_determinant() - 0.5 * quad;
        let mut ws = LinearWorkspace::new(2);
        let ours = ln_integrated_likelihood(&mut ws, &s, s2, |j| v[j]).unwrap();
        assert!((ours - dense).abs() < 1e-10, "{ours} vs {dense}");
    }

    /// Draws have the posterior mean and covariance `P^-1` (5 standard errors).
    #[test]
    fn coefficient_draws_have_posterior_moments() {
        let s = system();
        let (s2, v) = (0.4, DVector::from_vec(vec![0.8, 2.5]));
        let p = DMatrix::from_diagonal(&v.map(|x| 1.0 / x)) + &s.xtx / s2;
        let cov = p.clone().try_inverse().unwrap();
        let mean = &cov * &s.xty / s2;
        let mut ws = LinearWorkspace::new(2);
        let mut rng = StdRng::seed_from_u64(7);
        let mut out = DVector::zeros(2);
        let n = 20_000;
        let (mut m0, mut q00) = (0.0, 0.0);
        for _ in 0..n {
            draw_gaussian_coefficients(&mut ws, &s, s2, |j| v[j], &mut rng, &mut out).unwrap();
            m0 += out[0];
            q00 += (out[0] - mean[0]).powi(2);
        }
        m0 /= n as f64;
        q00 /= n as f64;
        let se = (cov[(0, 0)] / n as f64).sqrt();
        assert!((m0 - mean[0]).abs() < 5.0 * se, "{m0} vs {}", mean[0]);
        // variance of a sample variance ~ 2 var^2 / n
        assert!((q00 - cov[(0, 0)]).abs() < 5.0 * cov[(0, 0)] * (2.0 / n as f64).sqrt());
        let mut mo = DVector::zeros(2);
        gaussian_coefficients_mean(&mut ws, &s, s2, |j| v[j], &mut mo).unwrap();
        assert!((mo - mean).norm() < 1e-10);
    }
}

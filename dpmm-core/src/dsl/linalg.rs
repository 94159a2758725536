//! Allocation-free Gaussian algebra on sufficient statistics for generated
//! samplers: the conditional of a coefficient vector under a diagonal Gaussian
//! prior (paper Eq. 11), and the marginal likelihood with the coefficients
//! integrated out (MATH.md section 6).
//!
//! All work happens in a [`LinearWorkspace`] allocated once per chain, so the
//! hot loop does not allocate. The Cholesky factorisation is in place and
//! retries with a bounded diagonal jitter before returning
//! [`DpmmError::NotPositiveDefinite`].

use crate::data::SuffStats;
use crate::error::{DpmmError, Result};
use nalgebra::{DMatrix, DVector};
use rand::Rng;
use rand_distr::{Distribution, StandardNormal};

/// Largest relative diagonal jitter tried before a factorisation is an error.
pub const MAX_JITTER: f64 = 1e-8;

/// Scratch space for `p`-dimensional Gaussian computations.
#[derive(Debug, Clone)]
pub struct LinearWorkspace {
    a: DMatrix<f64>,
    t: DVector<f64>,
}

impl LinearWorkspace {
    /// Scratch space for `p` coefficients.
    #[must_use]
    pub fn new(p: usize) -> Self {
        Self {
            a: DMatrix::zeros(p, p),
            t: DVector::zeros(p),
        }
    }
}

/// In-place lower Cholesky factor of the symmetric matrix in `a` (only the
/// lower triangle is read and written). Returns `false` if not positive definite.
fn cholesky_in_place(a: &mut DMatrix<f64>) -> bool {
    let p = a.nrows();
    for j in 0..p {
        let mut d = a[(j, j)];
        for k in 0..j {
            d -= a[(j, k)] * a[(j, k)];
        }
        if d.is_nan() || d <= 0.0 || !d.is_finite() {
            return false;
        }
        let d = d.sqrt();
        a[(j, j)] = d;
        for i in (j + 1)..p {
            let mut s = a[(i, j)];
            for k in 0..j {
                s -= a[(i, k)] * a[(j, k)];
            }
            a[(i, j)] = s / d;
        }
    }
    true
}

/// Fill `ws.a` with `xtx * c + diag(d)` and factor it, with bounded jitter.
fn factor(
    ws: &mut LinearWorkspace,
    stats: &SuffStats,
    c: f64,
    d: impl Fn(usize) -> f64,
    context: &str,
) -> Result<()> {
    let p = stats.p();
    let mut jitter = 0.0;
    loop {
        let mut scale = 0.0f64;
        for i in 0..p {
            for j in 0..=i {
                ws.a[(i, j)] = stats.xtx[(i, j)] * c;
            }
            ws.a[(i, i)] += d(i);
            scale = scale.max(ws.a[(i, i)].abs());
        }
        for i in 0..p {
            ws.a[(i, i)] += jitter * scale.max(1.0);
        }
        if cholesky_in_place(&mut ws.a) {
            return Ok(());
        }
        jitter = if jitter == 0.0 { 1e-12 } else { jitter * 10.0 };
        if jitter > MAX_JITTER {
            return Err(DpmmError::NotPositiveDefinite {
                context: context.to_string(),
                jitter: MAX_JITTER,
            });
        }
    }
}

/// Solve `L x = b` in place (forward substitution with the factor in `a`).
fn forward(a: &DMatrix<f64>, x: &mut DVector<f64>) {
    let p = a.nrows();
    for i in 0..p {
        let mut s = x[i];
        for k in 0..i {
            s -= a[(i, k)] * x[k];
        }
        x[i] = s / a[(i, i)];
    }
}

/// Solve `L' x = b` in place (back substitution).
fn backward(a: &DMatrix<f64>, x: &mut DVector<f64>) {
    let p = a.nrows();
    for i in (0..p).rev() {
        let mut s = x[i];
        for k in (i + 1)..p {
            s -= a[(k, i)] * x[k];
        }
        x[i] = s / a[(i, i)];
    }
}

/// Draw `beta ~ N(P^-1 X'Y / s2, P^-1)` with `P = X'X / s2 + diag(1 / v)` into
/// `out`: the conditional of the coefficients of `N(Y | X beta, s2 I)` under the
/// prior `beta_j ~ N(0, v_j)`, `v_j = prior_var(j)` (paper Eq. 11 when `v = s2 tau2`; MATH.md section 4).
/// With `L L' = P`, the draw is `P^-1 X'Y / s2 + L^-T z`.
pub fn draw_gaussian_coefficients<R: Rng + ?Sized>(
    ws: &mut LinearWorkspace,
    stats: &SuffStats,
    sigma2: f64,
    prior_var: impl Fn(usize) -> f64,
    rng: &mut R,
    out: &mut DVector<f64>,
) -> Result<()> {
    let p = stats.p();
    factor(
        ws,
        stats,
        1.0 / sigma2,
        |j| 1.0 / prior_var(j),
        "coefficient conditional",
    )?;
    // mean = P^-1 X'Y / s2
    for j in 0..p {
        ws.t[j] = stats.xty[j] / sigma2;
    }
    forward(&ws.a, &mut ws.t);
    // add z, then back-substitute: L^-T (L^-1 b + z) = P^-1 b + L^-T z
    for j in 0..p {
        let z: f64 = StandardNormal.sample(rng);
        ws.t[j] += z;
    }
    backward(&ws.a, &mut ws.t);
    out.copy_from(&ws.t);
    if out.iter().all(|v| v.is_finite()) {
        Ok(())
    } else {
        Err(DpmmError::Numerical {
            context: "coefficient conditional".into(),
        })
    }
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
    let p = stats.p();
    factor(
        ws,
        stats,
        1.0 / sigma2,
        |j| 1.0 / prior_var(j),
        "coefficient conditional",
    )?;
    for j in 0..p {
        ws.t[j] = stats.xty[j] / sigma2;
    }
    forward(&ws.a, &mut ws.t);
    backward(&ws.a, &mut ws.t);
    out.copy_from(&ws.t);
    Ok(())
}

/// `log N(Y | 0, s2 I + X V X')`, `V = diag(v)`: the likelihood of the data with
/// the coefficients integrated out under `beta_j ~ N(0, v_j)` (MATH.md section 6,
/// written with `M = s2 V^-1 + X'X`):
///
/// `-n/2 log(2 pi s2) - 1/2 (sum_j log(v_j / s2) + log det M) - (Y'Y - b' M^-1 b) / (2 s2)`,
/// `b = X'Y`. `O(p^3)` from the statistics; no `n x n` matrix.
pub fn ln_integrated_likelihood(
    ws: &mut LinearWorkspace,
    stats: &SuffStats,
    sigma2: f64,
    prior_var: impl Fn(usize) -> f64,
) -> Result<f64> {
    let p = stats.p();
    factor(
        ws,
        stats,
        1.0,
        |j| sigma2 / prior_var(j),
        "integrated likelihood",
    )?;
    let mut ln_det = 0.0;
    for j in 0..p {
        ln_det += 2.0 * ws.a[(j, j)].ln() + (prior_var(j) / sigma2).ln();
    }
    ws.t.copy_from(&stats.xty);
    forward(&ws.a, &mut ws.t);
    let quad = (stats.yty - ws.t.norm_squared()).max(0.0);
    let n = stats.n as f64;
    let v = -0.5 * n * (2.0 * std::f64::consts::PI * sigma2).ln()
        - 0.5 * ln_det
        - quad / (2.0 * sigma2);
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

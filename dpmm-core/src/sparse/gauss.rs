//! Allocation-free Gaussian algebra of the sparse sampler's hot loop: the
//! marginal of one trajectory with `beta ~ N(0, sigma2 diag(tau2))`
//! integrated out, and the Gaussian posterior of `beta`, sharing one
//! Cholesky factor (MATH.md sections 4 and 6).
//!
//! With `A = X'X + diag(tau2)^-1 = L L'` and `z = L^-1 X'Y`:
//!
//! ```text
//! log N(Y | 0, s2 (I + X D X')) = -n/2 log(2 pi s2) - 1/2 (log det A + sum_j log tau2_j)
//!                                 - (Y'Y - ||z||^2) / (2 s2)
//! beta | Y, tau2 ~ N(L^-T z, s2 A^-1):   beta = L^-T (z + sqrt(s2) e),  e ~ N(0, I)
//! ```
//!
//! since `det(I + D^1/2 X'X D^1/2) = det(D) det(A)`. `tau2_j = +inf` (a flat
//! prior, `lambda = 0`) contributes `0` to `A` and is excluded from the
//! determinant (the marginal is then improper and only the posterior is used).
//! These are the same formulas as [`crate::marginal::gaussian`], fused so that
//! the factor computed for an auxiliary's weight is reused to draw its `beta`.

use crate::data::SuffStats;
use crate::error::{DpmmError, Result};
use nalgebra::{DMatrix, DVector};
use rand::Rng;
use rand_distr::{Distribution, StandardNormal};

/// A Cholesky factor of `A = X'X + diag(tau2)^-1` with `z = L^-1 X'Y`.
#[derive(Debug, Clone)]
pub(crate) struct GaussFactor {
    /// Lower factor in the lower triangle (upper triangle is scratch).
    l: DMatrix<f64>,
    z: DVector<f64>,
    /// `log det A`.
    ln_det: f64,
    /// `sum_j log tau2_j` over finite `tau2_j`.
    ln_det_d: f64,
}

impl GaussFactor {
    pub(crate) fn new(p: usize) -> Self {
        Self {
            l: DMatrix::zeros(p, p),
            z: DVector::zeros(p),
            ln_det: 0.0,
            ln_det_d: 0.0,
        }
    }

    /// Factor `A` for `stats` and `tau2` (no allocation). Errors if `A` is
    /// not positive definite (only possible with `tau2 = +inf` and a
    /// rank-deficient `X'X`).
    pub(crate) fn factor(&mut self, stats: &SuffStats, tau2: &DVector<f64>) -> Result<()> {
        let p = stats.p();
        self.l.copy_from(&stats.xtx);
        let mut ln_det_d = 0.0;
        for j in 0..p {
            let t = tau2[j];
            if t.is_finite() {
                self.l[(j, j)] += 1.0 / t;
                ln_det_d += t.ln();
            }
        }
        self.ln_det_d = ln_det_d;
        self.ln_det = cholesky_in_place(&mut self.l)?;
        self.z.copy_from(&stats.xty);
        forward_solve(&self.l, &mut self.z);
        Ok(())
    }

    /// The integrated marginal (module formula) for the factored statistics.
    pub(crate) fn ln_marginal(&self, stats: &SuffStats, sigma2: f64) -> f64 {
        let n = stats.n as f64;
        let quad = (stats.yty - self.z.norm_squared()).max(0.0);
        -0.5 * n * (2.0 * std::f64::consts::PI * sigma2).ln()
            - 0.5 * (self.ln_det + self.ln_det_d)
            - quad / (2.0 * sigma2)
    }

    /// Draw `beta` from the posterior `N(A^-1 X'Y, sigma2 A^-1)` into `out`.
    pub(crate) fn draw_beta<R: Rng + ?Sized>(
        &self,
        sigma2: f64,
        rng: &mut R,
        out: &mut DVector<f64>,
    ) {
        let s = sigma2.sqrt();
        for (o, z) in out.iter_mut().zip(self.z.iter()) {
            let e: f64 = StandardNormal.sample(rng);
            *o = z + s * e;
        }
        backward_solve_transpose(&self.l, out);
    }
}

/// Right-looking Cholesky of the symmetric matrix in `a` (lower triangle
/// used), in place; returns `log det`. Column-major axpys, so the inner loop
/// is contiguous.
pub(crate) fn cholesky_in_place(a: &mut DMatrix<f64>) -> Result<f64> {
    let p = a.nrows();
    let data = a.as_mut_slice();
    let mut ln_det = 0.0;
    for k in 0..p {
        let d = data[k * p + k];
        if !(d > 0.0 && d.is_finite()) {
            return Err(DpmmError::NotPositiveDefinite {
                context: "beta precision X'X + diag(tau2)^-1".into(),
                jitter: 0.0,
            });
        }
        let d = d.sqrt();
        ln_det += 2.0 * d.ln();
        let inv = 1.0 / d;
        data[k * p + k] = d;
        for v in &mut data[k * p + k + 1..(k + 1) * p] {
            *v *= inv;
        }
        for j in k + 1..p {
            let ljk = data[k * p + j];
            if ljk != 0.0 {
                let (head, tail) = data.split_at_mut(j * p);
                let colk = &head[k * p + j..(k + 1) * p];
                let colj = &mut tail[j..p];
                for (x, y) in colj.iter_mut().zip(colk) {
                    *x -= ljk * y;
                }
            }
        }
    }
    Ok(ln_det)
}

/// Solve `L x = b` in place (`L` lower, column-major).
pub(crate) fn forward_solve(l: &DMatrix<f64>, b: &mut DVector<f64>) {
    let p = l.nrows();
    let data = l.as_slice();
    let x = b.as_mut_slice();
    for k in 0..p {
        let xk = x[k] / data[k * p + k];
        x[k] = xk;
        for (xi, lik) in x[k + 1..].iter_mut().zip(&data[k * p + k + 1..(k + 1) * p]) {
            *xi -= lik * xk;
        }
    }
}

/// Solve `L' x = b` in place (`L` lower, column-major).
pub(crate) fn backward_solve_transpose(l: &DMatrix<f64>, b: &mut DVector<f64>) {
    let p = l.nrows();
    let data = l.as_slice();
    let x = b.as_mut_slice();
    for k in (0..p).rev() {
        let col = &data[k * p + k + 1..(k + 1) * p];
        let s: f64 = col.iter().zip(&x[k + 1..]).map(|(a, b)| a * b).sum();
        x[k] = (x[k] - s) / data[k * p + k];
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::data::LinearSystem;
    use rand::SeedableRng;

    fn system(n: usize, p: usize) -> LinearSystem {
        let x = DMatrix::from_fn(n, p, |r, c| {
            ((r * 31 + c * 17) % 11) as f64 / 5.0 - 1.0 + 0.3 * c as f64
        });
        let y = DVector::from_fn(n, |r, _| ((r * 13) % 7) as f64 / 3.0 - 1.0);
        LinearSystem::new("t", y, x).unwrap()
    }

    /// The fused marginal equals the dense n x n formula
    /// `log N(Y | 0, s2 (I + X D X'))` to 1e-10 (also with n < p).
    #[test]
    fn marginal_matches_dense_formula() {
        for (n, p) in [(9, 3), (5, 8)] {
            let sys = system(n, p);
            let s = sys.suff_stats();
            let tau2 = DVector::from_fn(p, |j, _| 0.3 + 0.7 * j as f64);
            let s2 = 0.8;
            let mut f = GaussFactor::new(p);
            f.factor(&s, &tau2).unwrap();
            let got = f.ln_marginal(&s, s2);
            let d = DMatrix::from_diagonal(&tau2);
            let cov = (DMatrix::identity(n, n) + sys.x() * d * sys.x().transpose()) * s2;
            let chol = cov.clone().cholesky().unwrap();
            let ln_det: f64 = chol.l().diagonal().iter().map(|v| 2.0 * v.ln()).sum();
            let quad = sys.y().dot(&chol.solve(sys.y()));
            let want = -0.5 * (n as f64 * (2.0 * std::f64::consts::PI).ln() + ln_det + quad);
            assert!(
                (got - want).abs() < 1e-10 * want.abs().max(1.0),
                "{got} vs {want}"
            );
        }
    }

    /// Posterior draws have mean `A^-1 X'Y` and covariance `s2 A^-1`
    /// (checked to 5 standard errors on 20k draws).
    #[test]
    fn posterior_draws_have_exact_moments() {
        let sys = system(7, 2);
        let s = sys.suff_stats();
        let tau2 = DVector::from_vec(vec![0.5, 2.0]);
        let s2 = 0.6;
        let mut f = GaussFactor::new(2);
        f.factor(&s, &tau2).unwrap();
        let a = &s.xtx + DMatrix::from_diagonal(&tau2.map(|t| 1.0 / t));
        let ainv = a.clone().try_inverse().unwrap();
        let mean = &ainv * &s.xty;
        let cov = &ainv * s2;
        let mut rng = rand::rngs::StdRng::seed_from_u64(5);
        let n = 20_000;
        let mut b = DVector::zeros(2);
        let mut sum = DVector::zeros(2);
        let mut dev0 = Vec::with_capacity(n);
        for _ in 0..n {
            f.draw_beta(s2, &mut rng, &mut b);
            sum += &b;
            dev0.push((b[0] - mean[0]) * (b[1] - mean[1]));
        }
        let m = sum / n as f64;
        for j in 0..2 {
            let se = (cov[(j, j)] / n as f64).sqrt();
            assert!((m[j] - mean[j]).abs() < 5.0 * se, "mean {j}");
        }
        let c01 = dev0.iter().sum::<f64>() / n as f64;
        let se01 = ((cov[(0, 0)] * cov[(1, 1)] + cov[(0, 1)].powi(2)) / n as f64).sqrt();
        assert!(
            (c01 - cov[(0, 1)]).abs() < 5.0 * se01,
            "cov {c01} vs {}",
            cov[(0, 1)]
        );
    }

    #[test]
    fn cholesky_rejects_indefinite() {
        let mut a = DMatrix::from_row_slice(2, 2, &[1.0, 2.0, 2.0, 1.0]);
        assert!(cholesky_in_place(&mut a).is_err());
    }
}

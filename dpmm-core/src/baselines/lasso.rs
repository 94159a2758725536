//! Lasso by cyclic coordinate descent on sufficient statistics.
//!
//! Minimises `f(beta) = 1/2 beta' A beta - b' beta + l1 ||beta||_1` with
//! `A = X'X` (or a weighted sum of such) and `b = X'Y`; this is
//! `1/2 ||Y - X beta||^2 + l1 ||beta||_1` up to a constant. Each coordinate
//! update is exact: `beta_j = S(b_j - sum_{l != j} A_jl beta_l, l1) / A_jj`
//! with the soft threshold `S(z, t) = sign(z) max(|z| - t, 0)` (Friedman,
//! Hastie & Tibshirani 2010). A feature with `A_jj = 0` (a zero column) gets
//! `beta_j = 0`. `f` is convex, so the iteration converges to the minimum.

use crate::error::{DpmmError, Result, non_negative};
use nalgebra::{DMatrix, DVector};

/// Settings of the coordinate descent.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct LassoConfig {
    /// Penalty `l1 >= 0` (`0` gives least squares, minimum-norm on zero columns).
    pub l1: f64,
    /// Stop when the largest coordinate change is below `tol * (1 + max |beta_j|)`.
    pub tol: f64,
    /// Maximum number of full cycles.
    pub max_cycles: usize,
}

impl Default for LassoConfig {
    fn default() -> Self {
        Self {
            l1: 1.0,
            tol: 1e-9,
            max_cycles: 10_000,
        }
    }
}

/// The Lasso minimiser of `1/2 beta'A beta - b'beta + l1 ||beta||_1`, from
/// `warm` (or zeros).
///
/// ```
/// use dpmm_core::baselines::{LassoConfig, lasso};
/// use nalgebra::{DMatrix, DVector};
/// // Orthonormal design: the solution is the soft-thresholded b.
/// let a = DMatrix::identity(2, 2);
/// let b = DVector::from_vec(vec![3.0, -0.5]);
/// let beta = lasso(&a, &b, &LassoConfig { l1: 1.0, ..Default::default() }, None).unwrap();
/// assert!((beta[0] - 2.0).abs() < 1e-12 && beta[1] == 0.0);
/// ```
pub fn lasso(
    a: &DMatrix<f64>,
    b: &DVector<f64>,
    config: &LassoConfig,
    warm: Option<&DVector<f64>>,
) -> Result<DVector<f64>> {
    let p = b.len();
    if a.nrows() != p || a.ncols() != p {
        return Err(DpmmError::DimensionMismatch {
            trajectory: "-".into(),
            field: "lasso A".into(),
            expected: p,
            got: a.nrows(),
        });
    }
    non_negative("l1", config.l1)?;
    let mut beta = match warm {
        Some(w) if w.len() == p => w.clone(),
        _ => DVector::zeros(p),
    };
    // Relative threshold for a numerically zero column.
    let scale = (0..p).map(|j| a[(j, j)]).fold(0.0_f64, f64::max);
    let tiny = 1e-12 * scale.max(1e-300);
    for _ in 0..config.max_cycles {
        let mut max_change = 0.0_f64;
        for j in 0..p {
            let ajj = a[(j, j)];
            let new = if ajj <= tiny {
                0.0
            } else {
                let mut z = b[j];
                for l in 0..p {
                    if l != j {
                        z -= a[(j, l)] * beta[l];
                    }
                }
                soft(z, config.l1) / ajj
            };
            max_change = max_change.max((new - beta[j]).abs());
            beta[j] = new;
        }
        if max_change <= config.tol * (1.0 + beta.amax()) {
            break;
        }
    }
    if beta.iter().any(|v| !v.is_finite()) {
        return Err(DpmmError::Numerical {
            context: "lasso coordinate descent".into(),
        });
    }
    Ok(beta)
}

/// Lasso objective `1/2 beta'A beta - b'beta + l1 ||beta||_1`.
#[must_use]
pub fn objective(a: &DMatrix<f64>, b: &DVector<f64>, l1: f64, beta: &DVector<f64>) -> f64 {
    0.5 * (beta.transpose() * a * beta)[(0, 0)] - b.dot(beta) + l1 * beta.lp_norm(1)
}

fn soft(z: f64, t: f64) -> f64 {
    if z > t {
        z - t
    } else if z < -t {
        z + t
    } else {
        0.0
    }
}

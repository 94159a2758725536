//! The normal family: univariate [`Normal`] (mean, variance) and the
//! precision-parameterised multivariate [`MvNormalPrecision`].

use super::{Dist, Univariate, std_normal_cdf};
use crate::error::{DpmmError, Result, positive};
use nalgebra::{Cholesky, DMatrix, DVector, Dyn};
use rand::Rng;
use rand_distr::{Distribution, StandardNormal};

/// Normal distribution with `mean` `m` and `variance` `v` (not the standard
/// deviation): density `(2 pi v)^(-1/2) exp(-(x - m)^2 / (2 v))`.
///
/// ```
/// use dpmm_core::dist::{Normal, Univariate};
/// let n = Normal::new(1.0, 4.0).unwrap();
/// assert_eq!(n.variance(), Some(4.0));
/// assert!((n.cdf(1.0) - 0.5).abs() < 1e-15);
/// assert!(Normal::new(0.0, 0.0).is_err());
/// ```
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Normal {
    mean: f64,
    var: f64,
}

impl Normal {
    /// New Normal(mean, variance); `mean` finite, `variance` finite and > 0,
    /// else [`InvalidParameter`](crate::error::DpmmError::InvalidParameter)
    /// naming `mean` or `variance`.
    pub fn new(mean: f64, variance: f64) -> Result<Self> {
        if !mean.is_finite() {
            return Err(DpmmError::invalid("mean", mean, "must be finite"));
        }
        Ok(Self {
            mean,
            var: positive("variance", variance)?,
        })
    }
    /// The mean.
    #[must_use]
    pub fn mu(&self) -> f64 {
        self.mean
    }
    /// The variance.
    #[must_use]
    pub fn var(&self) -> f64 {
        self.var
    }
}

impl Dist for Normal {
    type Value = f64;
    fn draw<R: Rng + ?Sized>(&self, rng: &mut R) -> f64 {
        let z: f64 = StandardNormal.sample(rng);
        self.mean + self.var.sqrt() * z
    }
    fn ln_pdf(&self, x: &f64) -> f64 {
        let d = x - self.mean;
        -0.5 * (2.0 * std::f64::consts::PI * self.var).ln() - d * d / (2.0 * self.var)
    }
}

impl Univariate for Normal {
    fn cdf(&self, x: f64) -> f64 {
        std_normal_cdf((x - self.mean) / self.var.sqrt())
    }
    fn mean(&self) -> Option<f64> {
        Some(self.mean)
    }
    fn variance(&self) -> Option<f64> {
        Some(self.var)
    }
}

/// Multivariate normal given by its mean and a Cholesky factor `L L' = A` of
/// its scaled precision: covariance `scale * A^-1`. This is the form of the
/// `beta` conditional (MATH.md section 4): draw `mean + sqrt(scale) L^-T z`,
/// `z ~ N(0, I)`, which has covariance `scale L^-T L^-1 = scale A^-1`.
///
/// # Density function
/// `ln f(x) = -p/2 ln(2 pi s) + sum_i ln L_ii - ||L'(x - mean)||^2 / (2 s)`
/// (`ln det A = 2 sum_i ln L_ii`).
///
/// ```
/// use dpmm_core::dist::{Dist, MvNormalPrecision};
/// use nalgebra::{Cholesky, DMatrix, DVector};
/// use rand::SeedableRng;
/// let a = DMatrix::from_row_slice(2, 2, &[2.0, 0.5, 0.5, 1.0]);
/// let mvn = MvNormalPrecision::new(DVector::from_vec(vec![1.0, -1.0]),
///                                  Cholesky::new(a).unwrap(), 0.5).unwrap();
/// let mut rng = rand::rngs::StdRng::seed_from_u64(7);
/// let mut out = DVector::zeros(2);
/// mvn.draw_into(&mut rng, &mut out); // no allocation
/// assert!(mvn.ln_pdf(&out).is_finite());
/// let cov = mvn.covariance(); // 0.5 * A^-1
/// assert!((cov[(1, 1)] - 0.5 * 2.0 / 1.75).abs() < 1e-12);
/// ```
#[derive(Debug, Clone)]
pub struct MvNormalPrecision {
    mean: DVector<f64>,
    chol: Cholesky<f64, Dyn>,
    scale: f64,
}

impl MvNormalPrecision {
    /// Build from mean, Cholesky factor of the precision matrix `A`, and the
    /// scale `s2` (covariance `s2 A^-1`). Errors: `scale` not finite and > 0,
    /// a non-finite mean entry, or a mean whose length differs from `A`'s.
    pub fn new(mean: DVector<f64>, chol: Cholesky<f64, Dyn>, scale: f64) -> Result<Self> {
        let scale = positive("scale", scale)?;
        let p = chol.l_dirty().nrows();
        if mean.len() != p {
            return Err(DpmmError::DimensionMismatch {
                trajectory: "-".into(),
                field: "mean (precision Cholesky dimension)".into(),
                expected: p,
                got: mean.len(),
            });
        }
        if let Some((j, &v)) = mean.iter().enumerate().find(|(_, v)| !v.is_finite()) {
            return Err(DpmmError::invalid(
                &format!("mean[{j}]"),
                v,
                "must be finite",
            ));
        }
        Ok(Self { mean, chol, scale })
    }
    /// The mean.
    #[must_use]
    pub fn mean(&self) -> &DVector<f64> {
        &self.mean
    }
    /// Cholesky factor of the precision `A` (covariance is `scale * A^-1`).
    #[must_use]
    pub fn precision_cholesky(&self) -> &Cholesky<f64, Dyn> {
        &self.chol
    }
    /// The scale `s2`.
    #[must_use]
    pub fn scale(&self) -> f64 {
        self.scale
    }
    /// The dimension `p`.
    #[must_use]
    pub fn dim(&self) -> usize {
        self.mean.len()
    }
    /// The covariance matrix `s2 A^-1` (allocates; for tests and reports).
    #[must_use]
    pub fn covariance(&self) -> DMatrix<f64> {
        self.chol.inverse() * self.scale
    }
    /// Draw into `out` without allocating: `out = mean + sqrt(s2) L^-T z`.
    ///
    /// # Panics
    /// If `out.len()` differs from [`dim`](Self::dim) (a programming error,
    /// not a data error).
    pub fn draw_into<R: Rng + ?Sized>(&self, rng: &mut R, out: &mut DVector<f64>) {
        assert_eq!(
            out.len(),
            self.mean.len(),
            "MvNormalPrecision::draw_into: output has the wrong length"
        );
        for v in out.iter_mut() {
            *v = StandardNormal.sample(rng);
        }
        // L has a strictly positive diagonal (a Cholesky factor), so the
        // triangular solve cannot fail; the upper triangle of `l_dirty` is ignored.
        let solved = self.chol.l_dirty().tr_solve_lower_triangular_mut(out);
        debug_assert!(solved);
        let s = self.scale.sqrt();
        for (o, m) in out.iter_mut().zip(self.mean.iter()) {
            *o = m + s * *o;
        }
    }
}

impl Dist for MvNormalPrecision {
    type Value = DVector<f64>;
    fn draw<R: Rng + ?Sized>(&self, rng: &mut R) -> DVector<f64> {
        let mut out = DVector::zeros(self.mean.len());
        self.draw_into(rng, &mut out);
        out
    }
    fn ln_pdf(&self, x: &DVector<f64>) -> f64 {
        if x.len() != self.mean.len() {
            return f64::NEG_INFINITY;
        }
        let l = self.chol.l_dirty();
        let p = self.mean.len();
        let mut quad = 0.0;
        let mut ln_det_half = 0.0;
        // (L' d)_j = sum_{i >= j} L_ij d_i, using only the lower triangle.
        for j in 0..p {
            ln_det_half += l[(j, j)].ln();
            let mut v = 0.0;
            for i in j..p {
                v += l[(i, j)] * (x[i] - self.mean[i]);
            }
            quad += v * v;
        }
        -0.5 * p as f64 * (2.0 * std::f64::consts::PI * self.scale).ln() + ln_det_half
            - quad / (2.0 * self.scale)
    }
}

//! The beta family: [`Beta`] on `(0, 1)` and [`Dirichlet`] on the simplex.

use super::gamma::standard_gamma;
use super::{Dist, Univariate};
use crate::error::{DpmmError, Result, positive};
use nalgebra::DVector;
use rand::Rng;
use statrs::function::beta::{beta_reg, ln_beta};
use statrs::function::gamma::ln_gamma;

/// Beta distribution with parameters `alpha`, `beta`.
///
/// # Density function
/// `f(x) = x^(a-1) (1-x)^(b-1) / B(a, b)` on `(0, 1)`; mean `a / (a+b)`,
/// variance `a b / ((a+b)^2 (a+b+1))`; CDF the regularised incomplete beta
/// function `I_x(a, b)`. Draws: `G_a / (G_a + G_b)` with independent
/// standard gammas.
///
/// ```
/// use dpmm_core::dist::{Beta, Univariate};
/// let b = Beta::new(2.0, 3.0).unwrap();
/// assert_eq!(b.mean(), Some(0.4));
/// assert!((b.cdf(0.5) - 0.6875).abs() < 1e-12);
/// ```
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Beta {
    a: f64,
    b: f64,
}

impl Beta {
    /// New Beta(alpha, beta); both finite and > 0, else
    /// [`InvalidParameter`](crate::error::DpmmError::InvalidParameter) naming
    /// `alpha` or `beta`.
    pub fn new(alpha: f64, beta: f64) -> Result<Self> {
        Ok(Self {
            a: positive("alpha", alpha)?,
            b: positive("beta", beta)?,
        })
    }
    /// First parameter `alpha`.
    #[must_use]
    pub fn alpha(&self) -> f64 {
        self.a
    }
    /// Second parameter `beta`.
    #[must_use]
    pub fn beta(&self) -> f64 {
        self.b
    }
}

impl Dist for Beta {
    type Value = f64;
    fn draw<R: Rng + ?Sized>(&self, rng: &mut R) -> f64 {
        let x = standard_gamma(self.a, rng);
        let y = standard_gamma(self.b, rng);
        let s = x + y;
        if s > 0.0 {
            x / s
        } else {
            // Both gammas underflowed (tiny shapes): the mass sits at the ends.
            if self.a >= self.b { 1.0 } else { 0.0 }
        }
    }
    fn ln_pdf(&self, x: &f64) -> f64 {
        let x = *x;
        if !(0.0..=1.0).contains(&x) {
            return f64::NEG_INFINITY;
        }
        let t1 = if self.a == 1.0 {
            0.0
        } else {
            (self.a - 1.0) * x.ln()
        };
        let t2 = if self.b == 1.0 {
            0.0
        } else {
            (self.b - 1.0) * (-x).ln_1p()
        };
        t1 + t2 - ln_beta(self.a, self.b)
    }
}

impl Univariate for Beta {
    fn cdf(&self, x: f64) -> f64 {
        if x <= 0.0 {
            0.0
        } else if x >= 1.0 {
            1.0
        } else {
            beta_reg(self.a, self.b, x)
        }
    }
    fn mean(&self) -> Option<f64> {
        Some(self.a / (self.a + self.b))
    }
    fn variance(&self) -> Option<f64> {
        let s = self.a + self.b;
        Some(self.a * self.b / (s * s * (s + 1.0)))
    }
}

/// Dirichlet distribution on the simplex with concentrations `alpha_1..alpha_K`.
///
/// # Density function
/// `f(x) = Gamma(sum a) / prod Gamma(a_k) prod x_k^(a_k - 1)` for `x` in the
/// simplex (density with respect to Lebesgue measure on the first `K - 1`
/// coordinates); marginals `x_k ~ Beta(a_k, sum a - a_k)`. Draws: normalised
/// independent standard gammas.
///
/// ```
/// use dpmm_core::dist::{Dirichlet, Dist};
/// use nalgebra::DVector;
/// use rand::SeedableRng;
/// let d = Dirichlet::new(DVector::from_vec(vec![1.0, 2.0, 3.0])).unwrap();
/// let mut rng = rand::rngs::StdRng::seed_from_u64(3);
/// let x = d.draw(&mut rng);
/// assert!((x.sum() - 1.0).abs() < 1e-12);
/// assert!((d.mean()[2] - 0.5).abs() < 1e-15);
/// ```
#[derive(Debug, Clone, PartialEq)]
pub struct Dirichlet {
    alpha: DVector<f64>,
}

impl Dirichlet {
    /// New Dirichlet; at least two concentrations, each finite and > 0
    /// (the error names `alpha[k]`).
    pub fn new(alpha: DVector<f64>) -> Result<Self> {
        if alpha.len() < 2 {
            return Err(DpmmError::DimensionMismatch {
                trajectory: "-".into(),
                field: "Dirichlet alpha (need at least 2 categories)".into(),
                expected: 2,
                got: alpha.len(),
            });
        }
        for (k, &a) in alpha.iter().enumerate() {
            positive(&format!("alpha[{k}]"), a)?;
        }
        Ok(Self { alpha })
    }
    /// The concentrations.
    #[must_use]
    pub fn alpha(&self) -> &DVector<f64> {
        &self.alpha
    }
    /// The mean `alpha / sum(alpha)`.
    #[must_use]
    pub fn mean(&self) -> DVector<f64> {
        &self.alpha / self.alpha.sum()
    }
    /// The marginal law of coordinate `k`: `Beta(alpha_k, sum alpha - alpha_k)`.
    /// `None` if `k` is out of range.
    #[must_use]
    pub fn marginal(&self, k: usize) -> Option<Beta> {
        let a = *self.alpha.get(k)?;
        let rest = self.alpha.sum() - a;
        Beta::new(a, rest).ok()
    }
    /// Draw into `out` without allocating.
    ///
    /// # Panics
    /// If `out.len()` differs from the number of categories.
    pub fn draw_into<R: Rng + ?Sized>(&self, rng: &mut R, out: &mut DVector<f64>) {
        assert_eq!(
            out.len(),
            self.alpha.len(),
            "Dirichlet::draw_into: wrong length"
        );
        let mut s = 0.0;
        for (o, &a) in out.iter_mut().zip(self.alpha.iter()) {
            *o = standard_gamma(a, rng);
            s += *o;
        }
        if s > 0.0 {
            *out /= s;
        } else {
            // Every gamma underflowed (all concentrations tiny): put the mass
            // on the largest concentration's corner.
            out.fill(0.0);
            out[self.alpha.imax()] = 1.0;
        }
    }
}

impl Dist for Dirichlet {
    type Value = DVector<f64>;
    fn draw<R: Rng + ?Sized>(&self, rng: &mut R) -> DVector<f64> {
        let mut out = DVector::zeros(self.alpha.len());
        self.draw_into(rng, &mut out);
        out
    }
    fn ln_pdf(&self, x: &DVector<f64>) -> f64 {
        if x.len() != self.alpha.len()
            || x.iter().any(|&v| !(0.0..=1.0).contains(&v))
            || (x.sum() - 1.0).abs() > 1e-9
        {
            return f64::NEG_INFINITY;
        }
        let mut lp = ln_gamma(self.alpha.sum());
        for (&a, &v) in self.alpha.iter().zip(x.iter()) {
            lp += if a == 1.0 { 0.0 } else { (a - 1.0) * v.ln() } - ln_gamma(a);
        }
        lp
    }
}

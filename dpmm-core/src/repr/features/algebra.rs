//! Polynomial building blocks and the combinators of the feature library:
//! monomials, gating by a mode indicator, pointwise products, relabelling.

use super::{Feature, FeatureRef, check_dims};
use crate::error::{DpmmError, Result};

/// The monomial `prod_k x_{dims[k]}^{powers[k]}`; with no dimensions, the
/// constant `1` (zero gradient). Gradient by the power rule, computed without
/// division so it is exact at zero coordinates.
///
/// ```
/// use dpmm_core::repr::features::{value_and_gradient, Monomial};
/// let f = Monomial::new(vec![0, 1], vec![2, 1]); // x0^2 x1
/// let (v, g) = value_and_gradient(&f, &[3.0, 2.0], &[]);
/// assert_eq!((v, g), (18.0, vec![12.0, 9.0]));
/// ```
#[derive(Debug, Clone, PartialEq)]
pub struct Monomial {
    dims: Vec<usize>,
    powers: Vec<u32>,
}

impl Monomial {
    /// The monomial with the given dimensions and powers (same length,
    /// distinct dimensions, powers `>= 1`; checked by [`Feature::validate`]).
    #[must_use]
    pub fn new(dims: Vec<usize>, powers: Vec<u32>) -> Self {
        Self { dims, powers }
    }

    /// The constant feature `1`.
    #[must_use]
    pub fn constant() -> Self {
        Self::new(Vec::new(), Vec::new())
    }

    /// Total degree.
    #[must_use]
    pub fn degree(&self) -> u32 {
        self.powers.iter().sum()
    }
}

impl Feature for Monomial {
    fn name(&self) -> String {
        if self.dims.is_empty() {
            return "1".into();
        }
        self.dims
            .iter()
            .zip(&self.powers)
            .map(|(d, &e)| {
                if e == 1 {
                    format!("x{d}")
                } else {
                    format!("x{d}^{e}")
                }
            })
            .collect::<Vec<_>>()
            .join("*")
    }

    fn eval(&self, state: &[f64], _cov: &[f64], grad: &mut [f64], _scratch: &mut [f64]) -> f64 {
        grad.fill(0.0);
        let mut value = 1.0;
        for (k, (&d, &e)) in self.dims.iter().zip(&self.powers).enumerate() {
            value *= state[d].powi(e as i32);
            // d/dx_d: e x_d^(e-1) times the other factors
            let mut g = f64::from(e) * state[d].powi(e as i32 - 1);
            for (j, (&d2, &e2)) in self.dims.iter().zip(&self.powers).enumerate() {
                if j != k {
                    g *= state[d2].powi(e2 as i32);
                }
            }
            grad[d] = g;
        }
        value
    }

    fn validate(&self, dim: usize) -> Result<()> {
        let name = self.name();
        if self.dims.len() != self.powers.len() {
            return Err(DpmmError::Config(format!(
                "feature {name}: {} dimensions but {} powers",
                self.dims.len(),
                self.powers.len()
            )));
        }
        if self.powers.contains(&0) {
            return Err(DpmmError::Config(format!("feature {name}: a power is 0")));
        }
        for (k, d) in self.dims.iter().enumerate() {
            if self.dims[..k].contains(d) {
                return Err(DpmmError::Config(format!(
                    "feature {name}: dimension {d} repeated"
                )));
            }
        }
        check_dims(&name, &self.dims, dim)
    }
}

/// A feature gated by a mode indicator in covariate column `covariate`:
/// `g = c` or, with `complement`, `g = 1 - c`; value `g phi(x)`, gradient
/// `g grad phi(x)` (the covariate is an input, not differentiated). The
/// paper's robot features are gated by the holding indicator `h`.
#[derive(Debug, Clone)]
pub struct Gated {
    inner: FeatureRef,
    covariate: usize,
    complement: bool,
}

impl Gated {
    /// Gate `inner` by covariate column `covariate` (or its complement).
    #[must_use]
    pub fn new(inner: FeatureRef, covariate: usize, complement: bool) -> Self {
        Self {
            inner,
            covariate,
            complement,
        }
    }
}

impl Feature for Gated {
    fn name(&self) -> String {
        if self.complement {
            format!("{}*(1-c{})", self.inner.name(), self.covariate)
        } else {
            format!("{}*c{}", self.inner.name(), self.covariate)
        }
    }

    fn eval(&self, state: &[f64], cov: &[f64], grad: &mut [f64], scratch: &mut [f64]) -> f64 {
        let c = cov[self.covariate];
        let g = if self.complement { 1.0 - c } else { c };
        let v = self.inner.eval(state, cov, grad, scratch);
        for x in grad.iter_mut() {
            *x *= g;
        }
        g * v
    }

    fn scratch_len(&self, dim: usize) -> usize {
        self.inner.scratch_len(dim)
    }

    fn validate(&self, dim: usize) -> Result<()> {
        self.inner.validate(dim)
    }

    fn n_covariates(&self) -> usize {
        self.inner.n_covariates().max(self.covariate + 1)
    }
}

/// The pointwise product `f g`, gradient `f' g + f g'` (product rule). Uses
/// `dim` entries of scratch for `g'` plus what its factors need.
#[derive(Debug, Clone)]
pub struct Product {
    f: FeatureRef,
    g: FeatureRef,
}

impl Product {
    /// The product of two features.
    #[must_use]
    pub fn new(f: FeatureRef, g: FeatureRef) -> Self {
        Self { f, g }
    }
}

impl Feature for Product {
    fn name(&self) -> String {
        format!("({})*({})", self.f.name(), self.g.name())
    }

    fn eval(&self, state: &[f64], cov: &[f64], grad: &mut [f64], scratch: &mut [f64]) -> f64 {
        let d = grad.len();
        let (g_grad, rest) = scratch.split_at_mut(d);
        let fv = self.f.eval(state, cov, grad, rest);
        let gv = self.g.eval(state, cov, g_grad, rest);
        for (a, b) in grad.iter_mut().zip(g_grad.iter()) {
            *a = *a * gv + fv * *b;
        }
        fv * gv
    }

    fn scratch_len(&self, dim: usize) -> usize {
        dim + self.f.scratch_len(dim).max(self.g.scratch_len(dim))
    }

    fn validate(&self, dim: usize) -> Result<()> {
        self.f.validate(dim)?;
        self.g.validate(dim)
    }

    fn n_covariates(&self) -> usize {
        self.f.n_covariates().max(self.g.n_covariates())
    }

    fn factors(&self) -> Option<(&FeatureRef, &FeatureRef)> {
        Some((&self.f, &self.g))
    }
}

/// A feature under a name of the user's choosing (values and gradients unchanged).
#[derive(Debug, Clone)]
pub struct Labelled {
    label: String,
    inner: FeatureRef,
}

impl Labelled {
    /// Rename `inner` to `label`.
    pub fn new(label: impl Into<String>, inner: FeatureRef) -> Self {
        Self {
            label: label.into(),
            inner,
        }
    }
}

impl Feature for Labelled {
    fn name(&self) -> String {
        self.label.clone()
    }

    fn eval(&self, state: &[f64], cov: &[f64], grad: &mut [f64], scratch: &mut [f64]) -> f64 {
        self.inner.eval(state, cov, grad, scratch)
    }

    fn scratch_len(&self, dim: usize) -> usize {
        self.inner.scratch_len(dim)
    }

    fn validate(&self, dim: usize) -> Result<()> {
        self.inner.validate(dim)
    }

    fn n_covariates(&self) -> usize {
        self.inner.n_covariates()
    }

    fn factors(&self) -> Option<(&FeatureRef, &FeatureRef)> {
        self.inner.factors()
    }
}

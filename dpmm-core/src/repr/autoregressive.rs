//! The vector autoregression VAR(L) as a linear representation
//! (MATH.md section 1: "any other linear representation ... yields the same
//! (Y_i, X_i) shape"), and a simulator for tests and examples.
//!
//! Model: `x_t = sum_{l=1..L} A_l x_{t-l} + c + e_t`, `x_t` in `R^d`.

use super::{Representation, Trajectory};
use crate::data::LinearSystem;
use crate::error::{DpmmError, Result};
use nalgebra::{DMatrix, DVector};
use rand::Rng;
use rand_distr::{Distribution, StandardNormal};
use std::ops::Range;

/// The coefficients of a VAR(L): the lag matrices `A_1..A_L` (each `d x d`)
/// and the intercept `c`, if any.
pub type VarCoefficients = (Vec<DMatrix<f64>>, Option<DVector<f64>>);

/// A VAR(L) with optional intercept over the whole state, as a
/// [`Representation`].
///
/// With `z_t = [x_{t-1}', ..., x_{t-L}', 1]'` (length `q = d L + 1`, or
/// `d L` without intercept), time `t = L..T-1` contributes `d` rows,
/// row `(t - L) d + r` being
///
/// ```text
/// y = x_t[r],    X row = e_r' kron z_t'   (z_t in columns r q .. (r + 1) q)
/// ```
///
/// so `n = d (T - L)` and `p = d q`. **Ordering of beta** (output-major):
/// `beta[r q + (l - 1) d + s] = A_l[r, s]` and `beta[r q + d L] = c[r]`, i.e.
/// `beta` stacks the rows of `[A_1, ..., A_L, c]`. [`Autoregressive::index`],
/// [`Autoregressive::coefficient_blocks`], [`Autoregressive::lags`],
/// [`Autoregressive::pack`] and [`Autoregressive::unpack`] translate.
/// Covariates and `dt` are not used.
///
/// ```
/// use dpmm_core::repr::{Autoregressive, Representation, Trajectory};
/// let var = Autoregressive::new(2, 2, true).unwrap();
/// assert_eq!(var.n_features(), 2 * (2 * 2 + 1));
/// assert_eq!(var.index(2, 1, 0), 5 + 2); // A_2[1, 0]
/// let rows: Vec<Vec<f64>> = (0..5).map(|t| vec![t as f64, 1.0]).collect();
/// let sys = var.linear_system(&Trajectory::from_rows("v", &rows, 1.0).unwrap()).unwrap();
/// assert_eq!(sys.n_rows(), 2 * 3);
/// // first row: output 0 at t = 2, z = [x_1, x_0, 1] = [1, 1, 0, 1, 1]
/// assert_eq!(sys.x().row(0).iter().copied().collect::<Vec<_>>(),
///            [1.0, 1.0, 0.0, 1.0, 1.0, 0.0, 0.0, 0.0, 0.0, 0.0]);
/// ```
#[derive(Debug, Clone, PartialEq)]
pub struct Autoregressive {
    dim: usize,
    order: usize,
    intercept: bool,
}

impl Autoregressive {
    /// A VAR(`order`) over a `dim`-dimensional state; `order >= 1`, `dim >= 1`
    /// ([`DpmmError::Config`] otherwise).
    pub fn new(dim: usize, order: usize, intercept: bool) -> Result<Self> {
        if dim == 0 || order == 0 {
            return Err(DpmmError::Config(format!(
                "autoregressive: dimension {dim} and order {order} must both be >= 1"
            )));
        }
        Ok(Self {
            dim,
            order,
            intercept,
        })
    }

    /// State dimension `d`.
    #[must_use]
    pub fn dim(&self) -> usize {
        self.dim
    }

    /// Order `L`.
    #[must_use]
    pub fn order(&self) -> usize {
        self.order
    }

    /// Whether there is an intercept `c`.
    #[must_use]
    pub fn has_intercept(&self) -> bool {
        self.intercept
    }

    /// Coefficients per output dimension, `q = d L (+ 1)`.
    #[must_use]
    pub fn per_output(&self) -> usize {
        self.dim * self.order + usize::from(self.intercept)
    }

    /// Position in `beta` of `A_lag[r, s]` (`lag` in `1..=L`).
    #[must_use]
    pub fn index(&self, lag: usize, r: usize, s: usize) -> usize {
        debug_assert!((1..=self.order).contains(&lag) && r < self.dim && s < self.dim);
        r * self.per_output() + (lag - 1) * self.dim + s
    }

    /// Position in `beta` of the intercept `c[r]`, if there is one.
    #[must_use]
    pub fn intercept_index(&self, r: usize) -> Option<usize> {
        self.intercept
            .then(|| r * self.per_output() + self.dim * self.order)
    }

    /// The contiguous blocks of `beta`, in order, covering `0..p`: for each
    /// output `r`, one block `A{l}[r,:]` of `d` coefficients per lag `l`, then
    /// `c[r]` (one coefficient) if there is an intercept. For a prior that
    /// differs per lag, group blocks by their lag (or use [`Autoregressive::lags`]).
    ///
    /// ```
    /// let var = dpmm_core::repr::Autoregressive::new(2, 2, true).unwrap();
    /// let blocks = var.coefficient_blocks();
    /// assert_eq!(blocks[0], ("A1[0,:]".to_string(), 0..2));
    /// assert_eq!(blocks[2], ("c[0]".to_string(), 4..5));
    /// assert_eq!(blocks[4], ("A2[1,:]".to_string(), 7..9));
    /// ```
    #[must_use]
    pub fn coefficient_blocks(&self) -> Vec<(String, Range<usize>)> {
        let (d, q) = (self.dim, self.per_output());
        let mut out = Vec::with_capacity(d * (self.order + 1));
        for r in 0..d {
            for l in 1..=self.order {
                let start = r * q + (l - 1) * d;
                out.push((format!("A{l}[{r},:]"), start..start + d));
            }
            if let Some(i) = self.intercept_index(r) {
                out.push((format!("c[{r}]"), i..i + 1));
            }
        }
        out
    }

    /// The lag of every coefficient of `beta` (`Some(l)` for `A_l`, `None` for
    /// the intercept), length `p`.
    #[must_use]
    pub fn lags(&self) -> Vec<Option<usize>> {
        let mut out = Vec::with_capacity(self.n_features());
        for _ in 0..self.dim {
            for l in 1..=self.order {
                out.extend(std::iter::repeat_n(Some(l), self.dim));
            }
            if self.intercept {
                out.push(None);
            }
        }
        out
    }

    /// `beta` from the lag matrices `A_1..A_L` (each `d x d`) and the
    /// intercept (required iff the model has one).
    pub fn pack(&self, a: &[DMatrix<f64>], c: Option<&DVector<f64>>) -> Result<DVector<f64>> {
        let d = self.dim;
        if a.len() != self.order {
            return Err(self.mismatch("lag matrices", self.order, a.len()));
        }
        if let Some(m) = a.iter().find(|m| m.shape() != (d, d)) {
            return Err(self.mismatch("lag matrix size", d, m.nrows().max(m.ncols())));
        }
        if c.is_some() != self.intercept || c.is_some_and(|c| c.len() != d) {
            return Err(self.mismatch(
                "intercept",
                usize::from(self.intercept) * d,
                c.map_or(0, |c| c.len()),
            ));
        }
        let mut beta = DVector::zeros(self.n_features());
        for r in 0..d {
            for (l, m) in a.iter().enumerate() {
                for s in 0..d {
                    beta[self.index(l + 1, r, s)] = m[(r, s)];
                }
            }
            if let (Some(i), Some(c)) = (self.intercept_index(r), c) {
                beta[i] = c[r];
            }
        }
        Ok(beta)
    }

    /// The lag matrices and intercept from `beta` (inverse of [`Autoregressive::pack`]).
    pub fn unpack(&self, beta: &DVector<f64>) -> Result<VarCoefficients> {
        let d = self.dim;
        if beta.len() != self.n_features() {
            return Err(self.mismatch("beta", self.n_features(), beta.len()));
        }
        let a = (1..=self.order)
            .map(|l| DMatrix::from_fn(d, d, |r, s| beta[self.index(l, r, s)]))
            .collect();
        let c = self
            .intercept
            .then(|| DVector::from_fn(d, |r, _| beta[self.intercept_index(r).unwrap_or(0)]));
        Ok((a, c))
    }

    fn mismatch(&self, field: &str, expected: usize, got: usize) -> DpmmError {
        DpmmError::DimensionMismatch {
            trajectory: "-".into(),
            field: format!("autoregressive {field}"),
            expected,
            got,
        }
    }
}

impl Representation for Autoregressive {
    fn n_features(&self) -> usize {
        self.dim * self.per_output()
    }

    fn feature_names(&self) -> Vec<String> {
        let mut out = Vec::with_capacity(self.n_features());
        for r in 0..self.dim {
            for l in 1..=self.order {
                for s in 0..self.dim {
                    out.push(format!("A{l}[{r},{s}]"));
                }
            }
            if self.intercept {
                out.push(format!("c[{r}]"));
            }
        }
        out
    }

    fn min_steps(&self) -> usize {
        self.order + 1
    }

    fn linear_system(&self, trajectory: &Trajectory) -> Result<LinearSystem> {
        trajectory.check_for(self.dim, 0, self.min_steps())?;
        let (d, big_l, q) = (self.dim, self.order, self.per_output());
        let x_in = &trajectory.states;
        let times = trajectory.n_steps() - big_l;
        let mut y = DVector::zeros(times * d);
        let mut x = DMatrix::zeros(times * d, self.n_features());
        for ti in 0..times {
            let t = ti + big_l;
            for r in 0..d {
                let row = ti * d + r;
                y[row] = x_in[(t, r)];
                for l in 1..=big_l {
                    for s in 0..d {
                        x[(row, r * q + (l - 1) * d + s)] = x_in[(t - l, s)];
                    }
                }
                if self.intercept {
                    x[(row, r * q + d * big_l)] = 1.0;
                }
            }
        }
        LinearSystem::new(&trajectory.name, y, x)
    }
}

/// Simulate `x_t = sum_l A_l x_{t-l} + c + noise_sd * z_t`, `z_t ~ N(0, I)`,
/// for `n_steps` states in all, the first `L` being the rows of `init`
/// (`L x d`). Returns a [`Trajectory`] named `name` with `dt = 1` and no
/// covariates; [`DpmmError::Numerical`] if the process explodes.
///
/// ```
/// use dpmm_core::repr::simulate_var;
/// use nalgebra::{DMatrix, DVector};
/// use rand::SeedableRng;
/// let mut rng = rand::rngs::StdRng::seed_from_u64(1);
/// let a = [DMatrix::from_row_slice(1, 1, &[0.5])];
/// let t = simulate_var("ar1", &a, Some(&DVector::from_vec(vec![1.0])),
///                      &DMatrix::zeros(1, 1), 100, 0.0, &mut rng).unwrap();
/// assert!((t.states[(99, 0)] - 2.0).abs() < 1e-9); // fixed point c / (1 - a)
/// ```
pub fn simulate_var<R: Rng + ?Sized>(
    name: &str,
    a: &[DMatrix<f64>],
    c: Option<&DVector<f64>>,
    init: &DMatrix<f64>,
    n_steps: usize,
    noise_sd: f64,
    rng: &mut R,
) -> Result<Trajectory> {
    let big_l = a.len();
    let d = init.ncols();
    let model = Autoregressive::new(d, big_l, c.is_some())?;
    model.pack(a, c)?; // checks every shape
    if init.nrows() != big_l || n_steps < big_l {
        return Err(DpmmError::DimensionMismatch {
            trajectory: name.into(),
            field: "initial rows (and at most n_steps)".into(),
            expected: big_l,
            got: init.nrows(),
        });
    }
    crate::error::non_negative("noise_sd", noise_sd)?;
    let mut states = DMatrix::zeros(n_steps, d);
    states.rows_mut(0, big_l).copy_from(init);
    for t in big_l..n_steps {
        for r in 0..d {
            let mut v = c.map_or(0.0, |c| c[r]);
            for (l, m) in a.iter().enumerate() {
                for s in 0..d {
                    v += m[(r, s)] * states[(t - l - 1, s)];
                }
            }
            let z: f64 = StandardNormal.sample(rng);
            states[(t, r)] = v + noise_sd * z;
        }
        if states.row(t).iter().any(|v| !v.is_finite()) {
            return Err(DpmmError::Numerical {
                context: format!("simulate_var {name}: process exploded at step {t}"),
            });
        }
    }
    Trajectory::without_covariates(name, states, 1.0)
}

//! Validated construction of a [`Trajectory`] and the checks every
//! representation repeats before it reads one (the fields are public, so a
//! trajectory may have been assembled by hand).

use super::Trajectory;
use crate::error::{DpmmError, Result};
use nalgebra::DMatrix;

impl Trajectory {
    /// Build a trajectory, checking that
    /// - `states` has at least one row and one column ([`DpmmError::Empty`]),
    /// - `covariates` has as many rows as `states`
    ///   ([`DpmmError::DimensionMismatch`], field `covariate rows`); a
    ///   covariate matrix with no columns is accepted whatever its row count
    ///   and stored as `T x 0`,
    /// - every state and covariate is finite ([`DpmmError::NonFinite`], with
    ///   the field naming the column, e.g. `state column 3`),
    /// - `dt` is finite and `> 0` ([`DpmmError::InvalidParameter`]).
    ///
    /// Every error names the trajectory.
    ///
    /// ```
    /// use dpmm_core::repr::Trajectory;
    /// use nalgebra::DMatrix;
    /// let states = DMatrix::from_row_slice(2, 2, &[0.0, 0.0, 0.1, 0.2]);
    /// let h = DMatrix::from_row_slice(2, 1, &[0.0, 1.0]);
    /// let t = Trajectory::new("run-1", states.clone(), h, 0.5).unwrap();
    /// assert_eq!((t.n_steps(), t.dim(), t.n_covariates()), (2, 2, 1));
    /// let bad = Trajectory::new("run-2", states, DMatrix::zeros(3, 1), 0.5).unwrap_err();
    /// assert!(bad.to_string().contains("run-2"));
    /// ```
    pub fn new(
        name: impl Into<String>,
        states: DMatrix<f64>,
        covariates: DMatrix<f64>,
        dt: f64,
    ) -> Result<Self> {
        let covariates = if covariates.ncols() == 0 {
            DMatrix::zeros(states.nrows(), 0)
        } else {
            covariates
        };
        let t = Self {
            name: name.into(),
            states,
            covariates,
            dt,
        };
        t.validate()?;
        Ok(t)
    }

    /// A trajectory with no covariates (`T x 0`), validated as in [`Trajectory::new`].
    pub fn without_covariates(
        name: impl Into<String>,
        states: DMatrix<f64>,
        dt: f64,
    ) -> Result<Self> {
        Self::new(name, states, DMatrix::zeros(0, 0), dt)
    }

    /// A trajectory from a slice of state rows (each of the same length `d`),
    /// without covariates. Rows of unequal length give
    /// [`DpmmError::DimensionMismatch`] naming the row.
    ///
    /// ```
    /// use dpmm_core::repr::Trajectory;
    /// let t = Trajectory::from_rows("t", &[vec![0.0, 1.0], vec![0.5, 1.5]], 0.1).unwrap();
    /// assert_eq!(t.states[(1, 1)], 1.5);
    /// ```
    pub fn from_rows<R: AsRef<[f64]>>(
        name: impl Into<String>,
        rows: &[R],
        dt: f64,
    ) -> Result<Self> {
        let name = name.into();
        let d = rows.first().map_or(0, |r| r.as_ref().len());
        for (i, r) in rows.iter().enumerate() {
            if r.as_ref().len() != d {
                return Err(DpmmError::DimensionMismatch {
                    trajectory: name.clone(),
                    field: format!("state row {i} length"),
                    expected: d,
                    got: r.as_ref().len(),
                });
            }
        }
        let states = DMatrix::from_row_iterator(
            rows.len(),
            d,
            rows.iter().flat_map(|r| r.as_ref().iter().copied()),
        );
        Self::without_covariates(name, states, dt)
    }

    /// Number of steps `T` (rows of `states`).
    #[must_use]
    pub fn n_steps(&self) -> usize {
        self.states.nrows()
    }

    /// State dimension `d` (columns of `states`).
    #[must_use]
    pub fn dim(&self) -> usize {
        self.states.ncols()
    }

    /// Number of covariate columns `c`.
    #[must_use]
    pub fn n_covariates(&self) -> usize {
        self.covariates.ncols()
    }

    /// Re-run the checks of [`Trajectory::new`] on this value.
    pub fn validate(&self) -> Result<()> {
        let name = &self.name;
        if self.states.nrows() == 0 || self.states.ncols() == 0 {
            return Err(DpmmError::Empty {
                what: format!(
                    "trajectory {name}: states are {} x {}",
                    self.states.nrows(),
                    self.states.ncols()
                ),
            });
        }
        if self.covariates.ncols() > 0 && self.covariates.nrows() != self.states.nrows() {
            return Err(DpmmError::DimensionMismatch {
                trajectory: name.clone(),
                field: "covariate rows".into(),
                expected: self.states.nrows(),
                got: self.covariates.nrows(),
            });
        }
        check_finite(name, "state", &self.states)?;
        check_finite(name, "covariate", &self.covariates)?;
        if !(self.dt.is_finite() && self.dt > 0.0) {
            return Err(DpmmError::invalid(
                &format!("trajectory {name}: dt"),
                self.dt,
                "must be finite and > 0",
            ));
        }
        Ok(())
    }

    /// Checks shared by the representations: the trajectory is valid, has
    /// `dim` state columns, at least `n_covariates` covariate columns and at
    /// least `min_steps` steps.
    pub(crate) fn check_for(
        &self,
        dim: usize,
        n_covariates: usize,
        min_steps: usize,
    ) -> Result<()> {
        self.validate()?;
        if self.dim() != dim {
            return Err(DpmmError::DimensionMismatch {
                trajectory: self.name.clone(),
                field: "state columns".into(),
                expected: dim,
                got: self.dim(),
            });
        }
        if self.n_covariates() < n_covariates {
            return Err(DpmmError::DimensionMismatch {
                trajectory: self.name.clone(),
                field: "covariate columns".into(),
                expected: n_covariates,
                got: self.n_covariates(),
            });
        }
        if self.n_steps() < min_steps {
            return Err(DpmmError::TooShort {
                trajectory: self.name.clone(),
                needed: min_steps,
                got: self.n_steps(),
            });
        }
        Ok(())
    }
}

/// First non-finite entry of `m` in row-major order, as a
/// [`DpmmError::NonFinite`] naming trajectory, row and column.
fn check_finite(name: &str, what: &str, m: &DMatrix<f64>) -> Result<()> {
    for row in 0..m.nrows() {
        for col in 0..m.ncols() {
            let value = m[(row, col)];
            if !value.is_finite() {
                return Err(DpmmError::NonFinite {
                    trajectory: name.to_string(),
                    field: format!("{what} column {col}"),
                    row,
                    value,
                });
            }
        }
    }
    Ok(())
}

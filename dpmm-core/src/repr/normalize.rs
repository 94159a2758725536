//! Scaling states into the unit box, as the paper does before building
//! features (and as `dpmm fit --normalize` does, issue 5), and back.

use super::Trajectory;
use crate::error::{DpmmError, Result};
use nalgebra::DMatrix;

/// The affine map `z = (x - lo) / (hi - lo)` per state dimension, with `lo`
/// and `hi` the smallest and largest value of that dimension over a set of
/// trajectories, so the data fill `[0, 1]^d`. A dimension with no spread
/// (`hi == lo`) is only shifted (scale 1), so the map is always invertible.
///
/// Covariates are not scaled. `dt` is unchanged, so a potential fitted on
/// normalised states describes velocities in unit-box coordinates.
///
/// ```
/// use dpmm_core::repr::{Trajectory, UnitBox};
/// let a = Trajectory::from_rows("a", &[[0.0, 5.0], [2.0, 5.0]], 1.0).unwrap();
/// let b = Trajectory::from_rows("b", &[[4.0, 5.0]], 1.0).unwrap();
/// let unit = UnitBox::fit(&[a.clone(), b]).unwrap();
/// let z = unit.apply(&a).unwrap();
/// assert_eq!(z.states.row(1).iter().copied().collect::<Vec<_>>(), [0.5, 0.0]);
/// assert_eq!(unit.invert(&z.states).unwrap(), a.states);
/// ```
#[derive(Debug, Clone, PartialEq)]
pub struct UnitBox {
    lo: Vec<f64>,
    scale: Vec<f64>,
}

impl UnitBox {
    /// Fit the box to a non-empty set of valid trajectories of equal state
    /// dimension ([`DpmmError::Empty`], [`DpmmError::DimensionMismatch`]
    /// naming the trajectory, or the trajectory's own validation error).
    pub fn fit(trajectories: &[Trajectory]) -> Result<Self> {
        let first = trajectories.first().ok_or_else(|| DpmmError::Empty {
            what: "unit box: no trajectories".into(),
        })?;
        let d = first.dim();
        let mut lo = vec![f64::INFINITY; d];
        let mut hi = vec![f64::NEG_INFINITY; d];
        for t in trajectories {
            t.validate()?;
            if t.dim() != d {
                return Err(DpmmError::DimensionMismatch {
                    trajectory: t.name.clone(),
                    field: "state columns".into(),
                    expected: d,
                    got: t.dim(),
                });
            }
            for (c, col) in t.states.column_iter().enumerate() {
                for &v in col.iter() {
                    lo[c] = lo[c].min(v);
                    hi[c] = hi[c].max(v);
                }
            }
        }
        let scale = lo
            .iter()
            .zip(&hi)
            .map(|(l, h)| if h > l { h - l } else { 1.0 })
            .collect();
        Ok(Self { lo, scale })
    }

    /// Lower corner `lo` of the fitted box, per dimension.
    #[must_use]
    pub fn lo(&self) -> &[f64] {
        &self.lo
    }

    /// Scale `hi - lo` per dimension (1 where the data had no spread).
    #[must_use]
    pub fn scale(&self) -> &[f64] {
        &self.scale
    }

    fn check(&self, name: &str, cols: usize) -> Result<()> {
        if cols == self.lo.len() {
            Ok(())
        } else {
            Err(DpmmError::DimensionMismatch {
                trajectory: name.into(),
                field: "state columns".into(),
                expected: self.lo.len(),
                got: cols,
            })
        }
    }

    /// The trajectory with states mapped into the box (same name, covariates, `dt`).
    pub fn apply(&self, trajectory: &Trajectory) -> Result<Trajectory> {
        self.check(&trajectory.name, trajectory.dim())?;
        let states = DMatrix::from_fn(trajectory.n_steps(), trajectory.dim(), |r, c| {
            (trajectory.states[(r, c)] - self.lo[c]) / self.scale[c]
        });
        Trajectory::new(
            trajectory.name.clone(),
            states,
            trajectory.covariates.clone(),
            trajectory.dt,
        )
    }

    /// States (one per row) mapped back from box to original coordinates,
    /// for example a [`rollout`](super::PotentialField::rollout) to plot over the data.
    pub fn invert(&self, states: &DMatrix<f64>) -> Result<DMatrix<f64>> {
        self.check("-", states.ncols())?;
        Ok(DMatrix::from_fn(states.nrows(), states.ncols(), |r, c| {
            states[(r, c)] * self.scale[c] + self.lo[c]
        }))
    }
}

//! Representations: from a recorded trajectory to a linear system `(Y, X)`.
//!
//! - [`PotentialField`]: Eq. 2 of the paper, `y_t = (x(t+dt) - x(t)) / sqrt(dt)`,
//!   `X_t = -sqrt(dt) J_phi(x_t)'`, over a composable feature library.
//! - [`Autoregressive`]: a vector autoregression of any order, optional intercept.
//!
//! SKELETON: the [`Trajectory`] type and the [`Representation`] trait are fixed by
//! the integrator; the module owner writes the feature library and both
//! representations, and may add items.

use crate::data::LinearSystem;
use crate::error::Result;
use nalgebra::DMatrix;

/// A recorded trajectory: `T` states of dimension `d` sampled every `dt`, with
/// optional per-step covariates that are inputs to features but not modelled
/// (for example the holding indicator `h` of the robot arena).
#[derive(Debug, Clone, PartialEq)]
pub struct Trajectory {
    /// Name used in errors and outputs.
    pub name: String,
    /// States, one row per step (`T x d`).
    pub states: DMatrix<f64>,
    /// Per-step covariates (`T x c`, `c` may be 0).
    pub covariates: DMatrix<f64>,
    /// Sampling interval.
    pub dt: f64,
}

/// Turns a trajectory into a linear system.
pub trait Representation: Send + Sync {
    /// Number of features `p` (columns of `X`).
    fn n_features(&self) -> usize;
    /// Human-readable feature names, length `p`.
    fn feature_names(&self) -> Vec<String>;
    /// Minimum number of steps a trajectory needs.
    fn min_steps(&self) -> usize;
    /// The linear system of one trajectory, validated (typed errors name the trajectory).
    fn linear_system(&self, trajectory: &Trajectory) -> Result<LinearSystem>;
}

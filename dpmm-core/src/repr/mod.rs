//! Representations: from a recorded trajectory to a linear system `(Y, X)`.
//!
//! - [`PotentialField`]: Eq. 2 of the paper (MATH.md section 1),
//!   `y_t = (x(t+dt) - x(t))[controlled] / sqrt(dt)`,
//!   `X_t = -sqrt(dt) J_phi(x_t)'[controlled]`, over the composable feature
//!   library of [`features`] (distance, Gaussian bump, grid of Gaussian
//!   attractors, polynomials, gating by a mode indicator, pairwise products).
//! - [`Autoregressive`]: a vector autoregression of any order with an optional
//!   intercept.
//! - [`UnitBox`]: scale states into the unit box (as the paper does) and back.
//! - [`FeatureSpec`]: the short command-line grammar for a feature library
//!   (`poly:2,rbf-grid:8x8:width=0.1,distance:0.5;0.5`).
//!
//! Every representation validates its input and returns typed errors that
//! name the trajectory: [`DpmmError::TooShort`](crate::error::DpmmError::TooShort),
//! [`DpmmError::DimensionMismatch`](crate::error::DpmmError::DimensionMismatch),
//! [`DpmmError::NonFinite`](crate::error::DpmmError::NonFinite).
//!
//! ```
//! use dpmm_core::repr::{FeatureSpec, Representation, Trajectory};
//! use nalgebra::DMatrix;
//! let states = DMatrix::from_row_slice(3, 2, &[0.1, 0.2, 0.15, 0.25, 0.2, 0.3]);
//! let traj = Trajectory::without_covariates("walk", states, 0.1).unwrap();
//! let field = FeatureSpec::parse("poly:1,distance:0.5;0.5").unwrap().build(2).unwrap();
//! let sys = field.linear_system(&traj).unwrap();
//! assert_eq!(sys.n_rows(), 2 * 2); // 2 steps x 2 controlled dims
//! assert_eq!(sys.n_features(), 4); // 1, x0, x1, distance
//! ```

mod autoregressive;
pub mod features;
mod normalize;
mod potential;
mod spec;
mod trajectory;

pub use autoregressive::{Autoregressive, VarCoefficients, simulate_var};
pub use features::{Anchor, Feature, FeatureExt, FeatureRef};
pub use normalize::UnitBox;
pub use potential::{PotentialField, PotentialFieldBuilder};
pub use spec::{FeatureSpec, SpecItem};

use crate::data::LinearSystem;
use crate::error::Result;
use nalgebra::DMatrix;

/// A recorded trajectory: `T` states of dimension `d` sampled every `dt`, with
/// optional per-step covariates that are inputs to features but not modelled
/// (for example the holding indicator `h` of the robot arena).
///
/// Build it with [`Trajectory::new`] (or [`Trajectory::without_covariates`],
/// [`Trajectory::from_rows`]), which validate; the fields are public for
/// reading, and every representation re-validates what it uses.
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

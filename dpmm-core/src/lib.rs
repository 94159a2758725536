//! # dpmm-core
//!
//! The runtime of dpmm: everything a generated sampler calls, usable without
//! the macro. Data flow (see `DESIGN.md`):
//!
//! ```text
//! trajectories --repr--> LinearSystem (Y_i, X_i) --> SuffStats (X'X, X'Y, Y'Y, n)
//!                                                     |
//!           model state <--kernels (dp, conjugate, marginal)--> DP partition
//!                |
//!             chain runner --draws--> summaries, diagnostics, writers
//! ```
//!
//! - [`data`]: linear systems, sufficient statistics, datasets.
//! - [`repr`]: trajectories to linear systems (potential fields, autoregressions).
//! - [`dist`]: distribution values (draw and evaluate).
//! - [`conjugate`]: the open registry of closed-form conditional rules.
//! - [`marginal`]: the conjugacy-breaking plug-ins (what a trajectory is worth to a new cluster).
//! - [`dp`]: the partition and the assignment kernels (Neal's Algorithms 2 and 8).
//! - [`model`]: the trait every sampler implements.
//! - [`sparse`]: the paper's sparse DP mixture, composed by hand from the kernels.
//! - [`chain`], [`summary`]: chains, draws, diagnostics and summaries.
//! - [`testing`]: Monte Carlo checks for users' own conditionals, marginals and samplers.
//! - [`sim`], [`baselines`]: the paper's robot arena and its comparison methods.
#![forbid(unsafe_code)]
#![deny(missing_docs)]

pub use nalgebra;
pub use rand;
pub use rand_distr;

pub mod baselines;
pub mod chain;
pub mod conjugate;
pub mod data;
pub mod dist;
pub mod dp;
pub mod error;
pub mod marginal;
pub mod model;
pub mod repr;
pub mod sim;
pub mod sparse;
pub mod summary;
pub mod testing;

pub use data::{Dataset, LinearSystem, SuffStats};
pub use error::{DpmmError, Result};

//! # dpmm
//!
//! Exact Gibbs samplers for sparse Dirichlet-process mixtures of linear
//! controllers (and other hierarchical linear models), with a model DSL.
//!
//! This facade re-exports the runtime [`dpmm_core`] and the [`model!`] macro.
#![forbid(unsafe_code)]
#![deny(missing_docs)]

pub use dpmm_core::*;
pub use dpmm_macros::model;

/// Runtime paths used by code that [`model!`] generates. Not a public API.
#[doc(hidden)]
pub mod __private {
    pub use dpmm_core;
    pub use dpmm_core::data::{Dataset, SuffStats};
    pub use dpmm_core::dsl;
    pub use dpmm_core::error::{DpmmError, Result};
    pub use dpmm_core::model::{Draw, Init, Model, PlanStep};
    pub use dpmm_core::nalgebra;
    pub use dpmm_core::rand;
    pub use dpmm_core::rand_distr;
    pub use dpmm_core::testing::geweke::GenerativeModel;
}

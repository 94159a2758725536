//! Bridge to the library's representations (`dpmm::repr`): the feature-spec
//! parser and the potential field of paper Eq. 2 built from it.
//!
//! NOTE: `dpmm::repr::FeatureSpec` / `PotentialField` were not on main when
//! this was written; until they land, trajectories input reports a clear
//! "not available yet" error and `linear` input works.

use crate::error::{CliError, CliResult};
use dpmm::repr::Representation;

/// A parsed feature spec.
#[derive(Debug, Clone)]
pub struct Spec(#[allow(dead_code)] String);

/// Parse a feature spec such as `poly:2,rbf-grid:8x8:width=0.1`.
pub fn parse_features(spec: &str) -> CliResult<Spec> {
    let _ = spec;
    Err(CliError::NotAvailable(
        "the `trajectories` format (feature library dpmm::repr)".into(),
    ))
}

/// The potential-field representation of `spec` for `d`-dimensional states.
pub fn build(spec: Spec, d: usize) -> CliResult<Box<dyn Representation>> {
    let _ = (spec, d);
    Err(CliError::NotAvailable(
        "the `trajectories` format (feature library dpmm::repr)".into(),
    ))
}

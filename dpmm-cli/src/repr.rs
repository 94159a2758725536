//! Bridge to the library's representations (`dpmm::repr`): the feature-spec
//! parser ([`dpmm::repr::FeatureSpec`], grammar in its rustdoc) and the
//! potential field of paper Eq. 2 built from it.

use crate::error::{CliError, CliResult};
use dpmm::repr::{FeatureSpec, PotentialField};

/// Parse a feature spec such as `poly:2,rbf-grid:8x8:width=0.1`.
pub fn parse_features(spec: &str) -> CliResult<FeatureSpec> {
    FeatureSpec::parse(spec).map_err(|e| CliError::Usage(format!("--features {spec:?}: {e}")))
}

/// The potential-field representation of `spec` for `d`-dimensional states.
pub fn build(spec: &FeatureSpec, d: usize) -> CliResult<PotentialField> {
    spec.build(d)
        .map_err(|e| CliError::Usage(format!("--features {spec}: {e}")))
}

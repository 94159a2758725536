//! Bridge to the library's representations (`dpmm::repr`): the feature-spec
//! parser ([`dpmm::repr::FeatureSpec`], grammar in its rustdoc and in
//! `dpmm fit --help`) and the potential field of paper Eq. 2 built from it.
//!
//! The number of features a spec makes is counted (with saturating
//! arithmetic) before anything is built, so `poly:12` on 40 state columns is
//! a one-line error instead of an allocation of billions of features.

use crate::error::{CliError, CliResult};
use dpmm::repr::{FeatureSpec, PotentialField, SpecItem};

/// Most features (columns of `X_i`) a fit accepts: every trajectory stores
/// `p x p` statistics (8 MB each at this limit).
pub const MAX_FEATURES: usize = 1000;

/// Parse a feature spec such as `poly:2,rbf-grid:8x8:width=0.1`.
pub fn parse_features(spec: &str) -> CliResult<FeatureSpec> {
    FeatureSpec::parse(spec).map_err(|e| CliError::Usage(format!("--features {spec:?}: {e}")))
}

/// The number of features `spec` makes for `d` state dimensions (saturating).
#[must_use]
pub fn count_features(spec: &FeatureSpec, d: usize) -> u128 {
    let mut n: u128 = 0;
    for item in spec.items() {
        let add = match item {
            SpecItem::Poly { degree } => {
                // C(d + deg, deg), saturating
                let mut c: u128 = 1;
                for k in 1..=u128::from(*degree) {
                    c = c.saturating_mul(d as u128 + k) / k;
                    if c > u128::from(u64::MAX) {
                        break;
                    }
                }
                c
            }
            SpecItem::RbfGrid { counts, .. } => counts
                .iter()
                .fold(1u128, |a, &c| a.saturating_mul(c as u128)),
            SpecItem::Distance { .. } | SpecItem::Bump { .. } => 1,
            SpecItem::Products { squares } => {
                let pairs = n.saturating_mul(n.saturating_sub(1)) / 2;
                if *squares {
                    pairs.saturating_add(n)
                } else {
                    pairs
                }
            }
        };
        n = n.saturating_add(add).min(u128::from(u64::MAX));
    }
    n
}

/// The potential-field representation of `spec` for `d`-dimensional states;
/// more than [`MAX_FEATURES`] features is an error.
pub fn build(spec: &FeatureSpec, d: usize) -> CliResult<PotentialField> {
    let n = count_features(spec, d);
    if n > MAX_FEATURES as u128 {
        return Err(CliError::Usage(format!(
            "--features {spec} makes {n} features for {d} state column(s); at most {MAX_FEATURES} are supported (each trajectory stores p x p statistics)"
        )));
    }
    spec.build(d)
        .map_err(|e| CliError::Usage(format!("--features {spec}: {e}")))
}

#[cfg(test)]
mod tests {
    use super::*;
    use dpmm::repr::Representation;

    #[test]
    fn feature_counts_match_the_built_fields() {
        for (s, d) in [
            ("poly:2,rbf-grid:8x8:width=0.1", 2),
            ("poly:0", 3),
            ("poly:3,distance:0.5;0.5;0.5,products", 3),
            ("poly:1,bump:0.2:a=4,products:squares", 1),
        ] {
            let spec = parse_features(s).unwrap();
            let field = build(&spec, d).unwrap();
            assert_eq!(count_features(&spec, d), field.n_features() as u128, "{s}");
        }
        let huge = parse_features("poly:40,products").unwrap();
        assert!(count_features(&huge, 40) > MAX_FEATURES as u128);
        let e = build(&huge, 40).unwrap_err().to_string();
        assert!(e.contains("at most 1000"), "{e}");
    }
}

//! The feature-spec grammar: round trips (examples and random specs), the
//! features it builds, and rejection of malformed specs with the token quoted.

use dpmm_core::DpmmError;
use dpmm_core::repr::features::{Feature, value_and_gradient};
use dpmm_core::repr::{FeatureSpec, Representation, SpecItem, Trajectory};
use proptest::prelude::*;

fn item() -> impl Strategy<Value = SpecItem> {
    let num = -10.0..10.0f64;
    let point = prop::collection::vec(num.clone(), 2);
    let corner = prop::option::of(prop::collection::vec(num.clone(), 1..3));
    prop_oneof![
        (0u32..5).prop_map(|degree| SpecItem::Poly { degree }),
        point.clone().prop_map(|point| SpecItem::Distance { point }),
        (point, 0.01..100.0f64).prop_map(|(point, a)| SpecItem::Bump { point, a }),
        (
            prop::collection::vec(1usize..10, 1..3),
            prop::option::of(0.001..1.0f64),
            corner.clone(),
            corner
        )
            .prop_map(|(counts, width, lo, hi)| SpecItem::RbfGrid {
                counts,
                width,
                lo,
                hi
            }),
        prop::bool::ANY.prop_map(|squares| SpecItem::Products { squares }),
    ]
}

proptest! {
    #[test]
    fn display_then_parse_is_identity(items in prop::collection::vec(item(), 1..6)) {
        let spec = FeatureSpec::from_items(items);
        let text = spec.to_string();
        prop_assert_eq!(FeatureSpec::parse(&text).unwrap(), spec, "{}", text);
    }
}

#[test]
fn example_specs_round_trip_and_build() {
    for text in [
        "poly:2,rbf-grid:8x8:width=0.1,distance:0.5;0.5,bump:0.2;0.3:a=4",
        "poly:0",
        "rbf-grid:3x4:width=0.25:lo=-1:hi=1;2",
        "distance:0;0,bump:1;1:a=0.5,products:squares",
    ] {
        let spec: FeatureSpec = text.parse().unwrap();
        assert_eq!(
            FeatureSpec::parse(&spec.to_string()).unwrap(),
            spec,
            "{text}"
        );
        spec.build(2).unwrap();
    }
    // whitespace around items is ignored; the bump rate defaults to 1
    let spec = FeatureSpec::parse(" poly:1 , bump:0;0 ").unwrap();
    assert_eq!(
        spec.items()[1],
        SpecItem::Bump {
            point: vec![0.0, 0.0],
            a: 1.0
        }
    );
}

#[test]
fn built_features_are_the_documented_ones() {
    let field =
        FeatureSpec::parse("poly:2,rbf-grid:8x8:width=0.1,distance:0.5;0.5,bump:0.2;0.3:a=4")
            .unwrap()
            .build(2)
            .unwrap();
    assert_eq!(field.n_features(), 6 + 64 + 2);
    let f = field.features();
    let at = |j: usize, x: [f64; 2]| value_and_gradient(&*f[j], &x, &[]).0;
    // grid centre 0 at (0, 0) with width 0.1: exp(-r^2 / 0.02)
    assert!((at(6, [0.0, 0.0]) - 1.0).abs() < 1e-15);
    assert!((at(6, [0.1, 0.0]) - (-0.5f64).exp()).abs() < 1e-15);
    // last grid centre at (1, 1)
    assert!((at(69, [1.0, 1.0]) - 1.0).abs() < 1e-15);
    assert!((at(70, [0.5, 1.5]) - 1.0).abs() < 1e-15); // distance
    assert!((at(71, [0.7, 0.3]) - (-1.0f64).exp()).abs() < 1e-15); // bump a=4, r=0.5
    // default width = grid spacing: 5 centres over [0, 1] -> 0.25
    let g = FeatureSpec::parse("rbf-grid:5").unwrap().build(1).unwrap();
    let v = value_and_gradient(&*g.features()[0], &[0.25], &[]).0;
    assert!((v - (-0.5f64).exp()).abs() < 1e-15);
    // products of everything before: 3 features -> 3 + 3 (+ 3 squares)
    let p = FeatureSpec::parse("poly:1,products")
        .unwrap()
        .build(2)
        .unwrap();
    assert_eq!(p.n_features(), 6);
    let p = FeatureSpec::parse("poly:1,products:squares")
        .unwrap()
        .build(2)
        .unwrap();
    assert_eq!(p.n_features(), 9);
    // controlled subset: points and grids live in the controlled dims
    let sub = FeatureSpec::parse("distance:1;2,rbf-grid:2x2")
        .unwrap()
        .build_with(6, &[0, 1])
        .unwrap();
    assert_eq!(sub.controlled(), &[0, 1]);
    let t = Trajectory::from_rows("t", &[[0.0; 6], [0.1; 6]], 0.1).unwrap();
    assert_eq!(sub.linear_system(&t).unwrap().n_rows(), 2);
    assert!(f.iter().all(|f| f.validate(2).is_ok()));
}

fn config_error(text: &str, dim: usize) -> String {
    let e = FeatureSpec::parse(text)
        .and_then(|s| s.build(dim))
        .unwrap_err();
    match e {
        DpmmError::Config(msg) => msg,
        other => panic!("{text}: expected a Config error, got {other:?}"),
    }
}

#[test]
fn bad_specs_are_config_errors_quoting_the_token() {
    for (text, token) in [
        ("poly:2,spline:3", "spline:3"),
        ("poly:x", "poly:x"),
        ("poly:-1", "poly:-1"),
        ("poly", "poly"),
        ("poly:1:2", "poly:1:2"),
        ("distance:0.5;abc", "distance:0.5;abc"),
        ("distance:0.5;NaN", "distance:0.5;NaN"),
        ("distance:0.5;inf", "distance:0.5;inf"),
        ("bump:0;0:a=-2", "bump:0;0:a=-2"),
        ("bump:0;0:b=2", "bump:0;0:b=2"),
        ("rbf-grid:8x0", "rbf-grid:8x0"),
        ("rbf-grid:8xx8", "rbf-grid:8xx8"),
        ("rbf-grid:8x8:width=0", "rbf-grid:8x8:width=0"),
        ("rbf-grid:8x8:size=2", "rbf-grid:8x8:size=2"),
        ("rbf-grid:8x8:width=1:width=2", "width=2"),
        ("rbf-grid", "rbf-grid"),
        ("products:cubes", "products:cubes"),
        ("poly:1,,poly:2", "\"\""),
        ("poly:1,", "\"\""),
    ] {
        let msg = config_error(text, 2);
        assert!(msg.contains(token), "{text}: {msg}");
    }
    assert!(config_error("", 2).contains("empty"));
    // errors found when building for a dimension also quote the item
    for (text, token) in [
        ("distance:0.5;0.5;0.5", "distance:0.5;0.5;0.5"),
        ("bump:1:a=2", "bump:1:a=2"),
        ("rbf-grid:8x8x8", "rbf-grid:8x8x8"),
        ("rbf-grid:2x2:lo=0;0;0", "rbf-grid:2x2:lo=0;0;0"),
        ("rbf-grid:2x2:lo=1:hi=0", "rbf-grid:2x2:lo=1:hi=0"),
        ("products,poly:1", "products"),
    ] {
        let msg = config_error(text, 2);
        assert!(msg.contains(token), "{text}: {msg}");
    }
}

//! Gradients of every feature of `dpmm_core::repr::features` against central
//! finite differences, over random points (proptest), plus the families'
//! sizes and orders.
//!
//! Tolerance: with step `h = 1e-5` the central difference has truncation
//! error `h^2 / 6 |phi'''|` and round-off about `eps |phi| / h`. On the
//! sampled domain (`|x_i| <= 2`, distances to anchors `>= 0.1`, rates `a <= 5`,
//! products of at most two features) `|phi'''| <= 1e4` and `|phi| <= 1e3`, so
//! the error is below `2e-6 + 2e-8`; we allow `1e-5` relative to
//! `1 + |grad|`. A wrong factor in any gradient (a missing `2` in the bump,
//! a dropped term of the product rule) gives an error of order 1.

use dpmm_core::repr::features::{
    Anchor, Bump, Distance, Gated, Monomial, Product, gaussian_grid, max_gradient_error,
    pairwise_products, polynomial, robot_arena, value_and_gradient,
};
use dpmm_core::repr::{Feature, FeatureExt, FeatureRef};
use proptest::prelude::*;

const H: f64 = 1e-5;
const TOL: f64 = 1e-5;

fn point6() -> impl Strategy<Value = Vec<f64>> {
    prop::collection::vec(-2.0..2.0f64, 6)
}

/// Distance of the robot (dims 0..2) to the two objects and to (0.3, -0.4).
fn min_anchor_distance(x: &[f64]) -> f64 {
    let d = |a: f64, b: f64| ((x[0] - a).powi(2) + (x[1] - b).powi(2)).sqrt();
    d(x[2], x[3]).min(d(x[4], x[5])).min(d(0.3, -0.4))
}

fn check(f: &dyn Feature, x: &[f64], cov: &[f64]) -> Result<(), TestCaseError> {
    let err = max_gradient_error(f, x, cov, H);
    prop_assert!(err < TOL, "{}: gradient error {err:e} at {x:?}", f.name());
    Ok(())
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(96))]

    #[test]
    fn distance_and_bump_gradients(x in point6(), a in 0.1..5.0f64) {
        prop_assume!(min_anchor_distance(&x) > 0.1);
        let anchors = [
            Anchor::Fixed(vec![0.3, -0.4]),
            Anchor::State(vec![2, 3]),
            Anchor::State(vec![4, 5]),
        ];
        for anchor in anchors {
            check(&Distance::new(0..2, anchor.clone()), &x, &[])?;
            check(&Bump::new(0..2, anchor, a), &x, &[])?;
        }
    }

    #[test]
    fn monomial_gradients(x in point6(), e in prop::collection::vec(1u32..4, 3)) {
        check(&Monomial::new(vec![0, 3, 5], e.clone()), &x, &[])?;
        check(&Monomial::new(vec![4], vec![e[0]]), &x, &[])?;
        for f in polynomial(&[0, 1, 2], 3) {
            check(&f, &x, &[])?;
        }
    }

    #[test]
    fn gated_and_product_gradients(x in point6(), h in 0.0..1.0f64, a in 0.1..5.0f64) {
        prop_assume!(min_anchor_distance(&x) > 0.1);
        let bump = Bump::new(0..2, Anchor::State(vec![2, 3]), a);
        let dist = Distance::new(0..2, Anchor::State(vec![4, 5]));
        let cov = [0.3, h];
        check(&bump.clone().gated(1), &x, &cov)?;
        check(&dist.clone().gated_complement(1), &x, &cov)?;
        check(&bump.clone().times(dist.clone()), &x, &cov)?;
        // nested: (bump * dist) * (x0^2 x4 gated by c0)
        let nested = bump.times(dist).times(Monomial::new(vec![0, 4], vec![2, 1]).gated(0));
        check(&nested, &x, &cov)?;
    }

    #[test]
    fn robot_features_and_their_products(x in point6(), h in prop::bool::ANY) {
        prop_assume!(min_anchor_distance(&x) > 0.1);
        let base = robot_arena([0.3, -0.4], 2.0);
        let cov = [if h { 1.0 } else { 0.0 }];
        for f in base.iter().chain(pairwise_products(&base, true).iter()) {
            check(f, &x, &cov)?;
        }
    }

    #[test]
    fn grid_gradients(x in prop::collection::vec(-0.5..1.5f64, 2)) {
        for f in gaussian_grid(&[0, 1], &[3, 4], &[0.0, 0.0], &[1.0, 1.0], 0.2).unwrap() {
            check(&f, &x, &[])?;
        }
    }
}

#[test]
fn finite_difference_check_detects_a_wrong_gradient() {
    /// A feature whose gradient is off by a factor 2 (the bump without its 2).
    #[derive(Debug)]
    struct Wrong;
    impl Feature for Wrong {
        fn name(&self) -> String {
            "wrong".into()
        }
        fn eval(&self, x: &[f64], _: &[f64], g: &mut [f64], _: &mut [f64]) -> f64 {
            let v = (-x[0] * x[0]).exp();
            g[0] = -x[0] * v;
            v
        }
        fn validate(&self, _: usize) -> dpmm_core::Result<()> {
            Ok(())
        }
    }
    assert!(max_gradient_error(&Wrong, &[0.7], &[], H) > 0.1);
}

#[test]
fn values_match_their_definitions() {
    let x = [0.4, -0.2, 1.0, 0.5, -1.0, 2.0];
    let r1 = ((0.4f64 - 1.0).powi(2) + (-0.2f64 - 0.5).powi(2)).sqrt();
    let (v, g) = value_and_gradient(&Distance::new(0..2, Anchor::State(vec![2, 3])), &x, &[]);
    assert!((v - r1).abs() < 1e-15);
    // opposite signs at the robot and the object
    assert!((g[0] + g[2]).abs() < 1e-15 && (g[1] + g[3]).abs() < 1e-15);
    assert_eq!(&g[4..], &[0.0, 0.0]);
    let (v, _) = value_and_gradient(&Bump::new(0..2, Anchor::State(vec![2, 3]), 3.0), &x, &[]);
    assert!((v - (-3.0 * r1 * r1).exp()).abs() < 1e-15);
    // gate by h and 1 - h
    let d = Distance::new(0..2, Anchor::State(vec![2, 3]));
    let (on, _) = value_and_gradient(&d.clone().gated(0), &x, &[0.25]);
    let (off, _) = value_and_gradient(&d.gated_complement(0), &x, &[0.25]);
    assert!((on - 0.25 * r1).abs() < 1e-15 && (off - 0.75 * r1).abs() < 1e-15);
    // distance at its anchor: value 0, gradient 0 (documented subgradient)
    let (v, g) = value_and_gradient(
        &Distance::new(0..2, Anchor::Fixed(vec![0.4, -0.2])),
        &x,
        &[],
    );
    assert_eq!(v, 0.0);
    assert!(g.iter().all(|&z| z == 0.0));
    // constant: value 1, zero gradient
    let (v, g) = value_and_gradient(&Monomial::constant(), &x, &[]);
    assert_eq!(v, 1.0);
    assert!(g.iter().all(|&z| z == 0.0));
    // monomial gradient exact at a zero coordinate
    let (_, g) = value_and_gradient(&Monomial::new(vec![0, 1], vec![1, 2]), &[0.0, 3.0], &[]);
    assert_eq!(g, vec![9.0, 0.0]);
}

#[test]
fn product_value_and_scratch_are_consistent() {
    let f: FeatureRef = Bump::new(0..2, Anchor::Fixed(vec![0.0, 0.0]), 1.0).into_ref();
    let g: FeatureRef = Distance::new(0..2, Anchor::Fixed(vec![1.0, 0.0])).into_ref();
    let p = Product::new(f.clone(), g.clone());
    let pp = Product::new(p.clone().into_ref(), p.clone().into_ref());
    assert_eq!(p.scratch_len(2), 2);
    assert_eq!(pp.scratch_len(2), 4);
    let x = [0.3, 0.4];
    let (fv, _) = value_and_gradient(&f, &x, &[]);
    let (gv, _) = value_and_gradient(&g, &x, &[]);
    let (pv, _) = value_and_gradient(&pp, &x, &[]);
    assert!((pv - (fv * gv).powi(2)).abs() < 1e-15);
    assert!(max_gradient_error(&pp, &x, &[], H) < TOL);
    let gated = Gated::new(p.into_ref(), 2, true);
    assert_eq!(gated.n_covariates(), 3);
}

#[test]
fn family_sizes_orders_and_centres() {
    // C(k + deg, deg) monomials
    assert_eq!(polynomial(&[0, 1], 3).len(), 10);
    assert_eq!(polynomial(&[0, 1, 2], 2).len(), 10);
    assert_eq!(polynomial(&[4], 0).len(), 1);
    let names: Vec<String> = polynomial(&[2, 5], 2).iter().map(|f| f.name()).collect();
    assert_eq!(names, ["1", "x2", "x5", "x2^2", "x2*x5", "x5^2"]);
    // grid: 3 x 2 centres, last dimension fastest, endpoints included
    let grid = gaussian_grid(&[0, 1], &[3, 2], &[0.0, -1.0], &[1.0, 1.0], 0.5).unwrap();
    assert_eq!(grid.len(), 6);
    let peak = |f: &FeatureRef, x: [f64; 2]| value_and_gradient(f, &x, &[]).0;
    assert!((peak(&grid[0], [0.0, -1.0]) - 1.0).abs() < 1e-15);
    assert!((peak(&grid[1], [0.0, 1.0]) - 1.0).abs() < 1e-15);
    assert!((peak(&grid[2], [0.5, -1.0]) - 1.0).abs() < 1e-15);
    assert!((peak(&grid[5], [1.0, 1.0]) - 1.0).abs() < 1e-15);
    // width w means exp(-r^2 / (2 w^2)): at r = w the value is exp(-1/2)
    assert!((peak(&grid[0], [0.5, -1.0]) - (-0.5f64).exp()).abs() < 1e-15);
    assert!(gaussian_grid(&[0], &[0], &[0.0], &[1.0], 0.1).is_err());
    assert!(gaussian_grid(&[0], &[2], &[0.0], &[1.0], 0.0).is_err());
    assert!(gaussian_grid(&[0, 1], &[2], &[0.0], &[1.0], 0.1).is_err());
    // robot features: 12, with 78 products including squares (paper Table 2: 90 in all)
    let robot = robot_arena([0.0, 0.0], 1.0);
    assert_eq!(robot.len() + pairwise_products(&robot, true).len(), 90);
}

#[test]
fn validation_names_the_feature() {
    let e = Distance::new(0..2, Anchor::State(vec![6, 7]))
        .validate(6)
        .unwrap_err();
    assert!(e.to_string().contains("dist("), "{e}");
    assert!(
        Bump::new(0..2, Anchor::Fixed(vec![0.0, 0.0]), -1.0)
            .validate(2)
            .is_err()
    );
    assert!(
        Bump::new(0..2, Anchor::Fixed(vec![0.0]), 1.0)
            .validate(2)
            .is_err()
    );
    assert!(
        Distance::new(0..2, Anchor::Fixed(vec![0.0, f64::NAN]))
            .validate(2)
            .is_err()
    );
    assert!(
        Distance::new(0..0, Anchor::Fixed(vec![]))
            .validate(2)
            .is_err()
    );
    assert!(Monomial::new(vec![0, 0], vec![1, 1]).validate(2).is_err());
    assert!(Monomial::new(vec![0], vec![0]).validate(2).is_err());
    assert!(Monomial::new(vec![3], vec![1]).validate(2).is_err());
}

//! The two representations end to end: Eq. 2 assembly on hand-computed
//! examples, recovery of known coefficients by least squares from simulated
//! trajectories (potential field and VAR(2)), and every input error.
//!
//! Recovery tolerances: the simulated data satisfy `Y = X beta + sigma z`
//! exactly, so the least-squares estimate is `N(beta, sigma^2 (X'X)^-1)`; each
//! coefficient must lie within 5 of its standard errors (a false-alarm rate
//! below 1e-5 for 10 coefficients; the seeds are fixed, so the test is
//! deterministic), and the standard errors must be small enough (stated per
//! test) for the check to mean something.

use dpmm_core::DpmmError;
use dpmm_core::SuffStats;
use dpmm_core::repr::features::{Anchor, Distance, Monomial, polynomial};
use dpmm_core::repr::{
    Autoregressive, FeatureExt, PotentialField, Representation, Trajectory, simulate_var,
};
use nalgebra::{DMatrix, DVector};
use rand::SeedableRng;
use rand::rngs::StdRng;
use rand_distr::{Distribution, StandardNormal, Uniform};

/// Least squares from statistics: estimate and its standard errors
/// `sigma_hat sqrt(diag (X'X)^-1)`, `sigma_hat^2 = RSS / (n - p)`.
fn ols(s: &SuffStats) -> (DVector<f64>, DVector<f64>) {
    let chol = s.xtx.clone().cholesky().expect("X'X positive definite");
    let beta = chol.solve(&s.xty);
    let sigma2 = s.rss(&beta) / (s.n - s.p()) as f64;
    let inv = chol.inverse();
    let se = DVector::from_fn(s.p(), |j, _| (sigma2 * inv[(j, j)]).sqrt());
    (beta, se)
}

fn assert_within_5_se(est: &DVector<f64>, se: &DVector<f64>, truth: &DVector<f64>, max_se: f64) {
    for j in 0..truth.len() {
        assert!(
            se[j] < max_se,
            "coefficient {j}: standard error {} too large",
            se[j]
        );
        let z = (est[j] - truth[j]) / se[j];
        assert!(
            z.abs() < 5.0,
            "coefficient {j}: {} vs {} ({z:.1} SE)",
            est[j],
            truth[j]
        );
    }
}

#[test]
fn eq2_assembly_by_hand_step_major() {
    // Features x0 (grad (1, 0)) and x0*x1 (grad (x1, x0)); dt = 4, sqrt(dt) = 2.
    let field = PotentialField::builder(2)
        .feature(Monomial::new(vec![0], vec![1]))
        .feature(Monomial::new(vec![0, 1], vec![1, 1]))
        .build()
        .unwrap();
    let t = Trajectory::from_rows("hand", &[[1.0, 2.0], [2.0, 4.0], [3.0, 3.0]], 4.0).unwrap();
    let s = field.linear_system(&t).unwrap();
    // y: step 0 = ((2-1)/2, (4-2)/2), step 1 = ((3-2)/2, (3-4)/2)
    assert_eq!(s.y().as_slice(), &[0.5, 1.0, 0.5, -0.5]);
    // X: -2 * grad at (1,2) then at (2,4), rows (step, dim)
    let expected = DMatrix::from_row_slice(4, 2, &[-2.0, -4.0, 0.0, -2.0, -2.0, -8.0, 0.0, -4.0]);
    assert_eq!(s.x(), &expected);
}

#[test]
fn eq2_robot_controlled_dims_and_state_anchor_by_hand() {
    // dist(robot, object 1) * h, state 6-D, robot dims 0..2 controlled, dt = 0.25.
    let field = PotentialField::builder(6)
        .controlled(0..2)
        .feature(Distance::new(0..2, Anchor::State(vec![2, 3])).gated(0))
        .feature(Monomial::constant())
        .build()
        .unwrap();
    let states = DMatrix::from_row_slice(
        2,
        6,
        &[0.0, 0.0, 3.0, 4.0, 9.0, 9.0, 0.5, 0.25, 3.0, 4.0, 9.0, 9.0],
    );
    let h = DMatrix::from_row_slice(2, 1, &[1.0, 0.0]);
    let t = Trajectory::new("robot", states, h, 0.25).unwrap();
    let s = field.linear_system(&t).unwrap();
    // y = (0.5, 0.25) / 0.5; X = -0.5 * h * (p - o) / ||p - o|| = -0.5 * (-0.6, -0.8)
    assert_eq!(s.y().as_slice(), &[1.0, 0.5]);
    assert!((s.x()[(0, 0)] - 0.3).abs() < 1e-15 && (s.x()[(1, 0)] - 0.4).abs() < 1e-15);
    // the constant is a zero column
    assert_eq!(
        s.x().column(1).iter().copied().collect::<Vec<_>>(),
        [0.0, 0.0]
    );
    // robot_arena: holding h = 1 switches on the h-gated features only
    // (base away from the robot: a bump has zero gradient at its centre)
    let robot = PotentialField::robot_arena([1.0, -1.0], 1.0).unwrap();
    let s = robot.linear_system(&t).unwrap();
    let names = robot.feature_names();
    for (j, name) in names.iter().enumerate() {
        let nonzero = s.x().column(j).iter().any(|v| *v != 0.0);
        assert_eq!(nonzero, !name.ends_with("(1-h)"), "{name}");
    }
    // dist(obj1)*h is feature 5 and equals the hand-built one above
    assert_eq!(names[5], "dist(obj1)*h");
    assert!((s.x()[(0, 5)] - 0.3).abs() < 1e-15);
}

/// Known potential on the plane, with its gradient written out by hand
/// (independently of the library): V = b0 exp(-4 ||p - (0.3, 0.3)||^2)
/// + b1 ||p - (0.8, 0.6)|| + b2 x0^2 + b3 x1 + b4 x0 x1.
fn grad_v(x: &[f64], b: &[f64]) -> [f64; 2] {
    let (dx, dy) = (x[0] - 0.3, x[1] - 0.3);
    let bump = (-4.0 * (dx * dx + dy * dy)).exp();
    let (ex, ey) = (x[0] - 0.8, x[1] - 0.6);
    let r = (ex * ex + ey * ey).sqrt();
    [
        b[0] * -8.0 * dx * bump + b[1] * ex / r + b[2] * 2.0 * x[0] + b[4] * x[1],
        b[0] * -8.0 * dy * bump + b[1] * ey / r + b[3] + b[4] * x[0],
    ]
}

#[test]
fn potential_field_recovers_known_beta_by_least_squares() {
    let field = PotentialField::builder(2)
        .feature(dpmm_core::repr::features::Bump::new(
            0..2,
            Anchor::Fixed(vec![0.3, 0.3]),
            4.0,
        ))
        .feature(Distance::new(0..2, Anchor::Fixed(vec![0.8, 0.6])))
        .feature(Monomial::new(vec![0], vec![2]))
        .feature(Monomial::new(vec![1], vec![1]))
        .feature(Monomial::new(vec![0, 1], vec![1, 1]))
        .build()
        .unwrap();
    let beta = [1.0, -0.5, 0.8, 0.2, -0.3];
    let (dt, sigma) = (0.01, 0.02);
    let mut rng = StdRng::seed_from_u64(7);
    let unit = Uniform::new(0.0, 1.0).unwrap();
    let mut total = SuffStats::zeros(5);
    for i in 0..20 {
        let mut x = [unit.sample(&mut rng), unit.sample(&mut rng)];
        let mut rows = vec![x.to_vec()];
        for _ in 0..100 {
            let g = grad_v(&x, &beta);
            for k in 0..2 {
                let z: f64 = StandardNormal.sample(&mut rng);
                x[k] += -dt * g[k] + dt.sqrt() * sigma * z;
            }
            rows.push(x.to_vec());
        }
        let t = Trajectory::from_rows(format!("sim-{i}"), &rows, dt).unwrap();
        total.add(&field.linear_system(&t).unwrap().suff_stats());
    }
    assert_eq!(total.n, 20 * 100 * 2);
    let (est, se) = ols(&total);
    // residual scale matches the simulated noise (Y = X beta + sigma z)
    let sigma_hat = (total.rss(&est) / (total.n - 5) as f64).sqrt();
    assert!(
        (sigma_hat / sigma - 1.0).abs() < 0.1,
        "sigma_hat {sigma_hat}"
    );
    assert_within_5_se(&est, &se, &DVector::from_column_slice(&beta), 0.1);
    // and the library's velocity is the hand-written -grad V
    let v = field
        .velocity(&[0.2, 0.7], &[], &DVector::from_column_slice(&beta))
        .unwrap();
    let g = grad_v(&[0.2, 0.7], &beta);
    assert!((v[0] + g[0]).abs() < 1e-12 && (v[1] + g[1]).abs() < 1e-12);
}

#[test]
fn rollout_reproduces_a_noiseless_trajectory() {
    // A trajectory generated by the rollout is fitted exactly: Y = X beta.
    let field = PotentialField::new(2, polynomial(&[0, 1], 2)).unwrap();
    let beta = DVector::from_vec(vec![0.0, -0.1, 0.2, 0.5, 0.1, 0.3]);
    let path = field.rollout(&[0.9, -0.4], &[], &beta, 0.05, 30).unwrap();
    assert_eq!(path.shape(), (31, 2));
    let t = Trajectory::without_covariates("roll", path, 0.05).unwrap();
    let s = field.linear_system(&t).unwrap();
    let resid = s.y() - s.x() * &beta;
    assert!(resid.amax() < 1e-12, "residual {}", resid.amax());
    // uncontrolled dims stay fixed; covariates can switch during a rollout
    let robot = PotentialField::robot_arena([0.0, 0.0], 1.0).unwrap();
    let mut b = DVector::zeros(12);
    b[1] = 1.0; // dist(base)*h: head to the base while holding
    b[7] = 1.0; // dist(obj1)*(1-h): head to object 1 otherwise
    let start = [0.5, 0.5, 1.0, 1.0, -1.0, 1.0];
    let path = robot
        .rollout_with(&start, &b, 0.05, 200, |_, x, cov| {
            let near = ((x[0] - x[2]).powi(2) + (x[1] - x[3]).powi(2)).sqrt() < 0.1;
            if near {
                cov[0] = 1.0;
            }
        })
        .unwrap();
    for (c, &s0) in start.iter().enumerate().skip(2) {
        assert!(path.column(c).iter().all(|v| *v == s0));
    }
    let end = path.row(200);
    assert!(
        end[0].hypot(end[1]) < 0.1,
        "robot ends near the base: {end}"
    );
}

#[test]
fn var2_recovers_its_lag_matrices() {
    let a1 = DMatrix::from_row_slice(2, 2, &[0.5, 0.1, -0.2, 0.3]);
    let a2 = DMatrix::from_row_slice(2, 2, &[0.2, 0.0, 0.1, -0.1]);
    let c = DVector::from_vec(vec![0.1, -0.2]);
    let var = Autoregressive::new(2, 2, true).unwrap();
    let truth = var.pack(&[a1.clone(), a2.clone()], Some(&c)).unwrap();
    let mut rng = StdRng::seed_from_u64(11);
    let t = simulate_var(
        "var",
        &[a1.clone(), a2.clone()],
        Some(&c),
        &DMatrix::zeros(2, 2),
        3000,
        0.1,
        &mut rng,
    )
    .unwrap();
    let sys = var.linear_system(&t).unwrap();
    assert_eq!(sys.n_rows(), 2 * 2998);
    let (est, se) = ols(&sys.suff_stats());
    assert_within_5_se(&est, &se, &truth, 0.05);
    let (a, c_hat) = var.unpack(&est).unwrap();
    assert!((&a[0] - &a1).amax() < 0.1 && (&a[1] - &a2).amax() < 0.1);
    assert!((c_hat.unwrap() - c).amax() < 0.1);
}

#[test]
fn var_design_is_the_kronecker_product() {
    // X row for output r at time t = e_r' kron [x_{t-1}', ..., x_{t-L}', 1]
    let var = Autoregressive::new(3, 2, true).unwrap();
    let rows: Vec<Vec<f64>> = (0..6)
        .map(|t| vec![t as f64, (t * t) as f64, -(t as f64)])
        .collect();
    let traj = Trajectory::from_rows("k", &rows, 1.0).unwrap();
    let s = var.linear_system(&traj).unwrap();
    for t in 2..6 {
        let mut z: Vec<f64> = rows[t - 1].clone();
        z.extend(&rows[t - 2]);
        z.push(1.0);
        let z = DMatrix::from_row_slice(1, 7, &z);
        for (r, &y_r) in rows[t].iter().enumerate() {
            let e = DMatrix::from_fn(1, 3, |_, k| if k == r { 1.0 } else { 0.0 });
            let row = (t - 2) * 3 + r;
            let got: Vec<f64> = s.x().row(row).iter().copied().collect();
            let want: Vec<f64> = e.kronecker(&z).iter().copied().collect();
            assert_eq!(got, want);
            assert_eq!(s.y()[row], y_r);
        }
    }
    // blocks tile 0..p, lags agree with blocks, names agree with index()
    let blocks = var.coefficient_blocks();
    let lags = var.lags();
    let names = var.feature_names();
    let mut next = 0;
    for (name, range) in &blocks {
        assert_eq!(range.start, next);
        next = range.end;
        for j in range.clone() {
            let lag = lags[j];
            assert_eq!(name.starts_with('c'), lag.is_none());
            if let Some(l) = lag {
                assert!(name.starts_with(&format!("A{l}[")));
            }
        }
    }
    assert_eq!(next, var.n_features());
    assert_eq!(names[var.index(2, 1, 0)], "A2[1,0]");
    assert_eq!(names[var.intercept_index(2).unwrap()], "c[2]");
    let no_c = Autoregressive::new(3, 1, false).unwrap();
    assert_eq!(no_c.n_features(), 9);
    assert!(no_c.lags().iter().all(|l| *l == Some(1)));
}

#[test]
fn trajectory_validation_errors_name_the_trajectory() {
    let mut states = DMatrix::from_element(4, 3, 0.5);
    states[(2, 1)] = f64::NAN;
    let e = Trajectory::without_covariates("walk-9", states.clone(), 0.1).unwrap_err();
    assert!(matches!(e, DpmmError::NonFinite { row: 2, .. }));
    let msg = e.to_string();
    assert!(
        msg.contains("walk-9") && msg.contains("state column 1") && msg.contains("row 2"),
        "{msg}"
    );
    let ok = DMatrix::from_element(4, 3, 0.5);
    let mut cov = DMatrix::from_element(4, 1, 0.0);
    cov[(3, 0)] = f64::INFINITY;
    let e = Trajectory::new("walk-9", ok.clone(), cov, 0.1).unwrap_err();
    assert!(e.to_string().contains("covariate column 0"), "{e}");
    for dt in [0.0, -1.0, f64::NAN] {
        let e = Trajectory::without_covariates("walk-9", ok.clone(), dt).unwrap_err();
        assert!(
            matches!(e, DpmmError::InvalidParameter { .. }) && e.to_string().contains("walk-9")
        );
    }
    let e = Trajectory::new("walk-9", ok.clone(), DMatrix::zeros(3, 1), 0.1).unwrap_err();
    assert!(
        matches!(e, DpmmError::DimensionMismatch { ref trajectory, expected: 4, got: 3, .. } if trajectory == "walk-9")
    );
    let e = Trajectory::without_covariates("walk-9", DMatrix::zeros(0, 3), 0.1).unwrap_err();
    assert!(matches!(e, DpmmError::Empty { .. }) && e.to_string().contains("walk-9"));
    let e = Trajectory::from_rows("ragged", &[vec![1.0, 2.0], vec![1.0]], 0.1).unwrap_err();
    assert!(e.to_string().contains("ragged") && e.to_string().contains("row 1"));
}

#[test]
fn representation_errors_name_the_trajectory() {
    let field = PotentialField::new(2, polynomial(&[0, 1], 1)).unwrap();
    assert_eq!(field.min_steps(), 2);
    let one = Trajectory::from_rows("short-1", &[[0.0, 0.0]], 0.1).unwrap();
    let e = field.linear_system(&one).unwrap_err();
    assert_eq!(
        e,
        DpmmError::TooShort {
            trajectory: "short-1".into(),
            needed: 2,
            got: 1
        }
    );
    let three_d = Trajectory::from_rows("wide", &[[0.0; 3], [1.0; 3]], 0.1).unwrap();
    let e = field.linear_system(&three_d).unwrap_err();
    assert!(
        matches!(e, DpmmError::DimensionMismatch { ref trajectory, expected: 2, got: 3, .. } if trajectory == "wide")
    );
    // the robot field needs the holding indicator
    let robot = PotentialField::robot_arena([0.0, 0.0], 1.0).unwrap();
    let no_h = Trajectory::from_rows("no-h", &[[0.0; 6], [1.0; 6]], 0.1).unwrap();
    let e = robot.linear_system(&no_h).unwrap_err();
    assert!(
        e.to_string().contains("no-h") && e.to_string().contains("covariate columns"),
        "{e}"
    );
    // a hand-assembled trajectory bypassing new() is re-validated
    let bad = Trajectory {
        name: "hand-made".into(),
        states: DMatrix::from_row_slice(2, 2, &[0.0, 0.0, f64::NAN, 1.0]),
        covariates: DMatrix::zeros(2, 0),
        dt: 0.1,
    };
    let e = field.linear_system(&bad).unwrap_err();
    assert!(
        matches!(e, DpmmError::NonFinite { ref trajectory, row: 1, .. } if trajectory == "hand-made")
    );
    // a feature whose gradient overflows is reported with the feature and row
    let steep = PotentialField::new(1, vec![Monomial::new(vec![0], vec![3]).into_ref()]).unwrap();
    let big = Trajectory::from_rows("huge", &[[1e200], [1e200]], 0.1).unwrap();
    let e = steep.linear_system(&big).unwrap_err();
    assert!(
        e.to_string().contains("huge") && e.to_string().contains("x0^3"),
        "{e}"
    );
    // VAR(3): needs 4 steps
    let var = Autoregressive::new(2, 3, false).unwrap();
    let t = Trajectory::from_rows("var-short", &[[0.0; 2]; 3], 1.0).unwrap();
    assert_eq!(
        var.linear_system(&t).unwrap_err(),
        DpmmError::TooShort {
            trajectory: "var-short".into(),
            needed: 4,
            got: 3
        }
    );
    let t = Trajectory::from_rows("var-wide", &[[0.0; 3]; 5], 1.0).unwrap();
    assert!(matches!(
        var.linear_system(&t),
        Err(DpmmError::DimensionMismatch { .. })
    ));
    assert!(Autoregressive::new(0, 1, true).is_err() && Autoregressive::new(2, 0, true).is_err());
    // point evaluations check their sizes
    let beta = DVector::zeros(2);
    assert!(matches!(
        field.velocity(&[0.0, 0.0], &[], &beta),
        Err(DpmmError::DimensionMismatch { .. })
    ));
    assert!(field.velocity(&[0.0], &[], &DVector::zeros(3)).is_err());
    assert!(
        field
            .rollout(&[0.0, 0.0], &[], &DVector::zeros(3), 0.0, 3)
            .is_err()
    );
}

#[test]
fn builder_rejects_bad_fields() {
    let f = || Distance::new(0..2, Anchor::Fixed(vec![0.0, 0.0]));
    assert!(matches!(
        PotentialField::builder(2).build(),
        Err(DpmmError::Empty { .. })
    ));
    assert!(
        PotentialField::builder(2)
            .controlled(0..3)
            .feature(f())
            .build()
            .is_err()
    );
    assert!(
        PotentialField::builder(2)
            .controlled([1, 1])
            .feature(f())
            .build()
            .is_err()
    );
    assert!(
        PotentialField::builder(2)
            .controlled(0..0)
            .feature(f())
            .build()
            .is_err()
    );
    assert!(PotentialField::builder(1).feature(f()).build().is_err());
    let ok = PotentialField::builder(3)
        .controlled([2, 0])
        .feature(f())
        .build()
        .unwrap();
    assert_eq!(ok.controlled(), &[2, 0]);
}

#[test]
fn cached_products_equal_direct_evaluation() {
    // The field evaluates products of its own features from cached factors;
    // each feature evaluated alone must give the same value and gradient.
    use dpmm_core::repr::FeatureSpec;
    use dpmm_core::repr::features::value_and_gradient;
    let field = FeatureSpec::parse("poly:1,distance:0.5;0.5,bump:0.2;0.9:a=3,products:squares")
        .unwrap()
        .build(2)
        .unwrap();
    assert_eq!(field.n_features(), 5 + 15);
    let robot = PotentialField::robot_arena_extended([0.1, 0.2], 2.0).unwrap();
    for (f, x, cov) in [
        (&field, vec![0.3, -0.7], vec![]),
        (&robot, vec![0.3, 0.4, 1.0, -0.5, 0.2, 0.9], vec![1.0]),
        (&robot, vec![0.3, 0.4, 1.0, -0.5, 0.2, 0.9], vec![0.0]),
    ] {
        let (values, jac) = f.evaluate(&x, &cov).unwrap();
        for (j, feat) in f.features().iter().enumerate() {
            let (v, g) = value_and_gradient(&**feat, &x, &cov);
            assert!(
                (values[j] - v).abs() <= 1e-14 * (1.0 + v.abs()),
                "{}",
                feat.name()
            );
            for (k, &c) in f.controlled().iter().enumerate() {
                assert!(
                    (jac[(k, j)] - g[c]).abs() <= 1e-14 * (1.0 + g[c].abs()),
                    "{}",
                    feat.name()
                );
            }
        }
    }
}

#[test]
fn unit_box_maps_data_into_the_box_and_back() {
    use dpmm_core::repr::UnitBox;
    let a = Trajectory::from_rows("a", &[[1.0, -3.0, 7.0], [3.0, 1.0, 7.0]], 0.5).unwrap();
    let b = Trajectory::from_rows("b", &[[2.0, 5.0, 7.0]], 0.5).unwrap();
    let unit = UnitBox::fit(&[a.clone(), b.clone()]).unwrap();
    assert_eq!(unit.lo(), &[1.0, -3.0, 7.0]);
    assert_eq!(unit.scale(), &[2.0, 8.0, 1.0]); // no spread in dim 2: scale 1
    for t in [&a, &b] {
        let z = unit.apply(t).unwrap();
        assert!(z.states.iter().all(|v| (0.0..=1.0).contains(v)));
        assert_eq!(z.dt, t.dt);
        assert!((unit.invert(&z.states).unwrap() - &t.states).amax() < 1e-15);
    }
    let z = unit.apply(&b).unwrap();
    assert_eq!(
        z.states.row(0).iter().copied().collect::<Vec<_>>(),
        [0.5, 1.0, 0.0]
    );
    assert!(matches!(UnitBox::fit(&[]), Err(DpmmError::Empty { .. })));
    let wide = Trajectory::from_rows("wide", &[[0.0; 4]], 0.5).unwrap();
    let e = UnitBox::fit(&[a.clone(), wide.clone()]).unwrap_err();
    assert!(e.to_string().contains("wide"));
    assert!(unit.apply(&wide).is_err() && unit.invert(&DMatrix::zeros(1, 2)).is_err());
}

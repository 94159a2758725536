//! Tests of the robot arena simulator: determinism, shapes, the linear system
//! against the controller, and the identifiability share of issue 4.

use dpmm_core::sim::{ArenaConfig, Behavior, FeatureSet, RobotArena, identifiability_share};

fn arena() -> RobotArena {
    RobotArena::new(ArenaConfig::default()).unwrap()
}

#[test]
fn same_seed_same_data_other_seed_other_data() {
    let a = arena();
    let d1 = a.generate(&Behavior::ALL, 2, 30, 11).unwrap();
    let d2 = a.generate(&Behavior::ALL, 2, 30, 11).unwrap();
    let d3 = a.generate(&Behavior::ALL, 2, 30, 12).unwrap();
    assert_eq!(d1, d2);
    assert_ne!(d1.train[0].trajectory.states, d3.train[0].trajectory.states);
    // A trajectory does not depend on how many others are drawn.
    let d4 = a.generate(&Behavior::ALL, 3, 30, 11).unwrap();
    assert_eq!(d1.train[0], d4.train[0]);
    assert_eq!(d1.train[2], d4.train[3]);
}

#[test]
fn shapes_and_labels() {
    let a = arena();
    let d = a.generate(&Behavior::ALL[..3], 4, 50, 3).unwrap();
    assert_eq!(d.train.len(), 12);
    assert_eq!(d.test.len(), 12);
    assert_eq!(d.train_labels(), vec![0, 0, 0, 0, 1, 1, 1, 1, 2, 2, 2, 2]);
    let t = &d.train[0].trajectory;
    assert_eq!((t.states.nrows(), t.states.ncols()), (51, 6));
    assert_eq!((t.covariates.nrows(), t.covariates.ncols()), (51, 1));
    let s = a.linear_system(&d.train[0], FeatureSet::Base12).unwrap();
    assert_eq!((s.n_rows(), s.n_features()), (100, 12));
    let s = a
        .linear_system(&d.train[0], FeatureSet::Extended90)
        .unwrap();
    assert_eq!(s.n_features(), 90);
    assert_eq!(FeatureSet::Extended90.names().len(), 90);
    assert!(d.train.iter().all(|t| {
        t.trajectory
            .covariates
            .iter()
            .all(|&h| h == 0.0 || h == 1.0)
    }));
    assert!(a.generate(&[], 1, 10, 0).is_err());
    assert!(a.simulate(Behavior::CollectBoth, 0, "x", 0).is_err());
    let bad = ArenaConfig {
        radius: -1.0,
        ..ArenaConfig::default()
    };
    assert!(RobotArena::new(bad).is_err());
}

/// Without any noise the linear system is exact: Y = X beta_true, row by row.
/// This ties the simulator's controller to the linear system of Eq. 2 (a sign
/// or scale error in either breaks it).
#[test]
fn noiseless_trajectory_is_solved_exactly_by_its_coefficients() {
    for (base, steps) in [
        (ArenaConfig::wide_routed(), 80),
        (ArenaConfig::paper(), 200),
        (ArenaConfig::routed(), 200),
    ] {
        noiseless_check(base, steps);
    }
}

/// With one controller update per sampling interval the simulator is the
/// explicit Euler step of paper Eq. 2, which the linear systems solve
/// exactly (the paper's arenas integrate with `substeps = 10`, which Eq. 2
/// approximates; see `sampled_states_lie_on_the_continuous_path`).
fn noiseless_check(base: ArenaConfig, steps: usize) {
    let cfg = ArenaConfig {
        process_sd: 0.0,
        obs_var: 0.0,
        substeps: 1,
        ..base
    };
    let a = RobotArena::new(cfg).unwrap();
    for b in Behavior::ALL {
        let t = a.simulate(b, steps, "clean", 5).unwrap();
        assert!(
            t.deliveries >= 1,
            "{b:?} delivered nothing in {steps} steps"
        );
        for set in [FeatureSet::Base12, FeatureSet::Extended90] {
            let s = a.linear_system(&t, set).unwrap();
            let beta = a.coefficients(b, set);
            let r = s.y() - s.x() * &beta;
            // Rows where the carried object's distance is undefined are fine:
            // its coefficients are zero. Every row must match.
            assert!(r.amax() < 1e-9, "{b:?} {set:?}: max residual {}", r.amax());
        }
    }
}

/// The sampled states are every `substeps`-th point of the continuous path,
/// the path moves by at most `dt / substeps` times the largest speed per
/// update (no jumps), and `substeps = 0` is refused.
#[test]
fn sampled_states_lie_on_the_continuous_path() {
    let cfg = ArenaConfig::paper();
    let n = cfg.substeps;
    assert!(n > 1, "the paper arena integrates the controller finely");
    let a = RobotArena::new(cfg.clone()).unwrap();
    for b in Behavior::ALL {
        let t = a.simulate(b, 60, "path", 11).unwrap();
        assert_eq!(t.path.nrows(), 60 * n + 1);
        for i in 0..=60 {
            for d in 0..2 {
                assert_eq!(t.path[(i * n, d)], t.true_states[(i, d)]);
            }
        }
        // Largest speed: attraction 0.5 plus the well's largest push
        // 1 * sqrt(2a) exp(-1/2), for "collect both" times 1.7, plus an
        // avoidance push; the interval's process noise (each coordinate
        // within 5 sd: probability 1 - 6e-7 each) spread over n updates.
        let a_rate = cfg.bump_rate;
        let vmax = 1.7 * (cfg.attract_dist + (2.0 * a_rate).sqrt() * (-0.5f64).exp())
            + cfg.avoid_bump * (2.0 * a_rate).sqrt() * (-0.5f64).exp();
        let bound = (vmax * cfg.dt + 5.0 * 2f64.sqrt() * cfg.process_sd) / n as f64;
        for i in 1..t.path.nrows() {
            let step = ((t.path[(i, 0)] - t.path[(i - 1, 0)]).powi(2)
                + (t.path[(i, 1)] - t.path[(i - 1, 1)]).powi(2))
            .sqrt();
            assert!(step <= bound, "{b:?}: update {i} moved {step} > {bound}");
        }
    }
    let bad = ArenaConfig { substeps: 0, ..cfg };
    assert!(RobotArena::new(bad).is_err());
}

/// The two placement rules: the routed arena makes (almost) every
/// trajectory best fit by its own behaviour's coefficients, the paper's
/// uniform arena does not (an avoiding robot that never meets the obstacle
/// is fit as well by the ignoring behaviour), as the paper's ambiguity
/// between classes 2/3 and 4/5 requires.
#[test]
fn routed_arena_is_identifiable_and_the_paper_arena_is_not() {
    let routed = RobotArena::new(ArenaConfig::routed()).unwrap();
    let uniform = RobotArena::new(ArenaConfig::paper()).unwrap();
    // Five data sets of 60 training trajectories per length (300 in all).
    const SEEDS: [u64; 5] = [2013, 7, 99, 1, 42];
    let n = (SEEDS.len() * 60) as f64;
    let share = |arena: &RobotArena, steps: usize| -> f64 {
        SEEDS
            .iter()
            .map(|&seed| {
                let d = arena.generate(&Behavior::ALL, 12, steps, seed).unwrap();
                identifiability_share(arena, &d.train).unwrap()
            })
            .sum::<f64>()
            / SEEDS.len() as f64
    };
    let (mut shares, mut ushares) = (Vec::new(), Vec::new());
    for steps in [50, 100, 200] {
        shares.push(share(&routed, steps));
        ushares.push(share(&uniform, steps));
    }
    println!("identifiability (route placement) 50/100/200: {shares:?}");
    println!("identifiability (uniform placement) 50/100/200: {ushares:?}");
    // 300 trajectories: a share of 0.95 has a binomial standard error of 0.013.
    assert!(shares[2] >= 0.95, "{shares:?}");
    // Uniform: below the routed share at every length by more than 2
    // binomial standard errors of the uniform share (about 0.02 each).
    for (s, u) in shares.iter().zip(&ushares) {
        let se = (u * (1.0 - u) / n).sqrt().max(0.005);
        assert!(
            u + 2.0 * se < *s,
            "uniform {ushares:?} vs routed {shares:?}"
        );
    }
}

/// The arena's 90-feature field: its Jacobian (robot dims) against central
/// differences of its values (the simulator's controller and linear systems
/// use this field).
#[test]
fn arena_field_gradients_match_finite_differences() {
    let a = arena();
    let field = a.field(FeatureSet::Extended90);
    let state = [3.0, 4.0, 4.2, 3.1, 6.0, 6.5];
    let (_, jac) = field.evaluate(&state, &[1.0]).unwrap();
    assert_eq!(jac.shape(), (2, 90));
    let eps = 1e-6;
    for dim in 0..2 {
        let (mut up, mut dn) = (state, state);
        up[dim] += eps;
        dn[dim] -= eps;
        let (vu, _) = field.evaluate(&up, &[1.0]).unwrap();
        let (vd, _) = field.evaluate(&dn, &[1.0]).unwrap();
        for j in 0..90 {
            assert!(((vu[j] - vd[j]) / (2.0 * eps) - jac[(dim, j)]).abs() < 1e-6);
        }
    }
}

/// How far Eq. 2 (one Euler step per interval) is from the paper arena's
/// continuous motion, noise-free: the residual of the true coefficients
/// relative to the response, pooled over 30 trajectories of 200 steps
/// (the figure the report and the README quote, 0.22). Exact (0) with one
/// update per interval; with ten it is positive, and the true coefficients
/// still explain most of the motion (the residual is below half the
/// response's RMS, i.e. R^2 above 3/4).
#[test]
fn euler_model_misfit_of_the_continuous_motion() {
    let ratio = |substeps: usize| {
        let cfg = ArenaConfig {
            substeps,
            process_sd: 0.0,
            obs_var: 0.0,
            ..ArenaConfig::paper()
        };
        let a = RobotArena::new(cfg).unwrap();
        let (mut rr, mut yy) = (0.0, 0.0);
        for b in Behavior::ALL {
            for seed in 0..6 {
                let t = a.simulate(b, 200, "x", seed).unwrap();
                let s = a.linear_system(&t, FeatureSet::Base12).unwrap();
                let r = s.y() - s.x() * a.coefficients(b, FeatureSet::Base12);
                rr += r.norm_squared();
                yy += s.y().norm_squared();
            }
        }
        (rr / yy).sqrt()
    };
    let (exact, continuous) = (ratio(1), ratio(ArenaConfig::paper().substeps));
    println!("residual / response RMS: substeps 1 {exact:.2e}, paper arena {continuous:.3}");
    assert!(exact < 1e-9, "{exact}");
    assert!(continuous > 0.0 && continuous < 0.5, "{continuous}");
}

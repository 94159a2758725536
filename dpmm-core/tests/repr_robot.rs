//! Cross-check of the feature library's robot fields
//! ([`PotentialField::robot_arena`], [`PotentialField::robot_arena_extended`],
//! which the simulator uses for both its controller and its linear systems)
//! against an independent hand-written implementation of paper Section 5.1
//! (module `oracle` below, the simulator's former private copy): on
//! simulated arena trajectories both give the same linear systems (to
//! round-off, 1e-12 relative) and the same feature names. The oracle's own
//! gradients are checked against central differences, so the two agree with
//! the definition and not only with each other.

use dpmm_core::repr::{PotentialField, Representation};
use dpmm_core::sim::{ArenaConfig, Behavior, FeatureSet, RobotArena};

/// The 12 robot features and their 78 products, written out by hand.
mod oracle {
    use dpmm_core::data::LinearSystem;
    use dpmm_core::repr::Trajectory;
    use nalgebra::{DMatrix, DVector};

    pub const N_BASE: usize = 12;

    /// Number of features of `extended` (90) or the base set (12).
    pub fn len(extended: bool) -> usize {
        if extended {
            N_BASE + N_BASE * (N_BASE + 1) / 2
        } else {
            N_BASE
        }
    }

    /// Names: `bump(o)*h`, `dist(o)*h`, `bump(o)*(1-h)`, `dist(o)*(1-h)` for
    /// `o` in base, obj1, obj2; then `phi_i.phi_j` for `i <= j`.
    pub fn names(extended: bool) -> Vec<String> {
        let mut base = Vec::with_capacity(N_BASE);
        for place in ["base", "obj1", "obj2"] {
            base.push(format!("bump({place})*h"));
            base.push(format!("dist({place})*h"));
            base.push(format!("bump({place})*(1-h)"));
            base.push(format!("dist({place})*(1-h)"));
        }
        let mut all = base.clone();
        if extended {
            for i in 0..N_BASE {
                for j in i..N_BASE {
                    all.push(format!("{}.{}", base[i], base[j]));
                }
            }
        }
        all
    }

    /// Values and robot-position gradients of the 12 base features at the
    /// 6-D state `(p, o1, o2)` with holding indicator `h`. The gradient of a
    /// distance at zero distance is taken as zero.
    pub fn base_features(
        state: &[f64; 6],
        h: f64,
        base: [f64; 2],
        a: f64,
        value: &mut [f64; N_BASE],
        grad: &mut [[f64; 2]; N_BASE],
    ) {
        let places = [base, [state[2], state[3]], [state[4], state[5]]];
        for (o, q) in places.iter().enumerate() {
            let r = [state[0] - q[0], state[1] - q[1]];
            let d2 = r[0] * r[0] + r[1] * r[1];
            let d = d2.sqrt();
            let e = (-a * d2).exp();
            let ge = [-2.0 * a * r[0] * e, -2.0 * a * r[1] * e];
            let gd = if d > 1e-12 {
                [r[0] / d, r[1] / d]
            } else {
                [0.0, 0.0]
            };
            for (k, (gate, v, g)) in [(h, e, ge), (h, d, gd), (1.0 - h, e, ge), (1.0 - h, d, gd)]
                .into_iter()
                .enumerate()
            {
                value[4 * o + k] = gate * v;
                grad[4 * o + k] = [gate * g[0], gate * g[1]];
            }
        }
    }

    /// Robot-position gradient of every feature (product rule for products).
    pub fn gradients(
        extended: bool,
        state: &[f64; 6],
        h: f64,
        base: [f64; 2],
        a: f64,
    ) -> Vec<[f64; 2]> {
        let mut value = [0.0; N_BASE];
        let mut grad = [[0.0; 2]; N_BASE];
        base_features(state, h, base, a, &mut value, &mut grad);
        let mut out = grad.to_vec();
        if extended {
            for i in 0..N_BASE {
                for j in i..N_BASE {
                    out.push([
                        value[i] * grad[j][0] + value[j] * grad[i][0],
                        value[i] * grad[j][1] + value[j] * grad[i][1],
                    ]);
                }
            }
        }
        out
    }

    /// Values of every feature.
    pub fn values(extended: bool, state: &[f64; 6], h: f64, base: [f64; 2], a: f64) -> Vec<f64> {
        let mut value = [0.0; N_BASE];
        let mut grad = [[0.0; 2]; N_BASE];
        base_features(state, h, base, a, &mut value, &mut grad);
        let mut out = value.to_vec();
        if extended {
            for i in 0..N_BASE {
                for j in i..N_BASE {
                    out.push(value[i] * value[j]);
                }
            }
        }
        out
    }

    /// Paper Eq. 2 for one arena trajectory: two rows per transition,
    /// `y = (p(t+dt) - p(t)) / sqrt(dt)`, `X = -sqrt(dt) d phi / d p`.
    pub fn linear_system(
        trajectory: &Trajectory,
        extended: bool,
        base: [f64; 2],
        a: f64,
    ) -> LinearSystem {
        let states = &trajectory.states;
        let steps = states.nrows() - 1;
        let sq = trajectory.dt.sqrt();
        let mut y = DVector::zeros(2 * steps);
        let mut x = DMatrix::zeros(2 * steps, len(extended));
        for t in 0..steps {
            let s: [f64; 6] = std::array::from_fn(|c| states[(t, c)]);
            let g = gradients(extended, &s, trajectory.covariates[(t, 0)], base, a);
            for dim in 0..2 {
                y[2 * t + dim] = (states[(t + 1, dim)] - states[(t, dim)]) / sq;
                for (j, gj) in g.iter().enumerate() {
                    x[(2 * t + dim, j)] = -sq * gj[dim];
                }
            }
        }
        LinearSystem::new(&trajectory.name, y, x).unwrap()
    }
}

#[test]
fn oracle_gradients_match_central_differences() {
    let (base, a, eps) = ([5.0, 5.0], 0.5, 1e-6);
    for (state, h) in [
        ([3.0, 4.0, 4.2, 3.1, 6.0, 6.5], 0.0),
        ([5.5, 5.2, 4.2, 3.1, 5.9, 5.0], 1.0),
    ] {
        for extended in [false, true] {
            let g = oracle::gradients(extended, &state, h, base, a);
            for dim in 0..2 {
                let (mut up, mut dn) = (state, state);
                up[dim] += eps;
                dn[dim] -= eps;
                let vu = oracle::values(extended, &up, h, base, a);
                let vd = oracle::values(extended, &dn, h, base, a);
                for j in 0..oracle::len(extended) {
                    let fd = (vu[j] - vd[j]) / (2.0 * eps);
                    assert!((fd - g[j][dim]).abs() < 1e-6, "feature {j} dim {dim}");
                }
            }
        }
    }
}

#[test]
fn library_robot_features_equal_the_oracle() {
    let config = ArenaConfig::default();
    let arena = RobotArena::new(config.clone()).unwrap();
    let data = arena.generate(&Behavior::ALL, 1, 60, 3).unwrap();
    for (set, extended, field) in [
        (
            FeatureSet::Base12,
            false,
            PotentialField::robot_arena(config.base, config.bump_rate).unwrap(),
        ),
        (
            FeatureSet::Extended90,
            true,
            PotentialField::robot_arena_extended(config.base, config.bump_rate).unwrap(),
        ),
    ] {
        assert_eq!(field.feature_names(), oracle::names(extended));
        assert_eq!(set.names(), oracle::names(extended));
        for t in &data.train {
            let ours = field.linear_system(&t.trajectory).unwrap();
            let theirs =
                oracle::linear_system(&t.trajectory, extended, config.base, config.bump_rate);
            // and the simulator's linear systems are the library's
            let sim = arena.linear_system(t, set).unwrap();
            assert_eq!(sim.x(), ours.x());
            assert_eq!(sim.y(), ours.y());
            assert_eq!(ours.y(), theirs.y());
            let scale = 1.0 + theirs.x().amax();
            let diff = (ours.x() - theirs.x()).amax();
            assert!(diff <= 1e-12 * scale, "{}: {diff:e}", t.trajectory.name);
            // and the coefficients that generated the data fit it as well under both
            let beta = arena.coefficients(t.behavior, set);
            let (a, b) = (ours.suff_stats().rss(&beta), theirs.suff_stats().rss(&beta));
            assert!((a - b).abs() <= 1e-9 * (1.0 + b));
        }
    }
}

/// The simulator's controller is the library's field: every noiseless
/// controller update moves the robot by exactly `-grad_p V dt / substeps`
/// computed by the oracle (objects and `h` as at the interval's start), with
/// one update per interval (Eq. 2's Euler step) and with the paper arena's
/// [`ArenaConfig::substeps`].
#[test]
fn simulator_controller_follows_the_oracle_gradient() {
    for substeps in [1, ArenaConfig::default().substeps] {
        let config = ArenaConfig {
            process_sd: 0.0,
            obs_var: 0.0,
            substeps,
            ..ArenaConfig::default()
        };
        let arena = RobotArena::new(config.clone()).unwrap();
        let h_sub = config.dt / substeps as f64;
        let mut checked = 0;
        for b in Behavior::ALL {
            let t = arena.simulate(b, 40, "clean", 9).unwrap();
            let beta = arena.coefficients(b, FeatureSet::Base12);
            let s = &t.trajectory.states;
            for step in 0..40 {
                // a pick-up or drop moves an object between steps; skip those
                if (2..6).any(|c| s[(step + 1, c)] != s[(step, c)]) {
                    continue;
                }
                let h = t.trajectory.covariates[(step, 0)];
                for k in step * substeps..(step + 1) * substeps {
                    let x: [f64; 6] =
                        std::array::from_fn(|c| if c < 2 { t.path[(k, c)] } else { s[(step, c)] });
                    let g = oracle::gradients(false, &x, h, config.base, config.bump_rate);
                    let v: [f64; 2] = std::array::from_fn(|dim| {
                        (0..oracle::N_BASE).map(|j| -g[j][dim] * beta[j]).sum()
                    });
                    for (dim, v) in v.into_iter().enumerate() {
                        let moved = t.path[(k + 1, dim)] - t.path[(k, dim)];
                        assert!(
                            (moved - v * h_sub).abs() < 1e-12,
                            "{b:?} substeps {substeps} step {step} update {k}"
                        );
                    }
                }
                checked += 1;
            }
        }
        assert!(checked >= 150, "only {checked} of 200 steps checked");
    }
}

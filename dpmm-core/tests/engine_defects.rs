//! Regression tests of three paths where the assignment engine's
//! accelerations changed the chain (issue 15), each through the public API:
//!
//! 1. Algorithm 2 left an item's own entry at a lower bound while a cluster
//!    opened earlier in the same sweep competed with it (the bound settles
//!    the draw only against the clusters that existed when the row was
//!    computed);
//! 2. the references across sweeps survived a change of data of the same
//!    shape (a scratch reused on new responses screened out clusters the new
//!    data prefer);
//! 3. a NaN coefficient could be hidden by a bound that never reads it.
//!
//! Each compares the accelerated chain with a chain whose scratch is new at
//! every sweep (no references: every screened entry bounded from the current
//! sweep's own tiles), from the same random numbers: they must agree bit for
//! bit. On the code before the fixes (f2a325f) tests 1 and 2 differ in most
//! seeds and test 3 returns `Ok`.

mod engine_common;

use dpmm_core::dp::Partition;
use dpmm_core::sparse::{
    CheckReport, LinearShared, NewClusterRule, SweepOptions, SweepScratch, assignment_sweep,
};
use engine_common::{Cl, Design, Lasso, behaviours, dataset, designs, fitted, refit, snapshot};
use rand::SeedableRng;
use rand::rngs::StdRng;

const P: usize = 12;

/// Six sweeps of Algorithm 2 from a fitted partition of 80 trajectories
/// of 8 separated behaviours (low noise, so every other cluster is screened
/// and, once the references are warm, from sweep 4 on, most own entries are
/// left at their bounds), the coefficients moved between sweeps (so the
/// bounds are tens of nats below the values); in sweep 5 trajectory 0 is
/// given a huge `ln q0`, so it opens
/// a cluster that the later members of its behaviour must weigh against
/// their own. Returns the final state and what the checking mode saw.
fn sweeps_opening_a_cluster(
    seed: u64,
    fresh: bool,
    options: SweepOptions,
) -> ((Vec<usize>, Vec<Vec<u64>>), CheckReport) {
    let m = 80;
    let labels: Vec<usize> = (0..m).map(|i| i % 8).collect();
    let x = designs(m, P, 30, Design::Full, 3);
    let data = dataset(&x, &behaviours(8, P, 1.0, 3), &labels, 0.05, 3);
    let shared = LinearShared::from_dataset(&data).unwrap();
    let prior = Lasso {
        p: P,
        s2: 0.0025,
        // scales of mean 2000: a flat prior, so the new cluster fits its behaviour
        lambda2: 1e-3,
    };
    let mut part = fitted(&data, &labels, 1.0, prior.s2);
    let mut rng = StdRng::seed_from_u64(seed);
    let mut scratch = SweepScratch::with_options(options);
    let mut report = CheckReport::default();
    for sweep in 0..6 {
        let mut ln_q0 = vec![-1e4; m];
        if sweep == 4 {
            ln_q0[0] = 1e4;
        }
        if fresh {
            scratch = SweepScratch::with_options(options);
        }
        let rule = NewClusterRule::Collapsed { ln_q0: &ln_q0 };
        assignment_sweep(
            &prior,
            &shared,
            data.stats(),
            &mut part,
            rule,
            1.0,
            &mut scratch,
            &mut rng,
        )
        .unwrap();
        report.add(scratch.take_check_report());
        refit(&data, &mut part, 1e-2, &mut rng);
        for c in 0..part.n_clusters() {
            part.param_mut(c).s2 = prior.s2;
        }
    }
    (snapshot(&part), report)
}

#[test]
fn algorithm2_own_bound_yields_to_a_cluster_opened_in_the_same_sweep() {
    for seed in 0..10 {
        let (fast, _) = sweeps_opening_a_cluster(seed, false, SweepOptions::default());
        let (fresh, _) = sweeps_opening_a_cluster(seed, true, SweepOptions::default());
        assert_eq!(fast, fresh, "seed {seed}");
    }
    // the checking mode sees the own entries at their bounds (sweeps 4 and
    // 6) and accepts every step
    let (_, report) = sweeps_opening_a_cluster(0, false, SweepOptions::checked());
    assert!(report.own_at_bound > 20, "{report:?}");
}

/// Three sweeps of Algorithm 8 or 2 on data A, then three on data B (the
/// same designs, responses from the behaviours in another order, so B's
/// trajectories prefer other clusters), with one scratch throughout, or a
/// new scratch at every sweep.
fn across_a_change_of_data(seed: u64, exact: bool, fresh: bool) -> (Vec<usize>, Vec<Vec<u64>>) {
    let m = 96;
    let labels: Vec<usize> = (0..m).map(|i| i % 6).collect();
    let shifted: Vec<usize> = (0..m).map(|i| (i + 1) % 6).collect();
    let x = designs(m, 20, 25, Design::Full, 9);
    let b = behaviours(6, 20, 1.0, 9);
    let a = dataset(&x, &b, &labels, 0.05, 1);
    let bdata = dataset(&x, &b, &shifted, 0.05, 2);
    let prior = Lasso {
        p: 20,
        s2: 0.0025,
        lambda2: 1.0,
    };
    let mut part: Partition<Cl> = fitted(&a, &labels, 1.0, prior.s2);
    let mut rng = StdRng::seed_from_u64(seed);
    let mut scratch = SweepScratch::new();
    let ln_q0 = vec![-1e4; m];
    for data in [&a, &bdata] {
        let shared = LinearShared::from_dataset(data).unwrap();
        for _ in 0..3 {
            if fresh {
                scratch = SweepScratch::new();
            }
            let rule = if exact {
                NewClusterRule::ExactAuxiliary { m_aux: 2 }
            } else {
                NewClusterRule::Collapsed { ln_q0: &ln_q0 }
            };
            assignment_sweep(
                &prior,
                &shared,
                data.stats(),
                &mut part,
                rule,
                1.0,
                &mut scratch,
                &mut rng,
            )
            .unwrap();
            // the clusters keep their coefficients (those of data A's fit)
            // in the first sweep on B, so B's items must move
            for c in 0..part.n_clusters() {
                part.param_mut(c).s2 = prior.s2;
            }
        }
    }
    snapshot(&part)
}

#[test]
fn references_are_dropped_when_the_data_change() {
    for exact in [true, false] {
        for seed in 0..5 {
            let fast = across_a_change_of_data(seed, exact, false);
            let fresh = across_a_change_of_data(seed, exact, true);
            assert_eq!(fast, fresh, "exact {exact}, seed {seed}");
        }
    }
}

#[test]
fn a_nan_coefficient_is_an_error_with_every_acceleration() {
    let m = 64;
    let labels: Vec<usize> = (0..m).map(|i| i % 4).collect();
    let x = designs(m, P, 30, Design::Full, 5);
    let data = dataset(&x, &behaviours(4, P, 1.0, 5), &labels, 0.05, 5);
    let shared = LinearShared::from_dataset(&data).unwrap();
    let prior = Lasso {
        p: P,
        s2: 0.0025,
        lambda2: 1.0,
    };
    let ln_q0 = vec![-1e4; m];
    for exact in [true, false] {
        for options in [SweepOptions::default(), SweepOptions::reference()] {
            let mut part = fitted(&data, &labels, 1.0, prior.s2);
            let mut rng = StdRng::seed_from_u64(1);
            let mut scratch = SweepScratch::with_options(options);
            let rule = |exact| {
                if exact {
                    NewClusterRule::ExactAuxiliary { m_aux: 2 }
                } else {
                    NewClusterRule::Collapsed { ln_q0: &ln_q0 }
                }
            };
            for _ in 0..3 {
                assignment_sweep(
                    &prior,
                    &shared,
                    data.stats(),
                    &mut part,
                    rule(exact),
                    1.0,
                    &mut scratch,
                    &mut rng,
                )
                .unwrap();
            }
            // a cluster that no trajectory is near, so every bound screens it
            let far = part.n_clusters() - 1;
            part.param_mut(far).beta[3] = f64::NAN;
            let got = assignment_sweep(
                &prior,
                &shared,
                data.stats(),
                &mut part,
                rule(exact),
                1.0,
                &mut scratch,
                &mut rng,
            );
            let err = got.expect_err("a NaN coefficient must be an error");
            assert!(
                err.to_string().contains("coefficient 3 of cluster"),
                "{err}"
            );
        }
    }
}

//! The assignment engine's checking mode ([`SweepOptions::check`]) over
//! varied cases at sizes where every acceleration acts (m >= 200, separated
//! behaviours, several tiles of features): at every step of every sweep the
//! whole row and every auxiliary's marginal are computed in full, and each
//! entry the accelerations skipped or bounded must be provably negligible
//! (or on the right side of its value); a failure is an error of the sweep.
//! Each test also asserts, from the [`CheckReport`], that the acceleration
//! it covers acted (entries skipped, own entries at bounds, lazy
//! auxiliaries), so none of them passes vacuously.
//!
//! Cases: Algorithm 8 (exact, auxiliary scales) and Algorithm 2 (the
//! closed-form Gaussian marginal of a ridge prior, the paper's Laplace
//! marginal, and an arbitrary `ln q0` that makes some trajectories open
//! clusters mid-sweep); partitions that must split (clusters opening) and
//! merge (clusters emptying); coefficients, `sigma2` and `lambda2` moving
//! between sweeps; a noise per cluster; full-rank, low-rank (`n < p`) and
//! rank-deficient designs; data replaced between sweeps with one scratch;
//! one and two threads (same chain).

mod engine_common;

use dpmm_core::data::{Dataset, SuffStats};
use dpmm_core::dp::Partition;
use dpmm_core::model::{Init, Model};
use dpmm_core::sparse::{
    CheckReport, LambdaPrior, LinearGaussianPrior, LinearShared, NewClusterRule, NewClusterScheme,
    SparseDpmm, SparseDpmmConfig, SweepOptions, SweepScratch, assignment_sweep,
};
use engine_common::{
    Cl, Design, Lasso, Nig, behaviours, dataset, designs, fitted, mixture, refit, snapshot,
};
use nalgebra::DMatrix;
use rand::SeedableRng;
use rand::rngs::StdRng;

/// Sweeps of the checked engine from `labels`, the coefficients refitted
/// (with jitter) between sweeps; the report of every step.
#[allow(clippy::too_many_arguments)]
fn checked_sweeps<P: LinearGaussianPrior<Cluster = Cl>>(
    prior: &P,
    data: &Dataset,
    labels: &[usize],
    rule: NewClusterRule<'_>,
    sweeps: usize,
    per_cluster_noise: bool,
    seed: u64,
) -> (CheckReport, Partition<Cl>) {
    let shared = LinearShared::from_dataset(data).unwrap();
    let mut part = fitted(data, labels, 1.0, 0.0025);
    let mut scratch = SweepScratch::with_options(SweepOptions::checked());
    let mut rng = StdRng::seed_from_u64(seed);
    for _ in 0..sweeps {
        assignment_sweep(
            prior,
            &shared,
            data.stats(),
            &mut part,
            rule,
            1.0,
            &mut scratch,
            &mut rng,
        )
        .unwrap();
        refit(data, &mut part, 1e-3, &mut rng);
        if !per_cluster_noise {
            for c in 0..part.n_clusters() {
                part.param_mut(c).s2 = 0.0025;
            }
        }
    }
    (scratch.take_check_report(), part)
}

/// Starting partitions: the truth, behaviours merged in pairs (items must
/// open clusters), each behaviour split in two (clusters must empty), one cluster.
fn starts(m: usize, k: usize) -> Vec<Vec<usize>> {
    vec![
        (0..m).map(|i| i % k).collect(),
        (0..m).map(|i| (i % k) / 2).collect(),
        (0..m).map(|i| i % (2 * k)).collect(),
        vec![0; m],
    ]
}

#[test]
fn algorithm8_checked_on_every_design_and_start() {
    for (design, p, n) in [
        (Design::Full, 20, 30),
        (Design::LowRank, 24, 10),
        (Design::RankDeficient, 16, 30),
    ] {
        let (data, _) = mixture(200, p, n, 8, 0.05, design, 11);
        let prior = Lasso {
            p,
            s2: 0.0025,
            lambda2: 0.5,
        };
        let mut total = CheckReport::default();
        for (s, labels) in starts(200, 8).iter().enumerate() {
            let rule = NewClusterRule::ExactAuxiliary { m_aux: 3 };
            let (report, _) = checked_sweeps(&prior, &data, labels, rule, 3, false, s as u64);
            total.add(report);
        }
        assert!(total.steps == 4 * 3 * 200, "{design:?}: {total:?}");
        assert!(
            total.skipped > 1000 && total.lazy_bounds > 1000,
            "{design:?}: {total:?}"
        );
    }
}

#[test]
fn algorithm8_checked_with_a_noise_per_cluster() {
    let (data, _) = mixture(200, 20, 30, 8, 0.05, Design::Full, 12);
    let prior = Nig {
        p: 20,
        kappa: 4.0,
        a0: 3.0,
        b0: 0.01,
    };
    let mut total = CheckReport::default();
    for (s, labels) in starts(200, 8).iter().enumerate() {
        let rule = NewClusterRule::ExactAuxiliary { m_aux: 2 };
        total.add(checked_sweeps(&prior, &data, labels, rule, 3, true, 20 + s as u64).0);
    }
    assert!(total.skipped > 1000 && total.lazy_bounds > 100, "{total:?}");
}

/// `log N(Y | 0, s2 (I + kappa X X'))` from the statistics (the ridge
/// prior's closed-form marginal).
fn ln_ridge_marginal(s: &SuffStats, s2: f64, kappa: f64) -> f64 {
    let p = s.p();
    let a = DMatrix::identity(p, p) / kappa + &s.xtx;
    let chol = a.clone().cholesky().unwrap();
    let ln_det_a: f64 = 2.0 * chol.l().diagonal().iter().map(|d| d.ln()).sum::<f64>();
    let quad = s.xty.dot(&chol.solve(&s.xty));
    let n = s.n as f64;
    -0.5 * n * (2.0 * std::f64::consts::PI * s2).ln()
        - 0.5 * (ln_det_a + p as f64 * kappa.ln())
        - (s.yty - quad) / (2.0 * s2)
}

#[test]
fn algorithm2_checked_with_a_gaussian_marginal_and_with_clusters_opening() {
    let (data, _) = mixture(200, 20, 30, 8, 0.05, Design::Full, 13);
    let kappa = 4.0;
    // fixed scales kappa: the ridge prior, whose q0 is exact
    let prior = Nig {
        p: 20,
        kappa,
        a0: 1e9,
        b0: 1e9 * 0.0025,
    };
    let ln_q0: Vec<f64> = data
        .stats()
        .iter()
        .map(|s| ln_ridge_marginal(s, 0.0025, kappa))
        .collect();
    let mut total = CheckReport::default();
    for (s, labels) in starts(200, 8).iter().enumerate() {
        let rule = NewClusterRule::Collapsed { ln_q0: &ln_q0 };
        total.add(checked_sweeps(&prior, &data, labels, rule, 3, false, 30 + s as u64).0);
    }
    assert!(total.skipped > 1000, "{total:?}");
    // q0 far below every own entry except for a few trajectories, which
    // open clusters at their steps: the own entries left at bounds meet
    // clusters opened earlier in the same sweep
    let mut rare = vec![-1e5; 200];
    for i in [120, 190] {
        rare[i] = 1e5;
    }
    let mut total = CheckReport::default();
    let labels: Vec<usize> = (0..200).map(|i| i % 8).collect();
    let flat = Lasso {
        p: 20,
        s2: 0.0025,
        lambda2: 1e-3,
    };
    for seed in 0..2 {
        let rule = NewClusterRule::Collapsed { ln_q0: &rare };
        total.add(checked_sweeps(&flat, &data, &labels, rule, 6, false, 40 + seed).0);
    }
    assert!(
        total.own_at_bound > 300 && total.skipped > 1000,
        "{total:?}"
    );
}

/// The paper's sampler, checked: `sigma2`, `lambda2` and `alpha` move
/// between sweeps; both schemes.
#[test]
fn sparse_sampler_checked_with_its_hyperparameters_moving() {
    let (data, _) = mixture(240, 24, 30, 12, 0.05, Design::Full, 14);
    for scheme in [
        NewClusterScheme::ExactAuxiliary { m_aux: 3 },
        NewClusterScheme::PaperLaplace,
    ] {
        // from the truth: from one cluster the Laplace scheme never opens another
        let config = SparseDpmmConfig {
            scheme,
            lambda: LambdaPrior::Gamma {
                shape: 1.0,
                rate: 0.1,
            },
            init: Init::Labels((0..240).map(|i| i % 12).collect()),
            ..SparseDpmmConfig::default()
        };
        let model = SparseDpmm::new(data.clone(), config)
            .unwrap()
            .with_sweep_options(SweepOptions::checked());
        let mut rng = StdRng::seed_from_u64(5);
        let mut state = model.init(&mut rng).unwrap();
        for _ in 0..12 {
            model.sweep(&mut state, &mut rng).unwrap();
        }
        let report = model.take_check_report();
        assert_eq!(report.steps, 12 * 240, "{scheme:?}: {report:?}");
        assert!(report.skipped > 1000, "{scheme:?}: {report:?}");
        // (at p = 24 the Laplace q0 is not 750 nats below the own entries,
        // so no own entry is left at a bound: the tests above cover those)
        if scheme != NewClusterScheme::PaperLaplace {
            assert!(report.lazy_bounds > 1000, "{report:?}");
        }
    }
}

/// One scratch across a change of data of the same shape: the references
/// are dropped, and every step of the sweeps on the new data checks out.
#[test]
fn data_replaced_between_sweeps_with_one_scratch() {
    let m = 200;
    let labels: Vec<usize> = (0..m).map(|i| i % 8).collect();
    let shifted: Vec<usize> = (0..m).map(|i| (i + 3) % 8).collect();
    let x = designs(m, 20, 30, Design::Full, 15);
    let b = behaviours(8, 20, 1.0, 15);
    let prior = Lasso {
        p: 20,
        s2: 0.0025,
        lambda2: 0.5,
    };
    let ln_q0 = vec![-1e5; m];
    for exact in [true, false] {
        let mut part = fitted(&dataset(&x, &b, &labels, 0.05, 1), &labels, 1.0, 0.0025);
        let mut scratch = SweepScratch::with_options(SweepOptions::checked());
        let mut rng = StdRng::seed_from_u64(16);
        for (round, l) in [&labels, &shifted, &labels].into_iter().enumerate() {
            let data = dataset(&x, &b, l, 0.05, round as u64);
            let shared = LinearShared::from_dataset(&data).unwrap();
            for _ in 0..2 {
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
            }
        }
        let report = scratch.take_check_report();
        assert!(report.skipped > 1000, "exact {exact}: {report:?}");
    }
}

/// The same checked chain on one and on two threads.
#[test]
fn one_and_two_threads_give_the_same_checked_chain() {
    let (data, _) = mixture(200, 24, 12, 8, 0.05, Design::LowRank, 17);
    let prior = Lasso {
        p: 24,
        s2: 0.0025,
        lambda2: 0.5,
    };
    // each behaviour split in two: clusters empty mid-sweep
    let labels: Vec<usize> = (0..200).map(|i| i % 16).collect();
    let run = |threads: usize| {
        let pool = rayon::ThreadPoolBuilder::new()
            .num_threads(threads)
            .build()
            .unwrap();
        pool.install(|| {
            let rule = NewClusterRule::ExactAuxiliary { m_aux: 3 };
            let (report, part) = checked_sweeps(&prior, &data, &labels, rule, 3, false, 18);
            (report, snapshot(&part))
        })
    };
    let (r1, s1) = run(1);
    let (r2, s2) = run(2);
    assert!(r1.skipped > 1000, "{r1:?}");
    assert_eq!(r1, r2);
    assert_eq!(s1, s2);
}

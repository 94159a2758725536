//! Tests of the baselines: the Lasso's optimality conditions, EM / TRC /
//! k-means recovering known clusters, determinism, and bad settings.

use dpmm_core::baselines::{
    EmConfig, LassoConfig, TrcConfig, cluster_coefficients, kmeans, kmeans_raw, lasso, resample,
    sparse_em, trc,
};
use dpmm_core::data::{LinearSystem, SuffStats};
use dpmm_core::sim::{ArenaConfig, Behavior, RobotArena};
use nalgebra::{DMatrix, DVector};
use rand::rngs::StdRng;
use rand::{RngExt, SeedableRng};
use rand_distr::{Distribution, StandardNormal};

/// Two groups of linear systems with different sparse coefficients.
fn mixture(seed: u64) -> (Vec<SuffStats>, Vec<usize>, [DVector<f64>; 2]) {
    let mut rng = StdRng::seed_from_u64(seed);
    let betas = [
        DVector::from_vec(vec![2.0, 0.0, 0.0, 0.5]),
        DVector::from_vec(vec![0.0, -2.0, 1.0, 0.0]),
    ];
    let mut stats = Vec::new();
    let mut labels = Vec::new();
    for i in 0..20 {
        let l = i % 2;
        let n = 60;
        let x = DMatrix::from_fn(n, 4, |_, _| rng.random::<f64>() * 2.0 - 1.0);
        let e = DVector::from_fn(n, |_, _| {
            0.3 * {
                let z: f64 = StandardNormal.sample(&mut rng);
                z
            }
        });
        let y = &x * &betas[l] + e;
        stats.push(LinearSystem::new("s", y, x).unwrap().suff_stats());
        labels.push(l);
    }
    (stats, labels, betas)
}

fn same_partition(a: &[usize], b: &[usize]) -> bool {
    (0..a.len()).all(|i| (0..a.len()).all(|j| (a[i] == a[j]) == (b[i] == b[j])))
}

/// KKT conditions of the Lasso: with g = A beta - b, g_j = -l1 sign(beta_j)
/// where beta_j != 0 and |g_j| <= l1 where beta_j = 0. A wrong soft threshold
/// or a wrong partial residual violates them.
#[test]
fn lasso_satisfies_the_optimality_conditions_on_a_correlated_design() {
    let mut rng = StdRng::seed_from_u64(4);
    let x = DMatrix::from_fn(50, 6, |_, _| {
        let z: f64 = StandardNormal.sample(&mut rng);
        z
    });
    // Correlate columns 1 and 2 with column 0.
    let mut x = x;
    for r in 0..50 {
        x[(r, 1)] += 0.8 * x[(r, 0)];
        x[(r, 2)] -= 0.6 * x[(r, 0)];
    }
    let beta_true = DVector::from_vec(vec![1.5, 0.0, -1.0, 0.0, 0.0, 0.3]);
    let y = &x * &beta_true
        + DVector::from_fn(50, |_, _| {
            0.2 * {
                let z: f64 = StandardNormal.sample(&mut rng);
                z
            }
        });
    let (a, b) = (x.tr_mul(&x), x.tr_mul(&y));
    for l1 in [0.0, 1.0, 10.0, 1e4] {
        let cfg = LassoConfig {
            l1,
            ..LassoConfig::default()
        };
        let beta = lasso(&a, &b, &cfg, None).unwrap();
        let g = &a * &beta - &b;
        for j in 0..6 {
            if beta[j] != 0.0 {
                assert!(
                    (g[j] + l1 * beta[j].signum()).abs() < 1e-6 * (1.0 + l1),
                    "l1={l1} j={j}"
                );
            } else {
                assert!(g[j].abs() <= l1 + 1e-6, "l1={l1} j={j}");
            }
        }
        if l1 == 1e4 {
            assert_eq!(beta.amax(), 0.0);
        }
    }
    assert!(
        lasso(
            &a,
            &b,
            &LassoConfig {
                l1: -1.0,
                ..Default::default()
            },
            None
        )
        .is_err()
    );
}

#[test]
fn sparse_em_recovers_two_linear_clusters() {
    let (stats, labels, betas) = mixture(7);
    let fit = sparse_em(&stats, &EmConfig::new(2, 3)).unwrap();
    assert!(same_partition(&fit.labels, &labels));
    for i in 0..stats.len() {
        let s: f64 = fit.responsibilities.row(i).sum();
        assert!((s - 1.0).abs() < 1e-12);
    }
    // Each recovered beta within 0.1 of a true one (standard error of each
    // coefficient from 600 rows with noise 0.3 is about 0.02; the penalty
    // lambda*sigma = 0.3 shifts it by 0.3 / (sum of x^2 = 200) = 0.0015).
    for b in &fit.betas {
        let best = betas
            .iter()
            .map(|t| (b - t).amax())
            .fold(f64::INFINITY, f64::min);
        assert!(best < 0.1, "{b}");
    }
    assert!((fit.sigma2 - 0.09).abs() < 0.02, "sigma2 {}", fit.sigma2);
    let cc = fit.coclustering();
    assert!((cc[(0, 2)] - 1.0).abs() < 1e-6 && cc[(0, 1)] < 1e-6);
    assert_eq!(fit, sparse_em(&stats, &EmConfig::new(2, 3)).unwrap());
    assert!(sparse_em(&stats, &EmConfig::new(0, 3)).is_err());
    assert!(sparse_em(&stats, &EmConfig::new(21, 3)).is_err());
}

#[test]
fn trc_and_cluster_coefficients_recover_two_linear_clusters() {
    let (stats, labels, betas) = mixture(8);
    let cfg = TrcConfig {
        k: 2,
        lasso: LassoConfig {
            l1: 0.1,
            ..Default::default()
        },
        restarts: 5,
        seed: 1,
    };
    let fit = trc(&stats, &cfg).unwrap();
    assert!(same_partition(&fit.labels, &labels));
    assert_eq!(fit.coefficients.len(), 20);
    let pooled = cluster_coefficients(
        &stats,
        &labels,
        2,
        &LassoConfig {
            l1: 0.0,
            ..Default::default()
        },
    )
    .unwrap();
    for (b, t) in pooled.iter().zip(&betas) {
        assert!((b - t).amax() < 0.1);
    }
}

#[test]
fn kmeans_separates_blobs_and_is_deterministic() {
    let mut rng = StdRng::seed_from_u64(2);
    let mut pts = Vec::new();
    let mut truth = Vec::new();
    for i in 0..30 {
        let c = (i % 3) as f64 * 10.0;
        pts.push(vec![c + rng.random::<f64>(), -c + rng.random::<f64>()]);
        truth.push(i % 3);
    }
    let a = kmeans(&pts, 3, 5, 9).unwrap();
    assert!(same_partition(&a.labels, &truth));
    assert_eq!(a, kmeans(&pts, 3, 5, 9).unwrap());
    // Inertia equals the sum of squared distances to the centres.
    let inertia: f64 = pts
        .iter()
        .zip(&a.labels)
        .map(|(p, &l)| {
            p.iter()
                .zip(&a.centers[l])
                .map(|(x, y)| (x - y).powi(2))
                .sum::<f64>()
        })
        .sum();
    assert!((inertia - a.inertia).abs() < 1e-9);
    assert!(kmeans(&pts, 0, 1, 0).is_err());
    assert!(kmeans(&[vec![1.0], vec![f64::NAN]], 1, 1, 0).is_err());
}

#[test]
fn resample_interpolates_and_kmeans_raw_runs_on_the_arena() {
    let arena = RobotArena::new(ArenaConfig::default()).unwrap();
    let d = arena.generate(&Behavior::ALL[..2], 3, 40, 5).unwrap();
    let t = &d.train[0].trajectory;
    let r = resample(t, 81).unwrap();
    assert_eq!(r.len(), 81 * 6);
    // Endpoints and midpoints of the interpolation.
    assert!((r[0] - t.states[(0, 0)]).abs() < 1e-12);
    assert!((r[80 * 6 + 5] - t.states[(40, 5)]).abs() < 1e-12);
    assert!((r[6] - 0.5 * (t.states[(0, 0)] + t.states[(1, 0)])).abs() < 1e-12);
    let trajs: Vec<_> = d.train.iter().map(|s| s.trajectory.clone()).collect();
    let fit = kmeans_raw(&trajs, 2, 20, 3, 1).unwrap();
    assert_eq!(fit.labels.len(), 6);
}

//! Partition summaries and coefficient recovery against hand-computed values,
//! brute force, and published reference values.

use dpmm_core::data::LinearSystem;
use dpmm_core::model::Draw;
use dpmm_core::summary::*;
use nalgebra::{DMatrix, DVector};
use rand::rngs::StdRng;
use rand::{RngExt, SeedableRng};

#[test]
fn coclustering_and_posterior_k_by_hand() {
    let draws = vec![
        vec![0, 0, 1, 2],
        vec![4, 4, 4, 1],
        vec![0, 1, 1, 0],
        vec![2, 2, 3, 3],
    ];
    let p = coclustering(&draws).unwrap();
    // Pairs (0,1): together in draws 0, 1, 3 -> 3/4. (2,3): draws 3 -> 1/4. (0,3): draw 2 -> 1/4.
    assert_eq!(p[(0, 1)], 0.75);
    assert_eq!(p[(1, 0)], 0.75);
    assert_eq!(p[(2, 3)], 0.25);
    assert_eq!(p[(0, 3)], 0.25);
    assert_eq!(p[(1, 2)], 0.5);
    for i in 0..4 {
        assert_eq!(p[(i, i)], 1.0);
    }
    let pk = posterior_k(&draws).unwrap();
    assert_eq!(pk.get(&3), Some(&0.25));
    assert_eq!(pk.get(&2), Some(&0.75));
    assert!(coclustering(&[vec![0, 1], vec![0]]).is_err());
    assert!(coclustering(&[]).is_err());
}

#[test]
fn point_estimates_minimise_their_losses_by_brute_force() {
    let mut rng = StdRng::seed_from_u64(4);
    // Draws concentrated around {0,1,2},{3,4},{5} with random perturbations.
    let base = [0usize, 0, 0, 1, 1, 2];
    let draws: Vec<Vec<usize>> = (0..60)
        .map(|_| {
            let mut d = base.to_vec();
            for l in d.iter_mut() {
                if rng.random_bool(0.15) {
                    *l = rng.random_range(0..4);
                }
            }
            // Label switching: permute labels.
            let shift = rng.random_range(0..4);
            d.iter().map(|l| (l + shift) % 4).collect()
        })
        .collect();
    let p = coclustering(&draws).unwrap();
    let ls = |d: &[usize]| {
        let mut s = 0.0;
        for i in 0..6 {
            for j in 0..6 {
                s += (f64::from(u8::from(d[i] == d[j])) - p[(i, j)]).powi(2);
            }
        }
        s
    };
    let bl = |d: &[usize]| {
        let mut s = 0.0;
        for i in 0..6 {
            for j in i + 1..6 {
                s += (f64::from(u8::from(d[i] == d[j])) - p[(i, j)]).abs();
            }
        }
        s
    };
    let evi = |d: &[usize]| {
        draws
            .iter()
            .map(|e| variation_of_information(d, e).unwrap())
            .sum::<f64>()
            / draws.len() as f64
    };
    for (est, loss) in [
        (dahl(&draws).unwrap(), &ls as &dyn Fn(&[usize]) -> f64),
        (binder(&draws).unwrap(), &bl),
        (min_vi(&draws).unwrap(), &evi),
    ] {
        let best = draws.iter().map(|d| loss(d)).fold(f64::INFINITY, f64::min);
        assert!((est.loss - best).abs() < 1e-9, "{} vs {best}", est.loss);
        assert!((loss(&est.labels) - best).abs() < 1e-9);
        assert_eq!(est.labels, canonical(&draws[est.draw]));
        // The concentrated partition is recovered.
        assert_eq!(est.labels, vec![0, 0, 0, 1, 1, 2]);
    }
}

#[test]
fn adjusted_rand_index_reference_values() {
    // Reference values from scikit-learn's documentation of adjusted_rand_score.
    let v = adjusted_rand_index(&[0, 0, 1, 1], &[0, 0, 1, 2]).unwrap();
    assert!((v - 4.0 / 7.0).abs() < 1e-12, "{v}"); // 0.5714...
    let v = adjusted_rand_index(&[0, 0, 0, 1, 1, 1], &[0, 0, 1, 1, 2, 2]).unwrap();
    assert!((v - 0.8 / 3.3).abs() < 1e-12, "{v}"); // 0.2424...
    // Symmetric and label-permutation invariant.
    let w = adjusted_rand_index(&[9, 9, 3, 3, 7, 7], &[1, 1, 1, 0, 0, 0]).unwrap();
    assert!((v - w).abs() < 1e-12);
    // A perfectly anti-correlated pair: each cluster split across the other.
    let v = adjusted_rand_index(&[0, 0, 1, 1], &[0, 1, 0, 1]).unwrap();
    assert!((v - (-0.5)).abs() < 1e-12, "{v}");
    assert_eq!(adjusted_rand_index(&[0, 0, 0], &[1, 1, 1]).unwrap(), 1.0);
    assert!(adjusted_rand_index(&[0, 0], &[0]).is_err());
}

#[test]
fn adjusted_rand_index_of_independent_labellings_averages_zero() {
    // Under independent random labellings E[ARI] = 0 (its defining property).
    let mut rng = StdRng::seed_from_u64(12);
    let reps = 2000;
    let vals: Vec<f64> = (0..reps)
        .map(|_| {
            let a: Vec<usize> = (0..30).map(|_| rng.random_range(0..3)).collect();
            let b: Vec<usize> = (0..30).map(|_| rng.random_range(0..4)).collect();
            adjusted_rand_index(&a, &b).unwrap()
        })
        .collect();
    let m = vals.iter().sum::<f64>() / reps as f64;
    let sd = (vals.iter().map(|v| (v - m).powi(2)).sum::<f64>() / (reps as f64 - 1.0)).sqrt();
    let se = sd / (reps as f64).sqrt();
    assert!(m.abs() < 4.0 * se, "mean ARI {m} with standard error {se}");
}

#[test]
fn variation_of_information_by_hand() {
    // [0,0,1,1] vs [0,1,1,1]: H(A)=ln 2, H(B)=H(1/4,3/4), H(A,B)=H(1/4,1/4,1/2).
    let h = |ps: &[f64]| -ps.iter().map(|p| p * p.ln()).sum::<f64>();
    let expected = 2.0 * h(&[0.25, 0.25, 0.5]) - h(&[0.5, 0.5]) - h(&[0.25, 0.75]);
    let v = variation_of_information(&[0, 0, 1, 1], &[0, 1, 1, 1]).unwrap();
    assert!((v - expected).abs() < 1e-12);
}

#[test]
fn test_rmse_from_stats_equals_rows_and_hand_value() {
    let mut rng = StdRng::seed_from_u64(2);
    let systems: Vec<LinearSystem> = (0..4)
        .map(|i| {
            let n = 20 + i;
            let x = DMatrix::from_fn(n, 3, |_, _| rng.random::<f64>() - 0.5);
            let y = DVector::from_fn(n, |_, _| rng.random::<f64>());
            LinearSystem::new(&format!("t{i}"), y, x).unwrap()
        })
        .collect();
    let betas = vec![
        DVector::from_vec(vec![1.0, 0.0, -1.0]),
        DVector::from_vec(vec![0.2, 0.3, 0.4]),
    ];
    let stats: Vec<_> = systems.iter().map(LinearSystem::suff_stats).collect();
    let a = test_rmse(&stats, &betas).unwrap();
    let b = test_rmse_rows(&systems, &betas).unwrap();
    let by_hand: f64 = systems
        .iter()
        .map(|s| {
            betas
                .iter()
                .map(|bk| {
                    let mut ss = 0.0;
                    for r in 0..s.n_rows() {
                        let fit: f64 = (0..3).map(|j| s.x()[(r, j)] * bk[j]).sum();
                        ss += (s.y()[r] - fit).powi(2);
                    }
                    (ss / s.n_rows() as f64).sqrt()
                })
                .fold(f64::INFINITY, f64::min)
        })
        .sum::<f64>()
        / 4.0;
    assert!((a - by_hand).abs() < 1e-10);
    assert!((b - by_hand).abs() < 1e-12);
    assert!(test_rmse(&stats, &[DVector::zeros(2)]).is_err());
}

fn permutations(n: usize) -> Vec<Vec<usize>> {
    if n == 0 {
        return vec![vec![]];
    }
    let mut out = vec![];
    for p in permutations(n - 1) {
        for i in 0..=p.len() {
            let mut q = p.clone();
            q.insert(i, n - 1);
            out.push(q);
        }
    }
    out
}

#[test]
fn hungarian_matches_brute_force() {
    let mut rng = StdRng::seed_from_u64(9);
    for (rows, cols) in [(5, 5), (3, 5), (6, 6), (1, 4)] {
        for _ in 0..20 {
            let cost = DMatrix::from_fn(rows, cols, |_, _| rng.random_range(0..10) as f64);
            let m = hungarian(&cost).unwrap();
            let total: f64 = m.iter().enumerate().map(|(r, &c)| cost[(r, c)]).sum();
            let mut cs = m.clone();
            cs.sort_unstable();
            cs.dedup();
            assert_eq!(cs.len(), rows, "injective");
            let best = permutations(cols)
                .iter()
                .map(|p| (0..rows).map(|r| cost[(r, p[r])]).sum::<f64>())
                .fold(f64::INFINITY, f64::min);
            assert_eq!(total, best);
        }
    }
    assert!(hungarian(&DMatrix::zeros(3, 2)).is_err());
}

#[test]
fn coefficients_are_aligned_through_label_switching_and_matched_to_truth() {
    let truth = vec![
        DVector::from_vec(vec![1.0, 0.0, 0.0, -2.0]),
        DVector::from_vec(vec![0.0, 3.0, 0.5, 0.0]),
        DVector::from_vec(vec![-1.0, -1.0, 0.0, 1.0]),
    ];
    let labels = vec![0, 0, 1, 1, 2, 2, 2];
    // Draws with switched labels and exact coefficients.
    let perms = [[0usize, 1, 2], [2, 0, 1], [1, 2, 0]];
    let draws: Vec<Draw> = perms
        .iter()
        .map(|perm| {
            let mut coefficients = vec![DVector::zeros(4); 3];
            for (t, &l) in perm.iter().enumerate() {
                coefficients[l] = truth[t].clone();
            }
            Draw {
                scalars: vec![],
                assignments: Some(labels.iter().map(|&t| perm[t]).collect()),
                coefficients,
            }
        })
        .collect();
    let point = dahl(&assignments(&draws).unwrap()).unwrap().labels;
    assert_eq!(point, labels);
    let rec = cluster_coefficients(&draws, &point).unwrap();
    for (r, t) in rec.iter().zip(&truth) {
        assert!((r - t).norm() < 1e-12);
    }
    // Shuffle the recovered clusters and add noise: the matching undoes it.
    let shuffled = vec![
        &rec[2] * 1.1,
        rec[0].map(|v| v + 0.01),
        rec[1].clone(),
        DVector::from_vec(vec![5.0, 5.0, 5.0, 5.1]),
    ];
    let out = coefficient_recovery(&shuffled, &truth).unwrap();
    let matched: Vec<_> = out.iter().map(|c| c.recovered).collect();
    assert_eq!(matched, vec![Some(1), Some(2), Some(0)]);
    assert!((out[0].true_l1 - 3.0).abs() < 1e-12);
    assert!((out[2].l1.unwrap() - 3.3).abs() < 1e-12);
    assert!(out.iter().all(|c| c.correlation.unwrap() > 0.99));
    // Overlap matching with a relabelled point clustering.
    let relabelled: Vec<usize> = point.iter().map(|&g| [1, 2, 0][g]).collect();
    let out = match_by_overlap(&shuffled, &truth, &relabelled, &labels).unwrap();
    assert_eq!(
        out.iter().map(|c| c.recovered).collect::<Vec<_>>(),
        vec![Some(1), Some(2), Some(0)]
    );
    // Fewer recovered than true classes: one class stays unmatched.
    let out = coefficient_recovery(&shuffled[..2], &truth).unwrap();
    assert_eq!(out.iter().filter(|c| c.recovered.is_none()).count(), 1);
}

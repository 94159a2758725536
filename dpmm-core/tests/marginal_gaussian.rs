//! Tests of the exact Gaussian marginal, the ridge marginal and the
//! auxiliary-scale plug-in (MATH.md section 6) against dense `n x n` formulas
//! computed from raw rows.

mod marginal_common;
use marginal_common::*;

use dpmm_core::DpmmError;
use dpmm_core::data::LinearSystem;
use dpmm_core::marginal::gaussian::ln_marginal_diag;
use dpmm_core::marginal::{
    AuxiliaryScales, BaseParams, GaussianWorkspace, Marginal, RidgeMarginal,
};
use nalgebra::{DMatrix, DVector};

/// (c) The per-auxiliary Gaussian marginal equals the dense formula to 1e-10
/// relative, on correlated designs with n > p, n < p, and a zero column.
#[test]
fn gaussian_marginal_matches_dense_formula() {
    let aux = AuxiliaryScales { p: 0 };
    let _ = aux;
    for (case, (n, p, seed)) in [(30, 8, 1), (5, 12, 2), (44, 20, 3), (1, 3, 4)]
        .into_iter()
        .enumerate()
    {
        let mut sys = correlated_system(n, p, 0.8, 0.5, seed);
        if case == 2 {
            // A zero column (a constant feature of a potential field).
            let mut x = sys.x().clone();
            x.column_mut(4).fill(0.0);
            sys = LinearSystem::new("zero-col", sys.y().clone(), x).unwrap();
        }
        let stats = sys.suff_stats();
        let mut ws = GaussianWorkspace::new(p);
        let mut r = rng(100 + seed);
        for sigma2 in [0.05, 0.7, 3.0] {
            let d = DVector::from_fn(p, |_, _| 0.01 + 2.0 * normal(&mut r).abs());
            let got = ln_marginal_diag(&stats, sigma2, &d, &mut ws).unwrap();
            let want = dense_ln_marginal(&sys, sigma2, &d);
            assert!(
                close(got, want, 1e-10),
                "case {case} sigma2 {sigma2}: {got} vs dense {want}"
            );
        }
        // Scales of zero drop features exactly.
        let mut d = DVector::from_element(p, 0.5);
        d[0] = 0.0;
        let got = ln_marginal_diag(&stats, 0.7, &d, &mut ws).unwrap();
        assert!(close(got, dense_ln_marginal(&sys, 0.7, &d), 1e-10));
    }
}

/// The auxiliary weight is the same function, and extreme scales stay finite
/// and tend to the right limits: `tau2 -> 0` gives `log N(Y | 0, sigma2 I)`.
#[test]
fn auxiliary_weight_limits_and_errors() {
    let sys = correlated_system(40, 6, 0.9, 0.3, 7);
    let stats = sys.suff_stats();
    let aux = AuxiliaryScales { p: 6 };
    let mut ws = GaussianWorkspace::new(6);
    let params = BaseParams {
        sigma2: 0.4,
        lambda2: 3.0,
    };
    let null = -20.0 * (2.0 * std::f64::consts::PI * 0.4).ln() - stats.yty / 0.8;
    let tiny = aux
        .ln_weight(&stats, &DVector::from_element(6, 1e-300), &params, &mut ws)
        .unwrap();
    assert!(close(tiny, null, 1e-12), "{tiny} vs {null}");
    for big in [1e6, 1e12, 1e100] {
        let w = aux
            .ln_weight(&stats, &DVector::from_element(6, big), &params, &mut ws)
            .unwrap();
        assert!(w.is_finite(), "tau2 = {big}: {w}");
    }
    // With huge scales the log marginal decreases like -p/2 log(tau2): a 1e6
    // factor in tau2 costs 3 * ln(1e6) nats for 6 features.
    let a = aux
        .ln_weight(&stats, &DVector::from_element(6, 1e6), &params, &mut ws)
        .unwrap();
    let b = aux
        .ln_weight(&stats, &DVector::from_element(6, 1e12), &params, &mut ws)
        .unwrap();
    assert!(((a - b) - 3.0 * 1e6f64.ln()).abs() < 1e-4, "{}", a - b);
    // Typed errors, no NaN.
    let mut bad = DVector::from_element(6, 1.0);
    bad[2] = f64::NAN;
    assert!(matches!(
        aux.ln_weight(&stats, &bad, &params, &mut ws),
        Err(DpmmError::InvalidParameter { .. })
    ));
    let neg = BaseParams {
        sigma2: -1.0,
        lambda2: 1.0,
    };
    assert!(
        aux.ln_weight(&stats, &DVector::from_element(6, 1.0), &neg, &mut ws)
            .is_err()
    );
    let mut ws5 = GaussianWorkspace::new(5);
    assert!(matches!(
        aux.ln_weight(&stats, &DVector::from_element(6, 1.0), &params, &mut ws5),
        Err(DpmmError::DimensionMismatch { .. })
    ));
    // Invalid lambda2 -> NaN scales -> typed error at the weight.
    let mut t = DVector::zeros(6);
    aux.draw_scales(
        &BaseParams {
            sigma2: 1.0,
            lambda2: 0.0,
        },
        &mut rng(1),
        &mut t,
    );
    assert!(aux.ln_weight(&stats, &t, &params, &mut ws).is_err());
}

/// Auxiliary scales are Exponential(rate lambda2 / 2): mean 2 / lambda2 and
/// variance (2 / lambda2)^2. 200_000 draws; tolerance 5 standard errors.
#[test]
fn auxiliary_scales_have_the_prior_moments() {
    let aux = AuxiliaryScales { p: 4 };
    let params = BaseParams {
        sigma2: 1.0,
        lambda2: 0.8,
    };
    let mut r = rng(11);
    let mut t = DVector::zeros(4);
    let (mut s1, mut s2, mut k) = (0.0, 0.0, 0.0);
    for _ in 0..50_000 {
        aux.draw_scales(&params, &mut r, &mut t);
        for &x in t.iter() {
            s1 += x;
            s2 += x * x;
            k += 1.0;
        }
    }
    let mean = 2.0 / 0.8;
    let m = s1 / k;
    // sd of an exponential equals its mean.
    assert!(
        (m - mean).abs() < 5.0 * mean / k.sqrt(),
        "mean {m} vs {mean}"
    );
    let second = s2 / k; // E x^2 = 2 mean^2, Var x^2 = 24 mean^4 - 4 mean^4 = 20 mean^4.
    assert!((second - 2.0 * mean * mean).abs() < 5.0 * (20.0f64).sqrt() * mean * mean / k.sqrt());
}

/// (d) The ridge marginal equals the dense formula with `D = v I`.
#[test]
fn ridge_matches_dense_formula() {
    for (n, p, seed) in [(25, 4, 21), (3, 9, 22)] {
        let sys = correlated_system(n, p, 0.5, 1.0, seed);
        let stats = sys.suff_stats();
        for v in [1e-3, 0.5, 40.0] {
            let ridge = RidgeMarginal { prior_var: v };
            let params = BaseParams {
                sigma2: 1.3,
                lambda2: f64::NAN,
            };
            let got = ridge
                .ln_marginal(&stats, &ridge.prepare(&stats).unwrap(), &params)
                .unwrap();
            let want = dense_ln_marginal(&sys, 1.3, &DVector::from_element(p, v));
            assert!(close(got, want, 1e-10), "v {v}: {got} vs {want}");
        }
    }
    let stats = correlated_system(5, 2, 0.5, 1.0, 1).suff_stats();
    let bad = RidgeMarginal { prior_var: -1.0 };
    assert!(
        bad.ln_marginal(
            &stats,
            &(),
            &BaseParams {
                sigma2: 1.0,
                lambda2: 1.0
            }
        )
        .is_err()
    );
}

/// The completion step draws from `N(A^-1 X'Y, sigma2 A^-1)`, `A = X'X + D^-1`:
/// sample mean and covariance of 40_000 draws against the dense posterior,
/// each entry within 5 standard errors (the SE of a covariance entry is
/// `sqrt((S_ii S_jj + S_ij^2) / N)` for Gaussian draws).
#[test]
fn completion_draws_from_the_gaussian_posterior() {
    let p = 3;
    let sys = correlated_system(6, p, 1.0, 0.5, 31);
    let stats = sys.suff_stats();
    let tau2 = DVector::from_vec(vec![0.5, 2.0, 0.05]);
    let sigma2 = 0.6;
    let a = &stats.xtx + DMatrix::from_diagonal(&tau2.map(|t| 1.0 / t));
    let a_inv = a.try_inverse().unwrap();
    let mean = &a_inv * &stats.xty;
    let cov = &a_inv * sigma2;
    let aux = AuxiliaryScales { p };
    let params = BaseParams {
        sigma2,
        lambda2: 1.0,
    };
    let mut ws = GaussianWorkspace::new(p);
    let mut r = rng(32);
    let big_n = 40_000;
    let mut beta = DVector::zeros(p);
    let mut sum = DVector::zeros(p);
    let mut draws = Vec::with_capacity(big_n);
    for _ in 0..big_n {
        aux.complete_into(&stats, &tau2, &params, &mut ws, &mut r, &mut beta)
            .unwrap();
        sum += &beta;
        draws.push(beta.clone());
    }
    let m = sum / big_n as f64;
    let nf = big_n as f64;
    for i in 0..p {
        assert!(
            (m[i] - mean[i]).abs() < 5.0 * (cov[(i, i)] / nf).sqrt(),
            "mean {i}: {} vs {}",
            m[i],
            mean[i]
        );
        for j in 0..p {
            let c: f64 = draws
                .iter()
                .map(|b| (b[i] - m[i]) * (b[j] - m[j]))
                .sum::<f64>()
                / (nf - 1.0);
            let se = ((cov[(i, i)] * cov[(j, j)] + cov[(i, j)].powi(2)) / nf).sqrt();
            assert!(
                (c - cov[(i, j)]).abs() < 5.0 * se,
                "cov {i}{j}: {c} vs {}",
                cov[(i, j)]
            );
        }
    }
    // The allocating form draws the same value from the same RNG state.
    let b1 = aux.complete(&stats, &tau2, &params, &mut rng(5)).unwrap();
    aux.complete_into(&stats, &tau2, &params, &mut ws, &mut rng(5), &mut beta)
        .unwrap();
    assert_eq!(b1, beta);
}

/// `posterior_diag` returns `N(A^-1 X'Y, sigma2 A^-1)`, `A = X'X + D^-1`: its
/// mean and the product `L L'` of its precision factor equal the dense values
/// to 1e-10 relative, also for tiny and huge scales; zero scales are refused.
#[test]
fn posterior_diag_matches_dense_posterior() {
    use dpmm_core::marginal::gaussian::posterior_diag;
    let p = 5;
    let stats = correlated_system(8, p, 0.9, 0.4, 41).suff_stats();
    let tau2 = DVector::from_vec(vec![0.3, 2.0, 1e-6, 50.0, 1.0]);
    let post = posterior_diag(&stats, 0.7, &tau2).unwrap();
    let a = &stats.xtx + DMatrix::from_diagonal(&tau2.map(|t| 1.0 / t));
    let mean = a.clone().cholesky().unwrap().solve(&stats.xty);
    let l = post.precision_cholesky().l();
    let llt = &l * l.transpose();
    assert!(
        (&llt - &a).norm() <= 1e-10 * a.norm(),
        "L L' differs from A"
    );
    assert!((post.mean() - &mean).norm() <= 1e-10 * mean.norm().max(1.0));
    assert_eq!(post.scale(), 0.7);
    let mut zero = tau2.clone();
    zero[1] = 0.0;
    assert!(matches!(
        posterior_diag(&stats, 0.7, &zero),
        Err(DpmmError::InvalidParameter { .. })
    ));
}

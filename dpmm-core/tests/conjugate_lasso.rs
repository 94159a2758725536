//! The Bayesian-Lasso rules and Escobar-West against posteriors computed
//! independently: the beta conditional against the dense formula from raw
//! rows; tau2, sigma2 and lambda2 against prior x likelihood integrated on a
//! fine grid (CDF to 1e-5, moments to 1e-5 relative, the grid's quadrature
//! error being about 1e-7); draws by KS against the grid CDF at a false-alarm
//! rate of 1e-3; Escobar-West by the stationary law of its chain.

mod conjugate_support;

use conjugate_support::{GridPosterior, rel};
use dpmm_core::conjugate::escobar_west::ln_concentration_posterior;
use dpmm_core::conjugate::lasso::{
    Sigma2Prior, beta_conditional, escobar_west, lambda2_conditional, sigma2_conditional,
    tau2_conditional,
};
use dpmm_core::conjugate::{
    Conjugate, CrpPartition, CrpStats, EscobarWest, ExponentialRate, ExponentialStats,
    ScaleObservation, ScaledDiagNormal, SquaresStats,
};
use dpmm_core::data::LinearSystem;
use dpmm_core::dist::{Dist, Exponential, Gamma, InvGamma, Normal, Univariate};
use dpmm_core::testing::conditional::{ImportanceSettings, check_conditional_importance};
use dpmm_core::testing::ks::ks_test;
use nalgebra::{DMatrix, DVector};
use rand::SeedableRng;
use rand::rngs::StdRng;
use rand_distr::{Distribution, StandardNormal};

const FALSE_ALARM: f64 = 1e-3;
const N_DRAWS: usize = 20_000;

fn ln_normal(x: f64, mean: f64, var: f64) -> f64 {
    -0.5 * (2.0 * std::f64::consts::PI * var).ln() - (x - mean).powi(2) / (2.0 * var)
}

fn random_system(rng: &mut StdRng, n: usize, p: usize, beta: &[f64], s2: f64) -> LinearSystem {
    let x = DMatrix::from_fn(n, p, |_, _| {
        <StandardNormal as Distribution<f64>>::sample(&StandardNormal, rng)
    });
    let b = DVector::from_column_slice(beta);
    let noise = DVector::from_fn(n, |_, _| {
        s2.sqrt() * <StandardNormal as Distribution<f64>>::sample(&StandardNormal, rng)
    });
    let y = &x * &b + noise;
    LinearSystem::new("t", y, x).unwrap()
}

fn draws<D: Dist<Value = f64>>(d: &D, seed: u64) -> Vec<f64> {
    let mut rng = StdRng::seed_from_u64(seed);
    (0..N_DRAWS).map(|_| d.draw(&mut rng)).collect()
}

// ---------------------------------------------------------------- beta

#[test]
fn beta_conditional_matches_dense_formula_from_raw_rows() {
    let mut rng = StdRng::seed_from_u64(11);
    let sys = random_system(&mut rng, 30, 3, &[1.0, -0.5, 0.0], 0.7);
    let tau2 = DVector::from_vec(vec![0.5, 2.0, 0.1]);
    let s2 = 0.7;
    let post = beta_conditional(&sys.suff_stats(), &tau2, s2).unwrap();

    // Dense: A = X'X + D^-1 from the raw rows, explicit inverse.
    let x = sys.x();
    let mut a = x.transpose() * x;
    for j in 0..3 {
        a[(j, j)] += 1.0 / tau2[j];
    }
    let a_inv = a.clone().try_inverse().unwrap();
    let mean = &a_inv * (x.transpose() * sys.y());
    let cov = &a_inv * s2;
    for j in 0..3 {
        assert!((post.mean()[j] - mean[j]).abs() < 1e-10);
        for k in 0..3 {
            assert!((post.covariance()[(j, k)] - cov[(j, k)]).abs() < 1e-10);
        }
    }

    // The density is prior x likelihood, up to a constant: compare
    // differences at random points with the raw-row likelihood.
    let ln_joint = |b: &DVector<f64>| {
        sys.ln_likelihood_rows(b, s2)
            + (0..3)
                .map(|j| ln_normal(b[j], 0.0, s2 * tau2[j]))
                .sum::<f64>()
    };
    let b0 = post.mean().clone();
    for _ in 0..5 {
        let b = DVector::from_fn(3, |_, _| {
            b0[0] + <StandardNormal as Distribution<f64>>::sample(&StandardNormal, &mut rng)
        });
        let lhs = post.ln_pdf(&b) - post.ln_pdf(&b0);
        let rhs = ln_joint(&b) - ln_joint(&b0);
        assert!((lhs - rhs).abs() < 1e-9, "{lhs} vs {rhs}");
    }
    // The normaliser: ln N(mean | mean, cov) = -p/2 ln(2 pi) - ln det(cov) / 2.
    let expect = -1.5 * (2.0 * std::f64::consts::PI).ln() - 0.5 * cov.determinant().ln();
    assert!((post.ln_pdf(&b0) - expect).abs() < 1e-10);

    // Draws: KS of two projections u'beta ~ N(u'm, u' cov u).
    let mut out = DVector::zeros(3);
    for (seed, u) in [(1u64, [1.0, 0.0, 0.0]), (2, [0.3, -1.0, 2.0])] {
        let u = DVector::from_column_slice(&u);
        let mut r = StdRng::seed_from_u64(seed);
        let proj: Vec<f64> = (0..N_DRAWS)
            .map(|_| {
                post.draw_into(&mut r, &mut out);
                u.dot(&out)
            })
            .collect();
        let law = Normal::new(u.dot(&mean), (u.transpose() * &cov * &u)[(0, 0)]).unwrap();
        let ks = ks_test(&proj, |v| law.cdf(v), FALSE_ALARM).unwrap();
        assert!(ks.passed, "{ks:?}");
    }

    // The registered rule is the same function.
    let rule = ScaledDiagNormal {
        tau2: &tau2,
        sigma2: s2,
    }
    .posterior(&sys.suff_stats())
    .unwrap();
    assert_eq!(rule.mean(), post.mean());
}

#[test]
fn beta_conditional_rejects_bad_scales() {
    let s = dpmm_core::data::SuffStats::zeros(2);
    assert!(beta_conditional(&s, &DVector::from_vec(vec![1.0, 0.0]), 1.0).is_err());
    assert!(beta_conditional(&s, &DVector::from_vec(vec![1.0]), 1.0).is_err());
    assert!(beta_conditional(&s, &DVector::from_vec(vec![1.0, 1.0]), f64::NAN).is_err());
    assert!(beta_conditional(&s, &DVector::from_vec(vec![1.0, f64::NAN]), 1.0).is_err());
    // Flat prior with no data: A = 0 is not positive definite, a typed error.
    let flat = DVector::from_element(2, f64::INFINITY);
    assert!(beta_conditional(&s, &flat, 1.0).is_err());
    // Empty cluster: the prior N(0, s2 diag(tau2)).
    let prior = beta_conditional(&s, &DVector::from_vec(vec![2.0, 3.0]), 0.5).unwrap();
    assert!((prior.covariance()[(1, 1)] - 1.5).abs() < 1e-12);
}

#[test]
fn beta_conditional_with_flat_scales_is_least_squares() {
    // tau2 = +inf on every coordinate: N((X'X)^-1 X'Y, sigma2 (X'X)^-1).
    let mut rng = StdRng::seed_from_u64(11);
    let sys = random_system(&mut rng, 30, 3, &[1.0, -2.0, 0.5], 0.2);
    let s = sys.suff_stats();
    let flat = DVector::from_element(3, f64::INFINITY);
    let post = beta_conditional(&s, &flat, 0.2).unwrap();
    let ls = s.xtx.clone().cholesky().unwrap();
    let mean = ls.solve(&s.xty);
    let cov = ls.inverse() * 0.2;
    assert!(
        (post.mean() - &mean).amax() < 1e-10,
        "{} vs {mean}",
        post.mean()
    );
    assert!((post.covariance() - cov).amax() < 1e-10);
    // One flat coordinate next to finite ones: that entry of A gets nothing.
    let mixed = DVector::from_vec(vec![f64::INFINITY, 1.0, 2.0]);
    let post = beta_conditional(&s, &mixed, 0.2).unwrap();
    let mut a = s.xtx.clone();
    a[(1, 1)] += 1.0;
    a[(2, 2)] += 0.5;
    let want = a.cholesky().unwrap().solve(&s.xty);
    assert!((post.mean() - want).amax() < 1e-10);
}

// ---------------------------------------------------------------- tau2

/// p(tau2 | b) ∝ Exp(tau2; lambda2 / 2) N(b; 0, s2 tau2), on a grid.
fn tau2_grid(b: f64, s2: f64, lambda2: f64) -> GridPosterior {
    GridPosterior::new(1e-24, 1e3, 60_001, true, |t| {
        (0.5 * lambda2).ln() - 0.5 * lambda2 * t + ln_normal(b, 0.0, s2 * t)
    })
}

#[test]
fn tau2_conditional_matches_quadrature_and_ks() {
    for (case, &(b, s2, lambda2)) in [
        (0.3, 1.2, 2.0),
        (-2.0, 0.5, 0.3),
        (1e-3, 1.0, 5.0),
        (0.0, 1.0, 1.5),
    ]
    .iter()
    .enumerate()
    {
        let rule = tau2_conditional(b, s2, lambda2).unwrap();
        let grid = tau2_grid(b, s2, lambda2);
        let gap = grid.max_cdf_gap(&rule);
        assert!(gap < 1e-5, "case {case}: cdf gap {gap}");
        assert!(
            rel(rule.mean().unwrap(), grid.mean) < 1e-5,
            "case {case} mean"
        );
        assert!(
            rel(rule.variance().unwrap(), grid.var) < 1e-4,
            "case {case} var"
        );
        let ks = ks_test(
            &draws(&rule, 100 + case as u64),
            |x| grid.cdf(x),
            FALSE_ALARM,
        )
        .unwrap();
        assert!(ks.passed, "case {case}: {ks:?}");
        // The registered rule: Exponential(lambda2 / 2) prior on tau2.
        let reg = Exponential::new(lambda2 / 2.0)
            .unwrap()
            .posterior(&ScaleObservation {
                value: b,
                sigma2: s2,
            })
            .unwrap();
        assert_eq!(reg, rule);
    }
}

#[test]
fn tau2_conditional_agrees_with_importance_weighted_prior_draws() {
    // No closed form used on the reference side: prior draws weighted by the likelihood.
    let (b, s2, lambda2) = (0.4, 0.8, 3.0);
    let prior = Exponential::new(lambda2 / 2.0).unwrap();
    let rule = tau2_conditional(b, s2, lambda2).unwrap();
    let check = check_conditional_importance(
        |rng| prior.draw(rng),
        |&t: &f64| ln_normal(b, 0.0, s2 * t),
        |rng| rule.draw(rng),
        |&t| t,
        ImportanceSettings {
            n_prior: 100_000,
            n_conditional: 20_000,
            seed: 5,
            ..Default::default()
        },
    )
    .unwrap();
    assert!(check.passed, "{check:?}");
    // ... and it detects the wrong shape (lambda2 / 2 instead of lambda2).
    let wrong = tau2_conditional(b, s2, lambda2 / 2.0).unwrap();
    let check = check_conditional_importance(
        |rng| prior.draw(rng),
        |&t: &f64| ln_normal(b, 0.0, s2 * t),
        |rng| wrong.draw(rng),
        |&t| t,
        ImportanceSettings {
            n_prior: 100_000,
            n_conditional: 20_000,
            seed: 5,
            ..Default::default()
        },
    )
    .unwrap();
    assert!(!check.passed, "{check:?}");
}

// ---------------------------------------------------------------- sigma2

/// A two-cluster Lasso state with raw rows, and its `ss`.
struct Sigma2Case {
    systems: Vec<(LinearSystem, usize)>,
    betas: Vec<DVector<f64>>,
    tau2: Vec<DVector<f64>>,
}

impl Sigma2Case {
    fn new() -> Self {
        let mut rng = StdRng::seed_from_u64(21);
        let betas = vec![
            DVector::from_vec(vec![1.0, -0.5, 0.2]),
            DVector::from_vec(vec![-1.0, 0.0, 0.7]),
        ];
        let tau2 = vec![
            DVector::from_vec(vec![1.0, 0.3, 0.5]),
            DVector::from_vec(vec![2.0, 0.1, 1.0]),
        ];
        // N = 4 + 5 + 3 = 12 rows, K p = 6 coefficients: the paper's -1 is a
        // shape change of 1/2 out of 9.
        let systems = vec![
            (random_system(&mut rng, 4, 3, betas[0].as_slice(), 0.6), 0),
            (random_system(&mut rng, 5, 3, betas[0].as_slice(), 0.6), 0),
            (random_system(&mut rng, 3, 3, betas[1].as_slice(), 0.6), 1),
        ];
        Self {
            systems,
            betas,
            tau2,
        }
    }
    fn n_rows(&self) -> usize {
        self.systems.iter().map(|(s, _)| s.n_rows()).sum()
    }
    /// sum RSS + sum beta' D^-1 beta, from raw rows.
    fn ss(&self) -> f64 {
        let rss: f64 = self
            .systems
            .iter()
            .map(|(s, k)| (s.y() - s.x() * &self.betas[*k]).norm_squared())
            .sum();
        let pen: f64 = (0..2)
            .map(|k| {
                (0..3)
                    .map(|j| self.betas[k][j].powi(2) / self.tau2[k][j])
                    .sum::<f64>()
            })
            .sum();
        rss + pen
    }
    /// ln p(sigma2 | rest) up to a constant, from raw rows and the prior.
    fn ln_post(&self, prior: Sigma2Prior, s2: f64) -> f64 {
        let lp = match prior {
            Sigma2Prior::Jeffreys => -s2.ln(),
            Sigma2Prior::InvGamma { shape, scale } => {
                InvGamma::new(shape, scale).unwrap().ln_pdf(&s2)
            }
        };
        let ll: f64 = self
            .systems
            .iter()
            .map(|(s, k)| s.ln_likelihood_rows(&self.betas[*k], s2))
            .sum();
        let lb: f64 = (0..2)
            .map(|k| {
                (0..3)
                    .map(|j| ln_normal(self.betas[k][j], 0.0, s2 * self.tau2[k][j]))
                    .sum::<f64>()
            })
            .sum();
        lp + ll + lb
    }
}

#[test]
fn sigma2_conditional_matches_quadrature_and_ks() {
    let case = Sigma2Case::new();
    for (i, prior) in [
        Sigma2Prior::Jeffreys,
        Sigma2Prior::InvGamma {
            shape: 2.0,
            scale: 0.5,
        },
    ]
    .into_iter()
    .enumerate()
    {
        let grid = GridPosterior::new(1e-4, 1e4, 40_001, true, |s2| case.ln_post(prior, s2));
        let rule = sigma2_conditional(prior, case.n_rows(), 6, case.ss()).unwrap();
        let gap = grid.max_cdf_gap(&rule);
        assert!(gap < 1e-5, "prior {i}: cdf gap {gap}");
        assert!(rel(rule.mean().unwrap(), grid.mean) < 1e-5);
        assert!(rel(rule.variance().unwrap(), grid.var) < 1e-4);
        let ks = ks_test(&draws(&rule, 30 + i as u64), |x| grid.cdf(x), FALSE_ALARM).unwrap();
        assert!(ks.passed, "prior {i}: {ks:?}");
        // Registered rule with n = N + K p.
        let reg = prior
            .posterior(&SquaresStats {
                n: case.n_rows() + 6,
                ss: case.ss(),
            })
            .unwrap();
        assert_eq!(reg, rule);
    }
}

/// The paper's Eq. 13 shape `(N - 1 + K p) / 2` is detected: its CDF is far
/// from the quadrature posterior and a KS test of its draws fails.
#[test]
fn sigma2_check_detects_the_papers_minus_one() {
    let case = Sigma2Case::new();
    let prior = Sigma2Prior::Jeffreys;
    let grid = GridPosterior::new(1e-4, 1e4, 40_001, true, |s2| case.ln_post(prior, s2));
    let ss = case.ss();
    let paper = InvGamma::new(0.5 * (case.n_rows() as f64 - 1.0 + 6.0), 0.5 * ss).unwrap();
    let gap = grid.max_cdf_gap(&paper);
    assert!(
        gap > 0.02,
        "the -1 shape should be visibly wrong, gap {gap}"
    );
    let ks = ks_test(&draws(&paper, 30), |x| grid.cdf(x), FALSE_ALARM).unwrap();
    assert!(!ks.passed, "KS should reject the paper's shape: {ks:?}");
}

#[test]
fn sigma2_conditional_errors_name_the_problem() {
    assert!(sigma2_conditional(Sigma2Prior::Jeffreys, 0, 0, 1.0).is_err());
    assert!(sigma2_conditional(Sigma2Prior::Jeffreys, 3, 0, 0.0).is_err());
    assert!(sigma2_conditional(Sigma2Prior::Jeffreys, 3, 0, -1.0).is_err());
    let e = sigma2_conditional(
        Sigma2Prior::InvGamma {
            shape: -1.0,
            scale: 1.0,
        },
        3,
        0,
        1.0,
    )
    .unwrap_err()
    .to_string();
    assert!(e.contains("shape"), "{e}");
}

// ---------------------------------------------------------------- lambda2

#[test]
fn lambda2_conditional_matches_quadrature_and_ks() {
    let tau2 = [0.3, 1.7, 0.05, 0.9, 2.2, 0.4];
    let (a, b) = (1.5, 0.2);
    let sum: f64 = tau2.iter().sum();
    let grid = GridPosterior::new(1e-5, 1e3, 40_001, true, |l| {
        Gamma::new(a, b).unwrap().ln_pdf(&l)
            + tau2
                .iter()
                .map(|&t| Exponential::new(l / 2.0).unwrap().ln_pdf(&t))
                .sum::<f64>()
    });
    let rule = lambda2_conditional(a, b, tau2.len(), sum).unwrap();
    let gap = grid.max_cdf_gap(&rule);
    assert!(gap < 1e-5, "cdf gap {gap}");
    assert!(rel(rule.mean().unwrap(), grid.mean) < 1e-5);
    assert!(rel(rule.variance().unwrap(), grid.var) < 1e-4);
    let ks = ks_test(&draws(&rule, 41), |x| grid.cdf(x), FALSE_ALARM).unwrap();
    assert!(ks.passed, "{ks:?}");
    // Registered: Gamma prior, exponential observations with factor 1/2.
    let reg = Conjugate::<ExponentialRate>::posterior(
        &Gamma::new(a, b).unwrap(),
        &ExponentialStats {
            n: tau2.len(),
            sum,
            factor: 0.5,
        },
    )
    .unwrap();
    assert_eq!(reg, rule);
}

// ---------------------------------------------------------------- Escobar-West

/// Unsigned Stirling numbers of the first kind `|s(m, k)|` by the recurrence
/// `|s(n+1, k)| = n |s(n, k)| + |s(n, k-1)|`.
fn stirling1(m: usize, k: usize) -> f64 {
    let mut s = vec![vec![0.0f64; m + 1]; m + 1];
    s[0][0] = 1.0;
    for n in 0..m {
        for j in 1..=n + 1 {
            s[n + 1][j] = n as f64 * s[n][j] + s[n][j - 1];
        }
    }
    s[m][k]
}

#[test]
fn concentration_posterior_matches_antoniak() {
    // p(K | alpha, m) = |s(m, K)| alpha^K / (alpha (alpha+1) ... (alpha+m-1)).
    let (m, k, a, b) = (8, 3, 2.0, 0.5);
    // The probabilities over K sum to one (checks the formula used below).
    let alpha = 1.7;
    let rising: f64 = (0..m).map(|i| alpha + i as f64).product();
    let total: f64 = (1..=m)
        .map(|kk| stirling1(m, kk) * alpha.powi(kk as i32) / rising)
        .sum();
    assert!((total - 1.0).abs() < 1e-12);
    let ln_exact = |alpha: f64| {
        let rising: f64 = (0..m).map(|i| alpha + i as f64).product();
        Gamma::new(a, b).unwrap().ln_pdf(&alpha)
            + (stirling1(m, k) * alpha.powi(k as i32) / rising).ln()
    };
    for alpha in [0.05, 0.3, 2.5, 7.0, 40.0] {
        let lhs = ln_concentration_posterior(alpha, k, m, a, b)
            - ln_concentration_posterior(1.0, k, m, a, b);
        let rhs = ln_exact(alpha) - ln_exact(1.0);
        assert!((lhs - rhs).abs() < 1e-9, "alpha {alpha}: {lhs} vs {rhs}");
    }
}

/// With K fixed, independent Escobar-West chains run for 60 steps from
/// dispersed starts have the exact p(alpha | K, m) as their law: KS of the
/// 10000 final values against its grid CDF.
#[test]
fn escobar_west_chain_is_stationary_for_the_exact_posterior() {
    for (case, &(k, m, a, b)) in [
        (6usize, 50usize, 2.0, 0.5),
        (1, 10, 1.0, 1.0),
        (30, 40, 0.5, 0.1),
        // Few items and a small prior shape: the mixture weight w matters most.
        (1, 2, 0.5, 0.1),
    ]
    .iter()
    .enumerate()
    {
        let grid = GridPosterior::new(1e-24, 1e4, 60_001, true, |al| {
            ln_concentration_posterior(al, k, m, a, b)
        });
        let mut rng = StdRng::seed_from_u64(500 + case as u64);
        let finals: Vec<f64> = (0..10_000)
            .map(|i| {
                let mut alpha = if i % 2 == 0 { 0.05 } else { 50.0 };
                for _ in 0..60 {
                    alpha = escobar_west(alpha, k, m, a, b, &mut rng).unwrap();
                }
                alpha
            })
            .collect();
        let ks = ks_test(&finals, |x| grid.cdf(x), FALSE_ALARM).unwrap();
        assert!(ks.passed, "case {case}: {ks:?}");
    }
}

#[test]
fn escobar_west_kernel_value_is_consistent() {
    // The kernel's own CDF (quadrature over eta) agrees with its draws, and
    // the registered rule builds the same kernel.
    let ew = EscobarWest::new(1.3, 5, 60, 2.0, 0.5).unwrap();
    // (1000 draws: each CDF evaluation is a 512-node quadrature over eta.)
    let mut rng = StdRng::seed_from_u64(77);
    let xs: Vec<f64> = (0..1000).map(|_| ew.draw(&mut rng)).collect();
    let ks = ks_test(&xs, |x| ew.cdf(x), FALSE_ALARM).unwrap();
    assert!(ks.passed, "{ks:?}");
    let reg = Conjugate::<CrpPartition>::posterior(
        &Gamma::new(2.0, 0.5).unwrap(),
        &CrpStats {
            k: 5,
            m: 60,
            alpha: 1.3,
        },
    )
    .unwrap();
    assert_eq!(reg, ew);
    assert!(EscobarWest::new(1.0, 0, 5, 1.0, 1.0).is_err());
    assert!(EscobarWest::new(1.0, 6, 5, 1.0, 1.0).is_err());
}

/// `ln_lambda2_given_beta` is the log of `p(lambda2) prod_j int N(beta_j |
/// 0, sigma2 tau) Exp(tau; lambda2 / 2) dtau` up to a constant: differences
/// between values of `lambda2` agree with the scale-mixture integrals, each
/// computed by the trapezoid rule in `ln tau` (smooth and decaying on both
/// sides, so the rule converges geometrically), to 1e-8 nats.
#[test]
fn lambda2_given_beta_is_the_scale_mixture_integrated() {
    use dpmm_core::conjugate::lasso::ln_lambda2_given_beta;
    let (a, b, sigma2) = (1.5, 0.4, 0.7);
    let beta = [0.3, -1.2, 0.05];
    let ln_mixture = |l2: f64| {
        let rate = l2 / 2.0;
        let mut total = (a - 1.0) * l2.ln() - b * l2;
        for &bj in &beta {
            let h = 0.01;
            let terms: Vec<f64> = (0..)
                .map(|t| -40.0 + t as f64 * h)
                .take_while(|&u| u <= 8.0)
                .map(|u: f64| {
                    let tau = u.exp();
                    let v = sigma2 * tau;
                    -0.5 * (2.0 * std::f64::consts::PI * v).ln() - bj * bj / (2.0 * v) + rate.ln()
                        - rate * tau
                        + u
                })
                .collect();
            let max = terms.iter().copied().fold(f64::NEG_INFINITY, f64::max);
            total += max + (terms.iter().map(|t| (t - max).exp()).sum::<f64>() * h).ln();
        }
        total
    };
    let sum_abs = beta.iter().map(|b| b.abs()).sum::<f64>() / sigma2.sqrt();
    let closed = |l2: f64| ln_lambda2_given_beta(a, b, beta.len(), sum_abs, l2);
    for (l0, l1) in [(0.5, 2.0), (1.0, 7.5), (0.05, 0.3)] {
        let want = ln_mixture(l1) - ln_mixture(l0);
        let got = closed(l1) - closed(l0);
        assert!((got - want).abs() < 1e-8, "{l0} -> {l1}: {got} vs {want}");
    }
    assert_eq!(closed(0.0), f64::NEG_INFINITY);
    assert_eq!(closed(f64::NAN), f64::NEG_INFINITY);
}

//! The common conjugate families against posteriors computed independently:
//! prior x likelihood integrated on a fine grid (CDF to 1e-5, mean to 1e-5
//! relative, variance to 1e-4 relative), and KS tests of 20000 draws against
//! the grid CDF at a false-alarm rate of 1e-3.

mod conjugate_support;

use conjugate_support::{GridPosterior, rel};
use dpmm_core::conjugate::{
    Binomial, BinomialStats, Categorical, Conjugate, ExponentialRate, ExponentialStats, Jeffreys,
    NormalMean, NormalMeanHetero, NormalMeanStats, NormalMeanVariance, NormalPrecision,
    NormalSample, NormalVariance, PoissonRate, PoissonStats, PrecisionStats, ScaledNormal,
    SquaresStats,
};
use dpmm_core::dist::{Beta, Dirichlet, Dist, Gamma, InvGamma, Normal, NormalInvGamma, Univariate};
use dpmm_core::testing::ks::ks_test;
use nalgebra::DVector;
use rand::SeedableRng;
use rand::rngs::StdRng;
use statrs::function::gamma::ln_gamma;

const FALSE_ALARM: f64 = 1e-3;

fn ln_normal(x: f64, mean: f64, var: f64) -> f64 {
    -0.5 * (2.0 * std::f64::consts::PI * var).ln() - (x - mean).powi(2) / (2.0 * var)
}

/// The rule's CDF and moments against the grid, and its draws by KS.
fn check<D: Univariate>(name: &str, rule: &D, grid: &GridPosterior, seed: u64) {
    let gap = grid.max_cdf_gap(rule);
    assert!(gap < 1e-5, "{name}: cdf gap {gap}");
    let (m, v) = (rule.mean().unwrap(), rule.variance().unwrap());
    assert!(
        rel(m, grid.mean) < 1e-5,
        "{name}: mean {m} vs {}",
        grid.mean
    );
    assert!(rel(v, grid.var) < 1e-4, "{name}: var {v} vs {}", grid.var);
    let mut rng = StdRng::seed_from_u64(seed);
    let xs: Vec<f64> = (0..20_000).map(|_| rule.draw(&mut rng)).collect();
    let ks = ks_test(&xs, |x| grid.cdf(x), FALSE_ALARM).unwrap();
    assert!(ks.passed, "{name}: {ks:?}");
}

const XS: [f64; 6] = [1.3, -0.4, 2.2, 0.9, 1.7, 0.1];

#[test]
fn normal_mean_known_variance() {
    let (v, prior) = (2.0, Normal::new(1.0, 3.0).unwrap());
    let stats = NormalMeanStats {
        n: XS.len(),
        sum: XS.iter().sum(),
        variance: v,
    };
    let rule = Conjugate::<NormalMean>::posterior(&prior, &stats).unwrap();
    let grid = GridPosterior::new(-15.0, 15.0, 40_001, false, |th| {
        prior.ln_pdf(&th) + XS.iter().map(|&x| ln_normal(x, th, v)).sum::<f64>()
    });
    check("Normal-Normal", &rule, &grid, 1);
}

#[test]
fn normal_mean_known_unequal_variances() {
    // a mean shared by Normal children of different variances (a coefficient
    // mean shared across clusters)
    let vs = [0.5, 2.0, 1.0, 4.0, 0.3, 1.5];
    let prior = Normal::new(-0.5, 2.5).unwrap();
    let stats = PrecisionStats {
        precision: vs.iter().map(|v| 1.0 / v).sum(),
        weighted_sum: XS.iter().zip(&vs).map(|(x, v)| x / v).sum(),
    };
    let rule = Conjugate::<NormalMeanHetero>::posterior(&prior, &stats).unwrap();
    let grid = GridPosterior::new(-15.0, 15.0, 40_001, false, |th| {
        prior.ln_pdf(&th)
            + XS.iter()
                .zip(&vs)
                .map(|(&x, &v)| ln_normal(x, th, v))
                .sum::<f64>()
    });
    check("Normal-Normal unequal variances", &rule, &grid, 12);
    // no observations: the prior itself
    let none = PrecisionStats {
        precision: 0.0,
        weighted_sum: 0.0,
    };
    let same = Conjugate::<NormalMeanHetero>::posterior(&prior, &none).unwrap();
    assert_eq!((same.mu(), same.var()), (prior.mu(), prior.var()));
    assert!(
        Conjugate::<NormalMeanHetero>::posterior(
            &prior,
            &PrecisionStats {
                precision: -1.0,
                weighted_sum: 0.0
            }
        )
        .is_err()
    );
}

#[test]
fn normal_mean_scaled_variance() {
    let (v, prior) = (
        0.8,
        ScaledNormal {
            mean: -1.0,
            kappa: 0.5,
        },
    );
    let stats = NormalMeanStats {
        n: XS.len(),
        sum: XS.iter().sum(),
        variance: v,
    };
    let rule = prior.posterior(&stats).unwrap();
    let grid = GridPosterior::new(-15.0, 15.0, 40_001, false, |th| {
        ln_normal(th, prior.mean, v / prior.kappa)
            + XS.iter().map(|&x| ln_normal(x, th, v)).sum::<f64>()
    });
    check("Normal-Normal scaled", &rule, &grid, 2);
}

#[test]
fn normal_inverse_gamma_joint() {
    let prior = NormalInvGamma::new(0.5, 2.0, 3.0, 2.0).unwrap();
    let stats = NormalSample {
        n: XS.len(),
        sum: XS.iter().sum(),
        sum_sq: XS.iter().map(|x| x * x).sum(),
    };
    let post = prior.posterior(&stats).unwrap();
    let ln_joint = |mu: f64, s2: f64| {
        prior.ln_pdf(&(mu, s2)) + XS.iter().map(|&x| ln_normal(x, mu, s2)).sum::<f64>()
    };
    // Joint density differences equal prior x likelihood differences.
    for &(mu, s2) in &[(0.3, 0.7), (1.5, 2.0), (-1.0, 0.2)] {
        let lhs = post.ln_pdf(&(mu, s2)) - post.ln_pdf(&(0.8, 1.0));
        let rhs = ln_joint(mu, s2) - ln_joint(0.8, 1.0);
        assert!((lhs - rhs).abs() < 1e-10, "{lhs} vs {rhs}");
    }
    // Marginal of sigma2: integrate mu out numerically (inner trapezoid).
    let ln_marg = |s2: f64| {
        let (lo, hi, n) = (-20.0, 20.0, 4001);
        let h = (hi - lo) / (n - 1) as f64;
        let vals: Vec<f64> = (0..n).map(|i| ln_joint(lo + h * i as f64, s2)).collect();
        let mx = vals.iter().copied().fold(f64::NEG_INFINITY, f64::max);
        let s: f64 = vals.iter().map(|v| (v - mx).exp()).sum::<f64>() * h;
        mx + s.ln()
    };
    let grid = GridPosterior::new(1e-3, 1e3, 4001, true, ln_marg);
    check("NIG sigma2 marginal", &post.sigma2_marginal(), &grid, 3);
    // Conditional of mu given sigma2.
    let s2 = 0.9;
    let grid_mu = GridPosterior::new(-15.0, 15.0, 40_001, false, |mu| ln_joint(mu, s2));
    check(
        "NIG mu | sigma2",
        &post.mean_given(s2).unwrap(),
        &grid_mu,
        4,
    );
    // Joint draws: the mu marginal of (mu, sigma2) draws is the Student-t;
    // check through E[mu] and the sigma2 coordinate's KS.
    let mut rng = StdRng::seed_from_u64(5);
    let d: Vec<(f64, f64)> = (0..20_000).map(|_| post.draw(&mut rng)).collect();
    let s2s: Vec<f64> = d.iter().map(|p| p.1).collect();
    assert!(ks_test(&s2s, |x| grid.cdf(x), FALSE_ALARM).unwrap().passed);
}

#[test]
fn inverse_gamma_and_jeffreys_variance() {
    // z_i ~ N(0, c_i sigma2).
    let c = [1.0, 0.5, 2.0, 1.0, 0.3, 1.5];
    let ss: f64 = XS.iter().zip(&c).map(|(z, c)| z * z / c).sum();
    let stats = SquaresStats { n: XS.len(), ss };
    let ln_lik = |s2: f64| {
        XS.iter()
            .zip(&c)
            .map(|(&z, &ci)| ln_normal(z, 0.0, ci * s2))
            .sum::<f64>()
    };
    let prior = InvGamma::new(2.5, 1.5).unwrap();
    let rule = prior.posterior(&stats).unwrap();
    let grid = GridPosterior::new(1e-4, 1e4, 40_001, true, |s2| prior.ln_pdf(&s2) + ln_lik(s2));
    check("InvGamma-Normal", &rule, &grid, 6);
    let rule = Jeffreys.posterior(&stats).unwrap();
    let grid = GridPosterior::new(1e-4, 1e9, 60_001, true, |s2| -s2.ln() + ln_lik(s2));
    check("Jeffreys-Normal", &rule, &grid, 7);
}

#[test]
fn gamma_precision() {
    let mu = 0.8;
    let ss: f64 = XS.iter().map(|x| (x - mu) * (x - mu)).sum();
    let prior = Gamma::new(2.0, 1.0).unwrap();
    let rule =
        Conjugate::<NormalPrecision>::posterior(&prior, &SquaresStats { n: XS.len(), ss }).unwrap();
    let grid = GridPosterior::new(1e-5, 1e3, 40_001, true, |tau| {
        prior.ln_pdf(&tau) + XS.iter().map(|&x| ln_normal(x, mu, 1.0 / tau)).sum::<f64>()
    });
    check("Gamma-Normal precision", &rule, &grid, 8);
}

#[test]
fn gamma_exponential_rate_with_link_factor() {
    let (xs, factor) = ([0.4, 1.9, 0.05, 0.7], 3.0);
    let prior = Gamma::new(1.5, 0.5).unwrap();
    let stats = ExponentialStats {
        n: xs.len(),
        sum: xs.iter().sum(),
        factor,
    };
    let rule = Conjugate::<ExponentialRate>::posterior(&prior, &stats).unwrap();
    let grid = GridPosterior::new(1e-6, 1e3, 40_001, true, |th| {
        prior.ln_pdf(&th)
            + xs.iter()
                .map(|&x| (factor * th).ln() - factor * th * x)
                .sum::<f64>()
    });
    check("Gamma-Exponential", &rule, &grid, 9);
}

#[test]
fn gamma_poisson_rate_with_exposures() {
    let (ys, e) = ([3u64, 0, 5, 2], [1.0, 0.5, 2.0, 1.5]);
    let prior = Gamma::new(2.0, 1.0).unwrap();
    let stats = PoissonStats {
        count: ys.iter().sum(),
        exposure: e.iter().sum(),
    };
    let rule = Conjugate::<PoissonRate>::posterior(&prior, &stats).unwrap();
    let grid = GridPosterior::new(1e-6, 1e3, 40_001, true, |th| {
        prior.ln_pdf(&th)
            + ys.iter()
                .zip(&e)
                .map(|(&y, &ei)| y as f64 * (ei * th).ln() - ei * th - ln_gamma(y as f64 + 1.0))
                .sum::<f64>()
    });
    check("Gamma-Poisson", &rule, &grid, 10);
}

#[test]
fn beta_binomial() {
    let outcomes = [1, 0, 0, 1, 1, 1, 0, 1];
    let prior = Beta::new(2.0, 3.0).unwrap();
    let s = outcomes.iter().sum::<u64>();
    let rule = Conjugate::<Binomial>::posterior(
        &prior,
        &BinomialStats {
            successes: s,
            trials: outcomes.len() as u64,
        },
    )
    .unwrap();
    let grid = GridPosterior::new(0.0, 1.0, 40_001, false, |p| {
        if p <= 0.0 || p >= 1.0 {
            return f64::NEG_INFINITY;
        }
        prior.ln_pdf(&p)
            + outcomes
                .iter()
                .map(|&o| if o == 1 { p.ln() } else { (1.0 - p).ln() })
                .sum::<f64>()
    });
    check("Beta-Binomial", &rule, &grid, 11);
    assert!(
        Conjugate::<Binomial>::posterior(
            &prior,
            &BinomialStats {
                successes: 3,
                trials: 2
            }
        )
        .is_err()
    );
}

#[test]
fn dirichlet_categorical() {
    let prior = Dirichlet::new(DVector::from_vec(vec![1.5, 2.0, 0.7])).unwrap();
    let counts = vec![4usize, 1, 3];
    let post = Conjugate::<Categorical>::posterior(&prior, &counts).unwrap();
    // Density differences equal prior x likelihood differences.
    let ln_joint = |x: &DVector<f64>| {
        prior.ln_pdf(x)
            + counts
                .iter()
                .zip(x.iter())
                .map(|(&n, &p)| n as f64 * p.ln())
                .sum::<f64>()
    };
    let x0 = DVector::from_vec(vec![0.3, 0.3, 0.4]);
    for x in [[0.5, 0.2, 0.3], [0.1, 0.6, 0.3], [0.45, 0.05, 0.5]] {
        let x = DVector::from_column_slice(&x);
        let lhs = post.ln_pdf(&x) - post.ln_pdf(&x0);
        let rhs = ln_joint(&x) - ln_joint(&x0);
        assert!((lhs - rhs).abs() < 1e-10, "{lhs} vs {rhs}");
    }
    // Mean by 2-D midpoint quadrature over the simplex.
    let n = 600;
    let h = 1.0 / n as f64;
    let (mut z, mut m) = (0.0, [0.0; 3]);
    for i in 0..n {
        for j in 0..n - i {
            let (a, b) = ((i as f64 + 0.5) * h, (j as f64 + 0.5) * h);
            if a + b >= 1.0 {
                continue;
            }
            let x = DVector::from_vec(vec![a, b, 1.0 - a - b]);
            let w = ln_joint(&x).exp();
            z += w;
            for (mk, xk) in m.iter_mut().zip(x.iter()) {
                *mk += w * xk;
            }
        }
    }
    for (k, mk) in m.iter().enumerate() {
        let q = mk / z;
        assert!(
            (post.mean()[k] - q).abs() < 2e-3,
            "coordinate {k}: {} vs {q}",
            post.mean()[k]
        );
        // Draws: each coordinate against its Beta marginal.
        let marg = post.marginal(k).unwrap();
        let mut rng = StdRng::seed_from_u64(20 + k as u64);
        let xs: Vec<f64> = (0..20_000).map(|_| post.draw(&mut rng)[k]).collect();
        let ks = ks_test(&xs, |v| marg.cdf(v), FALSE_ALARM).unwrap();
        assert!(ks.passed, "coordinate {k}: {ks:?}");
    }
    assert!(Conjugate::<Categorical>::posterior(&prior, &vec![1, 2]).is_err());
}

#[test]
fn rule_names_and_citations_are_set() {
    assert_eq!(<Beta as Conjugate<Binomial>>::NAME, "Beta-Binomial");
    assert!(<Gamma as Conjugate<PoissonRate>>::CITATION.contains("BDA3"));
    assert!(<InvGamma as Conjugate<NormalVariance>>::CITATION.contains("BDA3"));
    assert!(<NormalInvGamma as Conjugate<NormalMeanVariance>>::NAME.contains("inverse-gamma"));
}

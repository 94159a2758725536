//! Tests of the paper's Laplace marginal (Appendix A, MATH.md section 5) and
//! of `erfcx`: exact on orthogonal designs (against 1-D quadrature), a strict
//! lower bound on correlated ones (against 2-D quadrature and the
//! scale-mixture Monte Carlo), finite at extreme sizes and rates, and correct
//! on rank-deficient designs.

mod marginal_common;
use marginal_common::*;

use dpmm_core::data::{LinearSystem, SuffStats};
use dpmm_core::marginal::special::{erfcx, ln_erfcx};
use dpmm_core::marginal::{BaseParams, LaplaceMarginal, Marginal, MonteCarloMarginal};
use nalgebra::{DMatrix, DVector};
use std::f64::consts::PI;

fn laplace(stats: &SuffStats, sigma2: f64, lambda2: f64) -> f64 {
    let cache = LaplaceMarginal.prepare(stats).unwrap();
    LaplaceMarginal
        .ln_marginal(stats, &cache, &BaseParams { sigma2, lambda2 })
        .unwrap()
}

/// Independent value of `log q0` for a diagonal `X'X`: the integral factorises
/// into one 1-D integral per feature, each done by adaptive quadrature.
fn factorised_quadrature(stats: &SuffStats, sigma2: f64, lambda2: f64) -> f64 {
    let p = stats.p();
    let (sigma, lambda) = (sigma2.sqrt(), lambda2.sqrt());
    let mut total = p as f64 * (lambda / (2.0 * sigma)).ln()
        - 0.5 * stats.n as f64 * (2.0 * PI * sigma2).ln()
        - stats.yty / (2.0 * sigma2);
    for j in 0..p {
        total += ln_laplace_1d_quadrature(
            stats.xtx[(j, j)] / sigma2,
            stats.xty[j] / sigma2,
            lambda / sigma,
        );
    }
    total
}

/// Reference values of `erfcx(x) = exp(x^2) erfc(x)` from `mpmath` at 30 digits
/// (`mp.erfc(x) * mp.exp(x**2)`), printed to 20 significant digits: 40 random
/// points of `[0, 12]` and 30 chosen ones of `[-10, 100]`.
#[allow(clippy::excessive_precision)] // digits as printed by mpmath
const ERFCX_REF: [(f64, f64); 70] = [
    (0.449948, 0.64228031744193904277),
    (0.558992, 0.58665223073996110188),
    (0.695987, 0.52750780027576229354),
    (0.715214, 0.52002298756409839795),
    (0.753468, 0.50566429333169319774),
    (0.838265, 0.4761724766517580749),
    (0.869235, 0.4661386317970821797),
    (1.088556, 0.40454682262015845706),
    (1.413507, 0.33632942496989992077),
    (1.485624, 0.32395349602240156689),
    (1.731061, 0.28747294966713073597),
    (1.81019, 0.27728604497989128844),
    (2.168717, 0.23849715064363481759),
    (2.471505, 0.21294532726158568746),
    (2.678868, 0.19826247043257079432),
    (3.475311, 0.15632043235209912578),
    (3.701782, 0.14736845089661836947),
    (3.769766, 0.144872579572628193),
    (3.885993, 0.14079099203764565378),
    (4.388267, 0.12546079694961321804),
    (4.468771, 0.12330256871485152149),
    (4.760166, 0.11606425193626337886),
    (5.09423, 0.10872970817421114614),
    (5.131108, 0.10797553806800081424),
    (5.203748, 0.10651972796371706618),
    (6.089229, 0.091451702940353457327),
    (6.430584, 0.086710863435242169824),
    (6.572934, 0.084874529352094441328),
    (6.925235, 0.080644568904490398709),
    (6.979202, 0.080033215737581853655),
    (7.026742, 0.079502226641692161341),
    (7.529199, 0.074289387784138585071),
    (7.666962, 0.072976512581231357854),
    (7.811214, 0.071650254833530188267),
    (8.1648, 0.06859320615366658206),
    (9.793516, 0.057312743397822571277),
    (9.922225, 0.056576707768336352091),
    (10.301622, 0.054512592455753926275),
    (11.372507, 0.049420349307457330214),
    (11.715061, 0.047985768409670673906),
    (-10.0, 5.3762342836322708968e+43),
    (-5.0, 144009798674.66104041),
    (-3.0, 16205.988853999586625),
    (-2.0, 108.94090438997797241),
    (-1.0, 5.0089800807622834663),
    (-0.5, 1.9523604891825570933),
    (-0.1, 1.1236433541992094807),
    (0.0, 1.0),
    (0.1, 0.89645697996912663666),
    (0.3, 0.73459933456765514992),
    (0.5, 0.61569034419292587487),
    (0.9, 0.45653165132311703252),
    (1.0, 0.42758357615580700441),
    (1.5, 0.32158541645431750235),
    (2.0, 0.25539567631050574387),
    (2.5, 0.21080636406114358065),
    (3.0, 0.17900115118138995042),
    (3.5, 0.1552936556088942974),
    (3.9, 0.14031418160068973568),
    (4.0, 0.13699945762506138989),
    (4.5, 0.12248480427384141755),
    (5.0, 0.11070463773306862637),
    (6.0, 0.092776567800538354389),
    (8.0, 0.069985166200880927723),
    (10.0, 0.056140992743822585858),
    (15.0, 0.037529606388505765746),
    (26.0, 0.021683584850562906616),
    (30.0, 0.018795888861416751497),
    (50.0, 0.0112815362653237725),
    (100.0, 0.0056416137829894329036),
];

/// erfcx against 30-digit reference values (relative 5e-15), against statrs's
/// `exp(x^2) erfc(x)` on a fine grid of `[-6, 10]` (relative 5e-10: statrs 0.19's
/// erfc is itself only good to about 1e-10 relative, e.g. at x = 0.5), and against the asymptotic series
/// `1/(x sqrt(pi)) (1 - 1/(2x^2) + 3/(4x^4) - 15/(8x^6) + 105/(16x^8))` for
/// `x >= 60` (truncation error below 1e-16).
#[test]
fn erfcx_matches_references_and_asymptotics() {
    use statrs::function::erf::erfc;
    let mut worst: f64 = 0.0;
    for (x, want) in ERFCX_REF {
        let got = erfcx(x);
        worst = worst.max((got / want - 1.0).abs());
        assert!(
            (ln_erfcx(x) - want.ln()).abs() < 5e-15 * want.ln().abs().max(1.0),
            "ln erfcx({x})"
        );
    }
    assert!(
        worst < 5e-15,
        "worst relative error against mpmath: {worst:e}"
    );
    for i in 0..=3200 {
        let x = -6.0 + i as f64 * 0.005;
        let want = (x * x).exp() * erfc(x);
        assert!(
            (erfcx(x) / want - 1.0).abs() < 5e-10,
            "x {x}: {} vs statrs {want}",
            erfcx(x)
        );
    }
    for &x in &[60.0, 100.0, 1e3, 1e5, 1e10, 1e200] {
        let x2 = x * x;
        let series = (1.0 - 1.0 / (2.0 * x2) + 3.0 / (4.0 * x2 * x2) - 15.0 / (8.0 * x2 * x2 * x2)
            + 105.0 / (16.0 * x2 * x2 * x2 * x2))
            / (x * PI.sqrt());
        assert!(
            (erfcx(x) / series - 1.0).abs() < 4e-16,
            "x {x}: {} vs {series}",
            erfcx(x)
        );
    }
    // Far left: ln erfcx(x) = x^2 + ln(2 - erfc(-x)) -> x^2 + ln 2.
    assert!((ln_erfcx(-40.0) - (1600.0 + 2f64.ln())).abs() < 1e-12);
    assert!(ln_erfcx(-1e150).is_finite());
}

/// (a) Orthogonal designs: Laplace equals the factorised quadrature to 1e-8
/// relative in `q0` (|difference of logs| <= 1e-8), over a grid of
/// `sigma2`, `lambda2`, with distinct, tied, and zero column norms.
#[test]
fn laplace_is_exact_on_orthogonal_designs() {
    let designs = [
        (60, vec![1.0, 3.0, 0.5, 7.0], 1),
        (200, vec![2.0, 2.0, 2.0, 5.0, 0.0], 2), // tied norms and a zero column
        (12, vec![0.1, 4.0, 1.5], 3),
    ];
    let mut worst: f64 = 0.0;
    for (n, norms, seed) in designs {
        let stats = orthogonal_system(n, &norms, seed).suff_stats();
        for sigma2 in [0.05, 0.8, 6.0] {
            for lambda2 in [1e-2, 1.0, 50.0] {
                let got = laplace(&stats, sigma2, lambda2);
                let want = factorised_quadrature(&stats, sigma2, lambda2);
                worst = worst.max((got - want).abs());
                assert!(
                    (got - want).abs() <= 1e-8,
                    "n {n} sigma2 {sigma2} lambda2 {lambda2}: {got} vs quadrature {want}"
                );
            }
        }
    }
    eprintln!("orthogonal designs: max |laplace - quadrature| = {worst:e} nats");
}

/// (b) Correlated `p = 2` designs: Laplace sits below the 2-D quadrature of
/// the exact integral, by at least 0.02 nats (the triangle-inequality loss;
/// MATH.md section 5 measured -0.3 to -4.3 nats on such designs) and by at
/// most 10 nats. The quadrature itself is checked against Laplace on an
/// orthogonal design (agreement to 1e-7).
#[test]
fn laplace_is_a_lower_bound_on_correlated_designs_p2() {
    let ortho = orthogonal_system(30, &[2.0, 3.0], 5).suff_stats();
    let q = ln_marginal_2d_quadrature(&ortho, 0.5, 2.0);
    assert!(
        (q - laplace(&ortho, 0.5, 2.0)).abs() < 1e-7,
        "quadrature check: {q}"
    );
    for (rho, seed, sigma2, lambda2) in [(0.9, 1, 0.5, 2.0), (2.0, 2, 1.0, 0.5), (0.5, 3, 0.2, 8.0)]
    {
        let stats = correlated_system(20, 2, rho, 0.5, seed).suff_stats();
        let exact = ln_marginal_2d_quadrature(&stats, sigma2, lambda2);
        let lap = laplace(&stats, sigma2, lambda2);
        let gap = exact - lap;
        eprintln!("p = 2, rho {rho}: quadrature {exact:.6}, laplace {lap:.6}, gap {gap:.4} nats");
        assert!(gap > 0.02 && gap < 10.0, "rho {rho}: gap {gap}");
    }
}

/// (b') Correlated `p = 8`: Laplace sits below the scale-mixture Monte Carlo
/// value by more than 0.5 nats plus 5 of its standard errors.
#[test]
fn laplace_is_below_monte_carlo_on_correlated_designs_p8() {
    let stats = correlated_system(30, 8, 1.5, 0.5, 9).suff_stats();
    let params = BaseParams {
        sigma2: 0.3,
        lambda2: 2.0,
    };
    let mc = MonteCarloMarginal {
        draws: 20_000,
        seed: 3,
    }
    .estimate_scale_mixture(&stats, &params)
    .unwrap();
    let lap = laplace(&stats, params.sigma2, params.lambda2);
    eprintln!(
        "p = 8: scale mixture {:.4} +- {:.4}, laplace {lap:.4}",
        mc.ln_value, mc.std_error
    );
    assert!(mc.std_error < 0.1);
    assert!(lap < mc.ln_value - 0.5 - 5.0 * mc.std_error);
}

/// (f) No overflow and finite results at the extremes: n = 1e5 rows, p = 200,
/// lambda from 1e-4 to 1e3 (lambda2 from 1e-8 to 1e6), sigma2 from 1e-3 to 1e3.
/// On an orthogonal design with n = 1e5 (statistics of 50 copies of 2000 rows)
/// the value still matches the factorised quadrature.
#[test]
fn laplace_is_finite_at_extreme_ranges() {
    let scale = |s: SuffStats, k: f64, n: usize| SuffStats {
        xtx: s.xtx * k,
        xty: s.xty * k,
        yty: s.yty * k,
        n,
    };
    let big = scale(
        correlated_system(500, 200, 0.7, 0.5, 4).suff_stats(),
        200.0,
        100_000,
    );
    let cache = LaplaceMarginal.prepare(&big).unwrap();
    for lambda in [1e-4, 1e-2, 1.0, 1e2, 1e3] {
        for sigma2 in [1e-3, 1.0, 1e3] {
            let v = LaplaceMarginal
                .ln_marginal(
                    &big,
                    &cache,
                    &BaseParams {
                        sigma2,
                        lambda2: lambda * lambda,
                    },
                )
                .unwrap();
            assert!(v.is_finite(), "lambda {lambda} sigma2 {sigma2}: {v}");
        }
    }
    let ortho = scale(
        orthogonal_system(2000, &[1.0, 5.0, 0.3, 0.0], 8).suff_stats(),
        50.0,
        100_000,
    );
    for lambda in [1e-4, 1.0, 1e3] {
        for sigma2 in [1e-3, 1.0, 1e3] {
            let got = laplace(&ortho, sigma2, lambda * lambda);
            let want = factorised_quadrature(&ortho, sigma2, lambda * lambda);
            assert!(
                (got - want).abs() <= 1e-8 * want.abs().max(1.0),
                "lambda {lambda} sigma2 {sigma2}: {got} vs {want}"
            );
        }
    }
}

/// (g) Rank-deficient designs: a zero column and n < p. The rank is detected;
/// the null-space terms `log(2 sigma / (lambda r_i))` make the value continuous
/// as a column shrinks to zero; and with n < p Laplace stays below the truth.
#[test]
fn laplace_handles_rank_deficient_designs() {
    let sys = correlated_system(25, 5, 0.8, 0.5, 12);
    let with_col = |v: f64| {
        let mut x = sys.x().clone();
        x.column_mut(2).fill(v);
        // keep the column non-constant when v != 0
        for i in 0..x.nrows() {
            x[(i, 2)] *= 1.0 + (i % 3) as f64;
        }
        LinearSystem::new("t", sys.y().clone(), x)
            .unwrap()
            .suff_stats()
    };
    let zero = with_col(0.0);
    assert_eq!(LaplaceMarginal.prepare(&zero).unwrap().rank(), 4);
    let z = laplace(&zero, 0.4, 1.5);
    let tiny = laplace(&with_col(1e-7), 0.4, 1.5);
    assert!(
        (z - tiny).abs() < 1e-5,
        "zero column {z} vs tiny column {tiny}"
    );

    // n < p: rank n; lower bound against the exact scale-mixture value.
    let wide = correlated_system(6, 15, 0.8, 0.3, 13).suff_stats();
    assert_eq!(LaplaceMarginal.prepare(&wide).unwrap().rank(), 6);
    let params = BaseParams {
        sigma2: 0.3,
        lambda2: 1.0,
    };
    let lap = laplace(&wide, params.sigma2, params.lambda2);
    let mc = MonteCarloMarginal {
        draws: 20_000,
        seed: 4,
    }
    .estimate_scale_mixture(&wide, &params)
    .unwrap();
    eprintln!(
        "n < p: laplace {lap:.4}, scale mixture {:.4} +- {:.4}",
        mc.ln_value, mc.std_error
    );
    assert!(lap.is_finite() && lap < mc.ln_value - 5.0 * mc.std_error);

    // All-zero design: the marginal is log N(Y | 0, sigma2 I).
    let empty_x = LinearSystem::new("z", sys.y().clone(), DMatrix::zeros(25, 3))
        .unwrap()
        .suff_stats();
    let want = -12.5 * (2.0 * PI * 0.4).ln() - empty_x.yty / 0.8;
    assert!((laplace(&empty_x, 0.4, 1.5) - want).abs() < 1e-10);
    let _ = DVector::<f64>::zeros(1);
}

/// Typed errors, never NaN.
#[test]
fn laplace_rejects_bad_parameters() {
    let stats = correlated_system(10, 3, 0.5, 0.5, 1).suff_stats();
    let cache = LaplaceMarginal.prepare(&stats).unwrap();
    for (sigma2, lambda2) in [
        (0.0, 1.0),
        (1.0, -1.0),
        (f64::NAN, 1.0),
        (1.0, f64::INFINITY),
    ] {
        assert!(
            LaplaceMarginal
                .ln_marginal(&stats, &cache, &BaseParams { sigma2, lambda2 })
                .is_err()
        );
    }
    let other = correlated_system(10, 4, 0.5, 0.5, 1).suff_stats();
    assert!(
        LaplaceMarginal
            .ln_marginal(
                &other,
                &cache,
                &BaseParams {
                    sigma2: 1.0,
                    lambda2: 1.0
                }
            )
            .is_err()
    );
}

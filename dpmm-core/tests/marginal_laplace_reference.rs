//! The Laplace marginal (MATH.md section 5) against 60-digit `mpmath` values
//! on diagonal designs (`X'X = diag(mu)`, so `S = I`, `r_i = 1` and the
//! formula is the exact integral), in every regime the SIMD kernel has to
//! survive: `n` up to `1e5`, `sigma2` from `1e-3` to `1e3`, `lambda` from
//! `1e-4` to `1e3`, arguments of `erfcx` from about `-4e3` (so `exp(z^2)`
//! far beyond the double range) to `7e6`, arguments near zero and crossing
//! it, null-space coordinates (`mu_i = 0`) and a zero response.
//!
//! Reference: `log q0 = p log(lambda / (2 sigma)) - n/2 log(2 pi s2) - Y'Y / (2 s2)
//! + sum_i log(sqrt(pi / (2 d_i)) (erfcx(z_i1) + erfcx(z_i2)))` (null
//! coordinates: `log(2 sigma / lambda)`) with `erfcx = mp.exp(z*z) * mp.erfc(z)`
//! at `mp.dps = 60` (generator: `tests/mpmath/laplace_table.py`); it also checked one closed-form coordinate
//! against `mp.quad` of the integral (25 digits agree). `scale` is the sum of
//! the absolute values of those components; rounding the inputs of each
//! component to double precision moves it by a few ulp, so the tolerance
//! is `4 eps scale` (the largest such move is `2 z^2 eps` on a term of size
//! `z^2`).

mod marginal_common;
use marginal_common::*;

use dpmm_core::data::{LinearSystem, SuffStats};
use dpmm_core::marginal::special::ln_erfcx;
use dpmm_core::marginal::{BaseParams, LaplaceMarginal, Marginal};
use nalgebra::{DMatrix, DVector};
use std::f64::consts::PI;

struct Case {
    name: &'static str,
    mu: &'static [f64],
    q: &'static [f64],
    n: usize,
    yty: f64,
    sigma2: f64,
    lambda2: f64,
    ln_q0: f64,
    scale: f64,
}

#[allow(clippy::excessive_precision)]
const CASES: &[Case] = &[
    Case {
        name: "typical p71-like",
        mu: &[
            37.4227, 24.4835, 61.8899, 18.6182, 53.284, 40.5535, 17.5383, 51.1562, 16.0047,
            45.6367, 18.4252, 19.9853,
        ],
        q: &[
            -33.3213, 17.105, 10.1277, 9.97636, -33.8273, -34.8778, -17.7923, -9.36379, 6.10892,
            -0.918235, 10.4195, -12.8447,
        ],
        n: 44,
        yty: 181.223,
        sigma2: 0.09,
        lambda2: 1.0,
        ln_q0: -276.25074273726122125,
        scale: 1741.77,
    },
    Case {
        name: "typical, larger noise",
        mu: &[
            23.9903, 22.0109, 36.2744, 74.2463, 26.7183, 56.7037, 60.9907, 41.0553, 54.1713,
            17.8966, 17.6582, 28.6057,
        ],
        q: &[
            -8.9471, -19.1382, -10.4118, 24.4184, -16.1589, 4.89517, 8.53038, -29.7949, 0.969487,
            26.1249, -40.2873, -6.43188,
        ],
        n: 44,
        yty: 276.18,
        sigma2: 0.5,
        lambda2: 2.0,
        ln_q0: -134.79644568850018454,
        scale: 474.796,
    },
    Case {
        name: "strong signal, tiny noise",
        mu: &[
            308.011, 157.899, 393.259, 100.142, 202.162, 317.428, 111.675, 226.247,
        ],
        q: &[
            432.179, 108.673, 35.7822, -389.75, 184.633, -183.528, -135.811, -379.436,
        ],
        n: 200,
        yty: 4261.07,
        sigma2: 0.001,
        lambda2: 1.0,
        ln_q0: -491581.19986120693833,
        scale: 3.76949e+6,
    },
    Case {
        name: "n = 1e5, sigma2 = 1e-3",
        mu: &[128582.0, 107555.0, 172795.0, 190596.0, 110597.0, 142906.0],
        q: &[72167.5, 28924.8, -94997.2, -125912.0, 17869.9, -36813.1],
        n: 100000,
        yty: 254979.0,
        sigma2: 0.001,
        lambda2: 1e-08,
        ln_q0: -29205831.397739505324,
        scale: 2.25773e+8,
    },
    Case {
        name: "n = 1e5, lambda = 1e3",
        mu: &[95584.5, 143671.0, 33835.7, 108488.0, 58568.2, 49906.3],
        q: &[79700.2, 30951.4, 25932.5, 27386.9, -78415.5, 64086.7],
        n: 100000,
        yty: 473356.0,
        sigma2: 1.0,
        lambda2: 1000000.0,
        ln_q0: -189608.47653075755623,
        scale: 467535.0,
    },
    Case {
        name: "tiny eigenvalues, lambda = 1e3",
        mu: &[
            4.36988e-09,
            1.06362e-08,
            1.23405e-08,
            1.80175e-08,
            1.69278e-08,
            1.76877e-08,
        ],
        q: &[
            -1.84022e-07,
            1.01953e-06,
            -1.31119e-06,
            1.61011e-06,
            5.51964e-07,
            -1.50139e-07,
        ],
        n: 10,
        yty: 10.0005,
        sigma2: 1.0,
        lambda2: 1000000.0,
        ln_q0: -14.189635332046807697,
        scale: 88.7649,
    },
    Case {
        name: "tiny eigenvalues, lambda = 1e-4",
        mu: &[
            5.9957e-09,
            6.94327e-09,
            6.96671e-09,
            1.12444e-08,
            1.30151e-08,
            7.46669e-09,
        ],
        q: &[
            1.04168e-06,
            2.67989e-08,
            -8.80464e-07,
            9.46455e-07,
            1.4655e-06,
            -4.44826e-07,
        ],
        n: 10,
        yty: 10000.0,
        sigma2: 1000.0,
        lambda2: 1e-08,
        ln_q0: -51.016245174381739428,
        scale: 206.728,
    },
    Case {
        name: "near-zero arguments",
        mu: &[
            35.2901, 40.4972, 43.4862, 11.7536, 54.8762, 48.7784, 53.6002, 49.6915,
        ],
        q: &[
            -0.39352, 0.315761, 0.564345, 0.429501, 0.172612, 0.0711782, 0.0762409, 0.28764,
        ],
        n: 30,
        yty: 30000.0,
        sigma2: 1000.0,
        lambda2: 1e-08,
        ln_q0: -232.70156322101899565,
        scale: 273.385,
    },
    Case {
        name: "crossing zero",
        mu: &[
            2.63427, 1.16814, 0.90119, 1.67145, 1.41747, 2.75441, 1.03005, 5.3591, 4.03175, 1.65761,
        ],
        q: &[
            -0.0393168, 2.77135, -1.00969, 1.15748, 5.5119, -7.69404, -3.37173, 0.731691, 1.19501,
            0.71572,
        ],
        n: 30,
        yty: 112.204,
        sigma2: 1.0,
        lambda2: 4.0,
        ln_q0: -71.072119147326033285,
        scale: 99.1866,
    },
    Case {
        name: "with null coordinates",
        mu: &[0.0, 0.0, 42.7264, 14.3611, 8.48157, 47.9169, 29.9509],
        q: &[0.0, 0.0, 12.0792, 2.07239, 19.7689, -2.68676, -2.58014],
        n: 25,
        yty: 75.2137,
        sigma2: 0.4,
        lambda2: 1.5,
        ln_q0: -54.250303355541346352,
        scale: 164.15,
    },
    Case {
        name: "sigma2 = 1e3, lambda2 = 1e6",
        mu: &[
            461.695, 291.986, 806.147, 602.704, 812.197, 430.215, 339.585, 839.785,
        ],
        q: &[
            -73.3931, 194.817, -18.5069, 63.7388, -173.346, -4.56001, -71.5681, -93.1668,
        ],
        n: 500,
        yty: 500275.0,
        sigma2: 1000.0,
        lambda2: 1000000.0,
        ln_q0: -2436.5500718748946607,
        scale: 2480.72,
    },
    Case {
        name: "zero response",
        mu: &[6.98533, 6.94986, 15.5002, 14.8119, 29.5457],
        q: &[-0.0, 0.0, -0.0, 0.0, -0.0],
        n: 20,
        yty: 6.0,
        sigma2: 0.3,
        lambda2: 0.7,
        ln_q0: -23.371221364983735246,
        scale: 23.3712,
    },
];

#[test]
fn laplace_matches_mpmath_on_diagonal_designs() {
    for case in CASES {
        let p = case.mu.len();
        let stats = SuffStats {
            xtx: DMatrix::from_diagonal(&DVector::from_column_slice(case.mu)),
            xty: DVector::from_column_slice(case.q),
            yty: case.yty,
            n: case.n,
        };
        let cache = LaplaceMarginal.prepare(&stats).unwrap();
        let zeros = case.mu.iter().filter(|m| **m == 0.0).count();
        assert_eq!(cache.rank(), p - zeros, "{}", case.name);
        let got = LaplaceMarginal
            .ln_marginal(
                &stats,
                &cache,
                &BaseParams {
                    sigma2: case.sigma2,
                    lambda2: case.lambda2,
                },
            )
            .unwrap();
        let err = (got - case.ln_q0).abs();
        eprintln!(
            "{}: {got} vs mpmath {}: error {err:.2e} = {:.2} eps scale",
            case.name,
            case.ln_q0,
            err / (f64::EPSILON * case.scale)
        );
        assert!(
            err <= 4.0 * f64::EPSILON * case.scale,
            "{}: {got} vs mpmath {} (scale {})",
            case.name,
            case.ln_q0,
            case.scale
        );
    }
}

/// MATH.md section 5 transcribed literally (with erratum 1), from the
/// cache's public eigen-decomposition: `E = S' X'Y / s2`, `d_i = mu_i / s2`,
/// `b_i = -lambda r_i / sigma`, `log(T1_i + T2_i)` as a log-sum-exp of
/// `ln_erfcx`, and `log(2 sigma / (lambda r_i))` on the null space
/// (`mu_i <= p eps max mu`, the documented rule).
fn literal_formula(stats: &SuffStats, sigma2: f64, lambda2: f64) -> f64 {
    let cache = LaplaceMarginal.prepare(stats).unwrap();
    let (mu, s, r) = (cache.eigenvalues(), cache.eigenvectors(), cache.r());
    let p = stats.p();
    let (sigma, lambda) = (sigma2.sqrt(), lambda2.sqrt());
    let e = s.tr_mul(&stats.xty) / sigma2;
    let tol = p as f64 * f64::EPSILON * mu.max();
    let mut total = p as f64 * (lambda / (2.0 * sigma)).ln()
        - 0.5 * stats.n as f64 * (2.0 * PI * sigma2).ln()
        - stats.yty / (2.0 * sigma2);
    let mut rank = 0;
    for i in 0..p {
        let b = -lambda * r[i] / sigma;
        if mu[i] <= tol {
            total += (2.0 * sigma / (lambda * r[i])).ln();
            continue;
        }
        rank += 1;
        let d = mu[i] / sigma2;
        let l1 = ln_erfcx(-(b - e[i]) / (2.0 * d).sqrt());
        let l2 = ln_erfcx(-(b + e[i]) / (2.0 * d).sqrt());
        let (hi, lo) = if l1 >= l2 { (l1, l2) } else { (l2, l1) };
        total += 0.5 * (PI / (2.0 * d)).ln() + hi + (lo - hi).exp().ln_1p();
    }
    assert_eq!(rank, cache.rank());
    total
}

/// On correlated and rank-deficient designs, where `S` is a general rotation
/// and the null-space vectors have `r_i > 1` (duplicated columns, `n < p`,
/// the issue's `p = 71`, `n = 44` trajectories), the regrouped SIMD
/// evaluation equals the literal formula to `1e-12` relative (both are
/// double-precision evaluations of the same expression; the difference is
/// rounding of terms as large as `Y'Y / (2 s2)`).
#[test]
fn laplace_equals_the_literal_formula_on_rank_deficient_designs() {
    let duplicated = {
        let sys = correlated_system(30, 6, 0.8, 0.3, 21);
        let mut x = DMatrix::zeros(30, 9);
        x.columns_mut(0, 6).copy_from(sys.x());
        for (k, j) in [(6, 1), (7, 4), (8, 4)] {
            let col = sys.x().column(j).clone_owned();
            x.set_column(k, &col);
        }
        LinearSystem::new("dup", sys.y().clone(), x)
            .unwrap()
            .suff_stats()
    };
    let (data, _) =
        dpmm_core::sim::synthetic::sparse_linear_mixture(6, 71, 44, 3, 0.3, 42).unwrap();
    let mut designs = vec![
        ("duplicated columns", duplicated),
        ("n < p", correlated_system(6, 15, 0.8, 0.3, 13).suff_stats()),
        (
            "correlated p = 12",
            correlated_system(400, 12, 0.7, 0.3, 3).suff_stats(),
        ),
    ];
    designs.extend(data.stats().iter().map(|s| ("p = 71, n = 44", s.clone())));
    let mut worst: f64 = 0.0;
    for (name, stats) in &designs {
        let cache = LaplaceMarginal.prepare(stats).unwrap();
        let null_r: f64 = (0..stats.p())
            .filter(|&i| {
                cache.eigenvalues()[i]
                    <= stats.p() as f64 * f64::EPSILON * cache.eigenvalues().max()
            })
            .map(|i| cache.r()[i])
            .fold(0.0, f64::max);
        assert!(
            cache.rank() == stats.p() || null_r > 1.05,
            "{name}: null-space r {null_r}"
        );
        for (sigma2, lambda2) in [
            (0.09, 1.0),
            (0.5, 2.0),
            (1e-3, 1e-8),
            (1e3, 1e6),
            (0.01, 100.0),
        ] {
            let got = LaplaceMarginal
                .ln_marginal(stats, &cache, &BaseParams { sigma2, lambda2 })
                .unwrap();
            let want = literal_formula(stats, sigma2, lambda2);
            let rel = (got - want).abs() / want.abs().max(1.0);
            worst = worst.max(rel);
            assert!(
                rel <= 1e-12,
                "{name}, sigma2 {sigma2}, lambda2 {lambda2}: {got} vs {want}"
            );
        }
    }
    eprintln!("regrouped vs literal formula: worst relative difference {worst:e}");
}

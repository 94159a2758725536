//! Shared helpers of the `marginal_*` integration tests: random designs and
//! dense reference formulas computed from raw rows.
#![allow(dead_code)]

use dpmm_core::data::LinearSystem;
use nalgebra::{DMatrix, DVector};
use rand::SeedableRng;
use rand::rngs::StdRng;
use rand_distr::{Distribution, StandardNormal};

/// A seeded RNG.
pub fn rng(seed: u64) -> StdRng {
    StdRng::seed_from_u64(seed)
}

/// Standard normal draw.
pub fn normal(rng: &mut StdRng) -> f64 {
    StandardNormal.sample(rng)
}

/// `n x p` design with correlated columns (`x_j = z_0 * rho + z_j`), response
/// from a sparse `beta` plus noise of sd `noise`.
pub fn correlated_system(n: usize, p: usize, rho: f64, noise: f64, seed: u64) -> LinearSystem {
    let mut r = rng(seed);
    let mut x = DMatrix::zeros(n, p);
    for i in 0..n {
        let common = normal(&mut r);
        for j in 0..p {
            x[(i, j)] = rho * common + normal(&mut r);
        }
    }
    let beta = DVector::from_fn(p, |j, _| {
        if j % 3 == 0 {
            1.0 - 0.3 * j as f64
        } else {
            0.0
        }
    });
    let y = &x * &beta + DVector::from_fn(n, |_, _| noise * normal(&mut r));
    LinearSystem::new("correlated", y, x).unwrap()
}

/// Dense `log N(Y | 0, sigma2 (I + X D X'))` from raw rows, by an `n x n` Cholesky.
pub fn dense_ln_marginal(sys: &LinearSystem, sigma2: f64, d: &DVector<f64>) -> f64 {
    let x = sys.x();
    let n = sys.n_rows();
    let cov = (DMatrix::identity(n, n) + x * DMatrix::from_diagonal(d) * x.transpose()) * sigma2;
    let chol = cov.cholesky().expect("dense covariance is SPD");
    let quad = sys.y().dot(&chol.solve(sys.y()));
    -0.5 * n as f64 * (2.0 * std::f64::consts::PI).ln() - 0.5 * chol.ln_determinant() - 0.5 * quad
}

/// `|a - b| <= tol * max(1, |b|)`.
pub fn close(a: f64, b: f64, tol: f64) -> bool {
    (a - b).abs() <= tol * b.abs().max(1.0)
}

/// Gauss-Kronrod 7-15 nodes (non-negative half) and weights (Piessens et al.,
/// QUADPACK, 1983).
const XGK: [f64; 8] = [
    0.991_455_371_120_812_6,
    0.949_107_912_342_758_5,
    0.864_864_423_359_769_1,
    0.741_531_185_599_394_4,
    0.586_087_235_467_691_1,
    0.405_845_151_377_397_2,
    0.207_784_955_007_898_5,
    0.0,
];
const WGK: [f64; 8] = [
    0.022_935_322_010_529_22,
    0.063_092_092_629_978_55,
    0.104_790_010_322_250_2,
    0.140_653_259_715_525_9,
    0.169_004_726_639_267_9,
    0.190_350_578_064_785_4,
    0.204_432_940_075_298_9,
    0.209_482_141_084_727_8,
];
const WG: [f64; 4] = [
    0.129_484_966_168_869_7,
    0.279_705_391_489_276_7,
    0.381_830_050_505_118_9,
    0.417_959_183_673_469_4,
];

fn gk15(f: &mut dyn FnMut(f64) -> f64, a: f64, b: f64) -> (f64, f64) {
    let c = 0.5 * (a + b);
    let h = 0.5 * (b - a);
    let fc = f(c);
    let mut k = WGK[7] * fc;
    let mut g = WG[3] * fc;
    for i in 0..7 {
        let x = h * XGK[i];
        let s = f(c - x) + f(c + x);
        k += WGK[i] * s;
        if i % 2 == 1 {
            g += WG[i / 2] * s;
        }
    }
    (k * h, ((k - g) * h).abs())
}

/// Adaptive Gauss-Kronrod (G7-K15, global bisection of the interval with the
/// largest error estimate) of `f` over `[a, b]` to absolute error `tol`.
pub fn integrate(f: &mut dyn FnMut(f64) -> f64, a: f64, b: f64, tol: f64) -> f64 {
    let (v, e) = gk15(f, a, b);
    let mut parts = vec![(a, b, v, e)];
    for _ in 0..2000 {
        let total_err: f64 = parts.iter().map(|p| p.3).sum();
        if total_err <= tol {
            break;
        }
        let (idx, _) = parts
            .iter()
            .enumerate()
            .max_by(|x, y| x.1.3.total_cmp(&y.1.3))
            .unwrap();
        let (lo, hi, _, _) = parts.swap_remove(idx);
        let mid = 0.5 * (lo + hi);
        let (v1, e1) = gk15(f, lo, mid);
        let (v2, e2) = gk15(f, mid, hi);
        parts.push((lo, mid, v1, e1));
        parts.push((mid, hi, v2, e2));
    }
    parts.iter().map(|p| p.2).sum()
}

/// `ln integral_R exp(-d g^2 / 2 + e g - c |g|) dg` by adaptive quadrature on
/// each half line, each normalised by its own maximum (so it cannot overflow),
/// truncated where the integrand is below `exp(-80)` of its maximum.
pub fn ln_laplace_1d_quadrature(d: f64, e: f64, c: f64) -> f64 {
    let half = |a: f64| -> f64 {
        // integral_0^inf exp(-d g^2 / 2 + a g) dg
        let gstar = if d > 0.0 { (a / d).max(0.0) } else { 0.0 };
        let h = |g: f64| -0.5 * d * g * g + a * g;
        let hmax = h(gstar);
        // Natural width of the peak, then widen until the integrand is below
        // exp(-80) of its maximum on both sides (or the left side hits 0), so
        // the adaptive rule starts on intervals that resolve the peak.
        let w = 1.0 / (d.sqrt() + a.abs());
        let mut upper = gstar + w;
        while h(upper) - hmax > -80.0 {
            upper = gstar + 2.0 * (upper - gstar);
        }
        let mut lower = (gstar - w).max(0.0);
        while lower > 0.0 && h(lower) - hmax > -80.0 {
            lower = (gstar - 2.0 * (gstar - lower)).max(0.0);
        }
        let mut f = |g: f64| (h(g) - hmax).exp();
        let mut v = integrate(&mut f, lower, gstar, 1e-15 * (gstar - lower));
        v += integrate(&mut f, gstar, upper, 1e-15 * (upper - gstar));
        hmax + v.ln()
    };
    let l1 = half(e - c);
    let l2 = half(-e - c);
    let m = l1.max(l2);
    m + ((l1 - m).exp() + (l2 - m).exp()).ln()
}

/// `ln` of the exact Laplace-prior marginal for `p = 2` by nested adaptive
/// quadrature over a box that holds all but a negligible part of the mass,
/// with both axes split at 0 (the prior's kinks).
pub fn ln_marginal_2d_quadrature(stats: &dpmm_core::SuffStats, sigma2: f64, lambda2: f64) -> f64 {
    assert_eq!(stats.p(), 2);
    let sigma = sigma2.sqrt();
    let lambda = lambda2.sqrt();
    let ln_f = |b1: f64, b2: f64| {
        let b = DVector::from_vec(vec![b1, b2]);
        stats.ln_likelihood(&b, sigma2) + 2.0 * (lambda / (2.0 * sigma)).ln()
            - lambda * (b1.abs() + b2.abs()) / sigma
    };
    // Centre: ridge estimate; box: 14 prior-or-posterior standard deviations.
    let a = &stats.xtx + DMatrix::identity(2, 2) * 1e-9;
    let centre = a.clone().cholesky().unwrap().solve(&stats.xty);
    let width = 14.0
        * (sigma / lambda).max(
            (sigma2 / stats.xtx.symmetric_eigenvalues().min().max(1e-12))
                .sqrt()
                .min(sigma / lambda * 40.0),
        );
    let range = |c: f64| (c.min(0.0) - width, c.max(0.0) + width);
    let (lo1, hi1) = range(centre[0]);
    let (lo2, hi2) = range(centre[1]);
    // Normalise by the largest value on a grid.
    let mut m = f64::NEG_INFINITY;
    for i in 0..=200 {
        for j in 0..=200 {
            let b1 = lo1 + (hi1 - lo1) * i as f64 / 200.0;
            let b2 = lo2 + (hi2 - lo2) * j as f64 / 200.0;
            m = m.max(ln_f(b1, b2));
        }
    }
    let mut outer = |b1: f64| {
        let mut inner = |b2: f64| (ln_f(b1, b2) - m).exp();
        integrate(&mut inner, lo2, 0.0, 1e-13) + integrate(&mut inner, 0.0, hi2, 1e-13)
    };
    let v = integrate(&mut outer, lo1, 0.0, 1e-12) + integrate(&mut outer, 0.0, hi1, 1e-12);
    m + v.ln()
}

/// An `n x p` design with exactly orthogonal columns of the given norms
/// (a zero norm gives a zero column), from a Gram-Schmidt of random vectors.
pub fn orthogonal_system(n: usize, norms: &[f64], seed: u64) -> LinearSystem {
    let p = norms.len();
    assert!(n >= p);
    let mut r = rng(seed);
    let mut q = DMatrix::from_fn(n, p, |_, _| normal(&mut r));
    for j in 0..p {
        for k in 0..j {
            let proj = q.column(j).dot(&q.column(k));
            let ck = q.column(k).clone_owned();
            q.column_mut(j).axpy(-proj, &ck, 1.0);
        }
        let nrm = q.column(j).norm();
        q.column_mut(j).scale_mut(1.0 / nrm);
    }
    let x = q * DMatrix::from_diagonal(&DVector::from_column_slice(norms));
    let beta = DVector::from_fn(p, |j, _| if j % 2 == 0 { 0.7 } else { -0.2 });
    let y = &x * &beta + DVector::from_fn(n, |_, _| 0.6 * normal(&mut r));
    LinearSystem::new("orthogonal", y, x).unwrap()
}

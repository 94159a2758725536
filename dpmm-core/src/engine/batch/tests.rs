//! Tests of the tiled kernels against the dense formulas.

use super::*;
use crate::data::LinearSystem;
use crate::engine::gauss::GaussFactor;
use nalgebra::{DMatrix, DVector};

/// A system and its factor `R = X` (`R'R = X'X`) with `c = Y` (`R'c = X'Y`).
fn system(n: usize, p: usize) -> (LinearSystem, Vec<f64>, Vec<f64>) {
    let x = DMatrix::from_fn(n, p, |r, c| {
        ((r * 31 + c * 17 + r * c) % 11) as f64 / 5.0 - 1.0
    });
    let y = DVector::from_fn(n, |r, _| ((r * 13) % 7) as f64 / 3.0 - 1.0);
    let rows: Vec<f64> = x.transpose().as_slice().to_vec();
    let c = y.as_slice().to_vec();
    (LinearSystem::new("t", y, x).unwrap(), rows, c)
}

/// One trajectory's [`Tiles`].
fn tiled(rows: &[f64], c: &[f64], r: usize, p: usize) -> Tiles {
    let mut t = Tiles::default();
    t.push(rows, c, r, p);
    t
}

/// Batched marginals equal the dense `p x p` path to 1e-10, for five
/// scale vectors with different noise variances, at ranks that hit every
/// tile remainder (r + 1 from 2 to 46) and with `n < p` and `n >= p`,
/// with `R = X` (dense) and with the upper-trapezoidal `R` of a QR of
/// `X` (whose zero features the Gram skips).
#[test]
fn batched_marginals_match_dense_path() {
    for (n, p) in [
        (1, 3),
        (6, 11),
        (7, 20),
        (8, 9),
        (13, 20),
        (15, 15),
        (44, 71),
        (45, 50),
    ] {
        let (sys, rows, c) = system(n, p);
        let s = sys.suff_stats();
        let (q, u) = sys.x().clone().qr().unpack();
        assert!(u[(u.nrows() - 1, 0)] == 0.0 || u.nrows() == 1);
        let tri: Vec<f64> = u.transpose().as_slice().to_vec();
        let qty: Vec<f64> = (q.transpose() * sys.y()).as_slice().to_vec();
        for (rows, c, r) in [(rows, c, n), (tri, qty, u.nrows())] {
            let tiles = tiled(&rows, &c, r, p);
            let scales: Vec<f64> = (0..5 * p).map(|v| 0.2 + (v % 7) as f64 * 0.3).collect();
            let noise = [0.4, 0.9, 2.5, 1.1, 0.05];
            let mut out = [0.0; 5];
            let mut ws = BatchWork::default();
            let item = tiles.item(0, r, p, s.yty, s.n);
            ln_marginals(item, &scales, &noise, &mut out, &mut ws).unwrap();
            let mut f = GaussFactor::new(p);
            for a in 0..5 {
                f.factor(&s, &scales[a * p..(a + 1) * p]).unwrap();
                let want = f.ln_marginal(&s, noise[a]);
                assert!(
                    (out[a] - want).abs() < 1e-10 * want.abs().max(1.0),
                    "n {n} p {p} r {r} aux {a}: {} vs {want}",
                    out[a]
                );
            }
        }
    }
}

/// The tiled residual sums of squares equal `||Y - X b||^2` computed
/// directly, for block and single-column kernels, with a dense `R` and
/// with the echelon `R` of a QR (whose leading zeros are skipped).
#[test]
fn tiled_products_match_direct() {
    for (n, p, k) in [(3, 5, 8), (7, 9, 16), (44, 71, 32), (16, 12, 8)] {
        let (sys, rows, c) = system(n, p);
        let s = sys.suff_stats();
        let (q, u) = sys.x().clone().qr().unpack();
        let tri: Vec<f64> = u.transpose().as_slice().to_vec();
        let qty: Vec<f64> = (q.transpose() * sys.y()).as_slice().to_vec();
        let betas: Vec<f64> = (0..k * p)
            .map(|v| ((v * 7) % 13) as f64 / 6.0 - 1.0)
            .collect();
        let mut bpack = vec![0.0; p * k];
        for c in 0..k {
            for j in 0..p {
                bpack[j * k + c] = betas[c * p + j];
            }
        }
        for (rows, c, r) in [(rows, c, n), (tri, qty, u.nrows())] {
            let tiles = tiled(&rows, &c, r, p);
            let item = tiles.item(0, r, p, s.yty, s.n);
            let mut rss = vec![0.0; k];
            for cb in 0..k / TW {
                rss_block(pulp::Scalar::new(), &item, &bpack, k, cb, None, &mut rss);
            }
            for c in 0..k {
                let b = DVector::from_column_slice(&betas[c * p..(c + 1) * p]);
                let want = (sys.y() - sys.x() * &b).norm_squared();
                let tol = 1e-11 * (1.0 + want.abs());
                assert!((rss[c] - want).abs() < tol, "r {r} block {c}");
                let one = rss_one(pulp::Scalar::new(), &item, b.as_slice());
                assert!((one - want).abs() < tol, "r {r} one {c}");
                // the same operations as the block's column
                assert_eq!(one.to_bits(), rss[c].to_bits(), "r {r} one {c}");
            }
        }
    }
}

/// A bordered matrix that is not positive definite is a typed error.
#[test]
fn indefinite_matrix_is_an_error() {
    let ld = 8;
    let mut m = vec![0.0; ld * ld];
    m[0] = 1.0;
    m[ld + 1] = -1.0;
    let mut res = [(0.0, 0.0)];
    assert!(cholesky_bordered(&mut m, ld, 2, &mut res).is_err());
}

/// A trajectory of rank 0 (`X = 0`): no tiles, `log N(Y | 0, s2 I)` and
/// residual sums of squares `Y'Y`, whatever the coefficients.
#[test]
fn rank_zero_item() {
    let (p, n, yty) = (5, 7, 3.5);
    let tiles = tiled(&[], &[], 0, p);
    let item = tiles.item(0, 0, p, yty, n);
    let mut out = [0.0; 2];
    let noise = [0.5, 2.0];
    ln_marginals(
        item,
        &[1.0; 10],
        &noise,
        &mut out,
        &mut BatchWork::default(),
    )
    .unwrap();
    for (o, s2) in out.iter().zip(noise) {
        let want = -0.5 * n as f64 * (2.0 * std::f64::consts::PI * s2).ln() - yty / (2.0 * s2);
        assert!((o - want).abs() < 1e-12, "{o} vs {want}");
    }
    let b = vec![1.0; p * 8];
    let mut rss = [0.0; 8];
    rss_block(pulp::Scalar::new(), &item, &b, 8, 0, None, &mut rss);
    assert_eq!(rss, [yty; 8]);
    assert_eq!(rss_one(pulp::Scalar::new(), &item, &b[..p]), yty);
}

/// With limits, each block of [`rss_block`] gives either exactly (bit for
/// bit) its unlimited values or `+inf` in all eight columns, and `+inf` only
/// where every column's exact value is above its limit: limits on both
/// sides of the exact values, `-inf` for padding, a NaN limit (keeps the
/// block), for dense and echelon factors. Both outcomes must occur.
#[test]
fn limited_blocks_are_exact_or_above_their_limits() {
    let (mut kept, mut cut) = (0, 0);
    for (n, p) in [(44, 71), (20, 9), (9, 30)] {
        let (sys, rows, c) = system(n, p);
        let s = sys.suff_stats();
        let (q, u) = sys.x().clone().qr().unpack();
        let tri: Vec<f64> = u.transpose().as_slice().to_vec();
        let qty: Vec<f64> = (q.transpose() * sys.y()).as_slice().to_vec();
        let kp = 16;
        let bpack: Vec<f64> = (0..p * kp)
            .map(|v| ((v * 7) % 13) as f64 / 6.0 - 1.0)
            .collect();
        for (rows, c, r) in [(rows, c, n), (tri, qty, u.nrows())] {
            let tiles = tiled(&rows, &c, r, p);
            let item = tiles.item(0, r, p, s.yty, s.n);
            let mut exact = vec![0.0; kp];
            for cb in 0..kp / TW {
                rss_block(pulp::Scalar::new(), &item, &bpack, kp, cb, None, &mut exact);
            }
            for (case, scale) in [0.01, 0.5, 0.999, 1.001, 3.0].into_iter().enumerate() {
                let mut limits: Vec<f64> = exact.iter().map(|e| e * scale).collect();
                // column 7 is padding; block 1 sometimes has one NaN limit
                limits[7] = f64::NEG_INFINITY;
                if case % 2 == 1 {
                    limits[12] = f64::NAN;
                }
                let mut got = vec![0.0; kp];
                let mut lower = vec![f64::NAN; kp];
                for cb in 0..kp / TW {
                    rss_block(
                        pulp::Scalar::new(),
                        &item,
                        &bpack,
                        kp,
                        cb,
                        Some((&limits, &mut lower)),
                        &mut got,
                    );
                    let cols = cb * TW..(cb + 1) * TW;
                    if got[cols.clone()].iter().all(|g| *g == f64::INFINITY) {
                        cut += 1;
                        for k in cols {
                            assert!(exact[k] > limits[k] || limits[k] == f64::NEG_INFINITY);
                            // the partial sums: above the limits, at most the values
                            assert!(lower[k] > limits[k] && lower[k] <= exact[k], "{k}");
                        }
                    } else {
                        kept += 1;
                        assert_eq!(got[cols.clone()], exact[cols.clone()], "n {n} p {p} r {r}");
                        if cb == 1 && case % 2 == 1 {
                            continue;
                        }
                        // kept only if some column could not be ruled out
                        assert!(cols.clone().any(|k| exact[k] <= limits[k]) || scale < 1.0);
                    }
                }
            }
        }
    }
    assert!(kept > 0 && cut > 0, "kept {kept} cut {cut}");
}

/// The bounds of [`ln_marginal_bounds`] are above the marginals of
/// [`ln_marginals`] for random designs (full rank, `n < p`, repeated or
/// nearly collinear columns), with and without the pivots, scales
/// from `1e-4` to `1e3` and noise variances from `1e-3` to `50`; and they
/// are not vacuous: at the benchmark's shape they close at least half of
/// the gap between the trivial bound (`log det M >= 0`, `c'M^-1 c >= 0`)
/// and the marginal.
#[test]
fn marginal_bounds_are_above_the_marginals() {
    use crate::engine::LinearShared;
    use rand::{RngExt, SeedableRng};
    use rand_distr::{Distribution, Exp1, StandardNormal};
    let mut rng = rand::rngs::StdRng::seed_from_u64(8);
    let normal = |rng: &mut rand::rngs::StdRng| -> f64 { StandardNormal.sample(rng) };
    let mut closed = Vec::new();
    for (case, (n, p)) in [
        (44, 71),
        (12, 20),
        (30, 12),
        (5, 5),
        (1, 3),
        (20, 30),
        (25, 10),
    ]
    .into_iter()
    .enumerate()
    {
        let mut x = DMatrix::from_fn(n, p, |_, _| normal(&mut rng));
        if case == 5 {
            // repeated columns: the echelon factor skips them
            for j in (1..p).step_by(3) {
                let prev = x.column(j - 1).clone_owned();
                x.set_column(j, &prev);
            }
        }
        if case == 6 {
            // nearly collinear
            let prev = x.column(0).clone_owned();
            x.set_column(1, &(prev * (1.0 + 1e-13)));
        }
        let beta = DVector::from_fn(p, |j, _| if j % 4 == 0 { normal(&mut rng) } else { 0.0 });
        let y = &x * &beta + DVector::from_fn(n, |_, _| 0.3 * normal(&mut rng));
        let s = LinearSystem::new("t", y, x).unwrap().suff_stats();
        let shared = LinearShared::new(std::slice::from_ref(&s)).unwrap();
        let item = shared.item_tiles(0);
        let pivots = shared.bound_terms(0);
        assert_eq!(pivots.cols.len(), item.r, "case {case}");
        let no_pivots = BoundTerms {
            cols: &[],
            ..pivots
        };
        let mut bw = BoundWork::default();
        let mut mw = BatchWork::default();
        for scale in [1e-4, 0.05, 1.0, 40.0, 1e3] {
            for s2 in [1e-3, 0.09, 1.0, 50.0] {
                let scales: Vec<f64> = (0..3 * p)
                    .map(|_| {
                        let e: f64 = Exp1.sample(&mut rng);
                        (e * scale).max(f64::MIN_POSITIVE)
                    })
                    .collect();
                let noise = [s2; 3];
                let (mut exact, mut bound, mut loose, mut first) =
                    ([0.0; 3], [0.0; 3], [0.0; 3], [0.0; 3]);
                ln_marginals(item, &scales, &noise, &mut exact, &mut mw).unwrap();
                let all = f64::NEG_INFINITY;
                ln_marginal_bounds(item, pivots, &scales, &noise, all, &mut bound, &mut bw);
                ln_marginal_bounds(item, no_pivots, &scales, &noise, all, &mut loose, &mut bw);
                let none = f64::INFINITY;
                ln_marginal_bounds(item, pivots, &scales, &noise, none, &mut first, &mut bw);
                let trivial = -0.5 * n as f64 * (2.0 * std::f64::consts::PI * s2).ln()
                    - item.rss0() / (2.0 * s2);
                for a in 0..3 {
                    assert!(loose[a] >= bound[a].min(exact[a]) && loose[a] >= exact[a]);
                    assert!(first[a] >= bound[a] && first[a] >= exact[a]);
                    assert!(
                        bound[a] >= exact[a],
                        "case {case} scale {scale} s2 {s2}: bound {} below {}",
                        bound[a],
                        exact[a]
                    );
                    if case == 0 && s2 < 0.1 && trivial - exact[a] > 10.0 {
                        closed.push((trivial - bound[a]) / (trivial - exact[a]));
                    }
                }
                let _ = rng.random::<u8>();
            }
        }
    }
    closed.sort_by(f64::total_cmp);
    eprintln!(
        "closed median {} of {}",
        closed[closed.len() / 2],
        closed.len()
    );
    assert!(
        closed.len() >= 20 && closed[closed.len() / 2] > 0.5,
        "{closed:?}"
    );
}

//! Tests of the tiled kernels against the dense formulas.

use super::*;
use crate::data::LinearSystem;
use crate::sparse::gauss::GaussFactor;
use nalgebra::{DMatrix, DVector};

fn system(n: usize, p: usize) -> (LinearSystem, Vec<f64>) {
    let x = DMatrix::from_fn(n, p, |r, c| {
        ((r * 31 + c * 17 + r * c) % 11) as f64 / 5.0 - 1.0
    });
    let y = DVector::from_fn(n, |r, _| ((r * 13) % 7) as f64 / 3.0 - 1.0);
    let rows: Vec<f64> = x.transpose().as_slice().to_vec(); // R = X (R'R = X'X)
    (LinearSystem::new("t", y, x).unwrap(), rows)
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
        let (sys, rows) = system(n, p);
        let s = sys.suff_stats();
        let u = sys.x().clone().qr().r();
        assert!(u[(u.nrows() - 1, 0)] == 0.0 || u.nrows() == 1);
        let tri: Vec<f64> = u.transpose().as_slice().to_vec();
        for (rows, r) in [(rows, n), (tri, u.nrows())] {
            let mut tiles = Vec::new();
            push_tiles(&rows, s.xty.as_slice(), r, p, &mut tiles);
            let scales: Vec<f64> = (0..5 * p).map(|v| 0.2 + (v % 7) as f64 * 0.3).collect();
            let noise = [0.4, 0.9, 2.5, 1.1, 0.05];
            let mut out = [0.0; 5];
            let mut ws = BatchWork::default();
            let item = ItemTiles {
                tiles: &tiles,
                r,
                p,
                yty: s.yty,
                n: s.n,
            };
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

/// The tiled products equal `||R b||^2` and `b'X'Y` computed directly,
/// for block and single-column kernels.
#[test]
fn tiled_products_match_direct() {
    for (n, p, k) in [(3, 5, 8), (7, 9, 16), (44, 71, 32), (16, 12, 8)] {
        let (sys, rows) = system(n, p);
        let s = sys.suff_stats();
        let mut tiles = Vec::new();
        push_tiles(&rows, s.xty.as_slice(), n, p, &mut tiles);
        let betas: Vec<f64> = (0..k * p)
            .map(|v| ((v * 7) % 13) as f64 / 6.0 - 1.0)
            .collect();
        let mut bpack = vec![0.0; p * k];
        for c in 0..k {
            for j in 0..p {
                bpack[j * k + c] = betas[c * p + j];
            }
        }
        let (mut quad, mut lin) = (vec![0.0; k], vec![0.0; k]);
        quad_lin(
            pulp::Scalar::new(),
            &tiles,
            n,
            p,
            &bpack,
            k,
            &mut quad,
            &mut lin,
        );
        for c in 0..k {
            let b = DVector::from_column_slice(&betas[c * p..(c + 1) * p]);
            let want_q = (sys.x() * &b).norm_squared();
            let want_l = s.xty.dot(&b);
            let tol = 1e-11 * (1.0 + want_q.abs());
            assert!((quad[c] - want_q).abs() < tol, "quad {c}");
            assert!((lin[c] - want_l).abs() < tol, "lin {c}");
            let (q1, l1) = quad_lin_one(&tiles, n, p, b.as_slice());
            assert!(
                (q1 - want_q).abs() < tol && (l1 - want_l).abs() < tol,
                "one {c}"
            );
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

//! Small dense kernels on column-major `p x p` buffers, used by the marginal
//! plug-ins so the hot loop neither allocates nor goes through nalgebra's
//! consuming `Cholesky::new`: an in-place lower Cholesky factorisation and the
//! two triangular solves.
//!
//! Storage: the factor `L` is kept **row-major** in a `p x p` buffer (row `i`
//! of `L`, `L_i0 .. L_ii`, at `a[i p .. i p + i]`), which is the upper triangle
//! of a column-major buffer. The factorisation is the left-looking
//! (dot-product) variant of Golub and Van Loan, *Matrix
//! Computations* (4th ed.), section 4.2.5: `L_ij = (A_ij - L_i,0..j . L_j,0..j) / L_jj`,
//! so every inner loop is a dot product of two contiguous slices (loads only,
//! eight accumulators so it vectorises).

/// Dot product of two equal-length slices with eight independent
/// accumulators (so the adds are not latency-bound and the loop vectorises).
#[inline]
fn dot(x: &[f64], y: &[f64]) -> f64 {
    let n = x.len().min(y.len());
    let (x, y) = (&x[..n], &y[..n]);
    let mut acc = [0.0f64; 8];
    let xc = x.chunks_exact(8);
    let yc = y.chunks_exact(8);
    let (xr, yr) = (xc.remainder(), yc.remainder());
    for (a, b) in xc.zip(yc) {
        for k in 0..8 {
            acc[k] += a[k] * b[k];
        }
    }
    let mut tail = 0.0;
    for (a, b) in xr.iter().zip(yr) {
        tail += a * b;
    }
    ((acc[0] + acc[4]) + (acc[1] + acc[5])) + ((acc[2] + acc[6]) + (acc[3] + acc[7])) + tail
}

/// Factor the symmetric matrix whose lower triangle is given **row-major** in
/// `a` (`A_ij`, `j <= i`, at `a[i p + j]`) in place as `L L'`, `L` stored the
/// same way. Entries `a[i p + j]` with `j > i` are neither read nor written.
///
/// Returns `false` when a pivot is not strictly positive or not finite; the
/// buffer then holds garbage and must be refilled before retrying.
pub(crate) fn cholesky_in_place(a: &mut [f64], p: usize) -> bool {
    debug_assert_eq!(a.len(), p * p);
    for i in 0..p {
        let (done, rest) = a.split_at_mut(i * p);
        let row_i = &mut rest[..=i];
        for j in 0..i {
            let row_j = &done[j * p..j * p + j + 1];
            let s = row_i[j] - dot(&row_i[..j], &row_j[..j]);
            row_i[j] = s / row_j[j];
        }
        let d = row_i[i] - dot(&row_i[..i], &row_i[..i]);
        if !(d > 0.0 && d.is_finite()) {
            return false;
        }
        row_i[i] = d.sqrt();
    }
    true
}

/// Solve `L x = b` in place (`b` becomes `x`), `L` the row-major factor in `a`.
pub(crate) fn forward_solve(a: &[f64], p: usize, b: &mut [f64]) {
    for i in 0..p {
        let row = &a[i * p..i * p + i + 1];
        let s = b[i] - dot(&row[..i], &b[..i]);
        b[i] = s / row[i];
    }
}

/// Solve `L' x = b` in place (`b` becomes `x`), `L` the row-major factor in `a`.
pub(crate) fn backward_solve(a: &[f64], p: usize, b: &mut [f64]) {
    for k in (0..p).rev() {
        let row = &a[k * p..k * p + k + 1];
        let xk = b[k] / row[k];
        b[k] = xk;
        if xk != 0.0 {
            for (x, l) in b[..k].iter_mut().zip(&row[..k]) {
                *x -= xk * l;
            }
        }
    }
}

/// `sum_k ln L_kk` of the lower factor in `a`, by products renormalised
/// before they can overflow (one `ln` per few pivots instead of one each).
pub(crate) fn ln_diag_sum(a: &[f64], p: usize) -> f64 {
    let mut acc = 0.0;
    let mut prod = 1.0_f64;
    for k in 0..p {
        prod *= a[k * p + k];
        if !(1e-150..=1e150).contains(&prod) {
            acc += prod.ln();
            prod = 1.0;
        }
    }
    acc + prod.ln()
}

#[cfg(test)]
mod tests {
    use super::*;
    use nalgebra::DMatrix;

    #[test]
    fn matches_nalgebra_cholesky_and_solves() {
        let p = 7;
        let m = DMatrix::from_fn(p + 3, p, |i, j| {
            ((i * 7 + j * 3) % 11) as f64 - 5.0 + (i == j) as u8 as f64
        });
        let a = m.tr_mul(&m) + DMatrix::identity(p, p);
        let mut buf = a.transpose().as_slice().to_vec(); // row-major
        assert!(cholesky_in_place(&mut buf, p));
        let l = a.clone().cholesky().unwrap().l();
        for j in 0..p {
            for i in j..p {
                assert!((buf[i * p + j] - l[(i, j)]).abs() < 1e-10);
            }
        }
        let ln_det = a.clone().cholesky().unwrap().ln_determinant();
        assert!((2.0 * ln_diag_sum(&buf, p) - ln_det).abs() < 1e-10);
        let b: Vec<f64> = (0..p).map(|i| i as f64 - 2.5).collect();
        let mut x = b.clone();
        forward_solve(&buf, p, &mut x);
        backward_solve(&buf, p, &mut x);
        let ax = &a * nalgebra::DVector::from_vec(x);
        for i in 0..p {
            assert!((ax[i] - b[i]).abs() < 1e-9);
        }
        let mut bad = vec![1.0, 2.0, 2.0, 1.0];
        assert!(!cholesky_in_place(&mut bad, 2));
    }
}

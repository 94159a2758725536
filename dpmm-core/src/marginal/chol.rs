//! Small dense kernels on column-major `p x p` buffers, used by the marginal
//! plug-ins so the hot loop neither allocates nor goes through nalgebra's
//! consuming `Cholesky::new`: an in-place lower Cholesky factorisation and the
//! two triangular solves.
//!
//! The factorisation is the right-looking (outer-product) variant of Golub and
//! Van Loan, *Matrix Computations* (4th ed.), Algorithm 4.2.2: each step is an
//! `axpy` on a contiguous column, which the compiler vectorises.

/// Factor the lower triangle of the column-major `p x p` buffer `a` in place
/// as `L L'` (the strict upper triangle is neither read nor written).
///
/// Returns `false` when a pivot is not strictly positive or not finite; the
/// buffer then holds garbage and must be refilled before retrying.
pub(crate) fn cholesky_in_place(a: &mut [f64], p: usize) -> bool {
    debug_assert_eq!(a.len(), p * p);
    for k in 0..p {
        let (left, right) = a.split_at_mut((k + 1) * p);
        let colk = &mut left[k * p..];
        let akk = colk[k];
        if !(akk > 0.0 && akk.is_finite()) {
            return false;
        }
        let lkk = akk.sqrt();
        colk[k] = lkk;
        let inv = 1.0 / lkk;
        for x in &mut colk[k + 1..] {
            *x *= inv;
        }
        let colk = &*colk;
        for (off, colj) in right.chunks_exact_mut(p).enumerate() {
            let j = k + 1 + off;
            let f = colk[j];
            if f != 0.0 {
                for (x, y) in colj[j..].iter_mut().zip(&colk[j..]) {
                    *x -= f * y;
                }
            }
        }
    }
    true
}

/// Solve `L x = b` in place (`b` becomes `x`), `L` the lower factor in `a`.
pub(crate) fn forward_solve(a: &[f64], p: usize, b: &mut [f64]) {
    for k in 0..p {
        let col = &a[k * p..(k + 1) * p];
        let xk = b[k] / col[k];
        b[k] = xk;
        if xk != 0.0 {
            for (x, l) in b[k + 1..].iter_mut().zip(&col[k + 1..]) {
                *x -= xk * l;
            }
        }
    }
}

/// Solve `L' x = b` in place (`b` becomes `x`), `L` the lower factor in `a`.
pub(crate) fn backward_solve(a: &[f64], p: usize, b: &mut [f64]) {
    for k in (0..p).rev() {
        let col = &a[k * p..(k + 1) * p];
        let mut s = b[k];
        for (x, l) in b[k + 1..].iter().zip(&col[k + 1..]) {
            s -= x * l;
        }
        b[k] = s / col[k];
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
        let mut buf = a.as_slice().to_vec();
        assert!(cholesky_in_place(&mut buf, p));
        let l = a.clone().cholesky().unwrap().l();
        for j in 0..p {
            for i in j..p {
                assert!((buf[j * p + i] - l[(i, j)]).abs() < 1e-10);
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

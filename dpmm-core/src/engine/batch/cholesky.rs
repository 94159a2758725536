//! The blocked bordered Cholesky of the integrated marginals and of
//! `GaussFactor` ([`cholesky_bordered`]): left-looking by panels of eight
//! columns, each tile updated, factored or solved in registers.

use super::*;
use crate::engine::gauss::LnProd;
use crate::error::{DpmmError, Result};

/// Cholesky of the leading `r x r` block of each symmetric matrix in `ms`
/// (`res.len()` matrices back to back, column-major, leading dimension
/// `ld`, a multiple of [`TW`]; lower triangle read; rows `>= r + 1` zero), bordered by row/column `r`: `res[a] = (log det M_r, m_rr -
/// ||L^-1 m_r||^2)` of matrix `a`. The factor `L` replaces the lower
/// triangle (row `r` holds `(L^-1 m_r)'`; entries above the diagonal in the
/// diagonal tiles are overwritten with values that are never read).
#[inline(always)]
pub(crate) fn cholesky_bordered(
    ms: &mut [f64],
    ld: usize,
    r: usize,
    res: &mut [(f64, f64)],
) -> Result<()> {
    pulp::Arch::new().dispatch(CholOp { ms, ld, r, res })
}

/// The arguments of [`cholesky_bordered`], for [`pulp::WithSimd`].
struct CholOp<'a> {
    ms: &'a mut [f64],
    ld: usize,
    r: usize,
    res: &'a mut [(f64, f64)],
}

impl pulp::WithSimd for CholOp<'_> {
    type Output = Result<()>;
    #[inline(always)]
    fn with_simd<S: pulp::Simd>(self, simd: S) -> Result<()> {
        let Self { ms, ld, r, res } = self;
        for (m, o) in ms.chunks_exact_mut(ld * ld).zip(res) {
            *o = cholesky_tiles(simd, m, Layout::column_major(ld), r)?;
        }
        Ok(())
    }
}

/// [`cholesky_bordered`] for one matrix in layout `lay`: `(log det M_r,
/// pivot r)`.
///
/// Left-looking by panels of eight columns: each tile of a panel is loaded
/// once, updated by all earlier columns with the register block (subtracting
/// in registers from the loaded tile, [`update_tiles`]), factored
/// (the diagonal tile) or solved against it (the tiles below) in registers,
/// and stored. The column steps take the `L D L'` form (one division per
/// pivot on the dependency chain, the next pivot computed on a scalar chain;
/// `L = L~ D^1/2` is formed off it), and the diagonal tile of panel `u + 1`
/// is factored as soon as the tile it needs, `(u + 1, u)`, is solved, so
/// that its chain of column steps overlaps the rest of panel `u`. One matrix
/// at a time: factoring several in lockstep measured slower (their working
/// set outgrows L1).
#[inline(always)]
pub(super) fn cholesky_tiles<S: pulp::Simd>(
    simd: S,
    m: &mut [f64],
    lay: Layout,
    r: usize,
) -> Result<(f64, f64)> {
    let nt = n_tiles(r);
    let mut ln_det = LnProd::new();
    // per panel parity: L~ of the panel's diagonal tile (w[c][c2] =
    // L~[c2, c]) and D^-1/2
    let mut w = [[[0.0; TW]; TW]; 2];
    let mut sinv = [[0.0; TW]; 2];
    diag_step(simd, m, lay, 0, r, &mut w[0], &mut sinv[0], &mut ln_det)?;
    for u in 0..nt - 1 {
        let ([w0, w1], [s0, s1]) = (&mut w, &mut sinv);
        let (wc, wn, sc, sn) = if u % 2 == 0 {
            (w0, w1, s0, s1)
        } else {
            (w1, w0, s1, s0)
        };
        // tile (u + 1, u), which the next diagonal tile needs, in the first
        // block (with (u + 2, u) when there is one)
        let t1 = (u + 3).min(nt);
        sub_steps(simd, m, lay, u, u + 1, t1, wc, sc);
        diag_step(simd, m, lay, u + 1, r, wn, sn, &mut ln_det)?;
        sub_steps(simd, m, lay, u, t1, nt, wc, sc);
    }
    let last = lay.col(nt - 1, nt - 1, r % TW) + r % TW;
    Ok((ln_det.finish(), m[last]))
}

/// Update diagonal tile `u` of `m` by all earlier columns, factor it
/// ([`factor_diag`]) and store it.
#[inline(always)]
#[allow(clippy::too_many_arguments)]
fn diag_step<S: pulp::Simd>(
    simd: S,
    m: &mut [f64],
    lay: Layout,
    u: usize,
    r: usize,
    w: &mut [Lane; TW],
    sinv: &mut Lane,
    ln_det: &mut LnProd,
) -> Result<()> {
    let [mut v] = update_tiles::<S, 1>(simd, m, lay, u, u);
    factor_diag(simd, &mut v, (r - u * TW).min(TW), w, sinv, ln_det)?;
    store_tile(m, lay, u, u, &v);
    Ok(())
}

/// Update tiles `(t, u)`, `t0 <= t < t1`, of `m` by all earlier columns,
/// solve them against the factored diagonal tile `u` ([`solve_tile`]) and
/// store them.
#[inline(always)]
#[allow(clippy::too_many_arguments)]
fn sub_steps<S: pulp::Simd>(
    simd: S,
    m: &mut [f64],
    lay: Layout,
    u: usize,
    t0: usize,
    t1: usize,
    w: &[Lane; TW],
    sinv: &Lane,
) {
    let mut t = t0;
    while t < t1 {
        if t + 1 < t1 {
            for (n, mut x) in update_tiles::<S, 2>(simd, m, lay, t, u)
                .into_iter()
                .enumerate()
            {
                solve_tile(simd, &mut x, w, sinv);
                store_tile(m, lay, t + n, u, &x);
            }
            t += 2;
        } else {
            let [mut x] = update_tiles::<S, 1>(simd, m, lay, t, u);
            solve_tile(simd, &mut x, w, sinv);
            store_tile(m, lay, t, u, &x);
            t += 1;
        }
    }
}

/// Tiles `(t + n, u)`, `n < NT`, of `m` minus all earlier columns,
/// `M[., 8u + c] - sum_{j < 8u} L[., j] L[8u + c, j]`: the register block
/// subtracting from the freshly loaded tiles. (It repeats the loop of
/// [`block`] on purpose: one generic loop accumulating into a loaded
/// array measured 10% slower in `ln_marginals`.)
#[inline(always)]
fn update_tiles<S: pulp::Simd, const NT: usize>(
    simd: S,
    m: &[f64],
    lay: Layout,
    t: usize,
    u: usize,
) -> [[Lane; TW]; NT] {
    let cs = lay.cs;
    let mut acc = [[[0.0; TW]; TW]; NT];
    for (n, acc_n) in acc.iter_mut().enumerate() {
        for (c, acc_c) in acc_n.iter_mut().enumerate() {
            let o = lay.col(t + n, u, c);
            let (x, _) = S::as_simd_f64s(&m[o..o + TW]);
            let (dst, _) = S::as_mut_simd_f64s(acc_c);
            for (d, &x) in dst.iter_mut().zip(x) {
                *d = x;
            }
        }
    }
    let nj = u * TW;
    if nj == 0 {
        return acc;
    }
    let (bt, bu) = (lay.base(t), lay.base(u));
    let ts = if NT > 1 { lay.base(t + 1) - bt } else { 0 };
    let (a, b) = (&m[bt..], &m[bu..]);
    assert!(a.len() >= (NT - 1) * ts + (nj - 1) * cs + TW && b.len() >= (nj - 1) * cs + TW);
    for j in 0..nj {
        let bj: &Lane = b[j * cs..j * cs + TW].try_into().expect("lane");
        for (n, acc_n) in acc.iter_mut().enumerate() {
            let o = n * ts + j * cs;
            let (x, _) = S::as_simd_f64s(&a[o..o + TW]);
            for (acc_c, &bc) in acc_n.iter_mut().zip(bj) {
                let bv = simd.splat_f64s(bc);
                let (av, _) = S::as_mut_simd_f64s(acc_c);
                for (v, &xl) in av.iter_mut().zip(x) {
                    *v = simd.negate_mul_add_f64s(xl, bv, *v);
                }
            }
        }
    }
    acc
}

/// Tile `(t, u)` of `m` = `v`.
#[inline(always)]
fn store_tile(m: &mut [f64], lay: Layout, t: usize, u: usize, v: &[Lane; TW]) {
    for (c, vc) in v.iter().enumerate() {
        let o = lay.col(t, u, c);
        m[o..o + TW].copy_from_slice(vc);
    }
}

/// Factor columns `c < nc` of a diagonal tile (updated by all earlier
/// columns) in place: pivots `p_c` into `ln_det`, `w[c] = v_c / p_c` (its
/// lanes `> c` are `L~`), `sinv[c] = p_c^-1/2`, `v_c` scaled to `L`. Column
/// `nc` (the border, when `nc < 8`) is updated but not factored.
#[inline(always)]
fn factor_diag<S: pulp::Simd>(
    simd: S,
    v: &mut [Lane; TW],
    nc: usize,
    w: &mut [Lane; TW],
    sinv: &mut Lane,
    ln_det: &mut LnProd,
) -> Result<()> {
    let mut pn = v[0][0];
    for c in 0..TW {
        if c >= nc {
            break;
        }
        let pc = pn;
        if !(pc > 0.0 && pc.is_finite()) {
            return Err(DpmmError::NotPositiveDefinite {
                context: "Gaussian precision (X'X + diag(tau2)^-1, or I + R D R')".into(),
                jitter: 0.0,
            });
        }
        ln_det.push(pc);
        let rc = 1.0 / pc;
        let vc = v[c];
        let mut wc = vc;
        scale(simd, &mut wc, rc);
        if c + 1 < TW {
            // the next pivot on a scalar chain: the same operations as
            // lane c + 1 of the vector update below
            let f = vc[c + 1] * rc;
            pn = (-vc[c + 1]).mul_add(f, v[c + 1][c + 1]);
        }
        for (c2, v2) in v.iter_mut().enumerate() {
            if c2 > c {
                fnma(simd, v2, &vc, wc[c2]);
            }
        }
        w[c] = wc;
        let s = rc.sqrt();
        sinv[c] = s;
        scale(simd, &mut v[c], s);
    }
    Ok(())
}

/// Solve `X L~' = A` for a tile below the diagonal (`x = A` updated by all
/// earlier panels) against the panel's diagonal tile (`w`, `sinv` of
/// [`factor_diag`], all eight columns factored), then scale to `L`.
#[inline(always)]
fn solve_tile<S: pulp::Simd>(simd: S, x: &mut [Lane; TW], w: &[Lane; TW], sinv: &Lane) {
    for c in 0..TW {
        let xc = x[c];
        for (c2, x2) in x.iter_mut().enumerate() {
            if c2 > c {
                fnma(simd, x2, &xc, w[c][c2]);
            }
        }
        scale(simd, &mut x[c], sinv[c]);
    }
}

//! Dense kernels of the assignment sweep on row-tiled factors, compiled
//! through `pulp` for the best instruction set found at run time (AVX-512,
//! AVX2/FMA, or scalar).
//!
//! **Layout.** Each trajectory's augmented factor `F = [R; b']`
//! (`(r + 1) x p`, `R'R = X'X`, `b = X'Y`) is stored in tiles of [`TW`]
//! rows: tile `T` holds, for each feature `j`, the eight values
//! `F[8T..8T+8, j]` contiguously, and zero rows pad the last tile. A product
//! with any vector is then one 8-lane fused multiply-add per (tile, feature),
//! whatever the rank, and every kernel below is the same register block
//! ([`block`]): `NT` tiles times eight columns, `8 NT` accumulators of eight
//! lanes (16 for `NT = 2`, enough to hide the FMA latency on two ports).
//!
//! **Point likelihoods** ([`quad_lin`]): `F B` for a block of eight
//! coefficient vectors gives `||R b_k||^2` (sum of squares of the first `r`
//! rows) and `b'b_k` (row `r`) in one pass.
//!
//! **Integrated marginals** ([`ln_marginals`], MATH.md section 6). With scale
//! vector `d` and `E = F diag(d)`, the lower triangle of `F E'` is the
//! bordered matrix
//!
//! ```text
//! [ R D R'   R D b ]            M = I_r + R D R' = L L',   w = L^-1 R D b,
//! [ b'D R'   b'D b ]  (+ I_r):  Cholesky of the bordered matrix has last row w'
//!                               and last pivot b'D b - ||w||^2 = b'(D^-1 + X'X)^-1 b,
//! ```
//!
//! by Sylvester's identity and Woodbury (same formulas as
//! `gauss::LowRankFactor`), so
//!
//! ```text
//! log N(Y | 0, s2 (I + X D X')) = -n/2 log(2 pi s2) - 1/2 log det M
//!                                 - (Y'Y - b'(D^-1 + X'X)^-1 b) / (2 s2).
//! ```
//!
//! The Gram block costs `r^2 p / 2` multiply-adds (lower tiles only, written
//! packed tile by tile with `I_r` added on the way; features at which a tile
//! of `F` is zero are skipped) and the blocked Cholesky
//! ([`cholesky_bordered`]) `r^3 / 6`, its panel updates by the same register
//! block and its column steps in registers.

use super::gauss::LnProd;
use crate::error::{DpmmError, Result};

/// Rows per tile (and columns per register block).
pub(crate) const TW: usize = 8;

/// Eight lanes.
type Lane = [f64; TW];

/// Tiles of the augmented factor of a trajectory of rank `r`.
#[must_use]
pub(crate) fn n_tiles(r: usize) -> usize {
    (r + 1).div_ceil(TW)
}

/// Append the tiles of `[rows; b']` (`rows`: `r x p` row-major) to `out`.
pub(crate) fn push_tiles(rows: &[f64], b: &[f64], r: usize, p: usize, out: &mut Vec<f64>) {
    let base = out.len();
    out.resize(base + n_tiles(r) * p * TW, 0.0);
    for t in 0..=r {
        let src = if t < r { &rows[t * p..(t + 1) * p] } else { b };
        let (tile, lane) = (t / TW, t % TW);
        for (j, &v) in src.iter().enumerate() {
            out[base + (tile * p + j) * TW + lane] = v;
        }
    }
}

/// One trajectory's tiles (rank `r`, `p` features) with `Y'Y` and `n`: all
/// that its likelihoods and integrated marginals read.
#[derive(Debug, Clone, Copy)]
pub(crate) struct ItemTiles<'a> {
    pub(crate) tiles: &'a [f64],
    pub(crate) r: usize,
    pub(crate) p: usize,
    pub(crate) yty: f64,
    pub(crate) n: usize,
}

/// The register block: `acc[n][c][l] = sum_{j < nj} a[n ts + j lda + l] b[j ldb + c]`
/// for `NT` tiles of eight rows of `a` (tile stride `ts`, feature stride
/// `lda`) against eight columns of `b` (feature stride `ldb`).
#[inline(always)]
pub(crate) fn block<const NT: usize>(
    a: &[f64],
    ts: usize,
    lda: usize,
    b: &[f64],
    ldb: usize,
    nj: usize,
) -> [[Lane; TW]; NT] {
    let mut acc = [[[0.0; TW]; TW]; NT];
    if nj == 0 {
        return acc;
    }
    assert!(a.len() >= (NT - 1) * ts + (nj - 1) * lda + TW && b.len() >= (nj - 1) * ldb + TW);
    for j in 0..nj {
        let bj: &Lane = b[j * ldb..j * ldb + TW].try_into().expect("lane");
        for (n, acc_n) in acc.iter_mut().enumerate() {
            let o = n * ts + j * lda;
            let x: &Lane = a[o..o + TW].try_into().expect("lane");
            for (acc_c, &bc) in acc_n.iter_mut().zip(bj) {
                for (v, &xl) in acc_c.iter_mut().zip(x) {
                    *v = xl.mul_add(bc, *v);
                }
            }
        }
    }
    acc
}

/// `quad[c] = ||R b_c||^2` and `lin[c] = X'Y . b_c` for the `kp` columns of
/// `bpack` (`p x kp` row-major, `kp` a multiple of [`TW`]) from one
/// trajectory's tiles (rank `r`).
#[inline(always)]
pub(crate) fn quad_lin(
    tiles: &[f64],
    r: usize,
    p: usize,
    bpack: &[f64],
    kp: usize,
    quad: &mut [f64],
    lin: &mut [f64],
) {
    let nt = n_tiles(r);
    let ts = p * TW;
    for cb in 0..kp / TW {
        let b = &bpack[cb * TW..];
        let mut sq = [[0.0; TW]; TW];
        let mut t = 0;
        while t < nt {
            if t + 1 < nt {
                let acc = block::<2>(&tiles[t * ts..], ts, TW, b, kp, p);
                for (n, acc_n) in acc.iter().enumerate() {
                    accumulate_tile(t + n, r, acc_n, &mut sq, &mut lin[cb * TW..]);
                }
                t += 2;
            } else {
                let acc = block::<1>(&tiles[t * ts..], ts, TW, b, kp, p);
                accumulate_tile(t, r, &acc[0], &mut sq, &mut lin[cb * TW..]);
                t += 1;
            }
        }
        for (q, s) in quad[cb * TW..(cb + 1) * TW].iter_mut().zip(&sq) {
            *q = s.iter().sum();
        }
    }
}

/// Add the squares of rows `< r` of tile `tile` to `sq` and read row `r`
/// (the `b'b_c` row) into `lin`.
#[inline(always)]
fn accumulate_tile(tile: usize, r: usize, acc: &[Lane; TW], sq: &mut [Lane; TW], lin: &mut [f64]) {
    let w: Lane = std::array::from_fn(|l| if tile * TW + l < r { 1.0 } else { 0.0 });
    for (s, a) in sq.iter_mut().zip(acc) {
        for ((sl, &al), &wl) in s.iter_mut().zip(a).zip(&w) {
            *sl = (al * wl).mul_add(al, *sl);
        }
    }
    if r / TW == tile {
        for (o, a) in lin[..TW].iter_mut().zip(acc) {
            *o = a[r % TW];
        }
    }
}

/// `(quad, lin)` of [`quad_lin`] for a single coefficient vector `b`
/// (`p` values): one accumulator per tile.
#[inline(always)]
pub(crate) fn quad_lin_one(tiles: &[f64], r: usize, p: usize, b: &[f64]) -> (f64, f64) {
    let nt = n_tiles(r);
    let ts = p * TW;
    let (mut quad, mut lin) = (0.0, 0.0);
    for (t, tile) in tiles[..nt * ts].chunks_exact(ts).enumerate() {
        let mut acc = [0.0; TW];
        for (x, &bj) in tile.chunks_exact(TW).zip(b) {
            for (v, &xl) in acc.iter_mut().zip(x) {
                *v = xl.mul_add(bj, *v);
            }
        }
        for (l, &v) in acc.iter().enumerate() {
            let row = t * TW + l;
            if row < r {
                quad += v * v;
            } else if row == r {
                lin = v;
            }
        }
    }
    (quad, lin)
}

/// Buffers of [`ln_marginals`] (grown on demand, never shrunk).
#[derive(Debug, Clone, Default)]
pub(crate) struct BatchWork {
    e: Vec<f64>,
    m: Vec<f64>,
    /// [`leading_zeros`] of the trajectory's tiles.
    lz: Vec<usize>,
}

/// `log N(Y | 0, s2_a (I + X D_a X'))` for `a in 0..k` (module formula) for
/// one trajectory, with the `k` scale vectors back to back in `scales`
/// (`k x p`, all finite and `> 0`) and `noise[a] = s2_a`.
pub(crate) fn ln_marginals(
    item: ItemTiles<'_>,
    scales: &[f64],
    noise: &[f64],
    out: &mut [f64],
    ws: &mut BatchWork,
) -> Result<()> {
    // compile the loops below for the best instruction set found at run time
    pulp::Arch::new().dispatch(Marginals {
        item,
        scales,
        noise,
        out,
        ws,
    })
}

/// The arguments of [`ln_marginals`], for [`pulp::WithSimd`].
struct Marginals<'a> {
    item: ItemTiles<'a>,
    scales: &'a [f64],
    noise: &'a [f64],
    out: &'a mut [f64],
    ws: &'a mut BatchWork,
}

impl pulp::WithSimd for Marginals<'_> {
    type Output = Result<()>;
    #[inline(always)]
    fn with_simd<S: pulp::Simd>(self, simd: S) -> Result<()> {
        let Self {
            item,
            scales,
            noise,
            out,
            ws,
        } = self;
        let ItemTiles {
            tiles,
            r,
            p,
            yty,
            n,
        } = item;
        let nt = n_tiles(r);
        let ts = p * TW;
        let ln_2pi = (2.0 * std::f64::consts::PI).ln();
        grow(&mut ws.e, ts);
        let lay = Layout::packed();
        let mm = lay.size(nt);
        grow(&mut ws.m, mm);
        leading_zeros(tiles, r, p, &mut ws.lz);
        for (a, (d, &s2)) in scales.chunks_exact(p).zip(noise).enumerate() {
            let m = &mut ws.m[..mm];
            gram_lower(simd, tiles, &ws.lz, d, r, p, &mut ws.e[..ts], m);
            let (ln_det, schur) = cholesky_tiles(simd, m, lay, r)?;
            let quad = (yty - schur).max(0.0);
            out[a] = -0.5 * n as f64 * (ln_2pi + s2.ln()) - 0.5 * ln_det - quad / (2.0 * s2);
        }
        Ok(())
    }
}

/// Where the lower tiles of a matrix with tiles of [`TW`] rows live: entry
/// `(i, j)`, `i >= 8 floor(j / 8)`, at `base(i / 8) + j cs + i % 8`. Both
/// layouts stream a row of tiles as `TW`-vectors `cs` apart, which is what
/// the register block reads.
#[derive(Debug, Clone, Copy)]
struct Layout {
    /// Column stride.
    cs: usize,
    /// Row tiles packed back to back (tile row `t` holds `t + 1` tiles)
    /// instead of column-major with leading dimension `cs`.
    packed: bool,
}

impl Layout {
    /// Column-major with leading dimension `ld`.
    fn column_major(ld: usize) -> Self {
        Self {
            cs: ld,
            packed: false,
        }
    }

    /// Lower tiles only, row tile by row tile, each tile column by column.
    fn packed() -> Self {
        Self {
            cs: TW,
            packed: true,
        }
    }

    /// Offset of row tile `t`.
    #[inline(always)]
    fn base(self, t: usize) -> usize {
        if self.packed {
            TW * TW * t * (t + 1) / 2
        } else {
            TW * t
        }
    }

    /// Values of a packed matrix of `nt` row tiles.
    fn size(self, nt: usize) -> usize {
        self.base(nt)
    }

    /// Offset of column `c` of tile `(t, u)`.
    #[inline(always)]
    fn col(self, t: usize, u: usize, c: usize) -> usize {
        self.base(t) + (u * TW + c) * self.cs
    }
}

/// `e = f diag(d)` for tiles `f` (`E` of the module formula), with explicit
/// vectors: a loop the compiler may vectorise across features would gather.
#[inline(always)]
fn scale_features<S: pulp::Simd>(simd: S, f: &[f64], d: &[f64], e: &mut [f64]) {
    let per = TW / S::F64_LANES;
    let (fv, _) = S::as_simd_f64s(f);
    let (ev, _) = S::as_mut_simd_f64s(e);
    for (ej, (fj, &dj)) in ev
        .chunks_exact_mut(per)
        .zip(fv.chunks_exact(per).zip(d.iter().cycle()))
    {
        let dv = simd.splat_f64s(dj);
        for (o, &x) in ej.iter_mut().zip(fj) {
            *o = simd.mul_f64s(x, dv);
        }
    }
}

/// `lz[t]` = the number of leading features `j` at which all rows of tile
/// `t` are zero (all `nt` tiles; `p` for an all-zero tile).
fn leading_zeros(tiles: &[f64], r: usize, p: usize, lz: &mut Vec<usize>) {
    let ts = p * TW;
    lz.clear();
    lz.extend(tiles[..n_tiles(r) * ts].chunks_exact(ts).map(|tile| {
        tile.chunks_exact(TW)
            .take_while(|x| x.iter().all(|&v| v == 0.0))
            .count()
    }));
}

/// The lower tiles of `I_r + F E'`, `E = F diag(d)`, into `m` (packed
/// [`Layout`], `n_tiles(r)` row tiles). Tile `u` of `E` is formed in `e`
/// (`8 p` values) just before it is used, against up to three tiles of
/// `F` at a time (24 accumulators). Features at which one side of a
/// block is zero (`lz` of [`leading_zeros`]) are skipped: with an
/// upper-trapezoidal `R` (`R[i, j] = 0` for `j < i`, e.g. from a QR) block
/// `(t, u)` only needs features `j >= 8 t`.
#[inline(always)]
#[allow(clippy::too_many_arguments)]
fn gram_lower<S: pulp::Simd>(
    simd: S,
    tiles: &[f64],
    lz: &[usize],
    d: &[f64],
    r: usize,
    p: usize,
    e: &mut [f64],
    m: &mut [f64],
) {
    let nt = n_tiles(r);
    let ts = p * TW;
    let lay = Layout::packed();
    for u in 0..nt {
        scale_features(simd, &tiles[u * ts..(u + 1) * ts], d, e);
        let b = &*e;
        let mut t = u;
        while t < nt {
            if t + 2 < nt {
                let j0 = lz[t].min(lz[t + 1]).min(lz[t + 2]).max(lz[u]);
                let (a, b) = (&tiles[t * ts + j0 * TW..], &b[j0 * TW..]);
                let acc = block_s::<S, 3>(simd, a, ts, TW, b, TW, p - j0);
                write_tiles(&acc, t, u, r, lay, m);
                t += 3;
            } else if t + 1 < nt {
                let j0 = lz[t].min(lz[t + 1]).max(lz[u]);
                let (a, b) = (&tiles[t * ts + j0 * TW..], &b[j0 * TW..]);
                let acc = block_s::<S, 2>(simd, a, ts, TW, b, TW, p - j0);
                write_tiles(&acc, t, u, r, lay, m);
                t += 2;
            } else {
                let j0 = lz[t].max(lz[u]);
                let (a, b) = (&tiles[t * ts + j0 * TW..], &b[j0 * TW..]);
                let acc = block_s::<S, 1>(simd, a, ts, TW, b, TW, p - j0);
                write_tiles(&acc, t, u, r, lay, m);
                t += 1;
            }
        }
    }
}

/// Tiles `(t + n, u)` of `m` = `acc[n]`, plus `I_r` on the diagonal tile.
#[inline(always)]
fn write_tiles<const NT: usize>(
    acc: &[[Lane; TW]; NT],
    t: usize,
    u: usize,
    r: usize,
    lay: Layout,
    m: &mut [f64],
) {
    for (n, acc_n) in acc.iter().enumerate() {
        for (c, lane) in acc_n.iter().enumerate() {
            let o = lay.col(t + n, u, c);
            let dst: &mut Lane = (&mut m[o..o + TW]).try_into().expect("lane");
            *dst = *lane;
            if t + n == u && u * TW + c < r {
                dst[c] += 1.0;
            }
        }
    }
}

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
fn cholesky_tiles<S: pulp::Simd>(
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

/// `acc -= x b` on eight lanes.
#[inline(always)]
fn fnma<S: pulp::Simd>(simd: S, acc: &mut Lane, x: &Lane, b: f64) {
    let bv = simd.splat_f64s(b);
    let (av, _) = S::as_mut_simd_f64s(acc);
    let (xv, _) = S::as_simd_f64s(x);
    for (a, &x) in av.iter_mut().zip(xv) {
        *a = simd.negate_mul_add_f64s(x, bv, *a);
    }
}

/// `acc *= b` on eight lanes.
#[inline(always)]
fn scale<S: pulp::Simd>(simd: S, acc: &mut Lane, b: f64) {
    let bv = simd.splat_f64s(b);
    let (av, _) = S::as_mut_simd_f64s(acc);
    for a in av {
        *a = simd.mul_f64s(*a, bv);
    }
}

/// [`block`] with explicit vectors (the compiler does not always vectorise
/// the single-tile case by itself).
#[inline(always)]
fn block_s<S: pulp::Simd, const NT: usize>(
    simd: S,
    a: &[f64],
    ts: usize,
    lda: usize,
    b: &[f64],
    ldb: usize,
    nj: usize,
) -> [[Lane; TW]; NT] {
    let mut acc = [[[0.0; TW]; TW]; NT];
    if nj == 0 {
        return acc;
    }
    assert!(a.len() >= (NT - 1) * ts + (nj - 1) * lda + TW && b.len() >= (nj - 1) * ldb + TW);
    for j in 0..nj {
        let bj: &Lane = b[j * ldb..j * ldb + TW].try_into().expect("lane");
        for (n, acc_n) in acc.iter_mut().enumerate() {
            let o = n * ts + j * lda;
            let (x, _) = S::as_simd_f64s(&a[o..o + TW]);
            for (acc_c, &bc) in acc_n.iter_mut().zip(bj) {
                let bv = simd.splat_f64s(bc);
                let (av, _) = S::as_mut_simd_f64s(acc_c);
                for (v, &xl) in av.iter_mut().zip(x) {
                    *v = simd.mul_add_f64s(xl, bv, *v);
                }
            }
        }
    }
    acc
}

/// Tiles `(t + n, u)`, `n < NT`, of `m` minus all earlier columns,
/// `M[., 8u + c] - sum_{j < 8u} L[., j] L[8u + c, j]`: the register block
/// subtracting from the freshly loaded tiles.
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

fn grow(v: &mut Vec<f64>, n: usize) {
    if v.len() < n {
        v.resize(n, 0.0);
    }
}

#[cfg(test)]
mod tests {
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
            quad_lin(&tiles, n, p, &bpack, k, &mut quad, &mut lin);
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
}

#[cfg(test)]
mod timing {
    use super::*;

    /// Microseconds per call of one batch of `reps` calls.
    fn batch_us(reps: usize, f: &mut impl FnMut()) -> f64 {
        let t0 = std::time::Instant::now();
        for _ in 0..reps {
            f();
        }
        t0.elapsed().as_secs_f64() / reps as f64 * 1e6
    }

    /// Prints min and median over 31 batches of `reps` calls (the host is
    /// noisy: compare variants in one process, alternating, not across
    /// runs).
    fn report(name: &str, reps: usize, mut f: impl FnMut()) {
        let mut t: Vec<f64> = (0..31).map(|_| batch_us(reps, &mut f)).collect();
        t.sort_by(f64::total_cmp);
        eprintln!("{name}: min {:.2} med {:.2} us", t[0], t[t.len() / 2]);
    }

    struct Gram<'a>(
        &'a [f64],
        &'a [usize],
        &'a [f64],
        usize,
        usize,
        &'a mut [f64],
        &'a mut [f64],
    );
    impl pulp::WithSimd for Gram<'_> {
        type Output = ();
        #[inline(always)]
        fn with_simd<S: pulp::Simd>(self, simd: S) {
            let Self(tiles, lz, d, r, p, e, m) = self;
            gram_lower(simd, tiles, lz, d, r, p, e, m);
        }
    }
    struct Chol<'a>(&'a mut [f64], usize);
    impl pulp::WithSimd for Chol<'_> {
        type Output = Result<(f64, f64)>;
        #[inline(always)]
        fn with_simd<S: pulp::Simd>(self, simd: S) -> Self::Output {
            cholesky_tiles(simd, self.0, Layout::packed(), self.1)
        }
    }
    struct Quad<'a>(
        &'a [f64],
        usize,
        usize,
        &'a [f64],
        &'a mut [f64],
        &'a mut [f64],
    );
    impl pulp::WithSimd for Quad<'_> {
        type Output = ();
        #[inline(always)]
        fn with_simd<S: pulp::Simd>(self, _simd: S) {
            let kp = self.4.len();
            quad_lin(self.0, self.1, self.2, self.3, kp, self.4, self.5);
        }
    }

    /// Per-call cost of the kernels at the benchmark size (r = 44, p = 71):
    /// `cargo test --release -p dpmm-core --lib batch_kernel_timing -- --ignored --nocapture`.
    #[test]
    #[ignore = "timing"]
    fn batch_kernel_timing() {
        let (r, p) = (44, 71);
        let rows: Vec<f64> = (0..r * p)
            .map(|v| ((v * 37) % 101) as f64 / 50.0 - 1.0)
            .collect();
        let b: Vec<f64> = (0..p).map(|v| v as f64 / 10.0).collect();
        let mut tiles = Vec::new();
        push_tiles(&rows, &b, r, p, &mut tiles);
        let scales: Vec<f64> = (0..3 * p).map(|v| 0.2 + (v % 7) as f64 * 0.3).collect();
        let noise = [0.4, 0.9, 2.5];
        let item = ItemTiles {
            tiles: &tiles,
            r,
            p,
            yty: 1e3,
            n: 44,
        };
        let mut out = [0.0; 3];
        let mut ws = BatchWork::default();
        report("ln_marginals, 3 auxiliaries (divide by 3)", 2000, || {
            ln_marginals(item, &scales, &noise, &mut out, &mut ws).unwrap();
        });
        let nt = n_tiles(r);
        let d = vec![0.5; p];
        let mut e = vec![0.0; p * TW];
        let mut m = vec![0.0; Layout::packed().size(nt)];
        let mut lz = Vec::new();
        leading_zeros(&tiles, r, p, &mut lz);
        report("gram_lower", 2000, || {
            pulp::Arch::new().dispatch(Gram(&tiles, &lz, &d, r, p, &mut e, &mut m));
        });
        // the same with an upper-trapezoidal R (row i zero before feature i)
        let tri: Vec<f64> = (0..r * p)
            .map(|v| if v % p < v / p { 0.0 } else { rows[v] })
            .collect();
        let mut tiles_tri = Vec::new();
        push_tiles(&tri, &b, r, p, &mut tiles_tri);
        let mut lz_tri = Vec::new();
        leading_zeros(&tiles_tri, r, p, &mut lz_tri);
        let mut m_tri = m.clone();
        report("gram_lower, upper-trapezoidal R", 2000, || {
            pulp::Arch::new().dispatch(Gram(&tiles_tri, &lz_tri, &d, r, p, &mut e, &mut m_tri));
        });
        let m0 = m.clone();
        report("copy (subtract below)", 2000, || m.copy_from_slice(&m0));
        report("copy + cholesky", 2000, || {
            m.copy_from_slice(&m0);
            pulp::Arch::new().dispatch(Chol(&mut m, r)).unwrap();
        });
        let bpack: Vec<f64> = (0..p * 32)
            .map(|v| ((v * 7) % 13) as f64 / 6.0 - 1.0)
            .collect();
        let (mut quad, mut lin) = (vec![0.0; 32], vec![0.0; 32]);
        report("quad_lin, 32 columns", 2000, || {
            pulp::Arch::new().dispatch(Quad(&tiles, r, p, &bpack, &mut quad, &mut lin));
        });
        let x =
            nalgebra::DMatrix::from_fn(200, p, |i, j| ((i * 31 + j * 17) % 23) as f64 / 11.0 - 1.0);
        let y = nalgebra::DVector::from_fn(200, |i, _| (i % 7) as f64 / 3.0);
        let st = crate::data::LinearSystem::new("t", y, x)
            .unwrap()
            .suff_stats();
        let tau2 = vec![0.7; p];
        let mut f = crate::sparse::gauss::GaussFactor::new(p);
        report("GaussFactor::factor, p = 71", 2000, || {
            f.factor(&st, &tau2).unwrap();
        });
    }
}

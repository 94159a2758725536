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
//! The Gram block costs `r^2 p / 2` multiply-adds (lower tiles only) and the
//! blocked Cholesky ([`cholesky_bordered`]) `r^3 / 6`, its panel updates by
//! the same register block.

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
        let (ts, ld) = (p * TW, nt * TW);
        let ln_2pi = (2.0 * std::f64::consts::PI).ln();
        grow(&mut ws.e, ts);
        let mm = ld * ld;
        grow(&mut ws.m, GROUP * mm);
        let k = noise.len();
        let mut a0 = 0;
        while a0 < k {
            let g = (k - a0).min(GROUP);
            for (a, m) in ws.m.chunks_exact_mut(mm).take(g).enumerate() {
                let d = &scales[(a0 + a) * p..(a0 + a + 1) * p];
                gram_lower(simd, tiles, d, nt, p, &mut ws.e[..ts], m);
                for u in 0..r {
                    m[u * ld + u] += 1.0;
                }
            }
            let mut res = [(0.0, 0.0); GROUP];
            cholesky_bordered(&mut ws.m[..g * mm], ld, r, &mut res[..g])?;
            for (a, &(ln_det, schur)) in res[..g].iter().enumerate() {
                let s2 = noise[a0 + a];
                let quad = (yty - schur).max(0.0);
                out[a0 + a] =
                    -0.5 * n as f64 * (ln_2pi + s2.ln()) - 0.5 * ln_det - quad / (2.0 * s2);
            }
            a0 += g;
        }
        Ok(())
    }
}

/// Matrices factored in lockstep by [`cholesky_bordered`].
const GROUP: usize = 4;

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

/// The lower tiles of `F E'`, `E = F diag(d)`, into `m` (column-major,
/// leading dimension `8 nt`): column `u`, rows `t >= 8 floor(u / 8)`. Tile
/// `u` of `E` is formed in `e` (`8 p` values) just before it is used.
#[inline(always)]
fn gram_lower<S: pulp::Simd>(
    simd: S,
    tiles: &[f64],
    d: &[f64],
    nt: usize,
    p: usize,
    e: &mut [f64],
    m: &mut [f64],
) {
    let (ts, ld) = (p * TW, nt * TW);
    for u in 0..nt {
        scale_features(simd, &tiles[u * ts..(u + 1) * ts], d, e);
        let b = &*e;
        let mut t = u;
        while t < nt {
            if t + 1 < nt {
                let acc = block::<2>(&tiles[t * ts..], ts, TW, b, TW, p);
                write_tiles(&acc, t, u, ld, m, false);
                t += 2;
            } else {
                let acc = block::<1>(&tiles[t * ts..], ts, TW, b, TW, p);
                write_tiles(&acc, t, u, ld, m, false);
                t += 1;
            }
        }
    }
}

/// `M[rows of tile t + n, column 8 u + c] = acc[n][c]`, or `-=` with
/// `subtract`.
#[inline(always)]
fn write_tiles<const NT: usize>(
    acc: &[[Lane; TW]; NT],
    t: usize,
    u: usize,
    ld: usize,
    m: &mut [f64],
    subtract: bool,
) {
    for (n, acc_n) in acc.iter().enumerate() {
        for (c, lane) in acc_n.iter().enumerate() {
            let o = (u * TW + c) * ld + (t + n) * TW;
            let dst = &mut m[o..o + TW];
            if subtract {
                for (x, &v) in dst.iter_mut().zip(lane) {
                    *x -= v;
                }
            } else {
                dst.copy_from_slice(lane);
            }
        }
    }
}

/// Cholesky of the leading `r x r` block of each symmetric matrix in `ms`
/// (`res.len() <= GROUP` matrices back to back, column-major, leading
/// dimension `ld`, a multiple of [`TW`]; lower triangle read; rows `>= r +
/// 1` zero), bordered by row/column `r`: `res[a] = (log det M_r, m_rr -
/// ||L^-1 m_r||^2)` of matrix `a`. Blocked by panels of eight columns: each
/// panel is first updated by all earlier columns with the register block,
/// then factored column by column; the matrices advance in lockstep so that
/// their (latency-bound) column steps overlap.
#[inline(always)]
pub(crate) fn cholesky_bordered(
    ms: &mut [f64],
    ld: usize,
    r: usize,
    res: &mut [(f64, f64)],
) -> Result<()> {
    let g = res.len();
    let mm = ld * ld;
    let mut ln_det = [LnProd::new(); GROUP];
    let np = ld / TW;
    for kb in 0..np {
        let k0 = kb * TW;
        if k0 > r {
            break;
        }
        // panel update: M[t, k0 + c] -= sum_{j < k0} L[t, j] L[k0 + c, j], t >= k0
        if k0 > 0 {
            for m in ms.chunks_exact_mut(mm).take(g) {
                let mut t = kb;
                while t < np {
                    if t + 1 < np {
                        let acc = block::<2>(&m[t * TW..], TW, ld, &m[k0..], ld, k0);
                        write_tiles(&acc, t, kb, ld, m, true);
                        t += 2;
                    } else {
                        let acc = block::<1>(&m[t * TW..], TW, ld, &m[k0..], ld, k0);
                        write_tiles(&acc, t, kb, ld, m, true);
                        t += 1;
                    }
                }
            }
        }
        // factor the panel's columns < r (the border column r only receives
        // updates), on whole tiles of rows from k0: entries above the
        // diagonal in the panel's first tile are overwritten with values
        // that are never read
        for c in 0..TW {
            let col = k0 + c;
            if col >= r {
                break;
            }
            for (m, lp) in ms.chunks_exact_mut(mm).zip(ln_det.iter_mut()).take(g) {
                let d = m[col * ld + col];
                if !(d > 0.0 && d.is_finite()) {
                    return Err(DpmmError::NotPositiveDefinite {
                        context: "Gaussian precision (X'X + diag(tau2)^-1, or I + R D R')".into(),
                        jitter: 0.0,
                    });
                }
                lp.push(d);
                let inv = 1.0 / d.sqrt();
                for v in &mut m[col * ld + k0..(col + 1) * ld] {
                    *v *= inv;
                }
                let (head, tail) = m.split_at_mut((col + 1) * ld);
                let src = &head[col * ld + k0..];
                for (c2, dst) in tail.chunks_exact_mut(ld).take(TW - 1 - c).enumerate() {
                    let col2 = col + 1 + c2;
                    if col2 > r {
                        break;
                    }
                    let l = src[col2 - k0];
                    for (x, &y) in dst[k0..].iter_mut().zip(src) {
                        *x = (-l).mul_add(y, *x);
                    }
                }
            }
        }
    }
    for ((o, m), lp) in res.iter_mut().zip(ms.chunks_exact(mm)).zip(&ln_det) {
        *o = (lp.finish(), m[r * ld + r]);
    }
    Ok(())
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
    /// tile remainder (r + 1 from 2 to 46) and with `n < p` and `n >= p`.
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
            let mut tiles = Vec::new();
            push_tiles(&rows, s.xty.as_slice(), n, p, &mut tiles);
            let scales: Vec<f64> = (0..5 * p).map(|v| 0.2 + (v % 7) as f64 * 0.3).collect();
            let noise = [0.4, 0.9, 2.5, 1.1, 0.05];
            let mut out = [0.0; 5];
            let mut ws = BatchWork::default();
            let item = ItemTiles {
                tiles: &tiles,
                r: n,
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
                    "n {n} p {p} aux {a}: {} vs {want}",
                    out[a]
                );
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

    /// Minimum over 15 batches of `reps` calls, in microseconds per call.
    fn min_us(reps: usize, mut f: impl FnMut()) -> f64 {
        (0..15)
            .map(|_| {
                let t0 = std::time::Instant::now();
                for _ in 0..reps {
                    f();
                }
                t0.elapsed().as_secs_f64() / reps as f64 * 1e6
            })
            .fold(f64::INFINITY, f64::min)
    }

    struct Gram<'a>(
        &'a [f64],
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
            gram_lower(simd, self.0, self.1, self.2, self.3, self.4, self.5);
        }
    }
    struct Chol<'a>(&'a mut [f64], usize, usize);
    impl pulp::WithSimd for Chol<'_> {
        type Output = Result<(f64, f64)>;
        #[inline(always)]
        fn with_simd<S: pulp::Simd>(self, _simd: S) -> Self::Output {
            let mut res = [(0.0, 0.0)];
            cholesky_bordered(self.0, self.1, self.2, &mut res)?;
            Ok(res[0])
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
        let mut out = [0.0; 3];
        let mut ws = BatchWork::default();
        let per = min_us(2000, || {
            let item = ItemTiles {
                tiles: &tiles,
                r,
                p,
                yty: 1e3,
                n: 44,
            };
            ln_marginals(item, &scales, &noise, &mut out, &mut ws).unwrap();
        }) / 3.0;
        eprintln!("ln_marginals: {per:.2} us per auxiliary ({out:?})");
        let nt = n_tiles(r);
        let ld = nt * TW;
        let d = vec![0.5; p];
        let mut e = vec![0.0; p * TW];
        let mut m = vec![0.0; ld * ld];
        let per_g = min_us(2000, || {
            pulp::Arch::new().dispatch(Gram(&tiles, &d, nt, p, &mut e, &mut m));
        });
        eprintln!("gram_lower: {per_g:.2} us");
        for u in 0..r {
            m[u * ld + u] += 1.0;
        }
        let m0 = m.clone();
        let per_copy = min_us(2000, || m.copy_from_slice(&m0));
        let per_c = min_us(2000, || {
            m.copy_from_slice(&m0);
            pulp::Arch::new().dispatch(Chol(&mut m, ld, r)).unwrap();
        });
        eprintln!(
            "cholesky_bordered: {:.2} us (copy {per_copy:.2} us)",
            per_c - per_copy
        );
        let per_gc = min_us(2000, || {
            pulp::Arch::new().dispatch(Gram(&tiles, &d, nt, p, &mut e, &mut m));
            for u in 0..r {
                m[u * ld + u] += 1.0;
            }
            pulp::Arch::new().dispatch(Chol(&mut m, ld, r)).unwrap();
        });
        eprintln!("gram + cholesky in sequence: {per_gc:.2} us");
        let bpack: Vec<f64> = (0..p * 32)
            .map(|v| ((v * 7) % 13) as f64 / 6.0 - 1.0)
            .collect();
        let (mut quad, mut lin) = (vec![0.0; 32], vec![0.0; 32]);
        let per_q = min_us(2000, || {
            pulp::Arch::new().dispatch(Quad(&tiles, r, p, &bpack, &mut quad, &mut lin));
        });
        eprintln!("quad_lin, 32 columns: {per_q:.2} us");
        let x =
            nalgebra::DMatrix::from_fn(200, p, |i, j| ((i * 31 + j * 17) % 23) as f64 / 11.0 - 1.0);
        let y = nalgebra::DVector::from_fn(200, |i, _| (i % 7) as f64 / 3.0);
        let st = crate::data::LinearSystem::new("t", y, x)
            .unwrap()
            .suff_stats();
        let tau2 = vec![0.7; p];
        let mut f = crate::sparse::gauss::GaussFactor::new(p);
        let per_f = min_us(2000, || f.factor(&st, &tau2).unwrap());
        eprintln!("GaussFactor::factor, p = {p}: {per_f:.2} us");
    }
}

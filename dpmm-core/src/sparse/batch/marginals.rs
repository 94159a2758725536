//! Integrated marginals of auxiliary components ([`ln_marginals`], MATH.md
//! section 6): the lower tiles of `F diag(d) F'` plus `I_r` (the Gram),
//! then the bordered Cholesky.

use super::cholesky::cholesky_tiles;
use super::*;
use crate::error::Result;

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
pub(super) fn leading_zeros(tiles: &[f64], r: usize, p: usize, lz: &mut Vec<usize>) {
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
pub(super) fn gram_lower<S: pulp::Simd>(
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
                let acc = block::<S, 3>(simd, a, ts, TW, b, TW, p - j0);
                write_tiles(&acc, t, u, r, lay, m);
                t += 3;
            } else if t + 1 < nt {
                let j0 = lz[t].min(lz[t + 1]).max(lz[u]);
                let (a, b) = (&tiles[t * ts + j0 * TW..], &b[j0 * TW..]);
                let acc = block::<S, 2>(simd, a, ts, TW, b, TW, p - j0);
                write_tiles(&acc, t, u, r, lay, m);
                t += 2;
            } else {
                let j0 = lz[t].max(lz[u]);
                let (a, b) = (&tiles[t * ts + j0 * TW..], &b[j0 * TW..]);
                let acc = block::<S, 1>(simd, a, ts, TW, b, TW, p - j0);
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

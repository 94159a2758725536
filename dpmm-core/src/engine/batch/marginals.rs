//! Integrated marginals of auxiliary components ([`ln_marginals`], MATH.md
//! section 6): the lower tiles of `I_r + R diag(d) R'` (the Gram) bordered
//! by `c` and `c'c`, then the bordered Cholesky.

use super::cholesky::cholesky_tiles;
use super::*;
use crate::error::Result;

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
        let r = item.r;
        let ts = item.p * TW;
        let ln_2pi = (2.0 * std::f64::consts::PI).ln();
        grow(&mut ws.e, ts);
        let lay = Layout::packed();
        let mm = lay.size(n_tiles(r));
        grow(&mut ws.m, mm);
        for (a, (d, &s2)) in scales.chunks_exact(item.p).zip(noise).enumerate() {
            let m = &mut ws.m[..mm];
            gram_lower(simd, &item, d, &mut ws.e[..ts], m);
            write_border(&item, lay, m);
            let (ln_det, schur) = cholesky_tiles(simd, m, lay, r)?;
            let quad = (item.yty - schur).max(0.0);
            out[a] = -0.5 * item.n as f64 * (ln_2pi + s2.ln()) - 0.5 * ln_det - quad / (2.0 * s2);
        }
        Ok(())
    }
}

/// Row `r` of the bordered matrix, after [`gram_lower`]: `c'` and the
/// corner `c'c` (the rest of its tile row zeroed first when `r` is a
/// multiple of eight, a row the tiles of `R` do not reach; otherwise the
/// Gram wrote zeros there from the tiles' padding rows). Scalar stores:
/// setting the lanes before the Gram's vector stores measured 20-35% slower
/// in `ln_marginals`.
#[inline(always)]
fn write_border(item: &ItemTiles<'_>, lay: Layout, m: &mut [f64]) {
    let r = item.r;
    let (t, l) = (r / TW, r % TW);
    if l == 0 {
        m[lay.base(t)..lay.size(t + 1)].fill(0.0);
    }
    for (j, &cj) in item.c[..r].iter().enumerate() {
        m[lay.col(t, j / TW, j % TW) + l] = cj;
    }
    m[lay.col(t, t, l) + l] = item.cc;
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

/// The lower tiles of `I_r + R E'`, `E = R diag(d)`, into `m` (packed
/// [`Layout`], the [`r_tiles`] row tiles of `R`). Tile `u` of `E` is formed
/// in `e` (`8 p` values) just before it is used, against up to three tiles
/// of `R` at a time (24 accumulators). Features at which one side of a
/// block is zero (the tiles' leading zeros) are skipped: with an echelon
/// `R` block `(t, u)` only needs features `j >= 8 t`.
#[inline(always)]
pub(super) fn gram_lower<S: pulp::Simd>(
    simd: S,
    item: &ItemTiles<'_>,
    d: &[f64],
    e: &mut [f64],
    m: &mut [f64],
) {
    let ItemTiles {
        tiles, lz, r, p, ..
    } = *item;
    let nt = lz.len();
    let ts = p * TW;
    let lay = Layout::packed();
    for u in 0..nt {
        let ju = lz[u];
        scale_features(
            simd,
            &tiles[u * ts + ju * TW..(u + 1) * ts],
            &d[ju..],
            &mut e[ju * TW..],
        );
        let b = &*e;
        let mut t = u;
        while t < nt {
            if t + 2 < nt {
                let j0 = lz[t].min(lz[t + 1]).min(lz[t + 2]).max(ju);
                let (a, b) = (&tiles[t * ts + j0 * TW..], &b[j0 * TW..]);
                let acc = block::<S, 3>(simd, a, ts, TW, b, TW, p - j0);
                write_tiles(&acc, t, u, r, lay, m);
                t += 3;
            } else if t + 1 < nt {
                let j0 = lz[t].min(lz[t + 1]).max(ju);
                let (a, b) = (&tiles[t * ts + j0 * TW..], &b[j0 * TW..]);
                let acc = block::<S, 2>(simd, a, ts, TW, b, TW, p - j0);
                write_tiles(&acc, t, u, r, lay, m);
                t += 2;
            } else {
                let j0 = lz[t].max(ju);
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

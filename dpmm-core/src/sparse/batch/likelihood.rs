//! Residual sums of squares on row tiles, `||Y - X b_k||^2 = (Y'Y - c'c) +
//! ||R b_k - c||^2`, for blocks of eight clusters ([`rss_block`]) or one
//! ([`rss_one`]), skipping each tile's leading zero features.

use super::{ItemTiles, Lane, TW, block};

/// `rss[k] = ||Y - X b_k||^2` for the `kp` columns `b_k` of `bpack`
/// (`p x kp` row-major, `kp` a multiple of [`TW`]) from one trajectory's
/// tiles.
#[inline(always)]
pub(crate) fn rss_block<S: pulp::Simd>(
    simd: S,
    item: &ItemTiles<'_>,
    bpack: &[f64],
    kp: usize,
    rss: &mut [f64],
) {
    let ItemTiles {
        tiles, lz, c, p, ..
    } = *item;
    let nt = lz.len();
    let ts = p * TW;
    let rss0 = item.rss0();
    for cb in 0..kp / TW {
        let b = &bpack[cb * TW..];
        let mut sq = [[0.0; TW]; TW];
        let mut t = 0;
        while t < nt {
            if t + 1 < nt {
                let j0 = lz[t].min(lz[t + 1]);
                let (a, b) = (&tiles[t * ts + j0 * TW..], &b[j0 * kp..]);
                let acc = block::<S, 2>(simd, a, ts, TW, b, kp, p - j0);
                for (n, acc_n) in acc.iter().enumerate() {
                    add_squares(acc_n, lane(c, t + n), &mut sq);
                }
                t += 2;
            } else {
                let j0 = lz[t];
                let (a, b) = (&tiles[t * ts + j0 * TW..], &b[j0 * kp..]);
                let acc = block::<S, 1>(simd, a, ts, TW, b, kp, p - j0);
                add_squares(&acc[0], lane(c, t), &mut sq);
                t += 1;
            }
        }
        for (q, s) in rss[cb * TW..(cb + 1) * TW].iter_mut().zip(&sq) {
            *q = rss0 + s.iter().sum::<f64>();
        }
    }
}

/// Tile `t`'s eight values of the padded `c`.
#[inline(always)]
fn lane(c: &[f64], t: usize) -> &Lane {
    c[t * TW..(t + 1) * TW].try_into().expect("lane")
}

/// Add the squares of `acc[k] - c` (one tile's rows of `R b_k - c`) to `sq[k]`.
#[inline(always)]
fn add_squares(acc: &[Lane; TW], c: &Lane, sq: &mut [Lane; TW]) {
    for (s, a) in sq.iter_mut().zip(acc) {
        for ((sl, &al), &cl) in s.iter_mut().zip(a).zip(c) {
            let d = al - cl;
            *sl = d.mul_add(d, *sl);
        }
    }
}

/// [`rss_block`] for a single coefficient vector `b` (`p` values): one
/// accumulator per tile.
#[inline(always)]
pub(crate) fn rss_one(item: &ItemTiles<'_>, b: &[f64]) -> f64 {
    let ItemTiles {
        tiles, lz, c, p, ..
    } = *item;
    let ts = p * TW;
    let mut sq = 0.0;
    for (t, (tile, &j0)) in tiles.chunks_exact(ts).zip(lz).enumerate() {
        let mut acc = [0.0; TW];
        for (x, &bj) in tile[j0 * TW..].chunks_exact(TW).zip(&b[j0..]) {
            for (v, &xl) in acc.iter_mut().zip(x) {
                *v = xl.mul_add(bj, *v);
            }
        }
        for (&v, &cl) in acc.iter().zip(lane(c, t)) {
            sq += (v - cl) * (v - cl);
        }
    }
    item.rss0() + sq
}

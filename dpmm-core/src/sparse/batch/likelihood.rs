//! Point likelihood products on row tiles: `||R b_k||^2` and `b'b_k` for
//! blocks of eight clusters ([`quad_lin`]) or one ([`quad_lin_one`]).

use super::{Lane, TW, block, n_tiles};

/// `quad[c] = ||R b_c||^2` and `lin[c] = X'Y . b_c` for the `kp` columns of
/// `bpack` (`p x kp` row-major, `kp` a multiple of [`TW`]) from one
/// trajectory's tiles (rank `r`).
#[allow(clippy::too_many_arguments)]
#[inline(always)]
pub(crate) fn quad_lin<S: pulp::Simd>(
    simd: S,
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
                let acc = block::<S, 2>(simd, &tiles[t * ts..], ts, TW, b, kp, p);
                for (n, acc_n) in acc.iter().enumerate() {
                    accumulate_tile(t + n, r, acc_n, &mut sq, &mut lin[cb * TW..]);
                }
                t += 2;
            } else {
                let acc = block::<S, 1>(simd, &tiles[t * ts..], ts, TW, b, kp, p);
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

//! Residual sums of squares on row tiles, `||Y - X b_k||^2 = (Y'Y - c'c) +
//! ||R b_k - c||^2`, for blocks of eight clusters ([`rss_block`]) or one
//! ([`rss_one`]), skipping each tile's leading zero features, and for a
//! block optionally stopping early once every column's partial sum passes a
//! limit.

use super::{ItemTiles, Lane, TW, block};

/// `rss[k] = ||Y - X b_k||^2` for the eight columns `k` of block `cb` of
/// `bpack` (`p x kp` row-major, `kp` a multiple of [`TW`]; `rss` has `kp`
/// entries) from one trajectory's tiles.
///
/// With `(limits, lower)` (`kp` values each) the block stops early: tile 0
/// first, then two tiles at a time, and once the partial sums of all eight
/// columns exceed their limits the block gets `+inf` in `rss` and the
/// partial sums in `lower`. The partial sums are lower bounds (every tile
/// adds squares), so `+inf` is written only where the exact value exceeds
/// its limit too. Padding columns should have limit `-inf`; a NaN limit
/// keeps the block. `lower` is untouched for a block that is kept.
#[inline(always)]
pub(crate) fn rss_block<S: pulp::Simd>(
    simd: S,
    item: &ItemTiles<'_>,
    bpack: &[f64],
    kp: usize,
    cb: usize,
    limits: Option<(&[f64], &mut [f64])>,
    rss: &mut [f64],
) {
    let nt = item.lz.len();
    let rss0 = item.rss0();
    let total = |s: &Lane| rss0 + s.iter().sum::<f64>();
    let b = &bpack[cb * TW..];
    let cols = cb * TW..(cb + 1) * TW;
    let mut sq = [[0.0; TW]; TW];
    let Some((lim, lower)) = limits else {
        add_tiles(simd, item, b, kp, 0, nt, &mut sq);
        for (q, s) in rss[cols].iter_mut().zip(&sq) {
            *q = total(s);
        }
        return;
    };
    let lim = &lim[cols.clone()];
    let mut t = 0;
    while t < nt {
        let t1 = if t == 0 { 1 } else { (t + 2).min(nt) };
        add_tiles(simd, item, b, kp, t, t1, &mut sq);
        t = t1;
        if t < nt && sq.iter().zip(lim).all(|(s, &l)| total(s) > l) {
            rss[cols.clone()].fill(f64::INFINITY);
            for (lo, s) in lower[cols].iter_mut().zip(&sq) {
                *lo = total(s);
            }
            return;
        }
    }
    for (q, s) in rss[cols].iter_mut().zip(&sq) {
        *q = total(s);
    }
}

/// Add the squares of rows `8 t0..8 t1` of `R b_k - c` (`b` the block's
/// first column in the `p x kp` pack) to `sq[k]`, tiles two at a time.
#[inline(always)]
fn add_tiles<S: pulp::Simd>(
    simd: S,
    item: &ItemTiles<'_>,
    b: &[f64],
    kp: usize,
    t0: usize,
    t1: usize,
    sq: &mut [Lane; TW],
) {
    let ItemTiles {
        tiles, lz, c, p, ..
    } = *item;
    let ts = p * TW;
    let mut t = t0;
    while t < t1 {
        if t + 1 < t1 {
            let j0 = lz[t].min(lz[t + 1]);
            let (a, b) = (&tiles[t * ts + j0 * TW..], &b[j0 * kp..]);
            let acc = block::<S, 2>(simd, a, ts, TW, b, kp, p - j0);
            for (n, acc_n) in acc.iter().enumerate() {
                add_squares(acc_n, lane(c, t + n), sq);
            }
            t += 2;
        } else {
            let j0 = lz[t];
            let (a, b) = (&tiles[t * ts + j0 * TW..], &b[j0 * kp..]);
            let acc = block::<S, 1>(simd, a, ts, TW, b, kp, p - j0);
            add_squares(&acc[0], lane(c, t), sq);
            t += 1;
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

/// [`rss_block`] for a single coefficient vector `b` (`p` values), with the
/// same operations in the same order as one column of it (so the same
/// value, bit for bit): each tile's products summed feature by feature in
/// its own register, up to six tiles at a time, and the tiles' squares
/// added in tile order. Each tile starts at its first nonzero feature when
/// the group's leading zeros increase (an echelon factor), else at the
/// group's first; the zeros a tile holds before its own add exactly `+0`.
#[inline(always)]
pub(crate) fn rss_one<S: pulp::Simd>(simd: S, item: &ItemTiles<'_>, b: &[f64]) -> f64 {
    let ItemTiles { lz, .. } = *item;
    let mut sq: Lane = [0.0; TW];
    let mut t = 0;
    while t < lz.len() {
        let group = (lz.len() - t).min(6);
        match group {
            6 => column_group::<S, 6>(simd, item, b, t, &mut sq),
            5 => column_group::<S, 5>(simd, item, b, t, &mut sq),
            4 => column_group::<S, 4>(simd, item, b, t, &mut sq),
            3 => column_group::<S, 3>(simd, item, b, t, &mut sq),
            2 => column_group::<S, 2>(simd, item, b, t, &mut sq),
            _ => column_group::<S, 1>(simd, item, b, t, &mut sq),
        }
        t += group;
    }
    item.rss0() + sq.iter().sum::<f64>()
}

/// Add the squares of rows `8 t0..8 (t0 + NT)` of `R b - c` to `sq`.
#[inline(always)]
fn column_group<S: pulp::Simd, const NT: usize>(
    simd: S,
    item: &ItemTiles<'_>,
    b: &[f64],
    t0: usize,
    sq: &mut Lane,
) {
    let ItemTiles {
        tiles, lz, c, p, ..
    } = *item;
    let ts = p * TW;
    let lz = &lz[t0..t0 + NT];
    let mut acc = [[0.0; TW]; NT];
    let a = &tiles[t0 * ts..];
    assert!(a.len() >= (NT - 1) * ts + p * TW && b.len() >= p);
    if lz.is_sorted() {
        // phase `n`: features from tile n's first nonzero to tile n + 1's,
        // tiles 0..=n
        for n in 0..NT {
            let (j0, j1) = (lz[n].min(p), lz.get(n + 1).map_or(p, |&z| z.min(p)));
            match n + 1 {
                1 => fma_tiles::<S, NT, 1>(simd, a, ts, b, j0..j1, &mut acc),
                2 => fma_tiles::<S, NT, 2>(simd, a, ts, b, j0..j1, &mut acc),
                3 => fma_tiles::<S, NT, 3>(simd, a, ts, b, j0..j1, &mut acc),
                4 => fma_tiles::<S, NT, 4>(simd, a, ts, b, j0..j1, &mut acc),
                5 => fma_tiles::<S, NT, 5>(simd, a, ts, b, j0..j1, &mut acc),
                _ => fma_tiles::<S, NT, NT>(simd, a, ts, b, j0..j1, &mut acc),
            }
        }
    } else {
        let j0 = lz.iter().copied().min().unwrap_or(p).min(p);
        fma_tiles::<S, NT, NT>(simd, a, ts, b, j0..p, &mut acc);
    }
    for (n, a) in acc.iter().enumerate() {
        for ((s, &v), &cl) in sq.iter_mut().zip(a).zip(lane(c, t0 + n)) {
            let d = v - cl;
            *s = d.mul_add(d, *s);
        }
    }
}

/// `acc[n] += a[n ts + j TW ..][..TW] b[j]` for the first `A` of `NT`
/// tiles and features `js`, feature by feature.
#[inline(always)]
fn fma_tiles<S: pulp::Simd, const NT: usize, const A: usize>(
    simd: S,
    a: &[f64],
    ts: usize,
    b: &[f64],
    js: std::ops::Range<usize>,
    acc: &mut [Lane; NT],
) {
    for j in js {
        let bv = simd.splat_f64s(b[j]);
        for (n, acc_n) in acc.iter_mut().enumerate().take(A) {
            let o = n * ts + j * TW;
            let (x, _) = S::as_simd_f64s(&a[o..o + TW]);
            let (av, _) = S::as_mut_simd_f64s(acc_n);
            for (v, &xl) in av.iter_mut().zip(x) {
                *v = simd.mul_add_f64s(xl, bv, *v);
            }
        }
    }
}

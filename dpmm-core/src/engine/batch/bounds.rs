//! Upper bounds on the integrated marginals of [`super::ln_marginals`], from
//! two products with the factor instead of a Gram and a Cholesky
//! ([`ln_marginal_bounds`]): enough to show that an auxiliary's weight is
//! negligible next to a cluster's, so that its marginal need not be computed
//! unless a draw lands near it (`crate::dp::sample_log_weights_lazy`).
//!
//! With `M = I_r + R D R'` (module formula of [`super`]) the marginal is
//! `-n/2 log(2 pi s2) - 1/2 log det M - (Y'Y - c'c + c'M^-1 c) / (2 s2)`,
//! so an upper bound needs lower bounds on both `log det M` and `c'M^-1 c`:
//!
//! - **`c'M^-1 c`**: for every vector `u`, `c'M^-1 c >= 2 u'c - u'M u` (the
//!   maximum over `u` is at `u = M^-1 c`). Over `u` in the span of `c` and
//!   `Mc` (two steps of the Lanczos process: the Gauss-rule lower bound of
//!   Golub and Meurant, 2010, ch. 7), this needs `c'c`, `c'Mc`, `||Mc||^2`
//!   and `(Mc)'M(Mc)`: one product `R (D R'c)` and one `R'(Mc)`, `2 r p`
//!   multiply-adds against the marginal's `r^2 p / 2 + r^3 / 6`, for up to
//!   four auxiliaries at a time (each tile of `R` read once for all).
//! - **`log det M`**: `M >= R D R'`, and by the Cauchy-Binet formula
//!   `det(R D R') >= det(R_S)^2 prod_{j in S} d_j` for any `r` columns `S`
//!   of `R`. For an echelon factor, `S` = the pivot columns makes `R_S`
//!   triangular, with `det(R_S)^2` the product of the squared pivots
//!   (computed once per trajectory). Since `M >= I`, also `log det M >= 0`,
//!   the only bound used for other factors.
//!
//! Each bound is raised by a slack of `1e-6` of the magnitudes of its terms,
//! far above their rounding errors (about `r p` units in the last place),
//! so it stays above the marginal as computed.

use super::*;
use crate::numeric::ln_normal;

/// Relative slack added to each bound (see the module docs).
const SLACK: f64 = crate::tolerances::MARGINAL_BOUND_SLACK;

/// Buffers of [`ln_marginal_bounds`] (grown on demand, never shrunk).
#[derive(Debug, Clone, Default)]
pub(crate) struct BoundWork {
    /// `D_a b` for the auxiliaries of one block, back to back.
    db: Vec<f64>,
    /// `M_a c` for the same, in whole tiles, back to back.
    mc: Vec<f64>,
    /// The auxiliaries to refine and their scales (back to back).
    refine: Vec<usize>,
    scales: Vec<f64>,
}

/// What the bounds of one trajectory need beside its tiles, computed once
/// per dataset: `b = R'c`, and the pivot columns of an echelon factor with
/// `ln prod_a R[a, piv_a]^2`, or no columns (then `log det M >= 0` is the
/// bound used).
#[derive(Debug, Clone, Copy)]
pub(crate) struct BoundTerms<'a> {
    pub(crate) rtc: &'a [f64],
    pub(crate) cols: &'a [u32],
    pub(crate) ln_det2: f64,
}

/// `R'c` for the tiles of `item`, into `out` (`p` values).
pub(crate) fn rtc_of(item: ItemTiles<'_>, out: &mut [f64]) {
    struct Rtc<'a>(ItemTiles<'a>, &'a mut [f64]);
    impl pulp::WithSimd for Rtc<'_> {
        type Output = ();
        #[inline(always)]
        fn with_simd<S: pulp::Simd>(self, simd: S) {
            let Self(item, out) = self;
            transpose_times::<S, 1>(simd, &item, item.c, |j, v| out[j] = v[0]);
        }
    }
    pulp::Arch::new().dispatch(Rtc(item, out));
}

/// Upper bounds on `log N(Y | 0, s2_a (I + X D_a X'))`, `a in 0..k`, the
/// values [`super::ln_marginals`] computes, for one trajectory, with the
/// `k` scale vectors back to back in `scales` (`k x p`, all finite and
/// `> 0`) and `noise[a] = s2_a`. First with `u` along `c` alone, which
/// needs only `R'c` (once per trajectory) and `p` multiply-adds per
/// auxiliary; the bounds still at or above `refine_above` are then
/// tightened over the span of `c` and `Mc` (the two products with `R`).
pub(crate) fn ln_marginal_bounds(
    item: ItemTiles<'_>,
    terms: BoundTerms<'_>,
    scales: &[f64],
    noise: &[f64],
    refine_above: f64,
    out: &mut [f64],
    ws: &mut BoundWork,
) {
    pulp::Arch::new().dispatch(Bounds {
        item,
        terms,
        scales,
        noise,
        refine_above,
        out,
        ws,
    });
}

/// The arguments of [`ln_marginal_bounds`], for [`pulp::WithSimd`].
struct Bounds<'a> {
    item: ItemTiles<'a>,
    terms: BoundTerms<'a>,
    scales: &'a [f64],
    noise: &'a [f64],
    refine_above: f64,
    out: &'a mut [f64],
    ws: &'a mut BoundWork,
}

impl pulp::WithSimd for Bounds<'_> {
    type Output = ();
    #[inline(always)]
    fn with_simd<S: pulp::Simd>(self, simd: S) {
        let Self {
            item,
            terms,
            scales,
            noise,
            refine_above,
            out,
            ws,
        } = self;
        let p = item.p;
        grow(&mut ws.db, 4 * p);
        grow(&mut ws.mc, 4 * item.c.len());
        ws.refine.clear();
        for (a, (d, (&s2, o))) in scales
            .chunks_exact(p)
            .zip(noise.iter().zip(out.iter_mut()))
            .enumerate()
        {
            let g1 = d
                .iter()
                .zip(terms.rtc)
                .fold(item.cc, |g, (&dj, &bj)| (dj * bj).mul_add(bj, g));
            let quad_lb = quadratic_lower_bound(item.cc, g1, None);
            *o = marginal_bound(&item, s2, ln_det_lower_bound(terms, d), quad_lb);
            if *o >= refine_above {
                ws.refine.push(a);
            }
        }
        let mut done = 0;
        while done < ws.refine.len() {
            let k = (ws.refine.len() - done).min(4);
            ws.scales.clear();
            let mut s2 = [0.0; 4];
            for (n, &a) in ws.refine[done..done + k].iter().enumerate() {
                ws.scales.extend_from_slice(&scales[a * p..(a + 1) * p]);
                s2[n] = noise[a];
            }
            let d = std::mem::take(&mut ws.scales);
            let mut refined = [0.0; 4];
            let (s2, o) = (&s2[..k], &mut refined[..k]);
            match k {
                1 => block_bounds::<S, 1>(simd, &item, terms, &d, s2, o, ws),
                2 => block_bounds::<S, 2>(simd, &item, terms, &d, s2, o, ws),
                3 => block_bounds::<S, 3>(simd, &item, terms, &d, s2, o, ws),
                _ => block_bounds::<S, 4>(simd, &item, terms, &d, s2, o, ws),
            }
            ws.scales = d;
            for (n, &a) in ws.refine[done..done + k].iter().enumerate() {
                out[a] = out[a].min(refined[n]);
            }
            done += k;
        }
    }
}

/// The bound from lower bounds on `log det M` and `c'M^-1 c`, plus its
/// slack.
#[inline(always)]
fn marginal_bound(item: &ItemTiles<'_>, s2: f64, ln_det_lb: f64, quad_lb: f64) -> f64 {
    let ln_2pi = (2.0 * std::f64::consts::PI).ln();
    let rss = (item.yty - item.cc + quad_lb).max(0.0);
    let base = -0.5 * item.n as f64 * (ln_2pi + s2.ln());
    let slack = SLACK * (1.0 + base.abs() + ln_det_lb + (item.yty + item.cc) / (2.0 * s2));
    base - 0.5 * ln_det_lb - rss / (2.0 * s2) + slack
}

/// The bounds of `K` auxiliaries (scales `d`, `K x p`; noise `s2`).
#[inline(always)]
fn block_bounds<S: pulp::Simd, const K: usize>(
    simd: S,
    item: &ItemTiles<'_>,
    terms: BoundTerms<'_>,
    d: &[f64],
    s2: &[f64],
    out: &mut [f64],
    ws: &mut BoundWork,
) {
    let (p, rt) = (item.p, item.c.len());
    let cc = item.cc;
    // c'Mc = c'c + sum_j d_j b_j^2, and D b
    let mut g1 = [cc; K];
    for (a, g) in g1.iter_mut().enumerate() {
        let (db, da) = (&mut ws.db[a * p..(a + 1) * p], &d[a * p..(a + 1) * p]);
        for ((o, &bj), &dj) in db.iter_mut().zip(terms.rtc).zip(da) {
            *o = dj * bj;
            *g = o.mul_add(bj, *g);
        }
    }
    // Mc = c + R (D b), ||Mc||^2
    times::<S, K>(simd, item, &ws.db[..K * p], &mut ws.mc[..K * rt]);
    let mut h01 = [0.0; K];
    for (a, h) in h01.iter_mut().enumerate() {
        for (m, &c) in ws.mc[a * rt..(a + 1) * rt].iter_mut().zip(item.c) {
            *m += c;
            *h = m.mul_add(*m, *h);
        }
    }
    // (Mc)'M(Mc) = ||Mc||^2 + sum_j d_j (R'Mc)_j^2
    let mut h11 = h01;
    transpose_times::<S, K>(simd, item, &ws.mc[..K * rt], |j, w| {
        for (a, (h, wa)) in h11.iter_mut().zip(w).enumerate() {
            *h = (d[a * p + j] * wa).mul_add(wa, *h);
        }
    });
    for a in 0..K {
        let quad_lb = quadratic_lower_bound(cc, g1[a], Some((h01[a], h11[a])));
        let ln_det_lb = ln_det_lower_bound(terms, &d[a * p..(a + 1) * p]);
        out[a] = marginal_bound(item, s2[a], ln_det_lb, quad_lb);
    }
}

/// `max(0, max over u of 2 u'c - u'Mu)`, each candidate less its slack,
/// over `u` along `c` (from `g0 = c'c`, `g1 = c'Mc`) and, given
/// `(h01, h11) = (||Mc||^2, (Mc)'M(Mc))`, in the span of `c` and `Mc`.
#[inline(always)]
fn quadratic_lower_bound(g0: f64, g1: f64, krylov: Option<(f64, f64)>) -> f64 {
    let mut best = 0.0_f64;
    if g1 > 0.0 {
        // u = (c'c / c'Mc) c
        best = best.max(g0 * g0 / g1 - SLACK * g0);
    }
    let Some((h01, h11)) = krylov else {
        return best;
    };
    // u = alpha c + beta Mc: [g1 h01; h01 h11] [alpha; beta] = [g0; g1]
    let det = g1 * h11 - h01 * h01;
    if det > 1e-12 * g1 * h11 {
        let alpha = (h11 * g0 - h01 * g1) / det;
        let beta = (g1 * g1 - h01 * g0) / det;
        let uc = alpha * g0 + beta * g1;
        let umu = alpha * alpha * g1 + 2.0 * alpha * beta * h01 + beta * beta * h11;
        let size = alpha.abs() * g0
            + beta.abs() * g1
            + alpha * alpha * g1
            + 2.0 * (alpha * beta).abs() * h01
            + beta * beta * h11;
        let q = 2.0 * uc - umu - SLACK * (g0 + size);
        if q.is_finite() {
            best = best.max(q);
        }
    }
    best
}

/// `max(0, ln det(R_S)^2 + sum_{j in S} ln d_j)` over the pivot columns
/// `S` (Cauchy-Binet, module docs), less its slack. The logarithms are
/// summed as one logarithm of a product, whose binary exponents are
/// accumulated apart (the `d_j` are normal).
#[inline(always)]
pub(super) fn ln_det_lower_bound(terms: BoundTerms<'_>, d: &[f64]) -> f64 {
    const MANTISSA: u64 = (1 << 52) - 1;
    const ONE: u64 = 1023 << 52;
    if terms.cols.is_empty() {
        return 0.0;
    }
    let split = |v: f64| {
        let bits = v.to_bits();
        (
            ((bits >> 52) & 0x7ff) as i64 - 1023,
            f64::from_bits((bits & MANTISSA) | ONE),
        )
    };
    let (mut exponent, mut mantissa) = (0_i64, 1.0_f64);
    for chunk in terms.cols.chunks(32) {
        for &j in chunk {
            let (e, m) = split(d[j as usize].max(f64::MIN_POSITIVE));
            exponent += e;
            mantissa *= m;
        }
        // below 2^32: fold its exponent in before the next chunk
        let (e, m) = split(mantissa);
        exponent += e;
        mantissa = m;
    }
    let ln_d = exponent as f64 * std::f64::consts::LN_2 + ln_normal(mantissa);
    let sum = terms.ln_det2 + ln_d;
    (sum - SLACK * (1.0 + terms.ln_det2.abs() + ln_d.abs())).max(0.0)
}

/// `out[a] = R v_a` for `K` vectors `v` (`p` values each, back to back;
/// `out` in whole tiles, `8 r_tiles(r)` values each, zero in the padding
/// rows), each tile of `R` read once, its leading zero features skipped.
#[inline(always)]
pub(super) fn times<S: pulp::Simd, const K: usize>(
    simd: S,
    item: &ItemTiles<'_>,
    v: &[f64],
    out: &mut [f64],
) {
    let (p, rt) = (item.p, item.c.len());
    let ts = p * TW;
    for (t, (tile, &lz)) in item.tiles.chunks_exact(ts).zip(item.lz).enumerate() {
        let mut acc: [Lane; K] = [[0.0; TW]; K];
        for (j, x) in tile.chunks_exact(TW).enumerate().skip(lz) {
            let (xv, _) = S::as_simd_f64s(x);
            for (a, acc_a) in acc.iter_mut().enumerate() {
                let bv = simd.splat_f64s(v[a * p + j]);
                let (av, _) = S::as_mut_simd_f64s(acc_a);
                for (o, &xl) in av.iter_mut().zip(xv) {
                    *o = simd.mul_add_f64s(xl, bv, *o);
                }
            }
        }
        for (a, acc_a) in acc.iter().enumerate() {
            out[a * rt + t * TW..a * rt + (t + 1) * TW].copy_from_slice(acc_a);
        }
    }
}

/// `(R'v_a)_j` for `K` vectors `v` in whole tiles (back to back), passed
/// feature by feature to `f(j, [(R'v_a)_j; K])`: each feature's tiles
/// read once for all `K`, their leading zero features skipped.
#[inline(always)]
pub(super) fn transpose_times<S: pulp::Simd, const K: usize>(
    simd: S,
    item: &ItemTiles<'_>,
    v: &[f64],
    mut f: impl FnMut(usize, [f64; K]),
) {
    let (p, rt) = (item.p, item.c.len());
    let ts = p * TW;
    let nt = item.lz.len();
    for j in 0..p {
        let mut acc = [simd.splat_f64s(0.0); K];
        for t in (0..nt).filter(|&t| item.lz[t] <= j) {
            let (xv, _) = S::as_simd_f64s(&item.tiles[t * ts + j * TW..t * ts + (j + 1) * TW]);
            for (a, acc_a) in acc.iter_mut().enumerate() {
                let (vv, _) = S::as_simd_f64s(&v[a * rt + t * TW..a * rt + (t + 1) * TW]);
                for (&xl, &vl) in xv.iter().zip(vv) {
                    *acc_a = simd.mul_add_f64s(xl, vl, *acc_a);
                }
            }
        }
        // a loop, not `map`: a closure is not compiled for the instruction set
        let mut w = [0.0; K];
        for (w, &a) in w.iter_mut().zip(&acc) {
            *w = simd.reduce_sum_f64s(a);
        }
        f(j, w);
    }
}

//! The likelihood-row kernel of the assignment engine: item `i`'s point
//! log-likelihoods `log N(Y_i | X_i b_k, s2_k I)` under every cluster, from
//! the tiles of its factor `R_i` (`super::shared`), with or without a
//! [`Screen`]. One function per case:
//!
//! - [`RowsOp`]: rows `i0..i1`, dispatching each row to
//! - `one_at_a_time` (one or two clusters: one column each, [`rss_one`]),
//! - `all_blocks` (no screen: every block of eight clusters, [`rss_block`]),
//! - `screened` (a screen: the guard's column first, then only the clusters
//!   no bound settles), which first tries `own_at_bound` (Algorithm 2: the
//!   row settled by the references alone).
//!
//! Each entry is the same number whichever case computes it (`rss_one`
//! makes the operations of a column of `rss_block`, in the same order), or
//! `-inf` where the screen proved it negligible.

use super::batch::{ItemTiles, TW, rss_block, rss_one};
use super::screen_refs::RefRow;
use super::shared::LinearShared;
use crate::dp::NEGLIGIBLE_LOG_WEIGHT;

/// What lets [`LinearShared::ln_likelihood_row`] stop early for item `i`:
/// a cluster `own` certain to be occupied by another item at `i`'s
/// assignment step (so its weight there is at least its log-likelihood),
/// and `ln_count_max >= ln n_{-i,k}` for every cluster. Its entry is
/// computed first; then cluster `k` may be given `-inf` when `ln_count_max + log
/// N(Y_i | X_i b_k, s2_k I)` is below `own`'s log-likelihood minus
/// [`NEGLIGIBLE_LOG_WEIGHT`]: its weight would have been exactly `0` in
/// the draw, so the chain is bit-for-bit the one without the screen. The
/// bound comes from the first tiles of `R_i b_k - c_i`
/// ([`super::batch::rss_block`]).
///
/// With `new_weight`, the draw's only other weight (Algorithm 2's new
/// cluster, `ln alpha + ln q0_i`), the guard's own entry may be left at a
/// lower bound too: when the references bound every other cluster, and the
/// new weight, [`NEGLIGIBLE_LOG_WEIGHT`] below that bound, every other
/// weight is exactly `0` after the draw's exponential whatever the exact
/// value, so the draw is the same. That holds only against the clusters of
/// the row: a cluster opened later in the sweep must see the own entry in
/// full (`super::sweep` computes it at the step).
#[derive(Debug, Clone, Copy)]
pub(crate) struct Screen {
    pub(crate) own: usize,
    pub(crate) ln_count_max: f64,
    pub(crate) new_weight: Option<f64>,
}

/// The clusters' side of the likelihood matrix, prepared once per call:
/// coefficients packed for the register-blocked kernel and `log(2 pi s2_k)`.
pub(crate) struct LikelihoodInputs<'a> {
    betas: &'a [f64],
    /// `betas` as `p x kp` row-major, zero padded (empty: one column at a time).
    pub(crate) bpack: Vec<f64>,
    pub(crate) kp: usize,
    ln_norm: Vec<f64>,
    pub(crate) noise: &'a [f64],
    pub(crate) cols: &'a [usize],
}

impl<'a> LikelihoodInputs<'a> {
    /// `betas` is `p x K` column-major, `noise[k] = s2_k`, `cols[k]` the
    /// output column of cluster `k`.
    pub(crate) fn new(p: usize, betas: &'a [f64], noise: &'a [f64], cols: &'a [usize]) -> Self {
        let k = noise.len();
        debug_assert_eq!(betas.len(), p * k);
        // many clusters: register blocks of eight columns; one or two (a
        // cluster opened mid-sweep): one column at a time
        let kp = if k >= TILED_MIN_K {
            k.div_ceil(TW) * TW
        } else {
            0
        };
        let mut bpack = vec![0.0; p * kp];
        if kp > 0 {
            for c in 0..k {
                for j in 0..p {
                    bpack[j * kp + c] = betas[c * p + j];
                }
            }
        }
        Self {
            betas,
            bpack,
            kp,
            ln_norm: noise
                .iter()
                .map(|s2| (2.0 * std::f64::consts::PI * s2).ln())
                .collect(),
            noise,
            cols,
        }
    }

    /// Cluster `c`'s coefficients.
    #[inline(always)]
    fn beta(&self, c: usize, p: usize) -> &[f64] {
        &self.betas[c * p..(c + 1) * p]
    }

    /// `log N` of an item with `n` values at residual `rss` under cluster `c`.
    #[inline(always)]
    pub(crate) fn ll(&self, c: usize, nf: f64, rss: f64) -> f64 {
        -0.5 * nf * self.ln_norm[c] - rss / (2.0 * self.noise[c])
    }

    /// The `rss` above which cluster `c` is negligible against an own
    /// entry `ll_own`: `ln_count_max - n/2 ln(2 pi s2) - rss / (2 s2) <
    /// ll_own - margin`.
    #[inline(always)]
    fn limit(&self, c: usize, nf: f64, ln_count_max: f64, ll_own: f64) -> f64 {
        let lift = ln_count_max - ll_own + NEGLIGIBLE_LOG_WEIGHT;
        2.0 * self.noise[c] * (lift - 0.5 * nf * self.ln_norm[c])
    }
}

/// Clusters from which [`LinearShared::ln_likelihood_matrix`] uses the tiled kernel.
const TILED_MIN_K: usize = 4;

/// Columns of a screened row left to compute at most which are computed one
/// at a time ([`rss_one`]: no wasted columns, but no early stop); more go
/// through their blocks ([`rss_block`], stopping early against the limits).
const FEW_COLUMNS: usize = 3;

/// Rows `i0..i1` of the likelihood matrix as a [`pulp::WithSimd`] operation
/// (row `i` at `out[(i - i0) * stride..]`). Its output: whether the (last)
/// row's own entry was left at a lower bound ([`Screen::new_weight`]).
pub(crate) struct RowsOp<'a, 'b> {
    pub(crate) sh: &'a LinearShared,
    pub(crate) inputs: &'a LikelihoodInputs<'a>,
    pub(crate) i0: usize,
    pub(crate) i1: usize,
    pub(crate) stride: usize,
    pub(crate) screen: Option<Screen>,
    /// This sweep's references and the item's norm row (one row only).
    pub(crate) refs: Option<RefRow<'b>>,
    pub(crate) out: &'b mut [f64],
    pub(crate) buf: &'b mut Vec<f64>,
}

/// One item's view of the kernel: its tiles and bounds, and the clusters.
struct Item<'a> {
    it: ItemTiles<'a>,
    cx: &'a LikelihoodInputs<'a>,
    p: usize,
    nf: f64,
    rss0: f64,
    /// Upper bounds on `(||R_i||_2, ||R_i||_F)`.
    norms: (f64, f64),
}

/// Per-row buffers (`width` entries each).
struct RowBufs<'a> {
    rss: &'a mut [f64],
    limits: &'a mut [f64],
    lower: &'a mut [f64],
    todo: &'a mut [f64],
}

impl pulp::WithSimd for RowsOp<'_, '_> {
    type Output = bool;
    #[inline(always)]
    fn with_simd<S: pulp::Simd>(self, simd: S) -> bool {
        let Self {
            sh,
            inputs: cx,
            i0,
            i1,
            stride,
            screen,
            mut refs,
            out,
            buf,
        } = self;
        let (k, kp) = (cx.noise.len(), cx.kp);
        let width = kp.max(k);
        buf.resize(4 * width, 0.0);
        let (rss, rest) = buf.split_at_mut(width);
        let (limits, rest) = rest.split_at_mut(width);
        let (lower, todo) = rest.split_at_mut(width);
        let mut bufs = RowBufs {
            rss,
            limits,
            lower,
            todo,
        };
        let mut at_bound = false;
        for i in i0..i1 {
            let it = sh.item_tiles(i);
            let item = Item {
                it,
                cx,
                p: sh.n_features(),
                nf: it.n as f64,
                rss0: it.rss0(),
                norms: sh.operator_norms(i),
            };
            at_bound = false;
            match screen {
                _ if kp == 0 => item.one_at_a_time(simd, bufs.rss),
                Some(sc) => at_bound = item.screened(simd, sc, refs.as_mut(), &mut bufs),
                None => item.all_blocks(simd, bufs.rss),
            }
            if (kp == 0 || screen.is_none())
                && let Some(rr) = refs.as_mut()
            {
                for (c, &v) in bufs.rss[..k].iter().enumerate() {
                    rr.plan.update(c, rr.norm, v, item.rss0, item.norms);
                }
            }
            let row_out = &mut out[(i - i0) * stride..];
            for (c, &col) in cx.cols.iter().enumerate() {
                row_out[col] = cx.ll(c, item.nf, bufs.rss[c]);
            }
        }
        at_bound
    }
}

impl Item<'_> {
    /// Every cluster's `rss`, one column at a time.
    #[inline(always)]
    fn one_at_a_time<S: pulp::Simd>(&self, simd: S, rss: &mut [f64]) {
        for (c, o) in rss[..self.cx.noise.len()].iter_mut().enumerate() {
            *o = rss_one(simd, &self.it, self.cx.beta(c, self.p));
        }
    }

    /// Every cluster's `rss`, a block of eight at a time.
    #[inline(always)]
    fn all_blocks<S: pulp::Simd>(&self, simd: S, rss: &mut [f64]) {
        for cb in 0..self.cx.kp / TW {
            rss_block(simd, &self.it, &self.cx.bpack, self.cx.kp, cb, None, rss);
        }
    }

    /// Whether cluster `c`'s reference puts its `rss` above `limit`.
    #[inline(always)]
    fn screened_by_ref(&self, limit: f64, c: usize, rr: &RefRow<'_>) -> bool {
        !rr.plan.refreshes(c) && rr.plan.lower_rss(c, rr.norm, self.rss0, self.norms) > limit
    }

    /// An upper bound on the own `rss` that settles the row by the
    /// references alone (Algorithm 2, [`Screen::new_weight`]): the own
    /// entry at the lower bound it gives, every other cluster and the new
    /// weight [`NEGLIGIBLE_LOG_WEIGHT`] below it.
    #[inline(always)]
    fn own_at_bound(&self, sc: Screen, rr: &RefRow<'_>) -> Option<f64> {
        let new = sc.new_weight?;
        let ub = rr.plan.upper_rss(sc.own, rr.own, self.rss0, self.norms)?;
        let ll_low = self.cx.ll(sc.own, self.nf, ub);
        let settles = new < ll_low - NEGLIGIBLE_LOG_WEIGHT
            && !rr.plan.refreshes(sc.own)
            && (0..self.cx.noise.len()).all(|c| {
                c == sc.own
                    || self.screened_by_ref(
                        self.cx.limit(c, self.nf, sc.ln_count_max, ll_low),
                        c,
                        rr,
                    )
            });
        settles.then_some(ub)
    }

    /// A screened row (see [`Screen`]); `true` if its own entry was left at
    /// a lower bound.
    #[inline(always)]
    fn screened<S: pulp::Simd>(
        &self,
        simd: S,
        sc: Screen,
        refs: Option<&mut RefRow<'_>>,
        b: &mut RowBufs<'_>,
    ) -> bool {
        let (k, kp, cx) = (self.cx.noise.len(), self.cx.kp, self.cx);
        if let Some(ub) = refs.as_deref().and_then(|rr| self.own_at_bound(sc, rr)) {
            b.rss[..k].fill(f64::INFINITY);
            b.rss[sc.own] = ub;
            if let Some(rr) = refs {
                rr.plan.note_lazy_own(k - 1);
            }
            return true;
        }
        // the guard's column in full (the same value its block gives)
        let own = rss_one(simd, &self.it, cx.beta(sc.own, self.p));
        let ll_own = cx.ll(sc.own, self.nf, own);
        let limit = |c: usize| cx.limit(c, self.nf, sc.ln_count_max, ll_own);
        // todo[c] = 1: to compute; 0: screened by its reference, the guard
        // (its value is kept below) or padding
        let mut n_todo = 0;
        for c in 0..kp {
            let screened = c >= k
                || c == sc.own
                || refs
                    .as_deref()
                    .is_some_and(|rr| self.screened_by_ref(limit(c), c, rr));
            b.rss[c] = f64::INFINITY;
            b.limits[c] = if screened {
                f64::NEG_INFINITY
            } else {
                limit(c)
            };
            b.todo[c] = if screened { 0.0 } else { 1.0 };
            n_todo += usize::from(!screened);
        }
        if n_todo <= FEW_COLUMNS {
            for c in (0..k).filter(|&c| b.todo[c] > 0.0) {
                b.rss[c] = rss_one(simd, &self.it, cx.beta(c, self.p));
            }
        } else {
            // blocks with something to compute, each against its limits
            for cb in 0..kp / TW {
                if b.todo[cb * TW..(cb + 1) * TW].iter().any(|&t| t > 0.0) {
                    let limits = Some((&*b.limits, &mut *b.lower));
                    rss_block(simd, &self.it, &cx.bpack, kp, cb, limits, b.rss);
                }
            }
        }
        b.rss[sc.own] = own;
        b.todo[sc.own] = 1.0;
        if let Some(rr) = refs {
            self.record(sc, rr, own, &limit, b);
        }
        false
    }

    /// What a screened row teaches the references: the entries it
    /// computed (or a dropped block's partial sums, which bound them), the
    /// own entry as an upper bound, and the candidates that came out
    /// beyond their limits.
    #[inline(always)]
    fn record(
        &self,
        sc: Screen,
        rr: &mut RefRow<'_>,
        own: f64,
        limit: &impl Fn(usize) -> f64,
        b: &RowBufs<'_>,
    ) {
        let k = self.cx.noise.len();
        let by_ref = (0..k).filter(|&c| b.todo[c] == 0.0).count();
        rr.plan
            .screened
            .fetch_add(by_ref, std::sync::atomic::Ordering::Relaxed);
        rr.plan
            .record_own(sc.own, rr.own, own, self.rss0, self.norms.1);
        for c in (0..k).filter(|&c| b.todo[c] > 0.0) {
            let v = if b.rss[c] == f64::INFINITY {
                b.lower[c]
            } else {
                b.rss[c]
            };
            rr.plan.update(c, rr.norm, v, self.rss0, self.norms);
            if c != sc.own && b.rss[c] > limit(c) && !rr.plan.refreshes(c) {
                rr.plan.note_stale(c);
            }
        }
    }
}

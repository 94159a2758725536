//! Bounds across sweeps for the screen of the likelihood rows
//! ([`super::shared::Screen`]): [`ScreenRefs`].
//!
//! The screen drops cluster `k` from item `i`'s row when
//! `rss_ik = ||Y_i - X_i b_k||^2 = rss0_i + ||R_i b_k - c_i||^2` is certain
//! to exceed a limit. Within a sweep the lower bound came from the first
//! tile of `R_i`; across sweeps a cheaper one comes from a reference: if
//! `||R_i b_ref - c_i||` was computed for some earlier coefficients
//! `b_ref`, the triangle inequality gives, for the current `b_k`,
//!
//! ```text
//! ||R_i b_k - c_i|| >= ||R_i b_ref - c_i|| - ||R_i||_2 ||b_k - b_ref||,
//! ```
//!
//! one multiply-add per entry instead of a tile of products. Between sweeps
//! a cluster's coefficients move by the difference of two posterior draws,
//! which is small next to the distance between behaviours, so one full
//! evaluation per (trajectory, cluster) keeps screening for many sweeps
//! (measured on the benchmark chain, m = 474, K = 30: 13 743 of 13 746
//! entries screened 30 sweeps after the references were taken, against
//! 12 983 by the first tile).
//!
//! **Slots.** References are kept per slot: coefficients `b_s`, a member
//! of the cluster they came from (its anchor, to find the same cluster
//! again after the partition is relabelled), and for every item a lower
//! bound on `||R_i b_s - c_i||`. A cluster is refreshed (its slot takes its
//! current coefficients, and every row computes its entry in full and
//! stores it) when it has no slot, when it moved far more than the others,
//! or when the last sweep's bounds failed for more than one item in eight
//! where the value then turned out beyond the limit (with a back-off if
//! refreshing does not help).
//!
//! **Rounding.** The screen must agree with the computed values the
//! unscreened chain would use, so every step is inflated: the stored norm
//! is `sqrt(rss - rss0 - 1e-9 rss) (1 - 1e-9) - 1e-12 ||R||_F ||b||` (the
//! products `R b` are off by at most `71 u ||R||_F ||b||` in norm for
//! `p = 71` and unit roundoff `u`, so `1e-12` holds up to `p ~ 10^4`), the
//! shift `||b_k - b_ref||` is inflated by `1e-9` and `||R||_2` by
//! `1e-12` (`super::shared`), and the bound on `rss` is deflated by `1e-9`.
//! The screen's own margin ([`crate::dp::NEGLIGIBLE_LOG_WEIGHT`], 750 nats
//! where weights vanish below 745) is kept whole.
//!
//! **Own entries.** With Algorithm 2 the draw's only other weight, the new
//! cluster's, is known before the rows, so an item's own entry may be left
//! at a lower bound too (`super::shared::Screen`): from the value computed
//! in one of the last [`OWN_HISTORY`] sweeps, `||R_i b_k - c_i|| <=
//! ||R_i b_k(then) - c_i|| + ||R_i||_2 ||b_k - b_k(then)||` (the
//! coefficients of those sweeps are kept by slot). On the benchmark chain
//! that settles about 210 of the 444 guarded rows per sweep without
//! reading their factors.
//!
//! The references only decide how much work the rows take, never their
//! values: a stale reference of the same data (this scratch may have served
//! another chain of it) gives a valid, weaker bound. A reference of other
//! data bounds nothing, so the references are keyed on the data's identity
//! ([`super::LinearShared::data_id`]) and dropped when it changes.

use std::sync::atomic::{AtomicUsize, Ordering};

/// Relative slack of the stored norms, shifts and bounds.
const REL: f64 = crate::tolerances::REFS_REL;
/// Slack of a product `R b`, relative to `||R||_F ||b||`.
const ABS: f64 = crate::tolerances::REFS_ABS;
/// Sweeps of coefficients kept for the own entries' bounds.
const OWN_HISTORY: usize = 8;
/// Longest wait (in sweeps) between refreshes of a slot whose bounds keep failing.
const MAX_BACKOFF: u64 = 64;

/// References of the screen across sweeps (module docs): slots with their
/// coefficients and anchors, the per-item norm table and this sweep's plan.
#[derive(Debug, Default)]
pub(crate) struct ScreenRefs {
    /// Per-item lower bounds on `||R_i b_s - c_i||` (`m x cap`; `-inf`: none).
    pub(crate) table: RefTable,
    /// What this sweep's rows read and write besides the table.
    pub(crate) plan: RefPlan,
    p: usize,
    /// `b_s` of each slot (`cap x p`).
    betas: Vec<f64>,
    /// A member of each slot's cluster when it was refreshed (`usize::MAX`: free).
    anchor: Vec<usize>,
    /// The coefficients of the last [`OWN_HISTORY`] sweeps by slot
    /// (`OWN_HISTORY x cap x p`, sweep `t` at `t % OWN_HISTORY`), for the
    /// own entries' bounds.
    history: Vec<f64>,
    /// First sweep whose history is kept (the history restarts when slots are added).
    history_from: u64,
    /// Sweep of each slot's last refresh, and its current back-off.
    last_refresh: Vec<u64>,
    backoff: Vec<u64>,
    sweep: u64,
    /// The [`super::LinearShared::data_id`] the norms were computed on.
    data: u64,
}

impl Clone for ScreenRefs {
    /// An empty set (references are a cache: a clone starts without them).
    fn clone(&self) -> Self {
        Self::default()
    }
}

/// The per-item tables of [`ScreenRefs`]: norm rows of `cap` slots, and
/// each item's upper bound for its own cluster ([`OwnRef`]).
#[derive(Debug, Default)]
pub(crate) struct RefTable {
    pub(crate) norm: Vec<f64>,
    pub(crate) cap: usize,
    pub(crate) own: Vec<OwnRef>,
}

/// An upper bound `upper >= ||R_i b - c_i||` for the coefficients `b` of
/// the item's own cluster (slot `slot`) in sweep `sweep`, when its entry was
/// last computed, which bounds the own entry's `rss` from above in the
/// next [`OWN_HISTORY`]` - 1` sweeps ([`RefPlan::upper_rss`]).
#[derive(Debug, Clone, Copy)]
pub(crate) struct OwnRef {
    slot: usize,
    sweep: u64,
    upper: f64,
}

impl Default for OwnRef {
    fn default() -> Self {
        Self {
            slot: usize::MAX,
            sweep: 0,
            upper: f64::INFINITY,
        }
    }
}

/// What one item's row reads and writes of the references: this sweep's
/// plan, the item's norm row and its [`OwnRef`].
#[derive(Debug)]
pub(crate) struct RefRow<'a> {
    pub(crate) plan: &'a RefPlan,
    pub(crate) norm: &'a mut [f64],
    pub(crate) own: &'a mut OwnRef,
}

/// This sweep's use of the references, per cluster `k` of the partition.
#[derive(Debug, Default)]
pub(crate) struct RefPlan {
    /// Slot of cluster `k`.
    slot_of: Vec<usize>,
    /// Whether cluster `k`'s slot is refreshed this sweep.
    refresh: Vec<bool>,
    /// `||R||_2` factor of the shift: inflated `||b_k - b_s||` (`0` if refreshed).
    shift: Vec<f64>,
    /// `||b_k||`.
    bnorm: Vec<f64>,
    /// This sweep's number.
    sweep: u64,
    /// Inflated `||b_k - b_k(t - a)||` at `k * OWN_HISTORY + a` for
    /// `a = 1 .. OWN_HISTORY` (`+inf` where the history has no such sweep).
    own_shift: Vec<f64>,
    /// Per slot: candidates whose value came out beyond the limit this sweep.
    stale: Vec<AtomicUsize>,
    /// Entries screened by their references this sweep.
    pub(crate) screened: AtomicUsize,
    /// Rows whose own entry was left at its bound this sweep.
    pub(crate) lazy_own: AtomicUsize,
}

impl ScreenRefs {
    /// Plan this sweep on the data `data` (a [`super::LinearShared::data_id`])
    /// for the `k` clusters with coefficients `betas`
    /// (`k x p`, cluster by cluster) and the items' `labels`: find each
    /// cluster's slot, decide the refreshes, and compute the shifts. Norms
    /// stored for other data, or another shape, are dropped first.
    pub(crate) fn prepare(
        &mut self,
        data: u64,
        m: usize,
        p: usize,
        labels: &[usize],
        betas: &[f64],
    ) {
        let Some(k) = betas.len().checked_div(p) else {
            // no features: every rss is rss0, nothing to screen by
            *self = Self {
                data,
                ..Self::default()
            };
            self.grow(m, 8);
            return;
        };
        if self.data != data || self.p != p || self.table.norm.len() != m * self.table.cap {
            *self = Self {
                p,
                data,
                ..Self::default()
            };
        }
        if self.table.cap == 0 {
            self.grow(m, 8);
        }
        self.sweep += 1;
        let cap = self.table.cap;
        let stale: Vec<usize> = self
            .plan
            .stale
            .iter()
            .map(|s| s.load(Ordering::Relaxed))
            .collect();
        // each cluster's slot: the first slot whose anchor is now in it
        let plan = &mut self.plan;
        plan.slot_of.clear();
        plan.slot_of.resize(k, usize::MAX);
        for (s, &a) in self.anchor.iter().enumerate() {
            if let Some(&l) = labels.get(a)
                && l < k
                && plan.slot_of[l] == usize::MAX
            {
                plan.slot_of[l] = s;
            }
        }
        let mut free: Vec<usize> = (0..cap)
            .filter(|s| !plan.slot_of.contains(s))
            .rev()
            .collect();
        let mut fresh = vec![false; k];
        for (l, f) in fresh.iter_mut().enumerate() {
            if plan.slot_of[l] == usize::MAX {
                plan.slot_of[l] = free.pop().unwrap_or(usize::MAX);
                *f = true;
            }
        }
        let needed = plan.slot_of.iter().filter(|&&s| s == usize::MAX).count();
        if needed > 0 {
            self.grow(m, cap + needed.max(cap / 2).max(8));
            let missing = self.plan.slot_of.iter_mut().filter(|s| **s == usize::MAX);
            for (next, s) in (cap..).zip(missing) {
                *s = next;
            }
        }
        let plan = &mut self.plan;
        plan.bnorm.clear();
        plan.shift.clear();
        for (l, b) in betas.chunks_exact(p).enumerate() {
            let s = plan.slot_of[l];
            let old = &self.betas[s * p..(s + 1) * p];
            plan.shift.push(moved_by(b, old));
            plan.bnorm.push(b.iter().map(|x| x * x).sum::<f64>().sqrt());
        }
        // a cluster that moved far more than the typical one is another cluster
        let mut sorted: Vec<f64> = (0..k)
            .filter(|&l| !fresh[l])
            .map(|l| plan.shift[l])
            .collect();
        sorted.sort_by(f64::total_cmp);
        let typical = sorted.get(sorted.len() / 2).copied().unwrap_or(0.0);
        plan.refresh.clear();
        for l in 0..k {
            let s = plan.slot_of[l];
            let failing = stale.get(s).copied().unwrap_or(0) * 8 > m
                && self.sweep >= self.last_refresh[s] + self.backoff[s];
            let moved = sorted.len() >= 4 && plan.shift[l] > 4.0 * typical;
            let refresh = fresh[l] || failing || moved || self.anchor[s] == usize::MAX;
            if refresh {
                if failing && self.sweep <= self.last_refresh[s] + self.backoff[s] + 1 {
                    // refreshed last time it could be and failing again
                    self.backoff[s] = (2 * self.backoff[s]).min(MAX_BACKOFF);
                } else {
                    self.backoff[s] = 1;
                }
                self.last_refresh[s] = self.sweep;
                self.betas[s * p..(s + 1) * p].copy_from_slice(&betas[l * p..(l + 1) * p]);
                self.anchor[s] = labels.iter().position(|&x| x == l).unwrap_or(usize::MAX);
                plan.shift[l] = 0.0;
            }
            plan.refresh.push(refresh);
        }
        // this sweep's coefficients by slot, and each cluster's moves since
        // the sweeps kept
        let (h, sweep) = (OWN_HISTORY as u64, self.sweep);
        let cap_now = self.table.cap;
        let at = |t: u64, s: usize| ((t % h) as usize * cap_now + s) * p;
        for (l, b) in betas.chunks_exact(p).enumerate() {
            let o = at(sweep, plan.slot_of[l]);
            self.history[o..o + p].copy_from_slice(b);
        }
        plan.sweep = sweep;
        plan.own_shift.clear();
        for (l, b) in betas.chunks_exact(p).enumerate() {
            plan.own_shift.push(f64::INFINITY);
            for a in 1..h {
                let kept = sweep >= self.history_from + a;
                plan.own_shift.push(if kept {
                    let o = at(sweep - a, plan.slot_of[l]);
                    let old = &self.history[o..o + p];
                    moved_by(b, old)
                } else {
                    f64::INFINITY
                });
            }
        }
        plan.stale.clear();
        plan.stale.resize_with(self.table.cap, AtomicUsize::default);
        plan.screened = AtomicUsize::new(0);
        plan.lazy_own = AtomicUsize::new(0);
    }

    /// Room for `cap` slots (the table's rows re-laid out; new slots empty).
    fn grow(&mut self, m: usize, cap: usize) {
        let old = self.table.cap;
        let mut norm = vec![f64::NEG_INFINITY; m * cap];
        for (new_row, old_row) in norm
            .chunks_exact_mut(cap)
            .zip(self.table.norm.chunks_exact(old.max(1)))
        {
            new_row[..old].copy_from_slice(&old_row[..old]);
        }
        let own = std::mem::take(&mut self.table.own);
        self.table = RefTable { norm, cap, own };
        self.table.own.resize(m, OwnRef::default());
        self.betas.resize(cap * self.p, 0.0);
        self.anchor.resize(cap, usize::MAX);
        self.history = vec![0.0; OWN_HISTORY * cap * self.p];
        self.history_from = self.sweep + 1;
        self.last_refresh.resize(cap, 0);
        self.backoff.resize(cap, 1);
    }

    /// Items `range` got no stored entries for this sweep's refreshed
    /// clusters (their rows came from another kernel): forget those.
    pub(crate) fn forget_refreshed(&mut self, range: std::ops::Range<usize>) {
        let cap = self.table.cap;
        for row in self.table.norm[range.start * cap..range.end * cap].chunks_exact_mut(cap) {
            for (&s, _) in self
                .plan
                .slot_of
                .iter()
                .zip(&self.plan.refresh)
                .filter(|(_, r)| **r)
            {
                row[s] = f64::NEG_INFINITY;
            }
        }
    }
}

/// `||b - old||`, inflated by [`REL`] for its rounding: the shifts of the bounds.
fn moved_by(b: &[f64], old: &[f64]) -> f64 {
    let d2: f64 = b.iter().zip(old).map(|(x, y)| (x - y) * (x - y)).sum();
    d2.sqrt() * (1.0 + REL)
}

impl RefPlan {
    /// Whether cluster `k`'s entry is stored this sweep (so it is needed in full).
    #[inline]
    pub(crate) fn refreshes(&self, k: usize) -> bool {
        self.refresh[k]
    }

    /// A lower bound on the computed `rss` of cluster `k` for an item with
    /// norm row `row`, `rss0` and operator-norm bounds `(spec, fro)`.
    #[inline]
    pub(crate) fn lower_rss(
        &self,
        k: usize,
        row: &[f64],
        rss0: f64,
        (spec, fro): (f64, f64),
    ) -> f64 {
        let norm = row[self.slot_of[k]] - spec * self.shift[k] - ABS * fro * self.bnorm[k];
        if norm > 0.0 {
            (rss0 + norm * norm) * (1.0 - REL)
        } else {
            rss0 * (1.0 - REL)
        }
    }

    /// Record `v`, at most the computed `rss` of cluster `k` with this
    /// sweep's coefficients (the value, or a dropped block's partial sum),
    /// in the item's norm row: the new reference's norm if its slot is
    /// refreshed, else a bound on the old reference's norm by the same
    /// triangle inequality (`||R b_s - c|| >= ||R b_k - c|| - ||R||_2
    /// ||b_k - b_s||`) where it beats the stored one.
    #[inline]
    pub(crate) fn update(
        &self,
        k: usize,
        row: &mut [f64],
        v: f64,
        rss0: f64,
        (spec, fro): (f64, f64),
    ) {
        let s = self.slot_of[k];
        let norm = if v.is_finite() {
            let sq = (v - rss0 - REL * v.abs()).max(0.0);
            sq.sqrt() * (1.0 - REL) - ABS * fro * self.bnorm[k]
        } else {
            f64::NEG_INFINITY
        };
        if self.refresh[k] {
            row[s] = norm;
        } else {
            row[s] = row[s].max(norm - spec * self.shift[k]);
        }
    }

    /// An upper bound on the computed `rss` of cluster `k` (an item's own)
    /// from its [`OwnRef`], if that was recorded for `k`'s slot in one of
    /// the last [`OWN_HISTORY`]` - 1` sweeps:
    /// `||R b_k - c|| <= upper + ||R||_2 ||b_k - b_k(then)||`.
    #[inline]
    pub(crate) fn upper_rss(
        &self,
        k: usize,
        own: &OwnRef,
        rss0: f64,
        (spec, fro): (f64, f64),
    ) -> Option<f64> {
        let age = self.sweep.checked_sub(own.sweep)? as usize;
        let fresh = own.slot == self.slot_of[k] && (1..OWN_HISTORY).contains(&age);
        let shift = self.own_shift[k * OWN_HISTORY + age.min(OWN_HISTORY - 1)];
        (fresh && own.upper.is_finite() && shift.is_finite()).then(|| {
            let norm = own.upper + spec * shift + ABS * fro * self.bnorm[k];
            (rss0 + norm * norm) * (1.0 + REL)
        })
    }

    /// Record the computed `rss` `v` of cluster `k` (an item's own, with
    /// this sweep's coefficients) as an upper bound on `||R b_k - c||`.
    #[inline]
    pub(crate) fn record_own(&self, k: usize, own: &mut OwnRef, v: f64, rss0: f64, fro: f64) {
        let sq = (v - rss0 + REL * v.abs()).max(0.0);
        *own = OwnRef {
            slot: self.slot_of[k],
            sweep: self.sweep,
            upper: if v.is_finite() {
                sq.sqrt() * (1.0 + REL) + ABS * fro * self.bnorm[k]
            } else {
                f64::INFINITY
            },
        };
    }

    /// A row was settled by its references alone: `others` entries
    /// screened and the own entry left at its bound.
    #[inline]
    pub(crate) fn note_lazy_own(&self, others: usize) {
        self.screened.fetch_add(others, Ordering::Relaxed);
        self.lazy_own.fetch_add(1, Ordering::Relaxed);
    }

    /// Cluster `k` was computed for an item (its bound did not screen it)
    /// and came out beyond the limit after all.
    #[inline]
    pub(crate) fn note_stale(&self, k: usize) {
        self.stale[self.slot_of[k]].fetch_add(1, Ordering::Relaxed);
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::engine::LinearShared;
    use crate::engine::batch::rss_one;
    use rand::{RngExt, SeedableRng};

    /// For coefficients moved from their references by steps from 0 to far
    /// beyond the clusters' spread, the bound on `rss` is never above the
    /// computed value, and with no move it is tight; a value recorded for
    /// moved coefficients keeps bounding the reference's norm; a slot
    /// refreshed or taken over by another cluster forgets the old norms.
    #[test]
    fn bounds_across_sweeps_are_below_the_values() {
        let (data, labels) =
            crate::sim::synthetic::sparse_linear_mixture(60, 15, 12, 6, 0.2, 3).unwrap();
        let shared = LinearShared::from_dataset(&data).unwrap();
        let (m, p) = (data.len(), data.n_features());
        let k = 1 + labels.iter().max().unwrap();
        let mut rng = rand::rngs::StdRng::seed_from_u64(4);
        let base: Vec<f64> = (0..k * p).map(|_| rng.random_range(-2.0..2.0)).collect();
        let rss = |i: usize, b: &[f64]| rss_one(pulp::Scalar::new(), &shared.item_tiles(i), b);
        let mut refs = ScreenRefs::default();
        refs.prepare(1, m, p, &labels, &base);
        assert!((0..k).all(|c| refs.plan.refreshes(c)), "no references yet");
        let cap = refs.table.cap;
        for (i, &own_label) in labels.iter().enumerate() {
            let it = shared.item_tiles(i);
            let row = &mut refs.table.norm[i * cap..(i + 1) * cap];
            for c in 0..k {
                let v = rss(i, &base[c * p..(c + 1) * p]);
                refs.plan
                    .update(c, row, v, it.rss0(), shared.operator_norms(i));
                if c == own_label {
                    let own = &mut refs.table.own[i];
                    refs.plan
                        .record_own(c, own, v, it.rss0(), shared.operator_norms(i).1);
                }
            }
        }
        let (mut tight, mut checked) = (0, 0);
        for step in [0.0, 1e-9, 1e-4, 0.01, 0.3, 3.0] {
            // the same move for every cluster, so none counts as another cluster
            let dir: Vec<f64> = (0..p).map(|_| rng.random_range(-1.0..1.0)).collect();
            let norm = dir.iter().map(|d| d * d).sum::<f64>().sqrt();
            let now: Vec<f64> = base
                .iter()
                .enumerate()
                .map(|(j, b)| b + step * dir[j % p] / norm)
                .collect();
            refs.prepare(1, m, p, &labels, &now);
            assert!((0..k).all(|c| !refs.plan.refreshes(c)), "step {step}");
            for (i, &own_label) in labels.iter().enumerate() {
                let it = shared.item_tiles(i);
                let row = &mut refs.table.norm[i * cap..(i + 1) * cap];
                for c in 0..k {
                    let exact = rss(i, &now[c * p..(c + 1) * p]);
                    let lb = refs
                        .plan
                        .lower_rss(c, row, it.rss0(), shared.operator_norms(i));
                    assert!(
                        lb <= exact,
                        "step {step} item {i} cluster {c}: {lb} > {exact}"
                    );
                    checked += 1;
                    if step == 0.0 {
                        assert!(lb >= exact * (1.0 - 1e-6) - 1e-9, "{lb} vs {exact}");
                        tight += 1;
                    }
                    if c == own_label {
                        // the own entry's upper bound, from the first sweep's value
                        let own = &refs.table.own[i];
                        let ub = refs
                            .plan
                            .upper_rss(c, own, it.rss0(), shared.operator_norms(i));
                        let ub = ub.expect("recorded within the history");
                        assert!(ub >= exact, "step {step} item {i}: {ub} < {exact}");
                        if step == 0.0 {
                            assert!(ub <= exact * (1.0 + 1e-6) + 1e-9, "{ub} vs {exact}");
                        }
                    }
                    // recording the moved value keeps a bound on the reference's norm
                    refs.plan
                        .update(c, row, exact, it.rss0(), shared.operator_norms(i));
                    let at_ref = rss(i, &base[c * p..(c + 1) * p]) - it.rss0();
                    let s = refs.plan.slot_of[c];
                    assert!(row[s] <= at_ref.max(0.0).sqrt(), "step {step} {i} {c}");
                }
            }
        }
        assert!(tight == m * k && checked == 6 * m * k);
        // two clusters trade coefficients: far more than the others move
        let mut swapped = base.clone();
        for j in 0..p {
            swapped.swap(j, p + j);
        }
        refs.prepare(1, m, p, &labels, &swapped);
        let refreshed: Vec<bool> = (0..k).map(|c| refs.plan.refreshes(c)).collect();
        assert!(refreshed[0] && refreshed[1] && !refreshed[2..].iter().any(|&r| r));
        // relabelled clusters find their slots through their anchors
        let relabelled: Vec<usize> = labels.iter().map(|&l| (l + 1) % k).collect();
        let mut rotated = vec![0.0; k * p];
        for c in 0..k {
            let to = (c + 1) % k;
            rotated[to * p..(to + 1) * p].copy_from_slice(&swapped[c * p..(c + 1) * p]);
        }
        let slots: Vec<usize> = (0..k).map(|c| refs.plan.slot_of[c]).collect();
        refs.prepare(1, m, p, &relabelled, &rotated);
        for (c, &slot) in slots.iter().enumerate() {
            assert_eq!(refs.plan.slot_of[(c + 1) % k], slot);
            assert!(!refs.plan.refreshes((c + 1) % k));
        }
        // items whose rows came from another kernel forget the refreshed slots
        let mut fresh = rotated.clone();
        fresh[..p].iter_mut().for_each(|b| *b += 50.0);
        refs.prepare(1, m, p, &relabelled, &fresh);
        assert!(refs.plan.refreshes(0));
        refs.forget_refreshed(0..m);
        let s0 = refs.plan.slot_of[0];
        assert!((0..m).all(|i| refs.table.norm[i * cap + s0] == f64::NEG_INFINITY));
    }
}

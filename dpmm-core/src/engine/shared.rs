//! Per-trajectory data of the shared assignment kernel, computed once per
//! dataset: [`LinearShared`].
//!
//! For each trajectory `i` it keeps a factor `R_i` (`r_i x p`, `r_i =
//! rank(X_i) <= min(n_i, p)`) with `R_i'R_i = X_i'X_i`, `c_i` with
//! `R_i'c_i = X_i'Y_i` (for data `X_i = Q_i R_i`, `c_i = Q_i'Y_i`),
//! `Y_i'Y_i` and `n_i`. With them (MATH.md section 2)
//!
//! ```text
//! log N(Y_i | X_i b, s2 I) = -n_i/2 log(2 pi s2) - ((Y_i'Y_i - c_i'c_i) + ||R_i b - c_i||^2) / (2 s2)
//! ```
//!
//! so the point log-likelihoods of all `m` trajectories under `K` clusters
//! come from one matrix product per trajectory, `R_i B` with `B = [b_1 ..
//! b_K]` (`O(sum_i r_i p K)` flops, fewer for echelon factors, whose
//! leading zeros are skipped), computed in blocks of trajectories in
//! parallel by a register-blocked kernel on row tiles of the factors
//! ([`LinearShared::ln_likelihood_matrix`]; layout in `super::batch`). The
//! same tiles give the integrated marginals of Algorithm 8's auxiliaries.
//! The assignment sweep computes it row by row
//! ([`LinearShared::ln_likelihood_row`]), screening out clusters whose
//! weight is certain to vanish ([`Screen`]). Without a screen, the
//! statistics packed sixteen trajectories to a group give the whole matrix
//! with fewer bytes read and no squaring step (`super::packed`, after
//! [`LinearShared::prepare_packed`]).

use super::batch::{BoundTerms, ItemTiles, TW, Tiles, r_tiles, rtc_of};
use super::packed::{GROUP, PackedStats};
use super::rows::RowsOp;
pub(crate) use super::rows::{LikelihoodInputs, Screen};
use super::screen_refs::RefRow;
use crate::data::{Dataset, SuffStats};
use crate::error::{DpmmError, Result};
use crate::tolerances::FINGERPRINT_REL;
use nalgebra::DMatrix;
use rayon::prelude::*;

/// Trajectories per block of the batched likelihood products (fixed, so the
/// result does not depend on the number of threads).
pub(crate) const BLOCK: usize = 32;

/// Cached per-trajectory factors and statistics for
/// [`super::assignment_sweep`]; build once per dataset, reuse for every sweep.
///
/// ```
/// use dpmm_core::data::LinearSystem;
/// use dpmm_core::engine::LinearShared;
/// use nalgebra::{DMatrix, DVector};
/// let x = DMatrix::from_fn(3, 5, |r, c| (r + 2 * c) as f64);   // rank 2 < p = 5
/// let s = LinearSystem::new("t", DVector::from_vec(vec![1.0, 0.0, 2.0]), x)
///     .unwrap()
///     .suff_stats();
/// let shared = LinearShared::new(std::slice::from_ref(&s)).unwrap();
/// assert_eq!(shared.rank(0), 2);
/// let r = shared.factor(0);
/// assert!((r.transpose() * r - &s.xtx).amax() < 1e-9);
/// ```
#[derive(Debug, Clone)]
pub struct LinearShared {
    m: usize,
    p: usize,
    /// Rank `r_i` of each trajectory's factor (its rows).
    ranks: Vec<usize>,
    /// The factors `R_i` in row tiles with `c_i` (`R_i'c_i = X_i'Y_i`), in
    /// the `super::batch` layout, back to back.
    tiles: Tiles,
    /// Tile offset of each trajectory (`m + 1` entries).
    tile_offsets: Vec<usize>,
    /// `(X'X, X'Y, Y'Y)` packed sixteen trajectories to a group, built by
    /// [`LinearShared::prepare_packed`] the first time it is wanted
    /// (it is about 21 KB per trajectory at `p = 71`).
    packed: std::sync::OnceLock<PackedStats>,
    yty: Vec<f64>,
    n: Vec<usize>,
    /// Whether the `r x r` (Woodbury) path is cheaper than the `p x p` one
    /// for integrated marginals of trajectory `i`.
    low: Vec<bool>,
    /// `R_i'c_i` (`m x p`), the pivot columns of the echelon factors (none
    /// for the others), back to back from `pivot_offsets[i]`, and
    /// `ln prod_a R_i[a, piv_a]^2`: the terms of
    /// `super::batch::ln_marginal_bounds`.
    rtc: Vec<f64>,
    /// Upper bounds on `(||R_i||_2, ||R_i||_F)`, for the screen's bounds
    /// across sweeps (`super::screen_refs`).
    norms: Vec<(f64, f64)>,
    pivot_cols: Vec<u32>,
    pivot_offsets: Vec<usize>,
    ln_pivots: Vec<f64>,
    /// `sum_i (n_i + Y_i'Y_i)`, to catch a mismatched dataset.
    fingerprint: f64,
    /// Unique to the data this was built from ([`LinearShared::data_id`]).
    id: u64,
}

/// The next [`LinearShared::data_id`].
static NEXT_DATA_ID: std::sync::atomic::AtomicU64 = std::sync::atomic::AtomicU64::new(1);

impl LinearShared {
    /// Factor every trajectory's `X_i'X_i` (`O(m p^3)`, in parallel): an
    /// upper-echelon `R_i` (Cholesky without pivoting, skipping columns in
    /// the span of earlier ones) when it reproduces `X_i'X_i` to `1e-11` of
    /// its largest diagonal entry, else `R_i = diag(sqrt(l)) V'` from the
    /// symmetric eigen-decomposition, over the eigenvalues
    /// `l_j > 1e-12 max(l)`. Errors if there are no items, the
    /// items disagree on `p`, or a statistic is not finite.
    pub fn new(items: &[SuffStats]) -> Result<Self> {
        Self::with_progress(items, &|_| {})
    }

    /// [`LinearShared::new`], calling `progress(done)` with the number of
    /// trajectories factored so far (from the worker threads, every 256
    /// trajectories and at the end; the factorisations are most of the
    /// cost), for a progress bar on large inputs.
    ///
    /// ```
    /// use dpmm_core::engine::LinearShared;
    /// use std::sync::atomic::{AtomicUsize, Ordering};
    /// let (data, _) = dpmm_core::sim::synthetic::sparse_linear_mixture(300, 4, 10, 2, 0.3, 1).unwrap();
    /// let last = AtomicUsize::new(0);
    /// let sh = LinearShared::with_progress(data.stats(), &|d| {
    ///     last.fetch_max(d, Ordering::Relaxed);
    /// })
    /// .unwrap();
    /// assert_eq!(sh.n_items(), 300);
    /// assert_eq!(last.into_inner(), 300);
    /// ```
    pub fn with_progress(items: &[SuffStats], progress: &(dyn Fn(usize) + Sync)) -> Result<Self> {
        let m = items.len();
        if m == 0 {
            return Err(DpmmError::Empty {
                what: "linear kernel: no trajectories".into(),
            });
        }
        let p = items[0].p();
        for (i, s) in items.iter().enumerate() {
            if s.p() != p {
                return Err(DpmmError::DimensionMismatch {
                    trajectory: i.to_string(),
                    field: "features".into(),
                    expected: p,
                    got: s.p(),
                });
            }
            if let Some(v) = s
                .xtx
                .iter()
                .chain(s.xty.iter())
                .chain(std::iter::once(&s.yty))
                .find(|v| !v.is_finite())
            {
                return Err(DpmmError::invalid(
                    &format!("sufficient statistics of trajectory {i}"),
                    *v,
                    "must be finite",
                ));
            }
        }
        let done = std::sync::atomic::AtomicUsize::new(0);
        let factors: Vec<(DMatrix<f64>, Vec<f64>)> = items
            .par_iter()
            .map(|s| {
                let f = factor_of(s);
                let d = done.fetch_add(1, std::sync::atomic::Ordering::Relaxed) + 1;
                if d.is_multiple_of(256) || d == m {
                    progress(d);
                }
                f
            })
            .collect();
        let ranks: Vec<usize> = factors.iter().map(|(f, _)| f.nrows()).collect();
        let low = factors
            .iter()
            .map(|(f, _)| {
                let (r, pf) = (f.nrows() as f64, p as f64);
                // SYRK r^2 p / 2 + Cholesky r^3 / 3 versus Cholesky p^3 / 3 + copy p^2;
                // a zero-rank trajectory (all-zero features) has no r x r system
                f.nrows() > 0
                    && f.nrows() < p
                    && r * r * pf / 2.0 + r * r * r / 3.0 < pf * pf * pf / 3.0 + pf * pf
            })
            .collect();
        let mut pivot_cols = Vec::new();
        let mut pivot_offsets = vec![0];
        let mut ln_pivots = Vec::with_capacity(m);
        for (f, _) in &factors {
            ln_pivots.push(echelon_pivots(f, &mut pivot_cols));
            pivot_offsets.push(pivot_cols.len());
        }
        pivot_cols.shrink_to_fit();
        let norms = factors.par_iter().map(|(f, _)| operator_norms(f)).collect();
        // the tiles at their exact size, each factor dropped once copied (so
        // the factors and the tiles are never both held in full)
        let mut tile_offsets = Vec::with_capacity(m + 1);
        tile_offsets.push(0);
        let mut tiles = Tiles::with_capacity(ranks.iter().map(|&r| r_tiles(r)).sum(), p);
        for (f, c) in factors {
            // the transpose's column-major storage is f's rows, back to back
            tiles.push(f.transpose().as_slice(), &c, f.nrows(), p);
            tile_offsets.push(tiles.len());
        }
        let mut rtc = vec![0.0; m * p];
        for (i, out) in rtc.chunks_exact_mut(p).enumerate() {
            rtc_of(tiles.item(tile_offsets[i], ranks[i], p, 0.0, 0), out);
        }
        Ok(Self {
            m,
            p,
            norms,
            rtc,
            pivot_cols,
            pivot_offsets,
            ln_pivots,
            ranks,
            tiles,
            tile_offsets,
            packed: std::sync::OnceLock::new(),
            yty: items.iter().map(|s| s.yty).collect(),
            n: items.iter().map(|s| s.n).collect(),
            low,
            fingerprint: fingerprint(items),
            id: NEXT_DATA_ID.fetch_add(1, std::sync::atomic::Ordering::Relaxed),
        })
    }

    /// [`LinearShared::new`] on a dataset's statistics.
    pub fn from_dataset(data: &Dataset) -> Result<Self> {
        Self::new(data.stats())
    }

    /// An identity of the data: distinct for every [`LinearShared::new`]
    /// (even on statistics of the same shape), kept by clones. What the
    /// sweep caches across sweeps is keyed on it ([`super::SweepOptions::refs`]).
    #[must_use]
    pub fn data_id(&self) -> u64 {
        self.id
    }

    /// Number of trajectories `m`.
    #[must_use]
    pub fn n_items(&self) -> usize {
        self.m
    }

    /// Number of features `p`.
    #[must_use]
    pub fn n_features(&self) -> usize {
        self.p
    }

    /// Numerical rank `r_i` of `X_i'X_i` (rows of its factor).
    #[must_use]
    pub fn rank(&self, i: usize) -> usize {
        self.ranks[i]
    }

    /// The factor `R_i` (`r_i x p`) with `R_i'R_i = X_i'X_i` (a copy of the
    /// one the kernels read).
    #[must_use]
    pub fn factor(&self, i: usize) -> DMatrix<f64> {
        let it = self.item_tiles(i);
        DMatrix::from_fn(it.r, self.p, |a, j| it.r_at(a, j))
    }

    /// Trajectory `i`'s row tiles of `R_i` with `c_i`, `Y_i'Y_i` and `n_i`
    /// (`super::batch` layout).
    pub(crate) fn item_tiles(&self, i: usize) -> ItemTiles<'_> {
        self.tiles.item(
            self.tile_offsets[i],
            self.rank(i),
            self.p,
            self.yty[i],
            self.n[i],
        )
    }

    /// Upper bounds on trajectory `i`'s `||R_i||_2` and `||R_i||_F`
    /// ([`operator_norms`]).
    pub(crate) fn operator_norms(&self, i: usize) -> (f64, f64) {
        self.norms[i]
    }

    /// Trajectory `i`'s `R'c`, pivot columns and `ln det(R_S)^2` (no columns
    /// unless its factor is echelon).
    pub(crate) fn bound_terms(&self, i: usize) -> BoundTerms<'_> {
        BoundTerms {
            rtc: &self.rtc[i * self.p..(i + 1) * self.p],
            cols: &self.pivot_cols[self.pivot_offsets[i]..self.pivot_offsets[i + 1]],
            ln_det2: self.ln_pivots[i],
        }
    }

    /// Whether integrated marginals of trajectory `i` go through the `r x r`
    /// system (cheaper when `r_i` is well below `p`).
    #[must_use]
    pub fn uses_low_rank(&self, i: usize) -> bool {
        self.low[i]
    }

    /// Errors unless `items` look like the statistics this was built from
    /// (same count, `p`, and `sum_i (n_i + Y_i'Y_i)`).
    pub fn check_items(&self, items: &[SuffStats]) -> Result<()> {
        if items.len() != self.m {
            return Err(DpmmError::DimensionMismatch {
                trajectory: "-".into(),
                field: "linear kernel items".into(),
                expected: self.m,
                got: items.len(),
            });
        }
        if items[0].p() != self.p {
            return Err(DpmmError::DimensionMismatch {
                trajectory: "0".into(),
                field: "features".into(),
                expected: self.p,
                got: items[0].p(),
            });
        }
        let f = fingerprint(items);
        if (f - self.fingerprint).abs() > FINGERPRINT_REL * self.fingerprint.abs().max(1.0) {
            return Err(DpmmError::Config(
                "linear kernel: the statistics differ from those LinearShared was built from"
                    .into(),
            ));
        }
        Ok(())
    }

    /// Build the packed statistics of `items` (the statistics this was built
    /// from; checked when they are built) if they are not built yet: from then on
    /// [`LinearShared::ln_likelihood_matrix`] uses them for whole matrices
    /// (measured with `cargo bench -p dpmm-core --bench likelihood`, group
    /// `likelihood_matrix_*`: 12-15% faster than the tiles
    /// at m = 474 and 5000). Algorithm 2's sweep calls it when its screened
    /// rows do not pay (`super::sweep`).
    pub fn prepare_packed(&self, items: &[SuffStats]) -> Result<()> {
        if self.packed.get().is_none() {
            self.check_items(items)?;
            self.packed.get_or_init(|| PackedStats::new(items, self.p));
        }
        Ok(())
    }

    /// Whether the packed statistics have been built.
    #[cfg(test)]
    pub(crate) fn uses_packed(&self) -> bool {
        self.packed.get().is_some()
    }

    /// Point log-likelihoods `log N(Y_i | X_i b_k, s2_k I)` of the items
    /// `from..m` under `K` clusters (`betas` is `p x K` column-major, one
    /// column per cluster, `noise[k] = s2_k`), written to
    /// `out[i * stride + cols[k]]`. Fixed blocks of trajectories are
    /// processed in parallel (the two products `R_i B` and `X_i'Y_i . B` of
    /// the module formula per trajectory, or, once
    /// [`LinearShared::prepare_packed`] has run, with many clusters and
    /// `from` a multiple of 32, one product of packed statistics), so the result
    /// does not depend on the number of threads.
    #[allow(clippy::too_many_arguments)]
    pub fn ln_likelihood_matrix(
        &self,
        betas: &[f64],
        noise: &[f64],
        cols: &[usize],
        from: usize,
        out: &mut [f64],
        stride: usize,
    ) {
        if noise.is_empty() || from >= self.m {
            return;
        }
        debug_assert!(out.len() >= self.m * stride);
        let inputs = LikelihoodInputs::new(self.p, betas, noise, cols);
        let out = &mut out[from * stride..self.m * stride];
        if inputs.kp > 0
            && from.is_multiple_of(BLOCK)
            && let Some(pk) = self.packed.get()
        {
            let mut w = Vec::new();
            PackedStats::pack_clusters(&inputs.bpack, noise.len(), self.p, inputs.kp, &mut w);
            self.packed_likelihoods(pk, &inputs, &w, from, out, stride);
        } else {
            self.tiled_likelihoods(&inputs, from, out, stride);
        }
    }

    /// [`LinearShared::ln_likelihood_matrix`] for items `from..m` from the
    /// row tiles of the factors, into `out` (rows `from..m`).
    fn tiled_likelihoods(
        &self,
        inputs: &LikelihoodInputs<'_>,
        from: usize,
        out: &mut [f64],
        stride: usize,
    ) {
        out.par_chunks_mut(BLOCK * stride)
            .enumerate()
            .for_each_init(Vec::new, |buf: &mut Vec<f64>, (blk, chunk)| {
                let i0 = from + blk * BLOCK;
                let i1 = (i0 + BLOCK).min(self.m);
                pulp::Arch::new().dispatch(RowsOp {
                    sh: self,
                    inputs,
                    i0,
                    i1,
                    stride,
                    screen: None,
                    refs: None,
                    out: chunk,
                    buf,
                });
            });
    }

    /// [`LinearShared::ln_likelihood_matrix`] for items `from..m` (`from` a
    /// multiple of [`BLOCK`], many clusters) from the packed statistics and
    /// the clusters packed into `w` ([`PackedStats::pack_clusters`]), into
    /// `out` (rows `from..m`).
    fn packed_likelihoods(
        &self,
        pk: &PackedStats,
        cx: &LikelihoodInputs<'_>,
        w: &[f64],
        from: usize,
        out: &mut [f64],
        stride: usize,
    ) {
        let groups = pk.n_groups();
        out.par_chunks_mut(BLOCK * stride)
            .enumerate()
            .for_each(|(blk, chunk)| {
                pulp::Arch::new().dispatch(PackedOp {
                    sh: self,
                    pk,
                    cx,
                    w,
                    g0: (from + blk * BLOCK) / GROUP,
                    g1: ((from + (blk + 1) * BLOCK) / GROUP).min(groups),
                    out: chunk,
                    stride,
                });
            });
    }

    /// Row `i` of [`LinearShared::ln_likelihood_matrix`] for prepared
    /// `inputs` into `out` (`buf` is scratch), from the tiles: the
    /// assignment sweep's rows (in Algorithm 8's fused pass, the auxiliaries
    /// read the same tiles next). With a `screen`, an
    /// entry may be `-inf` instead of its value, but only where that value is
    /// negligible in the assignment draw ([`Screen`]). Returns whether the
    /// own entry was left at a lower bound ([`Screen::new_weight`]).
    #[allow(clippy::too_many_arguments)]
    pub(crate) fn ln_likelihood_row(
        &self,
        inputs: &LikelihoodInputs<'_>,
        i: usize,
        screen: Option<Screen>,
        refs: Option<RefRow<'_>>,
        out: &mut [f64],
        buf: &mut Vec<f64>,
    ) -> bool {
        pulp::Arch::new().dispatch(RowsOp {
            sh: self,
            inputs,
            i0: i,
            i1: (i + 1).min(self.m),
            stride: 0,
            screen,
            refs,
            out,
            buf,
        })
    }
}

/// Per-trajectory weights applied to built factors: [`LinearShared::rescaled`].
///
/// Invariant (exact in real arithmetic): scaling trajectory `i`'s data by
/// `sqrt(w_i)` (`X_i -> sqrt(w_i) X_i`, `Y_i -> sqrt(w_i) Y_i`, so `w_i X'X`,
/// `w_i X'Y`, `w_i Y'Y`) scales its factor `R_i` and its `c_i = Q_i'Y_i` by
/// `sqrt(w_i)` (`Q_i` is unchanged), `R_i'c_i` and `Y_i'Y_i` by `w_i`, the
/// norm bounds of `R_i` by `sqrt(w_i)` and `ln prod_a R_i[a, piv_a]^2` by
/// `r_i ln w_i`; the ranks, pivot columns, leading zeros and the choice of
/// the low-rank path do not change (every tolerance of
/// [`LinearShared::new`] is relative to the data's scale). Checked against
/// [`LinearShared::new`] on the scaled statistics by the tests below.
impl LinearShared {
    /// These factors for the data with trajectory `i` scaled by `sqrt(w[i])`
    /// (statistics `w_i X'X`, `w_i X'Y`, `w_i Y'Y`, `n_i` unchanged): what
    /// [`LinearShared::new`] gives on those statistics, in `O(sum_i r_i p)`
    /// instead of a factorisation per trajectory. The result has a new
    /// [`LinearShared::data_id`] (the sweep's cross-sweep caches key on it)
    /// and no packed statistics (built again by
    /// [`LinearShared::prepare_packed`] on the scaled statistics).
    ///
    /// Errors if `w` does not have one entry per trajectory, or a weight is
    /// not finite and `> 0`.
    ///
    /// ```
    /// use dpmm_core::data::LinearSystem;
    /// use dpmm_core::sparse::LinearShared;
    /// use nalgebra::{DMatrix, DVector};
    /// let x = DMatrix::from_fn(4, 2, |r, c| (r + 3 * c) as f64 - 2.0);
    /// let s = LinearSystem::new("t", DVector::from_vec(vec![1.0, 0.0, 2.0, -1.0]), x)
    ///     .unwrap()
    ///     .suff_stats();
    /// let shared = LinearShared::new(std::slice::from_ref(&s)).unwrap();
    /// let scaled = shared.rescaled(&[2.5]).unwrap();
    /// let r = scaled.factor(0);
    /// assert!((r.transpose() * r - &s.xtx * 2.5).amax() < 1e-9);
    /// assert_ne!(scaled.data_id(), shared.data_id());
    /// ```
    pub fn rescaled(&self, w: &[f64]) -> Result<Self> {
        if w.len() != self.m {
            return Err(DpmmError::DimensionMismatch {
                trajectory: "(weights)".into(),
                field: "per-trajectory weights".into(),
                expected: self.m,
                got: w.len(),
            });
        }
        if let Some((i, &wi)) = w
            .iter()
            .enumerate()
            .find(|(_, wi)| !(wi.is_finite() && **wi > 0.0))
        {
            return Err(DpmmError::invalid(
                &format!("weight of trajectory {i}"),
                wi,
                "must be finite and > 0",
            ));
        }
        let p = self.p;
        let mut tiles = Tiles::default();
        let mut tile_offsets = Vec::with_capacity(self.m + 1);
        tile_offsets.push(0);
        let (mut rows, mut c) = (Vec::new(), Vec::new());
        for (i, &wi) in w.iter().enumerate() {
            let it = self.item_tiles(i);
            let s = wi.sqrt();
            rows.clear();
            for a in 0..it.r {
                rows.extend((0..p).map(|j| s * it.r_at(a, j)));
            }
            c.clear();
            c.extend(it.c[..it.r].iter().map(|v| s * v));
            tiles.push(&rows, &c, it.r, p);
            tile_offsets.push(tiles.len());
        }
        let mut rtc = self.rtc.clone();
        for (out, &wi) in rtc.chunks_exact_mut(p.max(1)).zip(w) {
            out.iter_mut().for_each(|v| *v *= wi);
        }
        // the bounds stay bounds: one rounding of the product, covered by
        // a few ulps on top of the 1e-12 slack of `operator_norms`
        let grow = 1.0 + 4.0 * f64::EPSILON;
        let norms = self
            .norms
            .iter()
            .zip(w)
            .map(|(&(spec, fro), &wi)| {
                let s = wi.sqrt() * grow;
                (spec * s, fro * s)
            })
            .collect();
        let ln_pivots = (0..self.m)
            .map(|i| {
                let echelon = self.pivot_offsets[i + 1] > self.pivot_offsets[i];
                if echelon {
                    self.ln_pivots[i] + self.ranks[i] as f64 * w[i].ln()
                } else {
                    self.ln_pivots[i]
                }
            })
            .collect();
        let yty: Vec<f64> = self.yty.iter().zip(w).map(|(y, wi)| y * wi).collect();
        let fingerprint = self.n.iter().zip(&yty).map(|(&n, y)| n as f64 + y).sum();
        Ok(Self {
            m: self.m,
            p,
            ranks: self.ranks.clone(),
            tiles,
            tile_offsets,
            packed: std::sync::OnceLock::new(),
            yty,
            n: self.n.clone(),
            low: self.low.clone(),
            rtc,
            norms,
            pivot_cols: self.pivot_cols.clone(),
            pivot_offsets: self.pivot_offsets.clone(),
            ln_pivots,
            fingerprint,
            id: NEXT_DATA_ID.fetch_add(1, std::sync::atomic::Ordering::Relaxed),
        })
    }
}

/// [`LinearShared::rescaled`] against [`LinearShared::new`] on the scaled
/// statistics.
#[cfg(test)]
mod rescaled_tests {
    use super::tests::items;
    use super::*;
    use crate::data::LinearSystem;
    use nalgebra::DVector;

    fn close(a: f64, b: f64, scale: f64) -> bool {
        (a - b).abs() <= 1e-12 * scale.max(1e-300)
    }

    /// Every cached quantity (factor, `c`, `Y'Y`, `R'c`, norm bounds, pivot
    /// terms, ranks, low-rank choice) and the likelihood matrix agree with a
    /// fresh build on `w_i`-scaled statistics to 1e-12 relative (of the
    /// largest entry of each quantity), for echelon factors with `n < p`
    /// and `n > p`, a repeated column and weights over four decades.
    #[test]
    #[allow(clippy::needless_range_loop)] // i indexes four parallel structures
    fn rescaled_equals_new_on_scaled_statistics() {
        let mut sets = vec![items(7, 4, 9), items(6, 12, 7)];
        // a repeated column: rank below p, pivots skip a column
        let x = DMatrix::from_fn(9, 5, |r, c| ((r * (c % 4 + 2) * 7) % 11) as f64 / 3.0 - 1.0);
        let mut x2 = x.clone();
        x2.set_column(2, &x.column(0).clone_owned());
        let y = DVector::from_fn(9, |r, _| (r % 4) as f64 - 1.2);
        sets.push(vec![
            LinearSystem::new("t", y.clone(), x2).unwrap().suff_stats(),
            LinearSystem::new("t", y, x).unwrap().suff_stats(),
        ]);
        for its in sets {
            let m = its.len();
            let p = its[0].p();
            let w: Vec<f64> = (0..m)
                .map(|i| 10f64.powf(i as f64 * 4.0 / m as f64 - 2.0))
                .collect();
            let scaled: Vec<SuffStats> = its
                .iter()
                .zip(&w)
                .map(|(s, wi)| {
                    let mut o = s.clone();
                    o.xtx *= *wi;
                    o.xty *= *wi;
                    o.yty *= *wi;
                    o
                })
                .collect();
            let base = LinearShared::new(&its).unwrap();
            let got = base.rescaled(&w).unwrap();
            let want = LinearShared::new(&scaled).unwrap();
            assert_ne!(got.data_id(), base.data_id());
            assert_ne!(got.data_id(), want.data_id());
            got.check_items(&scaled).unwrap();
            assert_eq!(got.ranks, want.ranks);
            assert_eq!(got.low, want.low);
            assert_eq!(got.pivot_cols, want.pivot_cols);
            assert_eq!(got.pivot_offsets, want.pivot_offsets);
            assert_eq!(got.tile_offsets, want.tile_offsets);
            for i in 0..m {
                let (g, h) = (got.item_tiles(i), want.item_tiles(i));
                assert_eq!(g.lz, h.lz, "item {i}");
                let (rg, rh) = (got.factor(i), want.factor(i));
                let scale = rh.amax();
                if !got.bound_terms(i).cols.is_empty() {
                    // echelon factors are unique: compare them entrywise
                    assert!((&rg - &rh).amax() <= 1e-12 * scale, "item {i} factor");
                    let cs = h.c.iter().fold(0.0_f64, |a, v| a.max(v.abs()));
                    for (a, b) in g.c.iter().zip(h.c) {
                        assert!(close(*a, *b, cs), "item {i} c: {a} vs {b}");
                    }
                }
                let gram = rg.transpose() * &rg;
                assert!((&gram - &scaled[i].xtx).amax() <= 1e-11 * scaled[i].xtx.amax());
                assert!(close(g.yty, h.yty, h.yty));
                assert!(close(g.cc, h.cc, h.yty));
                let (tg, th) = (got.bound_terms(i), want.bound_terms(i));
                let rs = th.rtc.iter().fold(0.0_f64, |a, v| a.max(v.abs()));
                for (a, b) in tg.rtc.iter().zip(th.rtc) {
                    assert!(close(*a, *b, rs), "item {i} R'c: {a} vs {b}");
                }
                assert!((tg.ln_det2 - th.ln_det2).abs() <= 1e-10 * th.ln_det2.abs().max(1.0));
                let ((s1, f1), (s2, f2)) = (got.operator_norms(i), want.operator_norms(i));
                assert!(close(s1, s2, s2) && close(f1, f2, f2), "item {i} norms");
                // still upper bounds of the scaled factor's norms
                let fro = rh.norm();
                assert!(f1 >= fro && s1 >= rh.singular_values().max() * (1.0 - 1e-15));
            }
            // the likelihood matrix of both, against the per-item formula
            let k = 3;
            let betas: Vec<f64> = (0..k * p)
                .map(|v| ((v * 5) % 7) as f64 / 5.0 - 0.5)
                .collect();
            let noise = [0.4, 0.9, 1.7];
            let cols = [0, 1, 2];
            let (mut a, mut b) = (vec![0.0; m * k], vec![0.0; m * k]);
            got.ln_likelihood_matrix(&betas, &noise, &cols, 0, &mut a, k);
            want.ln_likelihood_matrix(&betas, &noise, &cols, 0, &mut b, k);
            for (x, y) in a.iter().zip(&b) {
                assert!((x - y).abs() <= 1e-10 * y.abs().max(1.0), "{x} vs {y}");
            }
            // packed statistics are built again on the scaled statistics
            assert!(got.clone().prepare_packed(&its).is_err());
            got.prepare_packed(&scaled).unwrap();
            assert!(got.packed.get().is_some());
        }
    }

    /// Bad weights are typed errors naming the trajectory.
    #[test]
    fn rescaled_rejects_bad_weights() {
        let its = items(3, 4, 2);
        let sh = LinearShared::new(&its).unwrap();
        assert!(sh.rescaled(&[1.0, 1.0]).is_err());
        for bad in [0.0, -1.0, f64::NAN, f64::INFINITY] {
            let e = sh.rescaled(&[1.0, bad, 1.0]).unwrap_err().to_string();
            assert!(e.contains("trajectory 1"), "{e}");
        }
        let same = sh.rescaled(&[1.0; 3]).unwrap();
        assert_eq!(same.factor(2), sh.factor(2));
    }
}

/// Likelihood rows of the trajectories of packed groups `g0..g1` (sixteen
/// trajectories each; see [`LinearShared::packed_likelihoods`]).
struct PackedOp<'a, 'b> {
    sh: &'a LinearShared,
    pk: &'a PackedStats,
    cx: &'a LikelihoodInputs<'a>,
    w: &'a [f64],
    g0: usize,
    g1: usize,
    out: &'b mut [f64],
    stride: usize,
}

impl pulp::WithSimd for PackedOp<'_, '_> {
    type Output = ();
    #[inline(always)]
    fn with_simd<S: pulp::Simd>(self, simd: S) {
        let Self {
            sh,
            pk,
            cx,
            w,
            g0,
            g1,
            out,
            stride,
        } = self;
        let (kp, k) = (cx.kp, cx.noise.len());
        let mut acc = [[[[0.0; TW]; TW]; 2]; MAX_PACKED_BLOCKS];
        for g in g0..g1 {
            for cb0 in (0..kp / TW).step_by(MAX_PACKED_BLOCKS) {
                let nb = (kp / TW - cb0).min(MAX_PACKED_BLOCKS);
                pk.rss_group(simd, g, &w[cb0 * TW..], kp, &mut acc[..nb]);
                for (b, acc_b) in acc[..nb].iter().enumerate() {
                    let cb = cb0 + b;
                    let live = k.saturating_sub(cb * TW).min(TW);
                    for (n, acc_n) in acc_b.iter().enumerate() {
                        for l in 0..TW {
                            let i = g * GROUP + n * TW + l;
                            if i >= sh.m {
                                break;
                            }
                            let row = &mut out[(i - g0 * GROUP) * stride..];
                            let nf = sh.n[i] as f64;
                            for (c, lanes) in acc_n.iter().enumerate().take(live) {
                                let kc = cb * TW + c;
                                let rss = lanes[l].max(0.0);
                                row[cx.cols[kc]] = cx.ll(kc, nf, rss);
                            }
                        }
                    }
                }
            }
        }
    }
}

/// Blocks of eight clusters per pass of [`PackedOp`] over a pair of tiles.
const MAX_PACKED_BLOCKS: usize = 8;

fn fingerprint(items: &[SuffStats]) -> f64 {
    items.iter().map(|s| s.n as f64 + s.yty).sum()
}

/// `R` (`r x p`) with `R'R = X'X`, and `c` with `R'c = X'Y`: the echelon
/// factor when it is accurate ([`echelon_factor`]; `c` by forward
/// substitution on its pivot columns), else from the eigen-decomposition
/// `X'X = V diag(l) V'`, keeping `l_j > 1e-12 max(l)`: `R = diag(sqrt(l)) V'`
/// and `c = diag(l)^-1/2 V'X'Y`. For data `X = Q R` (`Q'Q = I`), this `c`
/// is `Q'Y`: the least-squares projection of `X'Y` on the rows of `R`.
fn factor_of(s: &SuffStats) -> (DMatrix<f64>, Vec<f64>) {
    if let Some(r) = echelon_factor(s) {
        let c = echelon_border(&r, s.xty.as_slice());
        return (r, c);
    }
    if let Some(rc) = pivoted_factor(s) {
        return rc;
    }
    eigen_factor(s)
}

/// The factor of [`factor_of`] by a Cholesky factorisation with diagonal
/// pivoting (Higham, *Accuracy and Stability of Numerical Algorithms*, 2nd
/// ed., section 10.3): `P' X'X P = L L'` stopped once every remaining
/// diagonal entry is at most `1e-12 max_j (X'X)_jj`, so `R = (P L)'` (`r x
/// p`, dense in feature order) has `R'R = X'X` and `c` solves the leading
/// `r x r` triangle of `R'c = X'Y` in pivot order. `O(p^2 r)` where the
/// eigen factor costs `O(p^3)` with a large constant: it serves the
/// rank-deficient and ill-conditioned designs (`n < p`, near-collinear
/// features) that the echelon factor refuses. `None` (use the eigen factor)
/// unless it has at most `n` rows and reproduces `X'X` to `1e-11 max_j
/// (X'X)_jj`, the echelon factor's acceptance test.
fn pivoted_factor(s: &SuffStats) -> Option<(DMatrix<f64>, Vec<f64>)> {
    let p = s.p();
    let max_diag = (0..p).map(|j| s.xtx[(j, j)]).fold(0.0_f64, f64::max);
    if !(max_diag > 0.0 && max_diag.is_finite()) {
        return None;
    }
    // the trailing block in pivot order, symmetrised; columns of L below
    let mut a = DMatrix::from_fn(p, p, |i, j| 0.5 * (s.xtx[(i, j)] + s.xtx[(j, i)]));
    let mut perm: Vec<usize> = (0..p).collect();
    let mut l = DMatrix::zeros(p, p.min(s.n));
    let mut r = 0;
    while r < p {
        let (k, &d) = (r..p)
            .map(|j| (j, &a[(j, j)]))
            .max_by(|x, y| x.1.total_cmp(y.1))?;
        if d <= 1e-12 * max_diag {
            break;
        }
        if r == l.ncols() {
            return None;
        }
        a.swap_rows(r, k);
        a.swap_columns(r, k);
        perm.swap(r, k);
        l.swap_rows(r, k);
        let pivot = d.sqrt();
        l[(r, r)] = pivot;
        for i in r + 1..p {
            l[(i, r)] = a[(i, r)] / pivot;
        }
        for j in r + 1..p {
            let lj = l[(j, r)];
            for i in j..p {
                let v = a[(i, j)] - l[(i, r)] * lj;
                a[(i, j)] = v;
                a[(j, i)] = v;
            }
        }
        r += 1;
    }
    let mut f = DMatrix::zeros(r, p);
    for (i, &col) in perm.iter().enumerate() {
        for a_ in 0..r.min(i + 1) {
            f[(a_, col)] = l[(i, a_)];
        }
    }
    if !reproduces_gram(&f, s, max_diag) {
        return None;
    }
    let mut c = vec![0.0; r];
    for i in 0..r {
        let dot: f64 = (0..i).map(|a_| l[(i, a_)] * c[a_]).sum();
        c[i] = (s.xty[perm[i]] - dot) / l[(i, i)];
    }
    // The equations off the pivots hold to what the dropped part allows:
    // each feature's residual on the pivot features has squared norm at most
    // the stopping threshold, 1e-12 max_diag, so `|X'Y - R'c|_j <= 1e-6
    // sqrt(max_diag Y'Y)` (Cauchy-Schwarz; the eigen factor's dropped
    // eigenvalues, also below 1e-12 max_diag, give the same bound). Twice
    // that, for rounding.
    let rtc = f.transpose() * nalgebra::DVector::from_column_slice(&c);
    let scale = (max_diag * s.yty.max(0.0)).sqrt();
    let off = (rtc - &s.xty).amax();
    (off <= 2e-6 * scale || off == 0.0).then_some((f, c))
}

/// The eigen branch of [`factor_of`].
fn eigen_factor(s: &SuffStats) -> (DMatrix<f64>, Vec<f64>) {
    let p = s.p();
    let eig = nalgebra::SymmetricEigen::new((&s.xtx + s.xtx.transpose()) * 0.5);
    let max = eig.eigenvalues.iter().copied().fold(0.0_f64, f64::max);
    let keep: Vec<usize> = (0..p)
        .filter(|&j| max > 0.0 && eig.eigenvalues[j] > 1e-12 * max)
        .collect();
    let c = keep
        .iter()
        .map(|&k| eig.eigenvectors.column(k).dot(&s.xty) / eig.eigenvalues[k].sqrt())
        .collect();
    let r = DMatrix::from_fn(keep.len(), p, |row, c| {
        eig.eigenvalues[keep[row]].sqrt() * eig.eigenvectors[(c, keep[row])]
    });
    (r, c)
}

/// `c` with `R'c = b` on the pivot columns of an echelon `R` (row `a`'s
/// first nonzero entry, increasing with `a`): forward substitution.
/// Upper bounds on `||R||_2` and `||R||_F`: the Frobenius norm inflated by
/// `1e-12`, and the square root of the largest eigenvalue of `R R'` plus
/// `1e-12 tr(R R')` (a backward-stable symmetric eigensolver is off by a
/// small multiple of `1e-16 ||R R'||_2`), at most the Frobenius bound.
/// A zero-rank trajectory (all features zero, or below the rank tolerance)
/// has a factor with no rows: both norms are exactly zero.
fn operator_norms(r: &DMatrix<f64>) -> (f64, f64) {
    if r.nrows() == 0 || r.ncols() == 0 {
        return (0.0, 0.0);
    }
    let gram = r * r.transpose();
    let trace = gram.trace();
    let fro = trace.sqrt() * (1.0 + 1e-12);
    let top = gram.symmetric_eigenvalues().max();
    let spec = ((top + 1e-12 * trace).max(0.0).sqrt() * (1.0 + 1e-12)).min(fro);
    (spec, fro)
}

fn echelon_border(r: &DMatrix<f64>, b: &[f64]) -> Vec<f64> {
    let mut c: Vec<f64> = Vec::with_capacity(r.nrows());
    for a in 0..r.nrows() {
        let row = r.row(a);
        let j = row.iter().position(|&v| v != 0.0).unwrap_or(0);
        let dot: f64 = c.iter().enumerate().map(|(k, ck)| r[(k, j)] * ck).sum();
        c.push((b[j] - dot) / row[j]);
    }
    c
}

/// If row `a` of `r` starts (its first nonzero) at a column `piv_a` that
/// increases with `a`, append the `piv_a` to `cols` and return
/// `ln prod_a r[a, piv_a]^2` (so `r` restricted to those columns is
/// triangular with that squared determinant); else append nothing and
/// return `0`.
fn echelon_pivots(r: &DMatrix<f64>, cols: &mut Vec<u32>) -> f64 {
    let start = cols.len();
    let mut ln_det2 = 0.0;
    for a in 0..r.nrows() {
        let first = r.row(a).iter().position(|&v| v != 0.0);
        match first {
            Some(j) if cols.len() == start || j > *cols.last().expect("pivot") as usize => {
                cols.push(j as u32);
                ln_det2 += (r[(a, j)] * r[(a, j)]).ln();
            }
            _ => {
                cols.truncate(start);
                return 0.0;
            }
        }
    }
    if ln_det2.is_finite() {
        ln_det2
    } else {
        cols.truncate(start);
        0.0
    }
}

/// An upper-echelon `R` with `R'R = X'X`: the Cholesky factorisation of
/// `X'X` without pivoting, skipping every column whose pivot is below
/// `1e-10 max_j (X'X)_jj` (a column in the span of the earlier ones), so row
/// `k` starts at its pivot column and the pivot columns increase. Row tile
/// `t` of such a factor is zero before feature `8 t`, which the kernels of
/// `super::batch` skip. `None` (use the eigen factor) unless it has at most
/// `n` rows and reproduces `X'X` to `1e-11 max_j (X'X)_jj`; for generic
/// designs with `n < p` it has `n` rows.
fn echelon_factor(s: &SuffStats) -> Option<DMatrix<f64>> {
    let p = s.p();
    let a = &s.xtx;
    let max_diag = (0..p).map(|j| a[(j, j)]).fold(0.0_f64, f64::max);
    if !(max_diag > 0.0 && max_diag.is_finite()) {
        return None;
    }
    let tol = 1e-10 * max_diag;
    // rows of R, back to back (p values each)
    let mut rows: Vec<f64> = Vec::with_capacity(s.n.min(p) * p);
    for i in 0..p {
        let dot = |j: usize| -> f64 { rows.chunks_exact(p).map(|row| row[i] * row[j]).sum() };
        let v = a[(i, i)] - dot(i);
        if v <= tol {
            continue;
        }
        let pivot = v.sqrt();
        let mut row = vec![0.0; p];
        row[i] = pivot;
        for (j, x) in row.iter_mut().enumerate().skip(i + 1) {
            *x = (0.5 * (a[(i, j)] + a[(j, i)]) - dot(j)) / pivot;
        }
        rows.extend(row);
    }
    let r = rows.len() / p;
    if r > s.n {
        return None;
    }
    let f = DMatrix::from_row_slice(r, p, &rows);
    reproduces_gram(&f, s, max_diag).then_some(f)
}

/// Whether `R'R` reproduces `X'X` to `1e-11 max_j (X'X)_jj` (the acceptance
/// test of the echelon and pivoted factors; a NaN refuses).
fn reproduces_gram(f: &DMatrix<f64>, s: &SuffStats, max_diag: f64) -> bool {
    let err = (f.transpose() * f - &s.xtx).amax();
    err <= 1e-11 * max_diag
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::data::LinearSystem;
    use crate::dp::NEGLIGIBLE_LOG_WEIGHT;
    use nalgebra::DVector;

    /// A design whose second feature is the first plus a perturbation at
    /// 5e-6 of its size: the echelon factor skips its pivot (about 3e-11 of
    /// the largest diagonal, under its 1e-10 tolerance) and then misses
    /// `X'X` by more than 1e-11, so it refuses; the pivoted factor keeps
    /// the pivot and reproduces `X'X`, `X'Y` and every residual sum of
    /// squares.
    #[test]
    fn pivoted_factor_serves_a_near_collinear_design() {
        let (n, p) = (12, 5);
        let x = DMatrix::from_fn(n, p, |r, c| {
            let u = ((r * 7 + 3) % 11) as f64 / 5.0 - 1.0;
            match c {
                0 => u,
                1 => u + 5e-6 * (((r * 5 + 1) % 7) as f64 / 3.0 - 1.0),
                _ => ((r * 13 + c * 5) % 9) as f64 / 4.0 - 1.0,
            }
        });
        let y = DVector::from_fn(n, |r, _| ((r * 3) % 7) as f64 / 3.0 - 1.0);
        let s = LinearSystem::new("t", y, x).unwrap().suff_stats();
        assert!(echelon_factor(&s).is_none());
        let (f, c) = pivoted_factor(&s).expect("pivoted factor");
        assert_eq!(f.nrows(), p);
        let max_diag = (0..p).map(|j| s.xtx[(j, j)]).fold(0.0_f64, f64::max);
        assert!((f.transpose() * &f - &s.xtx).amax() <= 1e-11 * max_diag);
        let c = DVector::from_vec(c);
        assert!((f.transpose() * &c - &s.xty).amax() <= 1e-9);
        for k in 0..4 {
            let b = DVector::from_fn(p, |j, _| ((j * 3 + k * 5) % 7) as f64 / 2.0 - 1.5);
            let from_factor = (s.yty - c.dot(&c)) + (&f * &b - &c).norm_squared();
            let rss = s.rss(&b);
            assert!(
                (from_factor - rss).abs() <= 1e-9 * rss.max(1.0),
                "{from_factor} vs {rss}"
            );
        }
    }

    /// Rank-deficient designs (`n < p`, and a repeated column) factor by
    /// the pivoted route with `r = rank` rows.
    #[test]
    fn pivoted_factor_finds_the_rank() {
        let x = DMatrix::from_fn(4, 7, |r, c| {
            let c = if c == 6 { 2 } else { c };
            ((r * 5 + c * 3 + r * c) % 7) as f64 / 3.0 - 1.0
        });
        let y = DVector::from_fn(4, |r, _| r as f64 - 1.5);
        let s = LinearSystem::new("t", y, x.clone()).unwrap().suff_stats();
        let (f, c) = pivoted_factor(&s).expect("pivoted factor");
        assert_eq!(f.nrows(), x.rank(1e-9));
        let max_diag = (0..7).map(|j| s.xtx[(j, j)]).fold(0.0_f64, f64::max);
        assert!((f.transpose() * &f - &s.xtx).amax() <= 1e-11 * max_diag);
        assert!((f.transpose() * DVector::from_vec(c) - &s.xty).amax() <= 1e-9);
    }

    /// Trajectories of uneven lengths with dense, deterministic designs
    /// (shared with `rescaled_tests`).
    pub(super) fn items(m: usize, n: usize, p: usize) -> Vec<SuffStats> {
        (0..m)
            .map(|i| {
                let x = DMatrix::from_fn(n + i % 3, p, |r, c| {
                    ((r * 37 + c * 11 + r * c + i * 5) % 17) as f64 / 8.0 - 1.0
                });
                let y = DVector::from_fn(n + i % 3, |r, _| ((r * 7 + i) % 5) as f64 / 3.0 - 0.6);
                LinearSystem::new("t", y, x).unwrap().suff_stats()
            })
            .collect()
    }

    /// Each factor reproduces `X'X` and has at most `min(n, p)` rows.
    #[test]
    fn factors_reproduce_gram_matrices() {
        let its = items(5, 6, 9);
        let sh = LinearShared::new(&its).unwrap();
        for (i, s) in its.iter().enumerate() {
            let r = sh.factor(i);
            assert!(r.nrows() <= s.n.min(9));
            let err = (r.transpose() * r - &s.xtx).amax();
            assert!(err < 1e-9 * s.xtx.amax(), "item {i}: {err}");
        }
    }

    /// The batched likelihood matrix (tiled kernel, or dot products) equals the
    /// per-item formula from the statistics to 1e-10, for any starting item
    /// and column layout, with per-cluster noise.
    #[test]
    fn batched_likelihoods_equal_per_item() {
        let (m, p) = (37, 7);
        let its = items(m, 4, p);
        let sh = LinearShared::new(&its).unwrap();
        // k = 7 takes the tiled kernel, k = 2 the dot-product path; once the
        // packed statistics are prepared, k = 7 from 0 takes the packed kernel
        for (k, use_packed) in [(7, false), (2, false), (7, true), (2, true)] {
            if use_packed {
                sh.prepare_packed(&its).unwrap();
            }
            assert_eq!(sh.packed.get().is_some(), use_packed);
            let betas: Vec<DVector<f64>> = (0..k)
                .map(|c| DVector::from_fn(p, |j, _| ((j * 3 + c * 5) % 7) as f64 / 4.0 - 0.7))
                .collect();
            let noise: Vec<f64> = (0..k).map(|c| 0.3 + 0.2 * c as f64).collect();
            let mut packed = Vec::new();
            for b in &betas {
                packed.extend(b.iter());
            }
            let cols: Vec<usize> = (0..k).map(|c| (c * 4 + 1) % 9).collect();
            let stride = 9;
            for from in [0, 5, 36] {
                let mut out = vec![f64::NAN; m * stride];
                sh.ln_likelihood_matrix(&packed, &noise, &cols, from, &mut out, stride);
                for i in 0..m {
                    for c in 0..k {
                        let got = out[i * stride + cols[c]];
                        if i < from {
                            assert!(got.is_nan());
                            continue;
                        }
                        let want = its[i].ln_likelihood(&betas[c], noise[c]);
                        assert!(
                            (got - want).abs() < 1e-10 * want.abs().max(1.0),
                            "k {k} packed {use_packed} item {i} cluster {c}: {got} vs {want}"
                        );
                    }
                }
            }
        }
    }

    /// `R'c = X'Y` to 1e-10 of `max |X'Y|`, and `Y'Y - c'c` is the
    /// least-squares residual sum of squares.
    /// A screened row equals the unscreened one except for `-inf` entries,
    /// and those only where `ln_count_max + log-likelihood` is more than
    /// `NEGLIGIBLE_LOG_WEIGHT` below the guard's log-likelihood; the guard
    /// is each item's best cluster or its worst (then nothing may go).
    #[test]
    fn screened_rows_drop_only_negligible_clusters() {
        let (m, p, k) = (6, 20, 21);
        let its = items(m, 30, p);
        let sh = LinearShared::new(&its).unwrap();
        let betas: Vec<f64> = (0..k * p)
            .map(|v| ((v * 7 + v / p) % 13) as f64 / 2.0 - 3.0)
            .collect();
        let noise: Vec<f64> = (0..k).map(|c| 0.02 + 0.001 * c as f64).collect();
        let cols: Vec<usize> = (0..k).map(|c| (c * 5) % k).collect();
        let inputs = LikelihoodInputs::new(p, &betas, &noise, &cols);
        let (mut buf, mut dropped) = (Vec::new(), 0);
        for i in 0..m {
            let mut full = vec![f64::NAN; k];
            sh.ln_likelihood_row(&inputs, i, None, None, &mut full, &mut buf);
            let ll = |c: usize| full[cols[c]];
            let best = (0..k).max_by(|&a, &b| ll(a).total_cmp(&ll(b))).unwrap();
            let worst = (0..k).min_by(|&a, &b| ll(a).total_cmp(&ll(b))).unwrap();
            for own in [best, worst] {
                let ln_count_max = (m as f64).ln();
                let screen = Screen {
                    own,
                    ln_count_max,
                    new_weight: None,
                };
                let mut got = vec![f64::NAN; k];
                sh.ln_likelihood_row(&inputs, i, Some(screen), None, &mut got, &mut buf);
                for c in 0..k {
                    let (g, f) = (got[cols[c]], ll(c));
                    if g == f64::NEG_INFINITY {
                        dropped += 1;
                        assert!(
                            ln_count_max + f < ll(own) - NEGLIGIBLE_LOG_WEIGHT,
                            "item {i} cluster {c}"
                        );
                    } else {
                        assert_eq!(g.to_bits(), f.to_bits(), "item {i} cluster {c}");
                    }
                }
            }
        }
        assert!(dropped > 0);
    }

    /// The screen's margin, at its boundary: with `b_0` the least-squares
    /// fit of item 0 (the guard) and `b_c = b_0 + t_c R^-1 e_0`, cluster
    /// `c` is `t_c^2 / (2 s2)` nats below the guard, all of it in the first
    /// tile. A block of clusters `1 + ln m` nats beyond the margin must go;
    /// one `1 + ln m` nats short of it must stay, bit for bit.
    #[test]
    fn screen_keeps_clusters_inside_its_margin() {
        let (m, p, s2) = (5, 12, 0.05);
        let its = items(m, 30, p);
        let sh = LinearShared::new(&its).unwrap();
        let r = sh.factor(0);
        assert_eq!(r.nrows(), p);
        let c = DVector::from_column_slice(&sh.item_tiles(0).c[..p]);
        let b0 = r.clone().lu().solve(&c).unwrap();
        let v = r
            .lu()
            .solve(&DVector::from_fn(p, |j, _| f64::from(j == 0)))
            .unwrap();
        let ln_m = (m as f64).ln();
        let edge = NEGLIGIBLE_LOG_WEIGHT + ln_m;
        // block 0: the guard and seven near ones; block 1 beyond the edge,
        // block 2 inside it
        let gaps: Vec<f64> = (0..24)
            .map(|c| match c / 8 {
                _ if c == 0 => 0.0,
                0 => 10.0 * c as f64,
                1 => edge + 1.0,
                _ => edge - 1.0,
            })
            .collect();
        let mut betas = Vec::new();
        for g in &gaps {
            betas.extend((&b0 + &v * (2.0 * s2 * g).sqrt()).iter());
        }
        let noise = vec![s2; 24];
        let cols: Vec<usize> = (0..24).collect();
        let inputs = LikelihoodInputs::new(p, &betas, &noise, &cols);
        let mut buf = Vec::new();
        let (mut full, mut got) = (vec![0.0; 24], vec![0.0; 24]);
        sh.ln_likelihood_row(&inputs, 0, None, None, &mut full, &mut buf);
        for (c, g) in gaps.iter().enumerate() {
            assert!(
                (full[0] - full[c] - g).abs() < 1e-6 * g.max(1.0),
                "cluster {c}"
            );
        }
        let screen = Screen {
            own: 0,
            ln_count_max: ln_m,
            new_weight: None,
        };
        sh.ln_likelihood_row(&inputs, 0, Some(screen), None, &mut got, &mut buf);
        assert_eq!(got[..8], full[..8]);
        assert!(got[8..16].iter().all(|&v| v == f64::NEG_INFINITY));
        assert_eq!(got[16..], full[16..]);
    }

    fn check_border(s: &SuffStats, r: &DMatrix<f64>, c: &[f64]) {
        let c = DVector::from_column_slice(c);
        let err = (r.transpose() * &c - &s.xty).amax();
        assert!(err < 1e-10 * s.xty.amax().max(1.0), "R'c - X'Y: {err}");
        let beta = s.xtx.clone().pseudo_inverse(1e-10).unwrap() * &s.xty;
        let rss = s.rss(&beta);
        assert!(
            (s.yty - c.norm_squared() - rss).abs() < 1e-9 * s.yty.max(1.0),
            "Y'Y - c'c {} vs {rss}",
            s.yty - c.norm_squared()
        );
    }

    /// Both kinds of factor give `c` with `R'c = X'Y` (the eigen one also on
    /// designs the echelon one would take).
    #[test]
    fn borders_solve_the_normal_equations() {
        for s in items(4, 5, 9).iter().chain(&items(3, 12, 7)) {
            let (r, c) = factor_of(s);
            check_border(s, &r, &c);
            let (r, c) = eigen_factor(s);
            check_border(s, &r, &c);
        }
    }

    /// The factors are upper echelon (each row starts at a later column than
    /// the one before, zeros before it) with as many rows as the rank;
    /// designs whose leading columns repeat or vanish skip those columns
    /// and still reproduce `X'X` (and `X'Y` through `c`).
    #[test]
    fn factors_are_echelon_when_accurate() {
        let check = |s: &SuffStats| {
            let (r, c) = factor_of(s);
            check_border(s, &r, &c);
            let err = (r.transpose() * &r - &s.xtx).amax();
            assert!(err < 1e-10 * s.xtx.amax(), "reconstruction {err}");
            let lead: Vec<usize> = (0..r.nrows())
                .map(|k| (0..r.ncols()).find(|&j| r[(k, j)] != 0.0).unwrap())
                .collect();
            assert!(
                lead.windows(2).all(|w| w[0] < w[1]),
                "leading columns {lead:?}"
            );
            lead
        };
        for s in items(4, 5, 9) {
            let rank = s.xtx.rank(1e-9 * s.xtx.amax());
            assert_eq!(check(&s).len(), rank);
        }
        // column 1 repeats column 0 and column 3 is zero: rows start at 0, 2, 4, ...
        let x = DMatrix::from_fn(7, 6, |r, c| match c {
            1 => ((r * 5) % 7) as f64 - 3.0,
            3 => 0.0,
            _ => (((r + 2) * (c + 5) * 7) % 11) as f64 / 3.0 + if c == 0 { 0.0 } else { r as f64 },
        });
        let mut x = x;
        for r in 0..7 {
            x[(r, 0)] = x[(r, 1)];
        }
        let y = DVector::from_fn(7, |r, _| (r % 3) as f64 - 0.5);
        let s = LinearSystem::new("t", y, x).unwrap().suff_stats();
        assert_eq!(check(&s), vec![0, 2, 4, 5]);
    }

    #[test]
    fn rejects_mismatched_items() {
        let its = items(4, 5, 3);
        let sh = LinearShared::new(&its).unwrap();
        assert!(sh.check_items(&its).is_ok());
        assert!(sh.check_items(&its[..3]).is_err());
        let other = items(4, 6, 3);
        assert!(sh.check_items(&other).is_err());
        assert!(LinearShared::new(&[]).is_err());
    }
}

//! The likelihood matrix from packed sufficient statistics, eight
//! trajectories to a tile: the kernel of Algorithm 2's sweep, where every
//! trajectory is scored against every cluster and nothing else reads the
//! trajectories' factors.
//!
//! **Formula.** With `G = X'X`, `b = X'Y` and a cluster's coefficients `beta`,
//!
//! ```text
//! RSS = Y'Y - 2 b'beta + beta'G beta = v . w,
//! v = [G_jl (l >= j, column by column), b, Y'Y]        (one per trajectory)
//! w = [beta_j beta_l (x2 off the diagonal), -2 beta, 1] (one per cluster)
//! ```
//!
//! so the `m x K` residual sums of squares are one matrix product `V W` with
//! `q = p (p + 1) / 2 + p + 1` terms per entry. Against the row tiles of
//! `R` (`super::batch`, about `r p` multiply-adds per cluster, less the
//! leading zeros of an echelon `R`, plus the squares of `R beta - c`) this
//! needs `q ~ p^2 / 2` multiply-adds and as many values read per
//! trajectory: at `p = 71`, `n = 44` that is 2628 against 2448 for an
//! echelon factor (its tiles read from their first nonzero feature), with
//! no squaring step and one memory stream; measured in the sweep it is
//! still about 5% faster (Algorithm 2, m = 474). The product is the
//! same register block as the tiled kernels ([`super::batch::block`]): two
//! tiles of eight trajectories against eight clusters, 16 accumulators.
//!
//! **Layout.** Group `g` holds trajectories `16g..16g+16` (the two tiles of
//! the register block): for each term `e`, their sixteen values
//! contiguously (`data[(g q + e) 16 + l]`), so the kernel reads one
//! sequential stream; trajectories past the end are zero.

use super::batch::{TW, block};

/// Trajectories per group (two tiles of eight).
pub(crate) const GROUP: usize = 2 * TW;

/// Eight lanes.
type Lane = [f64; TW];
use crate::data::SuffStats;

/// Terms per chunk of [`PackedStats::rss_group`]: two tiles' chunk (4 KB)
/// and the clusters' (2 KB per block of eight) stay in L1. Measured at
/// `p = 71`: 32 and 64 are best (about 87% of the FMA peak in cache),
/// 512 or no chunking about 15% slower.
const CHUNK: usize = 32;

/// Packed statistics of all trajectories (module layout).
#[derive(Debug, Clone)]
pub(crate) struct PackedStats {
    /// Terms per trajectory, `p (p + 1) / 2 + p + 1`.
    q: usize,
    data: Vec<f64>,
}

/// Terms of the packed vector for `p` features.
pub(crate) fn n_terms(p: usize) -> usize {
    p * (p + 1) / 2 + p + 1
}

impl PackedStats {
    /// Pack every trajectory's `(X'X, X'Y, Y'Y)` (all with `p` features).
    pub(crate) fn new(items: &[SuffStats], p: usize) -> Self {
        let q = n_terms(p);
        let groups = items.len().div_ceil(GROUP);
        let mut data = vec![0.0; groups * q * GROUP];
        for (i, s) in items.iter().enumerate() {
            let (g, l) = (i / GROUP, i % GROUP);
            let group = &mut data[g * q * GROUP..(g + 1) * q * GROUP];
            let mut e = 0;
            for j in 0..p {
                for k in j..p {
                    group[e * GROUP + l] = s.xtx[(k, j)];
                    e += 1;
                }
            }
            for &v in s.xty.iter() {
                group[e * GROUP + l] = v;
                e += 1;
            }
            group[e * GROUP + l] = s.yty;
        }
        Self { q, data }
    }

    /// `w` of the module formula for each of the `k` clusters of `bpack`
    /// (`p x kp` row-major, `kp` a multiple of [`TW`], zero columns past
    /// `k`) into `out` as `q x kp` row-major (zero columns past `k`). Rows
    /// are products of two contiguous rows of `bpack`, and every entry is
    /// written, so `out` is not cleared first.
    pub(crate) fn pack_clusters(bpack: &[f64], k: usize, p: usize, kp: usize, out: &mut Vec<f64>) {
        let q = n_terms(p);
        out.resize(q * kp, 0.0);
        let mut rows = out.chunks_exact_mut(kp);
        for j in 0..p {
            let bj = &bpack[j * kp..(j + 1) * kp];
            for l in j..p {
                let row = rows.next().expect("q rows");
                let bl = &bpack[l * kp..(l + 1) * kp];
                let f = if l == j { 1.0 } else { 2.0 };
                for ((o, &a), &b) in row.iter_mut().zip(bj).zip(bl) {
                    *o = f * a * b;
                }
            }
        }
        for j in 0..p {
            let row = rows.next().expect("q rows");
            for (o, &b) in row.iter_mut().zip(&bpack[j * kp..(j + 1) * kp]) {
                *o = -2.0 * b;
            }
        }
        if let Some(row) = rows.next() {
            for (c, o) in row.iter_mut().enumerate() {
                *o = if c < k { 1.0 } else { 0.0 };
            }
        }
    }

    /// Residual sums of squares of the trajectories of group `g` under all
    /// `kp` clusters of `w` (`q x kp`, [`PackedStats::pack_clusters`]):
    /// `out[cb][n][c][l]` for trajectory `16 g + 8 n + l` and cluster
    /// `8 cb + c`. The terms are taken in chunks of [`CHUNK`] so that the
    /// group's chunk stays in L1 while every block of clusters is done.
    #[inline(always)]
    pub(crate) fn rss_group<S: pulp::Simd>(
        &self,
        simd: S,
        g: usize,
        w: &[f64],
        kp: usize,
        out: &mut [[[Lane; TW]; 2]],
    ) {
        let gs = self.q * GROUP;
        let group = &self.data[g * gs..(g + 1) * gs];
        for o in out.iter_mut() {
            *o = [[[0.0; TW]; TW]; 2];
        }
        let mut e0 = 0;
        while e0 < self.q {
            let nj = CHUNK.min(self.q - e0);
            for (cb, o) in out.iter_mut().enumerate().take(kp / TW) {
                // tile n of the group is lanes 8n..8n+8 of each term
                let acc = block::<S, 2>(
                    simd,
                    &group[e0 * GROUP..],
                    TW,
                    GROUP,
                    &w[e0 * kp + cb * TW..],
                    kp,
                    nj,
                );
                for (on, an) in o.iter_mut().zip(&acc) {
                    for (oc, ac) in on.iter_mut().zip(an) {
                        for (x, &v) in oc.iter_mut().zip(ac) {
                            *x += v;
                        }
                    }
                }
            }
            e0 += nj;
        }
    }

    /// Number of groups.
    pub(crate) fn n_groups(&self) -> usize {
        self.data.len() / (self.q * GROUP).max(1)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::data::LinearSystem;
    use nalgebra::{DMatrix, DVector};

    /// Every packed product equals the residual sum of squares computed from
    /// the raw rows, `||Y - X beta||^2`, for trajectories in full and partial
    /// tiles and every cluster of two blocks.
    #[test]
    fn packed_products_equal_residual_sums_of_squares() {
        let (m, p, k) = (19, 5, 11);
        let systems: Vec<LinearSystem> = (0..m)
            .map(|i| {
                let x = DMatrix::from_fn(3 + i % 4, p, |r, c| {
                    ((r * 13 + c * 7 + i * 3) % 11) as f64 / 5.0 - 1.0
                });
                let y = DVector::from_fn(3 + i % 4, |r, _| ((r * 5 + i) % 7) as f64 / 3.0 - 1.0);
                LinearSystem::new("t", y, x).unwrap()
            })
            .collect();
        let stats: Vec<SuffStats> = systems.iter().map(LinearSystem::suff_stats).collect();
        let packed = PackedStats::new(&stats, p);
        assert_eq!(packed.n_groups(), 2);
        let betas: Vec<f64> = (0..p * k)
            .map(|v| ((v * 7) % 9) as f64 / 4.0 - 1.0)
            .collect();
        let kp = 16;
        let mut bpack = vec![0.0; p * kp];
        for c in 0..k {
            for j in 0..p {
                bpack[j * kp + c] = betas[c * p + j];
            }
        }
        // every stale entry is overwritten
        let mut w = vec![f64::NAN; n_terms(p) * kp];
        PackedStats::pack_clusters(&bpack, k, p, kp, &mut w);
        for g in 0..packed.n_groups() {
            let mut acc = vec![[[[0.0; TW]; TW]; 2]; kp / TW];
            packed.rss_group(pulp::Scalar::new(), g, &w, kp, &mut acc);
            for (cb, acc_cb) in acc.iter().enumerate() {
                for (n, (c, lanes)) in acc_cb
                    .iter()
                    .enumerate()
                    .flat_map(|(n, t)| t.iter().enumerate().map(move |x| (n, x)))
                {
                    for (l, &got) in lanes.iter().enumerate() {
                        let (i, kc) = (g * GROUP + n * TW + l, cb * TW + c);
                        if i >= m || kc >= k {
                            assert_eq!(got, 0.0, "padding of item {i} cluster {kc}");
                            continue;
                        }
                        let beta = DVector::from_column_slice(&betas[kc * p..(kc + 1) * p]);
                        let s = &systems[i];
                        let want = (s.y() - s.x() * beta).norm_squared();
                        assert!(
                            (got - want).abs() < 1e-12 * (1.0 + stats[i].yty),
                            "item {i} cluster {kc}: {got} vs {want}"
                        );
                    }
                }
            }
        }
    }
}

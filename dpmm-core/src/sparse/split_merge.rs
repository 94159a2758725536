//! Exact split-merge moves for [`SparseDpmm`]: sequentially allocated
//! merge-split (Dahl 2003) or restricted Gibbs split-merge (Jain & Neal
//! 2004) on the marginal with `beta` integrated out given the scales
//! (MATH.md section 6), with the scales `tau2` of a proposed cluster carried
//! along as part of the proposal.
//!
//! One-at-a-time Gibbs moves cannot merge two large clusters or split one
//! without passing through states of low probability; a split-merge move
//! proposes the whole change at once and accepts it by Metropolis-Hastings.
//!
//! # The target of the move
//! `sigma2`, `lambda2` and `alpha` are fixed during a move. With `beta`
//! integrated out given the scales, the joint density of the partition `c`
//! and the scales is
//!
//! ```text
//! pi(c, tau2) ∝ alpha^K prod_k Gamma(n_k) * prod_k G(tau2_k) m(Y_k | tau2_k)
//! G(t)        = prod_d (lambda2/2) exp(-lambda2 t_d / 2)               (the Lasso scales)
//! m(Y_k | t)  = N(Y_k | 0, sigma2 (I + X_k diag(t) X_k'))             (MATH.md section 6)
//! ```
//!
//! (the CRP prior `alpha^K prod Gamma(n_k) Gamma(alpha)/Gamma(alpha + m)`,
//! whose last factor does not depend on `c`). A move changes `(c, tau2)` of
//! the (one or two) clusters holding two anchors `i`, `j`, leaving `pi`
//! invariant; then the `beta` of each cluster it created is drawn from its
//! Gaussian conditional `N(A^-1 X'Y, sigma2 A^-1)` (MATH.md section 4). The
//! composition is a block update of `(c_S, tau2_S, beta_S)` given the other
//! clusters (the CRP prior factorises over clusters, so the conditional of
//! the block is `pi` restricted to it), hence it leaves the full posterior
//! invariant. On rejection nothing changes (the kernel "keep `(c, tau2,
//! beta)`" is trivially reversible).
//!
//! # The proposal
//! 1. Draw an ordered pair of distinct trajectories `(i, j)`: `i`
//!    uniformly, `j` with probability 1/2 uniformly among the others and 1/2
//!    uniformly among the [`SplitMerge::neighbours`] trajectories nearest to
//!    `i` (or uniformly only, with `neighbours = 0`). The distance is fixed
//!    by the data alone: `d_ij = RSS_i(b_j) / n_i + RSS_j(b_i) / n_j`, each
//!    trajectory's residuals under the other's ridge estimate `b = (X'X +
//!    eps I)^-1 X'Y`, computed once. The pair's probability does not depend
//!    on the state, and the reverse move uses the same ordered pair, so it
//!    cancels in the ratio; what it buys is that most proposed merges are of
//!    alike clusters, and most proposed splits are of clusters holding
//!    alike but different behaviours. `S` is the set of the other members
//!    of the clusters of `i` and `j`.
//! 2. The scales of the two sides: the side of `i` takes `t_i` = the scales
//!    of `i`'s cluster. If `c_i = c_j` (a split is proposed) the side of `j`
//!    draws fresh scales `t_j ~ q(. | t_i)`; otherwise `t_j` = the scales of
//!    `j`'s cluster. `q` is the two-component mixture
//!    `w prod_d LogNormal(t_d; ln t_id, s^2) + (1 - w) G(t)` with
//!    `w = `[`SCALE_JITTER_WEIGHT`] and `s = `[`SCALE_JITTER_SD`]: all `p`
//!    scales near those of the cluster being split, or all from the prior.
//!    (A mixture per coordinate would, at `p = 70`, almost surely draw half
//!    the scales from the prior, which on low-noise data ruins nearly every
//!    split.) The prior component keeps `q(t_B | t_A) / G(t_B) >= 1 - w`
//!    in a merge, however far apart the two clusters' scales have drifted.
//! 3. The allocation of `S` to the two sides, with `i` on one and `j` on
//!    the other, in a uniformly random order of `S`:
//!    - [`SplitMerge::gibbs_scans`]` = 0`: sequential allocation (Dahl
//!      2003). Each `k` in turn joins side `a` with probability proportional
//!      to `n_a m(Y_{a+k} | t_a) / m(Y_a | t_a)` (`n_a` the side's current
//!      size, both sides started from the anchors alone); the proposal
//!      probability `q_alloc` is the product of these choices.
//!    - `gibbs_scans = t >= 1`: the launch state is a sequential allocation
//!      followed by `t - 1` restricted Gibbs scans (each `k` given the
//!      others, weight `n_{a,-k} m(Y_{a-k+k} | t_a) / m(Y_{a-k} | t_a)`);
//!      the proposal is one more restricted Gibbs scan from the launch, and
//!      `q_alloc` is the product of its choices (Jain & Neal 2004).
//!
//!    The launch depends only on `(i, j, S, t_i, t_j)`, which are the same
//!    in a state and in the state a move leads to, so it is an auxiliary
//!    variable with the same law in both directions and cancels.
//! 4. If `c_i = c_j`: the proposal is the split; `i`'s side keeps the label
//!    and the scales `t_i`, `j`'s side is a new cluster with `t_j`. If
//!    `c_i != c_j`: the proposal is the merge of the two clusters into one
//!    with the scales `t_i` of `i`'s cluster (`t_j` is dropped), and
//!    `q_alloc` is the probability that the final allocation step (forced)
//!    reproduces the current split.
//!
//! # The acceptance ratio, term by term
//! The split `(c, t_S) -> (c', t_a = t_S, t_b)` and the merge back are a
//! pair of moves on a space of matching dimension: the split adds `p` scales
//! drawn from `q(. | t_S)` (Jacobian 1: `t_a` is a copy, `t_b` is the
//! draw), the merge drops `t_b` deterministically. With `n_a + n_b = n_S`:
//!
//! ```text
//! ln A_split = ln alpha + ln Gamma(n_a) + ln Gamma(n_b) - ln Gamma(n_S)     CRP prior ratio
//!            + ln m(Y_a | t_S) + ln m(Y_b | t_b) - ln m(Y_S | t_S)         marginals, beta integrated
//!            + ln G(t_b)                                                 prior of the added scales
//!            - ln q(t_b | t_S)                                            proposal of the added scales
//!            - ln q_alloc(c' | launch)                                   proposal of the allocation
//! ```
//!
//! (`G(t_S)` appears in both states and cancels; so do the pair choice,
//! which depends on the data only, and the launch.) The merge `(c, t_A, t_B) -> (c', t_S = t_A)` has
//! `ln A_merge = -ln A_split` of the reverse split evaluated at the current
//! state: `- ln alpha - ln Gamma(n_A) - ln Gamma(n_B) + ln Gamma(n_S) + ln
//! m(Y_S | t_A) - ln m(Y_A | t_A) - ln m(Y_B | t_B) - ln G(t_B) + ln q(t_B |
//! t_A) + ln q_alloc(c | launch)`. Accepting with probability `min(1, A)`
//! gives detailed balance with respect to `pi` for each ordered pair, so the
//! move leaves `pi` invariant (Tierney 1998 for the mixed-dimension form).
//!
//! The tests check this: `tests/split_merge_partition.rs` runs chains whose
//! partition moves *only* by these moves
//! ([`SplitMerge::assignment_sweep`]` = false`) and compares their partition
//! frequencies with the exact partition posterior; `tests/split_merge_geweke.rs`
//! runs Geweke's joint-distribution test with the move on.
//!
//! # Choice of proposal (measured, README "Mixing")
//! Restricted Gibbs with `t` scans costs about `t + 1` sequential passes per
//! move (two Cholesky factorisations of a `p x p` matrix per trajectory of
//! `S` per pass). On the shapes benchmark the sequential allocation gives
//! most of the gain at the lowest cost, so it is the default
//! (`gibbs_scans = 0`); see the README for the measurement.
//!
//! References: S. Jain and R. M. Neal (2004), "A split-merge Markov chain
//! Monte Carlo procedure for the Dirichlet process mixture model", JCGS
//! 13:158-182; D. B. Dahl (2003), "An improved merge-split sampler for
//! conjugate Dirichlet process mixture models", Tech. report 1086, U.
//! Wisconsin.

use super::gauss::GaussFactor;
use super::{ClusterParams, SparseDpmm, SparseState};
use crate::data::SuffStats;
use crate::error::Result;
use crate::model::PlanStep;
use nalgebra::DVector;
use rand::{Rng, RngExt};
use rand_distr::{Distribution, Exp1, StandardNormal};
use statrs::function::gamma::ln_gamma;
use std::sync::atomic::{AtomicU64, Ordering};

/// Weight `w` of the log-normal part of the proposal of a new cluster's
/// scales, `q(t | t_anchor)` (module docs, step 2).
pub const SCALE_JITTER_WEIGHT: f64 = 0.5;
/// Standard deviation `s` of `ln t` around `ln t_anchor` in that part.
pub const SCALE_JITTER_SD: f64 = 0.5;

/// Settings of the split-merge moves of [`SparseDpmm`]
/// ([`SparseDpmm::with_split_merge`]).
///
/// ```
/// use dpmm_core::sparse::SplitMerge;
/// let sm = SplitMerge::default();
/// assert_eq!(sm.moves_per_sweep, 1);
/// assert_eq!(sm.gibbs_scans, 0); // sequential allocation (Dahl 2003)
/// assert!(sm.assignment_sweep);
/// ```
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct SplitMerge {
    /// Split-merge moves before each sweep (`0`: none).
    pub moves_per_sweep: usize,
    /// `0`: sequential allocation (Dahl 2003); `t >= 1`: restricted Gibbs
    /// split-merge with `t - 1` intermediate scans (Jain & Neal 2004).
    pub gibbs_scans: usize,
    /// Pair selection: `0` draws `j` uniformly among the others; `r >= 1`
    /// draws it with probability 1/2 uniformly and 1/2 among the `r`
    /// trajectories nearest to `i` (see the module docs, step 1).
    pub neighbours: usize,
    /// Whether the one-at-a-time assignment sweep still runs (`true`). `false`
    /// is a checking mode: the partition then moves only by split-merge,
    /// which isolates the move in the exactness tests.
    pub assignment_sweep: bool,
}

impl Default for SplitMerge {
    fn default() -> Self {
        Self {
            moves_per_sweep: 1,
            gibbs_scans: 0,
            neighbours: 8,
            assignment_sweep: true,
        }
    }
}

/// Counts of proposed and accepted moves since the sampler was built.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub struct SplitMergeCounts {
    /// Splits proposed.
    pub splits_proposed: u64,
    /// Splits accepted.
    pub splits_accepted: u64,
    /// Merges proposed.
    pub merges_proposed: u64,
    /// Merges accepted.
    pub merges_accepted: u64,
}

/// The settings and the shared counters (kept in [`SparseDpmm`]).
#[derive(Debug)]
pub(super) struct SplitMergeState {
    pub(super) config: SplitMerge,
    counts: [AtomicU64; 4],
    /// The `neighbours` nearest trajectories of each (built on first use).
    near: std::sync::OnceLock<Vec<Vec<usize>>>,
}

/// What one move did.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum Outcome {
    Split(bool),
    Merge(bool),
}

/// One side of a proposed split: its members' statistics, size and marginal.
struct Side {
    n: usize,
    stats: SuffStats,
    ln_m: f64,
}

/// The fixed quantities of one move.
struct Ctx<'a> {
    stats: &'a [SuffStats],
    sigma2: f64,
    lambda2: f64,
}

impl Ctx<'_> {
    fn ln_m(&self, f: &mut GaussFactor, s: &SuffStats, tau2: &[f64]) -> Result<f64> {
        f.factor(s, tau2)?;
        Ok(f.ln_marginal(s, self.sigma2))
    }

    /// `ln G(t)`: iid `Exponential(rate lambda2 / 2)`.
    fn ln_prior_scales(&self, t: &[f64]) -> f64 {
        let r = 0.5 * self.lambda2;
        t.iter().map(|&x| r.ln() - r * x).sum()
    }

    /// `ln q(t | anchor)` (module docs, step 2).
    fn ln_q_scales(&self, t: &[f64], anchor: &[f64]) -> f64 {
        let s = SCALE_JITTER_SD;
        let ln_norm = -(s * (2.0 * std::f64::consts::PI).sqrt()).ln();
        let ln_near: f64 = t
            .iter()
            .zip(anchor)
            .map(|(&x, &a)| {
                let z = (x.ln() - a.ln()) / s;
                ln_norm - x.ln() - 0.5 * z * z
            })
            .sum();
        log_add(
            SCALE_JITTER_WEIGHT.ln() + ln_near,
            (1.0 - SCALE_JITTER_WEIGHT).ln() + self.ln_prior_scales(t),
        )
    }

    fn draw_scales<R: Rng + ?Sized>(&self, anchor: &[f64], rng: &mut R) -> DVector<f64> {
        let near = rng.random::<f64>() < SCALE_JITTER_WEIGHT;
        DVector::from_iterator(
            anchor.len(),
            anchor.iter().map(|&a| {
                let t = if near {
                    let z: f64 = StandardNormal.sample(rng);
                    a * (SCALE_JITTER_SD * z).exp()
                } else {
                    let e: f64 = Exp1.sample(rng);
                    e * 2.0 / self.lambda2
                };
                t.clamp(f64::MIN_POSITIVE, f64::MAX)
            }),
        )
    }
}

fn log_add(a: f64, b: f64) -> f64 {
    let m = a.max(b);
    if m == f64::NEG_INFINITY {
        return m;
    }
    m + ((a - m).exp() + (b - m).exp()).ln()
}

/// `ln P(first)` and whether `first` is chosen, from two log weights
/// (`forced`: the choice to score instead of drawing one).
fn choose<R: Rng + ?Sized>(w_a: f64, w_b: f64, forced: Option<bool>, rng: &mut R) -> (bool, f64) {
    let ln_pa = -log_add(0.0, w_b - w_a);
    let ln_pb = -log_add(0.0, w_a - w_b);
    let to_a = forced.unwrap_or_else(|| rng.random::<f64>().ln() < ln_pa);
    (to_a, if to_a { ln_pa } else { ln_pb })
}

/// The two sides' scales and the allocation machinery of one move.
struct Proposal<'a> {
    ctx: &'a Ctx<'a>,
    ta: &'a [f64],
    tb: &'a [f64],
    factor: GaussFactor,
    trial_a: SuffStats,
    trial_b: SuffStats,
}

impl Proposal<'_> {
    fn side(&mut self, anchor: usize, t: &[f64]) -> Result<Side> {
        let stats = self.ctx.stats[anchor].clone();
        let ln_m = self.ctx.ln_m(&mut self.factor, &stats, t)?;
        Ok(Side { n: 1, stats, ln_m })
    }

    /// Sequential allocation of `order` (Dahl 2003); returns `ln q`.
    fn sequential<R: Rng + ?Sized>(
        &mut self,
        order: &[usize],
        in_a: &mut [bool],
        a: &mut Side,
        b: &mut Side,
        forced: Option<&[bool]>,
        rng: &mut R,
    ) -> Result<f64> {
        let ctx = self.ctx;
        let mut ln_q = 0.0;
        for (pos, &k) in order.iter().enumerate() {
            let item = &ctx.stats[k];
            self.trial_a.clone_from(&a.stats);
            self.trial_a.add(item);
            self.trial_b.clone_from(&b.stats);
            self.trial_b.add(item);
            let lm_a = self.ctx.ln_m(&mut self.factor, &self.trial_a, self.ta)?;
            let lm_b = self.ctx.ln_m(&mut self.factor, &self.trial_b, self.tb)?;
            let w_a = (a.n as f64).ln() + lm_a - a.ln_m;
            let w_b = (b.n as f64).ln() + lm_b - b.ln_m;
            let (to_a, lp) = choose(w_a, w_b, forced.map(|f| f[pos]), rng);
            ln_q += lp;
            in_a[pos] = to_a;
            if to_a {
                std::mem::swap(&mut a.stats, &mut self.trial_a);
                a.ln_m = lm_a;
                a.n += 1;
            } else {
                std::mem::swap(&mut b.stats, &mut self.trial_b);
                b.ln_m = lm_b;
                b.n += 1;
            }
        }
        Ok(ln_q)
    }

    /// One restricted Gibbs scan of `order` (Jain & Neal 2004); returns `ln q`.
    #[allow(clippy::too_many_arguments)]
    fn gibbs_scan<R: Rng + ?Sized>(
        &mut self,
        order: &[usize],
        in_a: &mut [bool],
        a: &mut Side,
        b: &mut Side,
        forced: Option<&[bool]>,
        rng: &mut R,
    ) -> Result<f64> {
        let ctx = self.ctx;
        let mut ln_q = 0.0;
        for (pos, &k) in order.iter().enumerate() {
            let item = &ctx.stats[k];
            // trial_a: side a without k, or with k (whichever it is not now)
            self.trial_a.clone_from(&a.stats);
            self.trial_b.clone_from(&b.stats);
            let (lm_a_wo, lm_a_with, lm_b_wo, lm_b_with);
            if in_a[pos] {
                self.trial_a.subtract(item);
                self.trial_b.add(item);
                lm_a_wo = self.ctx.ln_m(&mut self.factor, &self.trial_a, self.ta)?;
                lm_a_with = a.ln_m;
                lm_b_wo = b.ln_m;
                lm_b_with = self.ctx.ln_m(&mut self.factor, &self.trial_b, self.tb)?;
            } else {
                self.trial_a.add(item);
                self.trial_b.subtract(item);
                lm_a_wo = a.ln_m;
                lm_a_with = self.ctx.ln_m(&mut self.factor, &self.trial_a, self.ta)?;
                lm_b_wo = self.ctx.ln_m(&mut self.factor, &self.trial_b, self.tb)?;
                lm_b_with = b.ln_m;
            }
            let (na, nb) = if in_a[pos] {
                (a.n - 1, b.n)
            } else {
                (a.n, b.n - 1)
            };
            let w_a = (na as f64).ln() + lm_a_with - lm_a_wo;
            let w_b = (nb as f64).ln() + lm_b_with - lm_b_wo;
            let (to_a, lp) = choose(w_a, w_b, forced.map(|f| f[pos]), rng);
            ln_q += lp;
            if to_a != in_a[pos] {
                // k changes side: both trial statistics become the sides'
                std::mem::swap(&mut a.stats, &mut self.trial_a);
                std::mem::swap(&mut b.stats, &mut self.trial_b);
                if to_a {
                    (a.ln_m, b.ln_m) = (lm_a_with, lm_b_wo);
                    (a.n, b.n) = (a.n + 1, b.n - 1);
                } else {
                    (a.ln_m, b.ln_m) = (lm_a_wo, lm_b_with);
                    (a.n, b.n) = (a.n - 1, b.n + 1);
                }
                in_a[pos] = to_a;
            }
        }
        Ok(ln_q)
    }
}

fn sum_stats(stats: &[SuffStats], members: impl Iterator<Item = usize>, p: usize) -> SuffStats {
    let mut s = SuffStats::zeros(p);
    for k in members {
        s.add(&stats[k]);
    }
    s
}

impl SplitMergeState {
    pub(super) fn new(config: SplitMerge) -> Self {
        Self {
            config,
            counts: Default::default(),
            near: std::sync::OnceLock::new(),
        }
    }

    fn record(&self, o: Outcome) {
        let bump = |i: usize| {
            self.counts[i].fetch_add(1, Ordering::Relaxed);
        };
        match o {
            Outcome::Split(acc) => {
                bump(0);
                if acc {
                    bump(1);
                }
            }
            Outcome::Merge(acc) => {
                bump(2);
                if acc {
                    bump(3);
                }
            }
        }
    }

    pub(super) fn counts(&self) -> SplitMergeCounts {
        let c = |i: usize| self.counts[i].load(Ordering::Relaxed);
        SplitMergeCounts {
            splits_proposed: c(0),
            splits_accepted: c(1),
            merges_proposed: c(2),
            merges_accepted: c(3),
        }
    }
}

/// The `r` nearest trajectories of each by the data distance of the module
/// docs (step 1), nearest first, ties by index.
fn nearest(stats: &[SuffStats], r: usize) -> Vec<Vec<usize>> {
    let m = stats.len();
    let p = stats.first().map_or(0, SuffStats::p);
    let r = r.min(m.saturating_sub(1));
    let est: Vec<DVector<f64>> = stats
        .iter()
        .map(|s| {
            let eps = 1e-6 * (s.xtx.trace() / p.max(1) as f64).max(1e-12);
            let a = &s.xtx + nalgebra::DMatrix::identity(p, p) * eps;
            a.cholesky()
                .map_or_else(|| DVector::zeros(p), |c| c.solve(&s.xty))
        })
        .collect();
    let own: Vec<f64> = stats.iter().zip(&est).map(|(s, b)| s.rss(b)).collect();
    let per_row =
        |i: usize, b: &DVector<f64>| (stats[i].rss(b) - own[i]).max(0.0) / stats[i].n.max(1) as f64;
    (0..m)
        .map(|i| {
            let mut d: Vec<(f64, usize)> = (0..m)
                .filter(|&j| j != i)
                .map(|j| (per_row(i, &est[j]) + per_row(j, &est[i]), j))
                .collect();
            d.sort_by(|a, b| a.0.total_cmp(&b.0).then(a.1.cmp(&b.1)));
            d.into_iter().take(r).map(|(_, j)| j).collect()
        })
        .collect()
}

/// The plan step of the move.
pub(super) fn plan_step(config: &SplitMerge) -> PlanStep {
    PlanStep {
        variable: "c",
        update: if config.gibbs_scans == 0 {
            "split-merge, sequential allocation (Dahl 2003) on the marginal with beta integrated out given tau2; new scales proposed near the split cluster's or from the prior (exact MH)"
        } else {
            "split-merge, restricted Gibbs (Jain & Neal 2004) on the marginal with beta integrated out given tau2; new scales proposed near the split cluster's or from the prior (exact MH)"
        },
        source: "dpmm-core/src/sparse/split_merge.rs module docs",
    }
}

impl SparseDpmm {
    /// Interleave exact split-merge moves with the sweeps (see
    /// [`SplitMerge`] and the module docs of `sparse::split_merge` for the
    /// acceptance ratio). `moves_per_sweep = 0` turns them off again.
    ///
    /// ```
    /// use dpmm_core::data::{Dataset, LinearSystem};
    /// use dpmm_core::model::Model;
    /// use dpmm_core::sparse::{SparseDpmm, SparseDpmmConfig, SplitMerge};
    /// use nalgebra::{DMatrix, DVector};
    /// use rand::SeedableRng;
    /// let systems = (0..6)
    ///     .map(|i| {
    ///         let x = DMatrix::from_fn(20, 2, |r, c| ((r * 7 + c * 3 + i) % 5) as f64 - 2.0);
    ///         let b = if i < 3 { [1.0, 0.0] } else { [0.0, -1.0] };
    ///         LinearSystem::new("t", (&x * DVector::from_row_slice(&b)).add_scalar(0.01), x).unwrap()
    ///     })
    ///     .collect();
    /// let data = Dataset::from_systems(systems).unwrap();
    /// let model = SparseDpmm::new(data, SparseDpmmConfig::default())
    ///     .unwrap()
    ///     .with_split_merge(SplitMerge { moves_per_sweep: 2, ..SplitMerge::default() });
    /// let mut rng = rand::rngs::StdRng::seed_from_u64(1);
    /// let mut state = model.init(&mut rng).unwrap();
    /// for _ in 0..20 {
    ///     model.sweep(&mut state, &mut rng).unwrap();
    /// }
    /// let c = model.split_merge_counts().unwrap();
    /// assert_eq!(c.splits_proposed + c.merges_proposed, 40);
    /// ```
    #[must_use]
    pub fn with_split_merge(mut self, config: SplitMerge) -> Self {
        self.plan.retain(|s| !s.update.starts_with("split-merge"));
        if config.moves_per_sweep == 0 {
            self.split_merge = None;
            return self;
        }
        self.plan.insert(1, plan_step(&config));
        self.split_merge = Some(SplitMergeState::new(config));
        self
    }

    /// The split-merge settings, if the moves are on.
    #[must_use]
    pub fn split_merge(&self) -> Option<SplitMerge> {
        self.split_merge.as_ref().map(|s| s.config)
    }

    /// Proposed and accepted moves since the sampler was built (all chains),
    /// if the moves are on.
    #[must_use]
    pub fn split_merge_counts(&self) -> Option<SplitMergeCounts> {
        self.split_merge.as_ref().map(SplitMergeState::counts)
    }

    /// Whether the one-at-a-time assignment sweep runs (it does unless the
    /// split-merge checking mode turned it off).
    pub(super) fn runs_assignment_sweep(&self) -> bool {
        self.split_merge
            .as_ref()
            .is_none_or(|s| s.config.assignment_sweep)
    }

    /// The configured number of split-merge moves on `state` (none if off,
    /// or with `lambda = 0`, whose flat base measure makes the marginals
    /// improper).
    pub(super) fn split_merge_moves<R: Rng + ?Sized>(
        &self,
        state: &mut SparseState,
        lambda2: f64,
        rng: &mut R,
    ) -> Result<()> {
        let Some(sm) = &self.split_merge else {
            return Ok(());
        };
        if lambda2.is_nan() || lambda2 <= 0.0 || self.data.len() < 2 {
            return Ok(());
        }
        let ctx = Ctx {
            stats: self.data.stats(),
            sigma2: state.sigma2,
            lambda2,
        };
        let near: &[Vec<usize>] = if sm.config.neighbours > 0 {
            sm.near
                .get_or_init(|| nearest(ctx.stats, sm.config.neighbours))
        } else {
            &[]
        };
        for _ in 0..sm.config.moves_per_sweep {
            let o = one_move(&ctx, sm.config.gibbs_scans, near, state, rng)?;
            sm.record(o);
        }
        Ok(())
    }
}

/// One split-merge move (module docs).
fn one_move<R: Rng + ?Sized>(
    ctx: &Ctx<'_>,
    gibbs_scans: usize,
    near: &[Vec<usize>],
    state: &mut SparseState,
    rng: &mut R,
) -> Result<Outcome> {
    let m = state.labels.len();
    let p = ctx.stats.first().map_or(0, SuffStats::p);
    let i = rng.random_range(0..m);
    let j = match near.get(i) {
        Some(nb) if !nb.is_empty() && rng.random_bool(0.5) => nb[rng.random_range(0..nb.len())],
        _ => {
            let j = rng.random_range(0..m - 1);
            if j >= i { j + 1 } else { j }
        }
    };
    let (ci, cj) = (state.labels[i], state.labels[j]);
    let split = ci == cj;
    // S in a uniformly random order (Fisher-Yates)
    let mut order: Vec<usize> = (0..m)
        .filter(|&k| k != i && k != j && (state.labels[k] == ci || state.labels[k] == cj))
        .collect();
    for a in (1..order.len()).rev() {
        let b = rng.random_range(0..=a);
        order.swap(a, b);
    }
    let ta = state.clusters[ci].tau2.clone();
    let tb = if split {
        ctx.draw_scales(ta.as_slice(), rng)
    } else {
        state.clusters[cj].tau2.clone()
    };
    let current: Vec<bool> = order.iter().map(|&k| state.labels[k] == ci).collect();
    let forced = (!split).then_some(current.as_slice());
    let mut prop = Proposal {
        ctx,
        ta: ta.as_slice(),
        tb: tb.as_slice(),
        factor: GaussFactor::new(p),
        trial_a: SuffStats::zeros(p),
        trial_b: SuffStats::zeros(p),
    };
    let mut a = prop.side(i, ta.as_slice())?;
    let mut b = prop.side(j, tb.as_slice())?;
    let mut in_a = vec![false; order.len()];
    let ln_q = if gibbs_scans == 0 {
        prop.sequential(&order, &mut in_a, &mut a, &mut b, forced, rng)?
    } else {
        prop.sequential(&order, &mut in_a, &mut a, &mut b, None, rng)?;
        for _ in 1..gibbs_scans {
            prop.gibbs_scan(&order, &mut in_a, &mut a, &mut b, None, rng)?;
        }
        prop.gibbs_scan(&order, &mut in_a, &mut a, &mut b, forced, rng)?
    };
    // marginals of the two states from clean sums
    let members_a: Vec<usize> = std::iter::once(i)
        .chain(
            order
                .iter()
                .zip(&in_a)
                .filter(|(_, a)| **a)
                .map(|(k, _)| *k),
        )
        .collect();
    let members_b: Vec<usize> = std::iter::once(j)
        .chain(
            order
                .iter()
                .zip(&in_a)
                .filter(|(_, a)| !**a)
                .map(|(k, _)| *k),
        )
        .collect();
    let stats_a = sum_stats(ctx.stats, members_a.iter().copied(), p);
    let stats_b = sum_stats(ctx.stats, members_b.iter().copied(), p);
    let mut stats_s = stats_a.clone();
    stats_s.add(&stats_b);
    let f = &mut prop.factor;
    let lm_a = ctx.ln_m(f, &stats_a, ta.as_slice())?;
    let lm_b = ctx.ln_m(f, &stats_b, tb.as_slice())?;
    let lm_s = ctx.ln_m(f, &stats_s, ta.as_slice())?;
    let (na, nb) = (members_a.len() as f64, members_b.len() as f64);
    let ln_split = ln_alpha_ratio(state.alpha, na, nb) + lm_a + lm_b - lm_s
        + ctx.ln_prior_scales(tb.as_slice())
        - ctx.ln_q_scales(tb.as_slice(), ta.as_slice())
        - ln_q;
    let ln_acc = if split { ln_split } else { -ln_split };
    let accept = ln_acc >= 0.0 || rng.random::<f64>().ln() < ln_acc;
    if !accept {
        return Ok(if split {
            Outcome::Split(false)
        } else {
            Outcome::Merge(false)
        });
    }
    if split {
        let mut beta_b = DVector::zeros(p);
        f.factor(&stats_b, tb.as_slice())?;
        f.draw_beta(ctx.sigma2, rng, &mut beta_b);
        f.factor(&stats_a, ta.as_slice())?;
        f.draw_beta(ctx.sigma2, rng, &mut state.clusters[ci].beta);
        let new = state.clusters.len();
        state.clusters.push(ClusterParams {
            beta: beta_b,
            tau2: tb,
        });
        for &k in &members_b {
            state.labels[k] = new;
        }
        Ok(Outcome::Split(true))
    } else {
        f.factor(&stats_s, ta.as_slice())?;
        f.draw_beta(ctx.sigma2, rng, &mut state.clusters[ci].beta);
        state.clusters.remove(cj);
        for l in state.labels.iter_mut() {
            if *l == cj {
                *l = ci;
            }
            if *l > cj {
                *l -= 1;
            }
        }
        Ok(Outcome::Merge(true))
    }
}

/// `ln alpha + ln Gamma(n_a) + ln Gamma(n_b) - ln Gamma(n_a + n_b)`: the CRP
/// prior of the split over the merge.
fn ln_alpha_ratio(alpha: f64, na: f64, nb: f64) -> f64 {
    alpha.ln() + ln_gamma(na) + ln_gamma(nb) - ln_gamma(na + nb)
}

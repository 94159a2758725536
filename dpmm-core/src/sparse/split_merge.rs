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
//! invariant; then the `beta` of each cluster it changed is drawn from its
//! Gaussian conditional `N(A^-1 X'Y, sigma2 A^-1)` (MATH.md section 4). The
//! composition is a block update of `(c_S, tau2_S, beta_S)` given the other
//! clusters (the CRP prior factorises over clusters, so the conditional of
//! the block is `pi` restricted to it), hence it leaves the full posterior
//! invariant. On rejection nothing changes (an MH kernel on the marginal
//! followed, on acceptance only, by a draw from the conditional of the
//! integrated variable is invariant: the rejected mass stays where it is
//! with its `beta` already from the conditional).
//!
//! # The proposal
//! 1. Draw an ordered pair of distinct trajectories `(i, j)`: `i`
//!    uniformly, `j` with probability 1/2 uniformly among the others and 1/2
//!    uniformly among the [`SplitMerge::neighbours`] trajectories nearest to
//!    `i` (or uniformly only, with `neighbours = 0`). The distance is fixed
//!    by the data alone: `d_ij = RSS_i(b_j) / n_i + RSS_j(b_i) / n_j`, each
//!    trajectory's residuals under the other's ridge estimate. The pair's
//!    probability does not depend on the state, and the reverse move uses
//!    the same ordered pair, so it cancels. `S` is the set of the other
//!    members of the clusters of `i` and `j`, in a uniformly random order
//!    (also state-independent given `S`, the same in both directions).
//! 2. The side of `i` (side `a`) has the scales `t_S` of `i`'s cluster in
//!    both directions. The side of `j` (side `b`) is, in a split, the new
//!    cluster; in a merge, `j`'s cluster with scales `t_B`.
//! 3. The allocation of `S` to the two sides, `i` on `a` and `j` on `b`,
//!    each side's marginal under its *allocation scales* (`t_h I` on both
//!    sides for [`SplitScales::Conditional`], see below; `t_S` and the new
//!    or current `t_b` for [`SplitScales::Jitter`]):
//!    - [`SplitMerge::gibbs_scans`]` = 0`: sequential allocation (Dahl
//!      2003). Each `k` in turn joins side `a` with probability proportional
//!      to `n_a m(Y_{a+k} | t_a) / m(Y_a | t_a)` (`n_a` the side's current
//!      size, both sides started from the anchors alone); the proposal
//!      probability `q_alloc` is the product of these choices.
//!    - `gibbs_scans = t >= 1`: the launch state is a sequential allocation
//!      followed by `t - 1` restricted Gibbs scans (each `k` given the
//!      others); the proposal is one more restricted Gibbs scan from the
//!      launch, and `q_alloc` is the product of its choices (Jain & Neal
//!      2004).
//!
//!    The launch depends only on `(i, j, S, order)` and the allocation
//!    scales, which are the same in a state and in the state a move leads
//!    to, so it is an auxiliary variable with the same law in both
//!    directions and cancels. In a merge, `q_alloc` is the probability that
//!    the final pass (forced) reproduces the current split.
//! 4. The split keeps `i`'s label and `t_S` on side `a`; side `b` becomes a
//!    new cluster with scales `t_b` (below). The merge joins the two
//!    clusters into one with the scales `t_S` of `i`'s cluster (`t_B` is
//!    dropped).
//!
//! # The new cluster's scales
//! [`SplitScales::Conditional`] (the default). Let `t_h = pi / (2 lambda2)`
//! (the variance of `N(0, sigma2 t_h)` closest in KL to the Laplace prior
//! of a coefficient, `Laplace(0, sigma / lambda)`). After the allocation,
//! draw auxiliary coefficients `u ~ h = N(A_h^-1 X_b'Y_b, sigma2 A_h^-1)`,
//! `A_h = X_b'X_b + I / t_h` (the posterior of side `b`'s `beta` under the
//! Gaussian prior `N(0, sigma2 t_h I)`), then `t_b ~ k(. | u)`, the exact
//! Lasso conditional `1/t_bd ~ InvGaussian(sqrt(lambda2 sigma2 / u_d^2),
//! lambda2)` (MATH.md section 4). The reverse (merge) draws the auxiliary
//! from `r(u | t_B) = N(A_B^-1 X_B'Y_B, sigma2 A_B^-1)`, the conditional of
//! `B`'s `beta` given its scales. On the space extended by `u` (`u ~ r` in
//! the split state), the split's ratio has
//!
//! ```text
//! m(Y_b | t_b) G(t_b) r(u | t_b) / (h(u) k(t_b | u))
//!   = L(Y_b | u) N(u | 0, sigma2 t_b) G(t_b) / (h(u) k(t_b | u))   (Bayes, in beta given t_b)
//!   = L(Y_b | u) Lap(u) / h(u)                                      (Bayes, in t_b given u = beta)
//!   = m_h(Y_b) Lap(u) / N(u | 0, sigma2 t_h I)                       (Bayes, h is a posterior)
//! ```
//!
//! with `Lap(u) = prod_d lambda/(2 sigma) exp(-lambda |u_d| / sigma)`, the
//! Bayesian Lasso's marginal prior of `beta` (Park & Casella 2008), and
//! `m_h(Y_b) = m(Y_b | t_h I)`. The new scales cancel: the ratio sees an
//! importance-sampling estimate of side `b`'s evidence with both `beta`
//! and `tau2` integrated, from a Gaussian proposal that the data make
//! nearly right on low-noise trajectories. So
//!
//! ```text
//! ln A_split = ln alpha + ln Gamma(n_a) + ln Gamma(n_b) - ln Gamma(n_S)     CRP prior ratio
//!            + ln m(Y_a | t_S) - ln m(Y_S | t_S)                         side a, beta integrated
//!            + ln m(Y_b | t_h I)                                         side b, Gaussian evidence
//!            + sum_d [ln Lap(u_d) - ln N(u_d | 0, sigma2 t_h)]           its importance weight
//!            - ln q_alloc(c' | launch)                                   proposal of the allocation
//! ```
//!
//! [`SplitScales::Jitter`] (kept for comparison). In a split `t_b ~ q(. |
//! t_S)`, the mixture `w prod_d LogNormal(t_d; ln t_Sd, s^2) + (1 - w)
//! G(t)`, and the allocation uses `t_S` and `t_b`. The split adds `p`
//! scales (Jacobian 1: `t_a` is a copy, `t_b` the draw), the merge drops
//! `t_B`, and
//!
//! ```text
//! ln A_split = (CRP prior ratio) + ln m(Y_a | t_S) - ln m(Y_S | t_S)
//!            + ln m(Y_b | t_b) + ln G(t_b) - ln q(t_b | t_S) - ln q_alloc
//! ```
//!
//! In both, the merge `(c, t_S, t_B) -> (c', t_S)` has `ln A_merge = -ln
//! A_split` of the reverse split evaluated at the current state (with the
//! auxiliary `u ~ r(. | t_B)` for `Conditional`). Accepting with
//! probability `min(1, A)` gives detailed balance with respect to `pi` for
//! each ordered pair and order, so the move leaves `pi` invariant (Tierney
//! 1998 for the mixed-dimension form; Andrieu & Roberts 2009 for the
//! auxiliary variable).
//!
//! # Why `Conditional` (measured, README "Mixing")
//! Its ratio does not depend on the `p` new scales, only on how well the
//! Gaussian `h` matches the Laplace posterior of the new cluster's `beta`:
//! on the shapes benchmark (`p = 70`) the log importance weights of one
//! behaviour's evidence have a standard deviation of about 2.4 nats
//! (`split_merge::diagnose`, ignored), so the scales are no longer what a
//! split has to guess. The measured acceptance on the shapes is nevertheless
//! the same as the jitter proposal's (about 0.16% of 40 000 proposals, both):
//! what rejects a proposal there is the partition it proposes, not its
//! scales. It is the default because it is as good where measured, needs no
//! tuning constants, and its ratio is simpler.
//!
//! The tests: `tests/split_merge_partition.rs` runs chains whose partition
//! moves *only* by these moves ([`SplitMerge::assignment_sweep`]` = false`)
//! and compares their partition frequencies with the exact partition
//! posterior cell by cell (and shows that a move with a wrong term fails
//! the same check); `tests/split_merge_geweke.rs` runs Geweke's
//! joint-distribution test with the move on.
//!
//! References: S. Jain and R. M. Neal (2004), "A split-merge Markov chain
//! Monte Carlo procedure for the Dirichlet process mixture model", JCGS
//! 13:158-182; D. B. Dahl (2003), "An improved merge-split sampler for
//! conjugate Dirichlet process mixture models", Tech. report 1086, U.
//! Wisconsin; T. Park and G. Casella (2008), "The Bayesian Lasso", JASA
//! 103:681-686; C. Andrieu and G. O. Roberts (2009), "The pseudo-marginal
//! approach for efficient Monte Carlo computations", Ann. Stat. 37:697-725.

mod alloc;
mod pairs;
mod scales;

pub use scales::{SCALE_JITTER_SD, SCALE_JITTER_WEIGHT, SplitScales};

use super::gauss::GaussFactor;
use super::{ClusterParams, SparseDpmm, SparseState};
use crate::conjugate::lasso;
use crate::data::SuffStats;
use crate::error::{DpmmError, Result};
use crate::model::PlanStep;
use alloc::{Allocator, Side};
use nalgebra::DVector;
use rand::{Rng, RngExt};
use std::sync::atomic::{AtomicU64, Ordering};

/// Settings of the split-merge moves of [`SparseDpmm`]
/// ([`SparseDpmm::with_split_merge`]).
///
/// ```
/// use dpmm_core::sparse::{SplitMerge, SplitScales};
/// let sm = SplitMerge::default();
/// assert_eq!(sm.moves_per_sweep, 1);
/// assert_eq!(sm.gibbs_scans, 0); // sequential allocation (Dahl 2003)
/// assert_eq!(sm.scales, SplitScales::Conditional);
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
    /// How a split proposes the new cluster's scales.
    pub scales: SplitScales,
}

impl Default for SplitMerge {
    fn default() -> Self {
        Self {
            moves_per_sweep: 1,
            gibbs_scans: 0,
            neighbours: 8,
            assignment_sweep: true,
            scales: SplitScales::Conditional,
        }
    }
}

/// A deliberately wrong term in the acceptance ratio, for the power test of
/// the exactness checks (`tests/split_merge_partition.rs`): a check that
/// passes the correct move must reject these. Not for use.
#[doc(hidden)]
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum SplitMergeDefect {
    /// Leave out `- ln q_alloc` (the proposal probability of the allocation).
    OmitAllocation,
    /// Leave out the `ln Gamma` terms of the CRP prior ratio.
    OmitCrpSizes,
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
    defect: Option<SplitMergeDefect>,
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

/// The fixed quantities of one move.
struct Ctx<'a> {
    stats: &'a [SuffStats],
    sigma2: f64,
    lambda2: f64,
    config: SplitMerge,
    defect: Option<SplitMergeDefect>,
}

fn sum_stats(stats: &[SuffStats], members: &[usize], p: usize) -> SuffStats {
    let mut s = SuffStats::zeros(p);
    for &k in members {
        s.add(&stats[k]);
    }
    s
}

impl SplitMergeState {
    pub(super) fn new(config: SplitMerge) -> Self {
        Self {
            config,
            defect: None,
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

/// The plan step of the move.
pub(super) fn plan_step(config: &SplitMerge) -> PlanStep {
    let update = match (config.gibbs_scans == 0, config.scales) {
        (true, SplitScales::Conditional) => {
            "split-merge, sequential allocation (Dahl 2003) on the marginal with beta integrated out given tau2; the new cluster's beta proposed from a Gaussian posterior and its tau2 from their conditional (exact MH)"
        }
        (false, SplitScales::Conditional) => {
            "split-merge, restricted Gibbs (Jain & Neal 2004) on the marginal with beta integrated out given tau2; the new cluster's beta proposed from a Gaussian posterior and its tau2 from their conditional (exact MH)"
        }
        (true, SplitScales::Jitter) => {
            "split-merge, sequential allocation (Dahl 2003) on the marginal with beta integrated out given tau2; new scales proposed near the split cluster's or from the prior (exact MH)"
        }
        (false, SplitScales::Jitter) => {
            "split-merge, restricted Gibbs (Jain & Neal 2004) on the marginal with beta integrated out given tau2; new scales proposed near the split cluster's or from the prior (exact MH)"
        }
    };
    PlanStep {
        variable: "c",
        update,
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

    /// Put a deliberately wrong term into the split-merge acceptance ratio
    /// (the power test of the exactness checks); no effect if the moves are
    /// off. Not for use.
    #[doc(hidden)]
    #[must_use]
    pub fn with_split_merge_defect(mut self, defect: SplitMergeDefect) -> Self {
        if let Some(sm) = &mut self.split_merge {
            sm.defect = Some(defect);
        }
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
        if self.cluster_noise.is_some() {
            return Err(DpmmError::Config(
                "split-merge moves assume one global sigma2: they cannot run with a noise per cluster (SparseDpmm::with_cluster_noise)".into(),
            ));
        }
        if lambda2.is_nan() || lambda2 <= 0.0 || self.data.len() < 2 {
            return Ok(());
        }
        let ctx = Ctx {
            stats: self.data.stats(),
            sigma2: state.sigma2,
            lambda2,
            config: sm.config,
            defect: sm.defect,
        };
        let near: &[Vec<usize>] = if sm.config.neighbours > 0 {
            sm.near
                .get_or_init(|| pairs::nearest(ctx.stats, sm.config.neighbours))
        } else {
            &[]
        };
        for _ in 0..sm.config.moves_per_sweep {
            let o = one_move(&ctx, near, state, rng)?;
            sm.record(o);
        }
        Ok(())
    }
}

/// The ordered pair `(i, j)` (module docs, step 1).
fn draw_pair<R: Rng + ?Sized>(m: usize, near: &[Vec<usize>], rng: &mut R) -> (usize, usize) {
    let i = rng.random_range(0..m);
    let j = match near.get(i) {
        Some(nb) if !nb.is_empty() && rng.random_bool(0.5) => nb[rng.random_range(0..nb.len())],
        _ => {
            let j = rng.random_range(0..m - 1);
            if j >= i { j + 1 } else { j }
        }
    };
    (i, j)
}

/// One split-merge move (module docs).
fn one_move<R: Rng + ?Sized>(
    ctx: &Ctx<'_>,
    near: &[Vec<usize>],
    state: &mut SparseState,
    rng: &mut R,
) -> Result<Outcome> {
    let m = state.labels.len();
    let p = ctx.stats.first().map_or(0, SuffStats::p);
    let (i, j) = draw_pair(m, near, rng);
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
    let t_s = state.clusters[ci].tau2.clone();
    let t_h = DVector::from_element(p, scales::allocation_scale(ctx.lambda2));
    // Jitter: the new (split) or current (merge) scales of side b
    let t_jit = match (ctx.config.scales, split) {
        (SplitScales::Jitter, true) => Some(scales::draw_jitter(t_s.as_slice(), ctx.lambda2, rng)),
        (SplitScales::Jitter, false) => Some(state.clusters[cj].tau2.clone()),
        (SplitScales::Conditional, _) => None,
    };
    let (alloc_a, alloc_b) = match &t_jit {
        Some(tb) => (t_s.as_slice(), tb.as_slice()),
        None => (t_h.as_slice(), t_h.as_slice()),
    };

    // the allocation (step 3)
    let current: Vec<bool> = order.iter().map(|&k| state.labels[k] == ci).collect();
    let forced = (!split).then_some(current.as_slice());
    let mut al = Allocator::new(ctx.stats, ctx.sigma2, alloc_a, alloc_b);
    let mut a: Side = al.anchor(i, true)?;
    let mut b: Side = al.anchor(j, false)?;
    let mut side = vec![None; order.len()];
    let scans = ctx.config.gibbs_scans;
    let mut ln_q = al.scan(
        &order,
        &mut side,
        &mut a,
        &mut b,
        forced.filter(|_| scans == 0),
        rng,
    )?;
    if scans > 0 {
        for _ in 1..scans {
            al.scan(&order, &mut side, &mut a, &mut b, None, rng)?;
        }
        ln_q = al.scan(&order, &mut side, &mut a, &mut b, forced, rng)?;
    }
    let members = |on_a: bool, anchor: usize| -> Vec<usize> {
        std::iter::once(anchor)
            .chain(
                order
                    .iter()
                    .zip(&side)
                    .filter(|(_, s)| **s == Some(on_a))
                    .map(|(k, _)| *k),
            )
            .collect()
    };
    let members_a = members(true, i);
    let members_b = members(false, j);

    // the two states' densities from clean sums
    let stats_a = sum_stats(ctx.stats, &members_a, p);
    let stats_b = sum_stats(ctx.stats, &members_b, p);
    let mut stats_s = stats_a.clone();
    stats_s.add(&stats_b);
    let mut f = GaussFactor::new(p);
    let ln_m = |f: &mut GaussFactor, s: &SuffStats, t: &[f64]| Allocator::ln_m(f, s, t, ctx.sigma2);
    let lm_a = ln_m(&mut f, &stats_a, t_s.as_slice())?;
    let lm_s = ln_m(&mut f, &stats_s, t_s.as_slice())?;
    // side b's term, and the auxiliary coefficients of Conditional
    let mut u = DVector::zeros(p);
    let side_b = match &t_jit {
        Some(tb) => {
            ln_m(&mut f, &stats_b, tb.as_slice())?
                + scales::ln_prior_scales(tb.as_slice(), ctx.lambda2)
                - scales::ln_q_jitter(tb.as_slice(), t_s.as_slice(), ctx.lambda2)
        }
        None => {
            if !split {
                // u ~ r(. | t_B): B's beta given its scales
                f.factor(&stats_b, state.clusters[cj].tau2.as_slice())?;
                f.draw_beta(ctx.sigma2, rng, &mut u);
            }
            let lm_h = ln_m(&mut f, &stats_b, t_h.as_slice())?;
            if split {
                // u ~ h: side b's beta under the Gaussian prior N(0, sigma2 t_h I)
                f.draw_beta(ctx.sigma2, rng, &mut u);
            }
            lm_h + scales::ln_laplace_over_gauss(u.as_slice(), ctx.sigma2, ctx.lambda2, t_h[0])
        }
    };
    let crp = if ctx.defect == Some(SplitMergeDefect::OmitCrpSizes) {
        state.alpha.ln()
    } else {
        crate::dp::ln_crp_split_ratio(state.alpha, members_a.len(), members_b.len())
    };
    let ln_q = if ctx.defect == Some(SplitMergeDefect::OmitAllocation) {
        0.0
    } else {
        ln_q
    };
    let ln_split = crp + lm_a + side_b - lm_s - ln_q;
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
        let tb = match t_jit {
            Some(tb) => tb,
            None => {
                // t_b ~ k(. | u), the Lasso conditional of the scales given beta = u
                let mut tb = DVector::zeros(p);
                lasso::draw_tau2(
                    u.as_slice(),
                    ctx.sigma2,
                    ctx.lambda2,
                    tb.as_mut_slice(),
                    rng,
                )?;
                tb
            }
        };
        let mut beta_b = DVector::zeros(p);
        f.factor(&stats_b, tb.as_slice())?;
        f.draw_beta(ctx.sigma2, rng, &mut beta_b);
        f.factor(&stats_a, t_s.as_slice())?;
        f.draw_beta(ctx.sigma2, rng, &mut state.clusters[ci].beta);
        let new = state.clusters.len();
        state.clusters.push(ClusterParams {
            beta: beta_b,
            tau2: tb,
            noise: None,
        });
        for &k in &members_b {
            state.labels[k] = new;
        }
        Ok(Outcome::Split(true))
    } else {
        f.factor(&stats_s, t_s.as_slice())?;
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

#[cfg(test)]
mod diagnose {
    //! The posterior of merging behaviours of the shapes benchmark, at fixed
    //! `(sigma2, lambda2, alpha = 1)`: each cluster's evidence with `beta`
    //! and `tau2` integrated, `E(Y) = int L(Y | b) Lap(b) db`, estimated by
    //! the importance sampler of [`SplitScales::Conditional`] (`u ~ h`,
    //! weight `m_h(Y) Lap(u) / N(u | 0, sigma2 t_h I)`) with many draws.
    //! Ignored (a measurement):
    //! `cargo test --release -p dpmm-core --lib split_merge::diagnose -- --ignored --nocapture`.
    use super::*;
    use crate::sim::shapes::{self, Shape, ShapesConfig};
    use rand::SeedableRng;
    use statrs::function::gamma::ln_gamma;

    /// `ln E(Y)` and the standard deviation of the log weights.
    fn ln_evidence(s: &SuffStats, sigma2: f64, lambda2: f64, draws: usize) -> (f64, f64) {
        let p = s.p();
        let t_h = vec![scales::allocation_scale(lambda2); p];
        let mut f = GaussFactor::new(p);
        let lm_h = Allocator::ln_m(&mut f, s, &t_h, sigma2).unwrap();
        let mut rng = rand::rngs::StdRng::seed_from_u64(1);
        let mut u = DVector::zeros(p);
        let w: Vec<f64> = (0..draws)
            .map(|_| {
                f.draw_beta(sigma2, &mut rng, &mut u);
                scales::ln_laplace_over_gauss(u.as_slice(), sigma2, lambda2, t_h[0])
            })
            .collect();
        let max = w.iter().copied().fold(f64::NEG_INFINITY, f64::max);
        let lme = max + (w.iter().map(|x| (x - max).exp()).sum::<f64>() / draws as f64).ln();
        let mean = w.iter().sum::<f64>() / draws as f64;
        let sd = (w.iter().map(|x| (x - mean).powi(2)).sum::<f64>() / draws as f64).sqrt();
        (lm_h + lme, sd)
    }

    #[test]
    #[ignore = "measurement: cargo test --release -p dpmm-core --lib split_merge::diagnose -- --ignored --nocapture"]
    fn merging_behaviours() {
        let demos = shapes::generate(&ShapesConfig::default(), 1).unwrap();
        let data = shapes::dataset(&demos, shapes::DEFAULT_FEATURES).unwrap();
        let labels = shapes::labels(&demos);
        let p = data.n_features();
        let shape_stats = |name: &str| {
            let s = Shape::ALL.iter().position(|x| x.name() == name).unwrap();
            let members: Vec<usize> = (0..labels.len()).filter(|&i| labels[i] == s).collect();
            (sum_stats(data.stats(), &members, p), members.len())
        };
        let groups: [&[&str]; 6] = [
            &["c", "valley", "l"],
            &["line-right", "bow"],
            &["line-up", "step"],
            &["reverse-c", "ridge"],
            &["j", "hook"],
            &["s", "wave"],
        ];
        for (sigma2, lambda2) in [(2.8e-3, 0.24), (2.4e-3, 0.06)] {
            for g in groups {
                let mut merged = SuffStats::zeros(p);
                let (mut sep, mut n_tot, mut crp) = (0.0, 0, 0.0);
                let mut sds = Vec::new();
                for name in g {
                    let (s, n) = shape_stats(name);
                    let (le, sd) = ln_evidence(&s, sigma2, lambda2, 4000);
                    sep += le;
                    sds.push(sd);
                    merged.add(&s);
                    n_tot += n;
                    crp += ln_gamma(n as f64);
                }
                let (le_m, sd_m) = ln_evidence(&merged, sigma2, lambda2, 4000);
                // alpha = 1: ln CRP(merged) - ln CRP(separate)
                let d_crp = ln_gamma(n_tot as f64) - crp;
                eprintln!(
                    "sigma2 {sigma2:.1e} lambda2 {lambda2}: {g:?}: ln P(merged) - ln P(separate) = {:.1} (evidence {:.1}, CRP {:.1}; sd of log weights separate {sds:.1?}, merged {sd_m:.1})",
                    le_m - sep + d_crp,
                    le_m - sep,
                    d_crp
                );
            }
        }
    }
}

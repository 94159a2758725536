//! An exact slice sampler for the paper's sparse DP mixture (Walker 2007;
//! Kalli, Griffin & Walker 2011), built so that trajectories are updated
//! independently given a small global state, and a sweep needs one
//! reduction of per-component sums: the kernel of a sharded (multi-rank)
//! run. Same model and priors as [`SparseDpmm`] (MATH.md section 3), same
//! state ([`SparseState`], inside [`SliceState`]).
//!
//! # The augmented target
//! With `G = sum_j w_j delta_{theta_j}` the DP's random measure (`theta_j =
//! (beta_j, tau2_j)`), `c_i | G ~ w`, and a slice variable per trajectory,
//!
//! ```text
//! p(c, u, G, sigma2, lambda2, alpha | Y) ∝ prod_i 1(u_i < w_{c_i}) N(Y_i | X_i beta_{c_i}, sigma2 I)
//!                                        x DP(G | alpha, G0(sigma2, lambda2)) p(sigma2) p(lambda2) p(alpha).
//! ```
//!
//! Integrating `u_i` gives back `w_{c_i}`, and integrating `G` gives back
//! the CRP and the model of [`SparseDpmm`]: the chain's marginal on `(c,
//! theta of occupied clusters, sigma2, lambda2, alpha)` is the exact
//! posterior. Nothing is truncated: `G` has infinitely many atoms, but only
//! those with `w_j > min_i u_i` can take a trajectory, and they are finitely
//! many; the others are never instantiated.
//!
//! # One sweep
//! From the state `(c, theta_k for the K occupied clusters, sigma2,
//! lambda2, alpha)`:
//!
//! 1. **`G | c, theta`** (rank 0): the DP posterior (Ferguson 1973; Pitman
//!    1996): `G = sum_k W_k delta_{theta_k} + R G'` with `(W_1..W_K, R) ~
//!    Dirichlet(n_1, .., n_K, alpha)` and `G' ~ DP(alpha, G0)`, whose atoms
//!    are stick-broken from `R` (`v ~ Beta(1, alpha)`) with `theta ~ G0`
//!    (`tau2_j ~ Exp(lambda2 / 2)`, `beta_j ~ N(0, sigma2 tau2_j)`), until the
//!    mass left is below `min_i u_i` (it is known before the `u_i` are
//!    drawn, see below). Drawing the weights afresh from their posterior
//!    given the partition, rather than carrying ordered sticks from sweep
//!    to sweep, means the labels carry no order: there is no label switching
//!    to handle, and the state between sweeps is a partition.
//! 2. **`u_i | c, G ~ U(0, W_{c_i})`**, written `u_i = W_{c_i} s_i` with
//!    `s_i ~ U(0, 1)` independent of everything.
//! 3. **`c_i | u_i, G, sigma2`** (each shard, for its own trajectories, in
//!    any order or at once): `P(c_i = j) ∝ 1(w_j > u_i) N(Y_i | X_i beta_j,
//!    sigma2 I)`, from `O(p^2)` per candidate with the trajectory's
//!    sufficient statistics; the own component is always a candidate.
//!    `u` and the unused atoms are then dropped (integrated out).
//! 4. **`beta_k, tau2_k | c`** (rank 0, per occupied cluster, from its
//!    summed statistics `X'X, X'Y, Y'Y, n`): the Gaussian conditional
//!    (Eq. 11) then the inverse-Gaussian `1/tau2` (Eq. 12), by the same code
//!    as [`SparseDpmm`] (the engine's Cholesky, [`crate::conjugate::lasso`]).
//!    A new cluster's `tau2` is its prior draw from step 1.
//! 5. **`sigma2, lambda2 | ...`** (rank 0): corrected Eqs. 13-14 over the
//!    occupied clusters; the cluster's `RSS_k` from its summed statistics.
//! 6. **`alpha | K, m`** (rank 0): Escobar & West, exact given the partition
//!    (`G` was integrated out after step 3).
//!
//! Each step draws from the exact conditional of the augmented target
//! (steps 1-3 are one data-augmentation block on `c`), so the sweep leaves
//! the posterior invariant. The partition-enumeration and Geweke tests
//! (`tests/slice_*.rs`) check it.
//!
//! # Shards, streams and the one reduction
//! Trajectory `i`'s randomness in sweep `t` is the stream
//! `indexed_stream(seed_t, i)` (first draw `s_i`, then the categorical draw),
//! where `seed_t` is drawn by rank 0 one sweep ahead and broadcast with the
//! state, so a shard can also draw `s_i` of the *next* sweep right after
//! assigning `c_i` and report each component's smallest one: rank 0 then
//! knows `min_i u_i = min_k W_k min_{i in k} s_i` of the next sweep from the
//! same reduction, and no second collective is needed for step 1. Rank 0's
//! draws come from the chain's own generator. So the draws do not depend on
//! how the trajectories are split, and the per-component sums are exact
//! integer sums ([`fixed`]): 1, 2 or 3 shards give the same chain bit for
//! bit (`tests/slice_shards.rs`).
//!
//! Per sweep, with `K*` instantiated components (occupied clusters plus
//! the new atoms above the slice minimum):
//! - one broadcast from rank 0: `3 + K* (p + 1)` doubles (two seeds,
//!   `sigma2`, then each component's weight and `beta`), plus its length;
//! - one reduction of [`reduce::Sums`]: per component
//!   `2 + 3 (p (p + 1) / 2 + p + 1)` 64-bit integers (trajectory and row
//!   counts, the three limbs of each statistic's entries; summed) and one double (the slice
//!   minimum; minimised): `8 (3 + 3 (p (p + 1) / 2 + p + 1))` bytes per
//!   component, 2 208 bytes at `p = 12`, 62 232 at `p = 71`; independent of
//!   `m`. Over MPI (`dpmm-cli`'s `mpi` feature) it is two `MPI_Allreduce`
//!   calls back to back (integer `SUM`, double `MIN`): one user-defined
//!   operation would need rsmpi's libffi-based closures.
//!
//! The labels never cross the network; a trajectory's share of the work is
//! `O(K* p^2)` per sweep (one residual sum of squares per candidate).
//!
//! # Limits
//! New clusters open only from prior atoms (`beta ~ N(0, sigma2 tau2)`),
//! which rarely fit a trajectory when `p` is large: from one cluster, the
//! robot arena (p = 12, 3 behaviours) opened none in 100 sweeps, while
//! trajectories move freely between existing clusters. Start from more
//! clusters than expected ([`SliceDpmm::init_with`]'s `k0`, or singletons
//! on one process). The Gibbs sampler of [`SparseDpmm`] integrates `beta`
//! out for its auxiliary components and does not have this problem.
//! A state changed outside the sampler must have its `summary` cleared
//! (or be built by [`SliceState::new`]); in a distributed run, every rank
//! must agree on that.
//!
//! # Accuracy of the sums
//! Cluster statistics are sums on a fixed-point grid `2^-100` relative to
//! each block's largest entry ([`fixed`]), rounded once to `f64`: they
//! differ from [`SparseDpmm`]'s floating-point sums by round-off only.

pub mod fixed;
pub mod reduce;
mod shard;

use crate::conjugate::lasso::{self};
use crate::data::{Dataset, SuffStats};
use crate::dist::Dist;
use crate::dp::Concentration;
use crate::engine::LinearGaussianPrior;
use crate::engine::gauss::GaussFactor;
use crate::error::{DpmmError, Result};
use crate::model::{Draw, Model, PlanStep};
use crate::sparse::sampler::SparsePrior;
use crate::sparse::{
    AlphaPrior, ClusterParams, LambdaPrior, SparseDpmm, SparseDpmmConfig, SparseState,
};
use fixed::{FixedScale, LIMBS, Limbs};
use nalgebra::DVector;
use rand::Rng;
use rand_distr::{Beta, Distribution, Gamma, StandardNormal};
use reduce::{Communicator, Serial, Sums};

/// A deliberately wrong variant, for the tests' power checks.
#[doc(hidden)]
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum SliceDefect {
    /// The exact sampler.
    #[default]
    None,
    /// Every instantiated component is a candidate, whatever `u_i` (the
    /// slice indicator dropped).
    IgnoreSlice,
    /// The occupied weights drawn from `Dirichlet(n_k + 1, .., alpha)`.
    WeightsOffByOne,
}

/// The chain's state: the partition and parameters ([`SparseState`]) and
/// what the last sweep's reduction left for the next one.
#[derive(Debug, Clone, PartialEq)]
pub struct SliceState {
    /// Partition, cluster parameters, `sigma2`, `lambda2`, `alpha`.
    pub sparse: SparseState,
    /// The seed of the next sweep's per-trajectory streams (drawn a sweep
    /// ahead, see the module documentation).
    pub next_seed: u64,
    /// Per cluster: its size and the smallest next-sweep slice uniform of
    /// its members. Recomputed (by one extra reduction) whenever it does not
    /// match the partition, for example for a state built outside the
    /// sampler.
    pub summary: Vec<(usize, f64)>,
}

impl SliceState {
    /// A state from a [`SparseState`] and the next sweep's seed.
    #[must_use]
    pub fn new(sparse: SparseState, next_seed: u64) -> Self {
        Self {
            sparse,
            next_seed,
            summary: Vec::new(),
        }
    }
}

/// What rank 0 broadcasts each sweep.
#[derive(Debug, Default)]
struct Global {
    seed: u64,
    next_seed: u64,
    sigma2: f64,
    weights: Vec<f64>,
    betas: Vec<DVector<f64>>,
}

impl Global {
    fn pack(&self, buf: &mut Vec<f64>) {
        buf.clear();
        buf.push(f64::from_bits(self.seed));
        buf.push(f64::from_bits(self.next_seed));
        buf.push(self.sigma2);
        for (w, b) in self.weights.iter().zip(&self.betas) {
            buf.push(*w);
            buf.extend(b.iter());
        }
    }

    fn unpack(buf: &[f64], p: usize) -> Result<Self> {
        let bad = || DpmmError::Numerical {
            context: format!("slice sampler: broadcast of {} values", buf.len()),
        };
        if buf.len() < 3 || !(buf.len() - 3).is_multiple_of(p + 1) {
            return Err(bad());
        }
        let k = (buf.len() - 3) / (p + 1);
        let mut g = Global {
            seed: buf[0].to_bits(),
            next_seed: buf[1].to_bits(),
            sigma2: buf[2],
            weights: Vec::with_capacity(k),
            betas: Vec::with_capacity(k),
        };
        for c in buf[3..].chunks(p + 1) {
            g.weights.push(c[0]);
            g.betas.push(DVector::from_column_slice(&c[1..]));
        }
        Ok(g)
    }
}

/// The exact slice sampler of the sparse DP mixture, for one data set (or,
/// in a distributed run, one rank's share of it), split into in-process
/// shards.
///
/// ```
/// use dpmm_core::data::{Dataset, LinearSystem};
/// use dpmm_core::model::Model;
/// use dpmm_core::slice::SliceDpmm;
/// use dpmm_core::sparse::SparseDpmmConfig;
/// use nalgebra::{DMatrix, DVector};
/// use rand::SeedableRng;
/// let systems = (0..6)
///     .map(|i| {
///         let x = DMatrix::from_fn(20, 2, |r, c| ((r * 7 + c * 3 + i) % 5) as f64 - 2.0);
///         let b = if i < 3 { [1.0, 0.0] } else { [0.0, -1.0] };
///         let y = &x * DVector::from_row_slice(&b);
///         LinearSystem::new("t", y.add_scalar(0.01), x).unwrap()
///     })
///     .collect();
/// let data = Dataset::from_systems(systems).unwrap();
/// let model = SliceDpmm::new(data, SparseDpmmConfig::default()).unwrap().with_shards(2);
/// let mut rng = rand::rngs::StdRng::seed_from_u64(1);
/// let mut state = model.init(&mut rng).unwrap();
/// for _ in 0..20 {
///     model.sweep(&mut state, &mut rng).unwrap();
/// }
/// assert!(state.sparse.sigma2 > 0.0 && model.log_joint(&state).is_finite());
/// ```
#[derive(Debug)]
pub struct SliceDpmm {
    /// The model (data, settings, log joint, records).
    inner: SparseDpmm,
    scale: FixedScale,
    /// Each trajectory's encoded statistics, `scale.len()` entries each.
    encoded: Vec<i128>,
    /// Global index of the first local trajectory (its random stream).
    offset: usize,
    shards: usize,
    concentration: Concentration,
    defect: SliceDefect,
    plan: Vec<PlanStep>,
}

/// Integers per component in the reduction: counts, rows, limbs.
fn width(scale: &FixedScale) -> usize {
    2 + LIMBS * scale.len()
}

impl SliceDpmm {
    /// The sampler for `data` with the model's `config` (its `scheme` is
    /// not used). Errors as [`SparseDpmm::new`], and if `lambda` is fixed at
    /// `0` (an improper base measure: the slice sampler needs atoms from it).
    pub fn new(data: Dataset, config: SparseDpmmConfig) -> Result<Self> {
        Self::from_model(SparseDpmm::new(data, config)?)
    }

    /// The slice sampler of an already built model (its data, settings and
    /// fixed `sigma2`, if any; not its split-merge moves or scheme).
    pub fn from_model(inner: SparseDpmm) -> Result<Self> {
        let (data, config) = (inner.data(), inner.config());
        if matches!(config.lambda, LambdaPrior::Fixed(l) if l == 0.0) {
            return Err(DpmmError::Config(
                "the slice sampler needs a proper base measure: lambda fixed at 0 is flat".into(),
            ));
        }
        if inner.cluster_noise().is_some() {
            return Err(DpmmError::Config(
                "the slice sampler has one global sigma2: a noise per cluster (SparseDpmm::with_cluster_noise) is not available with it".into(),
            ));
        }
        if data.len() >= fixed::MAX_ITEMS {
            return Err(DpmmError::Config(format!(
                "the slice sampler's exact sums hold fewer than {} trajectories",
                fixed::MAX_ITEMS
            )));
        }
        let concentration = match config.alpha {
            AlphaPrior::Fixed(a) => Concentration::Fixed(a),
            AlphaPrior::Gamma { shape, rate } => Concentration::EscobarWest { shape, rate },
        };
        let scale = FixedScale::new(data.stats())?;
        let mut encoded = Vec::with_capacity(data.len() * scale.len());
        for s in data.stats() {
            encoded.extend(scale.encode(s)?);
        }
        let mut out = Self {
            inner,
            scale,
            encoded,
            offset: 0,
            shards: 1,
            concentration,
            defect: SliceDefect::None,
            plan: Vec::new(),
        };
        out.plan = out.make_plan();
        Ok(out)
    }

    /// Split the trajectories into `n` contiguous in-process shards (at
    /// least 1), updated in parallel; results do not depend on `n`.
    #[must_use]
    pub fn with_shards(mut self, n: usize) -> Self {
        self.shards = n.max(1);
        self
    }

    /// One rank's share of a distributed data set: its local trajectory
    /// `i` is trajectory `offset + i` of the whole (its random stream), and
    /// its statistics are encoded on the whole data set's `scale` (the same
    /// on every rank: [`FixedScale::from_max`] of the reduced block maxima).
    pub fn with_global(mut self, offset: usize, scale: FixedScale) -> Result<Self> {
        let mut encoded = Vec::with_capacity(self.inner.data().len() * scale.len());
        for s in self.inner.data().stats() {
            encoded.extend(scale.encode(s)?);
        }
        self.encoded = encoded;
        self.scale = scale;
        self.offset = offset;
        Ok(self)
    }

    /// A starting state that needs no global data, the same on every rank
    /// and for any split: trajectory `i` (global index) in cluster `i mod
    /// k0` (`k0 >= 1`, at most the number of trajectories), each with `beta = 0`,
    /// `tau2` at its prior mean `2 / lambda2`, `sigma2 = 1` (or its fixed
    /// value), `lambda2` and `alpha` at their prior means (or fixed values);
    /// then the slice minima (one reduction). The first sweep's cluster
    /// update draws the cluster's parameters from the data.
    ///
    /// Starting with `k0` above the number of behaviours helps: new
    /// clusters open only from prior atoms, which fit a trajectory rarely
    /// when `p` is large, while trajectories move between existing clusters
    /// freely.
    pub fn init_with<C: Communicator, R: Rng + ?Sized>(
        &self,
        comm: &C,
        k0: usize,
        rng: &mut R,
    ) -> Result<SliceState> {
        let k0 = k0.max(1);
        let p = self.inner.data().n_features();
        let config = self.inner.config();
        let lambda2 = match config.lambda {
            LambdaPrior::Fixed(l) => l * l,
            LambdaPrior::Gamma { shape, rate } => shape / rate,
        };
        let alpha = match config.alpha {
            AlphaPrior::Fixed(a) => a,
            AlphaPrior::Gamma { shape, rate } => shape / rate,
        };
        let sparse = SparseState {
            labels: (0..self.inner.data().len())
                .map(|i| (self.offset + i) % k0)
                .collect(),
            clusters: vec![
                ClusterParams {
                    beta: DVector::zeros(p),
                    tau2: DVector::from_element(p, 2.0 / lambda2),
                    noise: None,
                };
                k0
            ],
            sigma2: self.inner.fixed_sigma2().unwrap_or(1.0),
            lambda2,
            alpha,
        };
        let mut state = SliceState::new(sparse, rng.next_u64());
        // the seed is rank 0's
        let mut buf = vec![f64::from_bits(state.next_seed)];
        comm.broadcast(&mut buf)?;
        state.next_seed = buf.first().map_or(0, |b| b.to_bits());
        self.refresh_summary(comm, &mut state)?;
        Ok(state)
    }

    /// Hold `sigma2` fixed (as [`SparseDpmm::with_fixed_sigma2`]).
    pub fn with_fixed_sigma2(mut self, value: f64) -> Result<Self> {
        self.inner = self.inner.with_fixed_sigma2(value)?;
        self.plan = self.make_plan();
        Ok(self)
    }

    /// A deliberately wrong variant (tests only).
    #[doc(hidden)]
    #[must_use]
    pub fn with_defect(mut self, defect: SliceDefect) -> Self {
        self.defect = defect;
        self
    }

    /// The model with the same data and settings (log joint, records).
    #[must_use]
    pub fn model(&self) -> &SparseDpmm {
        &self.inner
    }

    fn make_plan(&self) -> Vec<PlanStep> {
        let mut plan = vec![PlanStep {
            variable: "c",
            update: "slice sampler: G | c from the DP posterior, u_i ~ U(0, w_{c_i}), c_i | u_i, G (exact, conditionally independent)",
            source: "Walker (2007); Kalli, Griffin & Walker (2011); dpmm_core::slice",
        }];
        // beta, tau2, sigma2, lambda2, alpha: as the model's own plan
        plan.extend(self.inner.plan().iter().skip(1).copied());
        plan
    }

    fn lambda2(&self, state: &SparseState) -> f64 {
        match self.inner.config().lambda {
            LambdaPrior::Fixed(l) => l * l,
            LambdaPrior::Gamma { .. } => state.lambda2,
        }
    }

    /// Contiguous local trajectory ranges of the shards.
    fn chunk(&self) -> usize {
        self.inner.data().len().div_ceil(self.shards).max(1)
    }

    /// One sweep of a chain whose state between sweeps is the partition
    /// only ([`SparseState`]): the next sweep's seed is drawn from `rng`
    /// first and the per-cluster slice minima recomputed (one extra pass,
    /// one uniform per trajectory), so a chain resumed from a saved
    /// [`SparseState`] continues exactly. What `dpmm fit --sampler slice`
    /// runs.
    pub fn sweep_partition<R: Rng + ?Sized>(
        &self,
        state: &mut SparseState,
        rng: &mut R,
    ) -> Result<()> {
        let sparse = std::mem::replace(
            state,
            SparseState {
                labels: Vec::new(),
                clusters: Vec::new(),
                sigma2: 1.0,
                lambda2: 1.0,
                alpha: 1.0,
            },
        );
        let mut s = SliceState::new(sparse, rng.next_u64());
        let out = self.sweep(&mut s, rng);
        *state = s.sparse;
        out
    }

    /// One sweep with the collective operations of `comm` (the in-process
    /// [`Model::sweep`] is this with [`Serial`]).
    pub fn sweep_with<C: Communicator, R: Rng + ?Sized>(
        &self,
        comm: &C,
        state: &mut SliceState,
        rng: &mut R,
    ) -> Result<()> {
        let p = self.inner.data().n_features();
        let k = state.sparse.clusters.len();
        if state.summary.is_empty() || comm.is_root() && state.summary.len() != k {
            // on rank 0 only when the state was changed outside the sampler
            // (a single process); other ranks agree on an empty summary
            self.refresh_summary(comm, state)?;
        }
        // 1. G | c (rank 0), broadcast
        let mut new_tau2 = Vec::new();
        let mut buf = Vec::new();
        if comm.is_root() {
            let g = self.draw_measure(state, &mut new_tau2, rng)?;
            g.pack(&mut buf);
        }
        comm.broadcast(&mut buf)?;
        let g = Global::unpack(&buf, p)?;
        let kstar = g.weights.len();
        // 2-3. each shard: u_i, c_i, next s_i, per-component sums
        let w = width(&self.scale);
        let chunk = self.chunk();
        let stats = self.inner.data().stats();
        let mut parts: Vec<Sums> = {
            use rayon::prelude::*;
            state
                .sparse
                .labels
                .par_chunks_mut(chunk)
                .enumerate()
                .map(|(s, labels)| {
                    let mut sums = Sums::default();
                    sums.reset(kstar, w);
                    shard::assign(self, s * chunk, labels, stats, &g, &mut sums)?;
                    Ok(sums)
                })
                .collect::<Result<Vec<_>>>()?
        };
        let mut sums = parts.swap_remove(0);
        for s in &parts {
            sums.merge(s);
        }
        comm.all_reduce(&mut sums)?;
        // compaction: occupied components in index order (old clusters
        // first, in their order, then new atoms)
        let mut map = vec![usize::MAX; kstar];
        let mut occupied = Vec::new();
        for (j, m) in map.iter_mut().enumerate() {
            if sums.ints[j * w] > 0 {
                *m = occupied.len();
                occupied.push(j);
            }
        }
        for l in &mut state.sparse.labels {
            *l = map[*l];
        }
        state.summary = occupied
            .iter()
            .map(|&j| (sums.ints[j * w] as usize, sums.mins[j]))
            .collect();
        state.next_seed = g.next_seed;
        // 4-6. rank 0: cluster parameters and hyperparameters; the other
        // ranks keep placeholders (their parameters arrive with the next
        // broadcast)
        if comm.is_root() {
            self.update_globals(state, &sums, &occupied, new_tau2, g.betas, rng)?;
        } else {
            state.sparse.clusters.truncate(occupied.len());
            state.sparse.clusters.resize(
                occupied.len(),
                ClusterParams {
                    beta: DVector::zeros(0),
                    tau2: DVector::zeros(0),
                    noise: None,
                },
            );
        }
        Ok(())
    }

    /// Per cluster: size and smallest next-sweep uniform (one reduction).
    fn refresh_summary<C: Communicator>(&self, comm: &C, state: &mut SliceState) -> Result<()> {
        let k = state.sparse.clusters.len();
        let mut sums = Sums::default();
        sums.reset(k, 1);
        for (i, &c) in state.sparse.labels.iter().enumerate() {
            if c >= k {
                return Err(DpmmError::Config(format!(
                    "state label {c} >= number of clusters {k}"
                )));
            }
            sums.ints[c] += 1;
            let u = shard::slice_uniform(state.next_seed, self.offset + i);
            sums.mins[c] = sums.mins[c].min(u);
        }
        comm.all_reduce(&mut sums)?;
        state.summary = (0..k)
            .map(|c| (sums.ints[c] as usize, sums.mins[c]))
            .collect();
        Ok(())
    }

    /// Step 1: the occupied weights, the new atoms down to the slice
    /// minimum, the seeds; `new_tau2` gets the new atoms' scales.
    fn draw_measure<R: Rng + ?Sized>(
        &self,
        state: &SliceState,
        new_tau2: &mut Vec<DVector<f64>>,
        rng: &mut R,
    ) -> Result<Global> {
        let p = self.inner.data().n_features();
        let s = &state.sparse;
        let gamma = |shape: f64, rng: &mut R| -> Result<f64> {
            Gamma::new(shape, 1.0)
                .map(|g| g.sample(rng))
                .map_err(|_| DpmmError::invalid("Dirichlet shape", shape, "must be > 0"))
        };
        let extra = if self.defect == SliceDefect::WeightsOffByOne {
            1.0
        } else {
            0.0
        };
        let mut weights = Vec::with_capacity(s.clusters.len() + 4);
        for &(n, _) in &state.summary {
            weights.push(gamma(n as f64 + extra, rng)?);
        }
        let rest = gamma(s.alpha, rng)?;
        let total: f64 = weights.iter().sum::<f64>() + rest;
        if !(total > 0.0 && total.is_finite()) {
            return Err(DpmmError::Numerical {
                context: format!("slice sampler: Dirichlet normaliser {total}"),
            });
        }
        for w in &mut weights {
            *w /= total;
        }
        let mut rem = rest / total;
        let min_u = weights
            .iter()
            .zip(&state.summary)
            .map(|(w, &(_, smin))| w * smin)
            .fold(f64::INFINITY, f64::min);
        let mut betas: Vec<DVector<f64>> = s.clusters.iter().map(|c| c.beta.clone()).collect();
        let prior = SparsePrior {
            p,
            sigma2: s.sigma2,
            lambda2: self.lambda2(s),
            cluster_noise: None,
        };
        let stick = Beta::new(1.0, s.alpha)
            .map_err(|_| DpmmError::invalid("alpha", s.alpha, "must be > 0"))?;
        let mut atom = prior.new_cluster();
        while rem >= min_u {
            if weights.len() > 10_000_000 {
                return Err(DpmmError::Numerical {
                    context: format!(
                        "slice sampler: more than 10^7 atoms above the slice minimum {min_u}"
                    ),
                });
            }
            let v: f64 = stick.sample(rng);
            weights.push(rem * v);
            rem *= 1.0 - v;
            prior.draw_base(&mut atom, rng)?;
            for (b, &t) in atom.beta.iter_mut().zip(atom.tau2.iter()) {
                let z: f64 = StandardNormal.sample(rng);
                *b = (s.sigma2 * t).sqrt() * z;
            }
            betas.push(atom.beta.clone());
            new_tau2.push(atom.tau2.clone());
        }
        Ok(Global {
            seed: state.next_seed,
            next_seed: rng.next_u64(),
            sigma2: s.sigma2,
            weights,
            betas,
        })
    }

    /// Steps 4-6 from the reduced sums (rank 0).
    fn update_globals<R: Rng + ?Sized>(
        &self,
        state: &mut SliceState,
        sums: &Sums,
        occupied: &[usize],
        new_tau2: Vec<DVector<f64>>,
        betas: Vec<DVector<f64>>,
        rng: &mut R,
    ) -> Result<()> {
        let p = self.inner.data().n_features();
        let w = width(&self.scale);
        let e = self.scale.len();
        let s = &mut state.sparse;
        let k_old = s.clusters.len();
        let lambda2 = self.lambda2(s);
        let sigma2 = s.sigma2;
        let mut old: Vec<Option<ClusterParams>> = std::mem::take(&mut s.clusters)
            .into_iter()
            .map(Some)
            .collect();
        let mut new_tau2: Vec<Option<DVector<f64>>> = new_tau2.into_iter().map(Some).collect();
        let mut betas: Vec<Option<DVector<f64>>> = betas.into_iter().map(Some).collect();
        let mut factor = GaussFactor::new(p);
        let mut cstats = SuffStats::zeros(p);
        let mut acc = vec![0i128; e];
        let (mut ss, mut st, mut rows) = (0.0, 0.0, 0usize);
        for (c, &j) in occupied.iter().enumerate() {
            let base = j * w;
            for (a, l) in acc
                .iter_mut()
                .zip(sums.ints[base + 2..base + w].chunks(LIMBS))
            {
                *a = Limbs::join(l);
            }
            let n_rows = sums.ints[base + 1] as usize;
            rows += n_rows;
            self.scale.decode_into(&acc, n_rows, &mut cstats);
            let mut prm = if j < k_old {
                old[j]
                    .take()
                    .ok_or_else(|| DpmmError::Config("cluster taken twice".into()))?
            } else {
                ClusterParams {
                    beta: betas[j].take().unwrap_or_else(|| DVector::zeros(p)),
                    tau2: new_tau2[j - k_old]
                        .take()
                        .ok_or_else(|| DpmmError::Config("atom taken twice".into()))?,
                    noise: None,
                }
            };
            factor
                .factor(&cstats, prm.tau2.as_slice())
                .map_err(|err| match err {
                    DpmmError::NotPositiveDefinite { jitter, .. } => {
                        DpmmError::NotPositiveDefinite {
                            context: format!("slice sampler, cluster {c}: X'X + diag(tau2)^-1"),
                            jitter,
                        }
                    }
                    other => other,
                })?;
            factor.draw_beta(sigma2, rng, &mut prm.beta);
            lasso::draw_tau2(
                prm.beta.as_slice(),
                sigma2,
                lambda2,
                prm.tau2.as_mut_slice(),
                rng,
            )?;
            ss += cstats.rss(&prm.beta);
            for (b, t) in prm.beta.iter().zip(prm.tau2.iter()) {
                finite_positive("tau2", *t)?;
                ss += b * b / t;
                st += t;
            }
            s.clusters.push(prm);
        }
        let k = s.clusters.len();
        let m: usize = state.summary.iter().map(|c| c.0).sum();
        let config = self.inner.config();
        if self.inner.fixed_sigma2().is_none() {
            let d = lasso::sigma2_conditional(config.sigma2_prior, rows, k * p, ss)?;
            s.sigma2 = finite_positive("sigma2", d.draw(rng))?;
        }
        if let LambdaPrior::Gamma { shape, rate } = config.lambda {
            let d = lasso::lambda2_conditional(shape, rate, k * p, st)?;
            s.lambda2 = finite_positive("lambda2", d.draw(rng))?;
        }
        s.alpha = finite_positive("alpha", self.concentration.update(s.alpha, k, m, rng)?)?;
        Ok(())
    }
}

fn finite_positive(name: &str, v: f64) -> Result<f64> {
    if v.is_finite() && v > 0.0 {
        Ok(v)
    } else {
        Err(DpmmError::Numerical {
            context: format!("slice sampler: draw of {name} = {v}"),
        })
    }
}

impl Model for SliceDpmm {
    type State = SliceState;

    fn init<R: Rng + ?Sized>(&self, rng: &mut R) -> Result<SliceState> {
        let sparse = self.inner.init(rng)?;
        let mut state = SliceState::new(sparse, rng.next_u64());
        self.refresh_summary(&Serial, &mut state)?;
        Ok(state)
    }

    fn sweep<R: Rng + ?Sized>(&self, state: &mut SliceState, rng: &mut R) -> Result<()> {
        self.sweep_with(&Serial, state, rng)
    }

    fn log_joint(&self, state: &SliceState) -> f64 {
        self.inner.log_joint(&state.sparse)
    }

    fn scalar_names(&self) -> Vec<String> {
        self.inner.scalar_names()
    }

    fn record(&self, state: &SliceState) -> Draw {
        self.inner.record(&state.sparse)
    }

    fn plan(&self) -> &[PlanStep] {
        &self.plan
    }
}

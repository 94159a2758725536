//! [`Model`] for [`SparseDpmm`]: initialisation, the sweep (paper Algorithm 1
//! with the corrected conditionals of MATH.md section 4), the log joint
//! density, the flat record of a draw, and the plan.

use super::gauss::GaussFactor;
use super::indexed_stream;
use super::{
    AlphaPrior, ClusterParams, LambdaPrior, LinearGaussianPrior, NewClusterRule, NewClusterScheme,
    SparseDpmm, SparseDpmmConfig, SparseState, assignment_sweep,
};
use crate::conjugate::lasso::{self, Sigma2Prior};
use crate::data::SuffStats;
use crate::dist::{Dist, InvGamma};
use crate::dp::Partition;
use crate::dp::partition::StatsCache;
use crate::error::{DpmmError, Result};
use crate::marginal::{BaseParams, LaplaceMarginal, Marginal};
use crate::model::{Draw, Model, PlanStep};
use nalgebra::DVector;
use rand::Rng;
use rand_distr::Distribution;
use rayon::prelude::*;
use statrs::function::gamma::ln_gamma;

/// The plan of the sampler for `config` (and a fixed `sigma2`, if any).
pub(super) fn plan_for(
    config: &SparseDpmmConfig,
    sigma2_fixed: Option<f64>,
    cluster_noise: Option<(f64, f64)>,
) -> Vec<PlanStep> {
    let mut plan = vec![match config.scheme {
        NewClusterScheme::ExactAuxiliary { .. } => PlanStep {
            variable: "c",
            update: "Neal (2000) Algorithm 8, auxiliary tau2 from the prior, beta integrated out (exact)",
            source: "MATH.md section 6; Neal (2000) JCGS 9:249",
        },
        NewClusterScheme::PaperLaplace => PlanStep {
            variable: "c",
            update: "Neal (2000) Algorithm 2 with the Laplace marginal (approximate)",
            source: "paper Appendix A; MATH.md section 5 errata 2 and 4",
        },
    }];
    if cluster_noise.is_some() {
        plan.push(PlanStep {
            variable: "sigma2_k",
            update: "inverse gamma (a + N_k/2, b + Y'(I + X D X')^-1 Y / 2), beta_k integrated out (one block with beta_k)",
            source: "MATH.md section 6 marginal; SparseDpmm::with_cluster_noise",
        });
    }
    plan.push(PlanStep {
        variable: "beta",
        update: "multivariate normal N(A^-1 X'Y, sigma2 A^-1), A = X'X + diag(tau2)^-1",
        source: "paper Eq. 11; MATH.md section 4",
    });
    let lambda_zero = matches!(config.lambda, LambdaPrior::Fixed(l) if l == 0.0);
    plan.push(PlanStep {
        variable: "tau2",
        update: if lambda_zero {
            "fixed at +inf (lambda = 0, flat prior)"
        } else {
            "1/tau2 ~ InverseGaussian(sqrt(lambda2 sigma2 / beta^2), lambda2)"
        },
        source: "paper Eq. 12; MATH.md section 4",
    });
    plan.push(match sigma2_fixed {
        _ if cluster_noise.is_some() => PlanStep {
            variable: "sigma2",
            update: "none: a noise variance per cluster (sigma2_k above)",
            source: "SparseDpmm::with_cluster_noise",
        },
        Some(_) => PlanStep {
            variable: "sigma2",
            update: "fixed",
            source: "SparseDpmm::with_fixed_sigma2",
        },
        None => PlanStep {
            variable: "sigma2",
            update: "inverse gamma, shape (N + K p)/2",
            source: "paper Eq. 13 corrected; MATH.md section 4",
        },
    });
    plan.push(match config.lambda {
        LambdaPrior::Fixed(_) => PlanStep {
            variable: "lambda2",
            update: "fixed",
            source: "config",
        },
        LambdaPrior::Gamma { .. } => PlanStep {
            variable: "lambda2",
            update: "gamma(a + K p, b + sum tau2 / 2)",
            source: "paper Eq. 14; MATH.md section 4",
        },
    });
    plan.push(match config.alpha {
        AlphaPrior::Fixed(_) => PlanStep {
            variable: "alpha",
            update: "fixed",
            source: "config",
        },
        AlphaPrior::Gamma { .. } => PlanStep {
            variable: "alpha",
            update: "Escobar & West auxiliary-variable update",
            source: "Escobar & West (1995) JASA 90:577; MATH.md section 4",
        },
    });
    plan
}

/// The paper's cluster family for the shared kernel: `beta ~ N(0, sigma2
/// diag(tau2))`, `tau2_j ~ Exponential(rate lambda2 / 2)` (`+inf` when
/// `lambda = 0`), one global `sigma2` (MATH.md section 3).
pub(crate) struct SparsePrior {
    pub(crate) p: usize,
    pub(crate) sigma2: f64,
    /// `0` means a flat prior: no cluster can be opened.
    pub(crate) lambda2: f64,
    /// `(shape, scale)` of `sigma2_k ~ InvGamma`, with a noise per cluster.
    pub(crate) cluster_noise: Option<(f64, f64)>,
}

impl LinearGaussianPrior for SparsePrior {
    type Cluster = ClusterParams;
    fn n_features(&self) -> usize {
        self.p
    }
    fn beta<'c>(&self, c: &'c ClusterParams) -> &'c DVector<f64> {
        &c.beta
    }
    fn beta_mut<'c>(&self, c: &'c mut ClusterParams) -> &'c mut DVector<f64> {
        &mut c.beta
    }
    fn noise(&self, c: &ClusterParams) -> f64 {
        c.noise.unwrap_or(self.sigma2)
    }
    fn scales(&self, c: &ClusterParams, out: &mut [f64]) {
        out.copy_from_slice(c.tau2.as_slice());
    }
    fn draw_base<R: Rng + ?Sized>(&self, c: &mut ClusterParams, rng: &mut R) -> Result<()> {
        if let Some((shape, scale)) = self.cluster_noise {
            c.noise = Some(finite_positive(
                "sigma2_k",
                InvGamma::new(shape, scale)?.draw(rng),
            )?);
        }
        if self.lambda2 == 0.0 {
            c.tau2.fill(f64::INFINITY);
            return Ok(());
        }
        // tau2 ~ Exponential(rate lambda2 / 2): a standard exponential (the
        // ziggurat of rand_distr, no logarithm on its fast path) times the
        // scale (measured: as fast as inversion with logarithms in SIMD lanes)
        let scale = 2.0 / self.lambda2;
        for t in c.tau2.iter_mut() {
            let e: f64 = rand_distr::Exp1.sample(rng);
            *t = (e * scale).max(f64::MIN_POSITIVE);
        }
        Ok(())
    }
    fn new_cluster(&self) -> ClusterParams {
        ClusterParams {
            beta: DVector::zeros(self.p),
            tau2: DVector::from_element(self.p, 1.0),
            noise: self.cluster_noise.map(|_| self.sigma2),
        }
    }
}

/// Buffers of the per-cluster updates of one chain (one per chain running
/// at once, in [`SparseDpmm`]'s pool): the cluster statistics of the last
/// sweep keyed by membership (so that [`Model::sweep`] rebuilds only the
/// clusters whose members changed, bit-identically) and the Cholesky
/// workspace. Their contents never affect results.
#[derive(Debug, Default)]
pub(super) struct ClusterScratch {
    cache: StatsCache,
    /// One Cholesky workspace per cluster (updated in parallel).
    factors: Vec<GaussFactor>,
    /// Each cluster's terms of the `sigma2` and `lambda2` sums.
    sums: Vec<(f64, f64)>,
}

/// Bound on the buffers [`SparseDpmm`] keeps for the per-cluster updates
/// (each holds the statistics of up to `K` clusters, `K p^2` numbers).
const MAX_POOLED: usize = 64;

/// The member-weighted mean of the clusters' own noise variances (what
/// [`SparseState::sigma2`] reports with a noise per cluster; `fallback`
/// for clusters without one).
fn mean_cluster_noise(part: &Partition<ClusterParams>, fallback: f64) -> f64 {
    let total: f64 = part
        .params()
        .iter()
        .zip(part.counts())
        .map(|(c, &n)| n as f64 * c.noise.unwrap_or(fallback))
        .sum();
    total / part.n_items() as f64
}

/// A cluster's `tau2_j | beta_j, sigma2, lambda2` (inverse Gaussian, Eq.
/// 12), each draw checked finite and positive.
fn draw_cluster_tau2<R: Rng + ?Sized>(
    prm: &mut ClusterParams,
    sigma2: f64,
    lambda2: f64,
    rng: &mut R,
) -> Result<()> {
    lasso::draw_tau2(
        prm.beta.as_slice(),
        sigma2,
        lambda2,
        prm.tau2.as_mut_slice(),
        rng,
    )?;
    for &t in prm.tau2.iter() {
        finite_positive("tau2", t)?;
    }
    Ok(())
}

fn finite_positive(name: &str, v: f64) -> Result<f64> {
    if v.is_finite() && v > 0.0 {
        Ok(v)
    } else {
        Err(DpmmError::Numerical {
            context: format!("sparse sampler: draw of {name} = {v}"),
        })
    }
}

impl SparseDpmm {
    /// The noise variance of cluster `c`: its own with a noise per cluster,
    /// else the global `sigma2`.
    fn noise_of(&self, c: &ClusterParams, sigma2: f64) -> f64 {
        match self.cluster_noise {
            Some(_) => c.noise.unwrap_or(sigma2),
            None => sigma2,
        }
    }

    fn lambda_is_zero(&self) -> bool {
        matches!(self.config.lambda, LambdaPrior::Fixed(l) if l == 0.0)
    }

    /// Draw `beta_k` and then `tau2_k` for one cluster (Eqs. 11-12); with a
    /// noise per cluster, `(sigma2_k, beta_k)` as one block first
    /// ([`SparseDpmm::with_cluster_noise`]). `sigma2` is the global noise
    /// (unused with a noise per cluster).
    #[allow(clippy::too_many_arguments)]
    fn update_cluster<R: Rng + ?Sized>(
        &self,
        k: usize,
        stats: &SuffStats,
        prm: &mut ClusterParams,
        sigma2: f64,
        lambda2: f64,
        factor: &mut GaussFactor,
        rng: &mut R,
    ) -> Result<()> {
        factor
            .factor(stats, prm.tau2.as_slice())
            .map_err(|e| match e {
                DpmmError::NotPositiveDefinite { jitter, .. } => DpmmError::NotPositiveDefinite {
                    context: format!(
                        "cluster {k}: X'X + diag(tau2)^-1 (with lambda = 0, X'X must be full rank)"
                    ),
                    jitter,
                },
                e => e,
            })?;
        let sigma2 = match self.cluster_noise {
            Some((shape, scale)) => {
                // beta integrated out: InvGamma(a + N_k / 2, b + residual / 2)
                let post = InvGamma::new(
                    shape + 0.5 * stats.n as f64,
                    scale + 0.5 * factor.residual(),
                )?;
                let s2 = finite_positive("sigma2_k", post.draw(rng))?;
                prm.noise = Some(s2);
                s2
            }
            None => sigma2,
        };
        factor.draw_beta(sigma2, rng, &mut prm.beta);
        if lambda2 > 0.0 {
            draw_cluster_tau2(prm, sigma2, lambda2, rng)?;
        }
        Ok(())
    }

    /// The `(lambda2, tau2)` block of [`SparseDpmm::with_collapsed_lambda2`]:
    /// `lambda2` by one slice step on its conditional given `beta` (every
    /// `tau2` integrated), then each cluster's `tau2` given the new value.
    fn lambda2_block<R: Rng + ?Sized>(
        &self,
        part: &mut Partition<ClusterParams>,
        state: &SparseState,
        shape: f64,
        rate: f64,
        rng: &mut R,
    ) -> Result<f64> {
        let noise = |c: &ClusterParams| self.noise_of(c, state.sigma2);
        let sum_abs: f64 = part
            .params()
            .iter()
            .map(|c| c.beta.iter().map(|b| b.abs()).sum::<f64>() / noise(c).sqrt())
            .sum();
        let n_coef = part.n_clusters() * self.data.n_features();
        let lambda2 = crate::dsl::slice::slice_step_positive(
            "lambda2",
            state.lambda2,
            |l2| lasso::ln_lambda2_given_beta(shape, rate, n_coef, sum_abs, l2),
            &crate::dsl::slice::SliceConfig::default(),
            rng,
        )?;
        let lambda2 = finite_positive("lambda2", lambda2)?;
        for k in 0..part.n_clusters() {
            let c = part.param_mut(k);
            let s2 = noise(c);
            draw_cluster_tau2(c, s2, lambda2, rng)?;
        }
        Ok(lambda2)
    }

    /// One update of the assignments only (the kernel of the configured
    /// scheme), at the current `beta`, `tau2`, `sigma2`, `lambda2`, `alpha`:
    /// computes the Laplace `q0_i` once (paper scheme, in parallel), then
    /// runs [`assignment_sweep`] over all trajectories (no cluster
    /// statistics are needed). What the `sweep` benchmark measures.
    pub fn assignment_sweep<R: Rng + ?Sized>(
        &self,
        state: &mut SparseState,
        rng: &mut R,
    ) -> Result<()> {
        let mut part = self.partition_of(state)?;
        self.assign(&mut part, state, rng)?;
        self.write_back(part, state);
        Ok(())
    }

    fn partition_of(&self, state: &mut SparseState) -> Result<Partition<ClusterParams>> {
        let k = state.clusters.len();
        if state.labels.len() != self.data.len() {
            return Err(DpmmError::DimensionMismatch {
                trajectory: "-".into(),
                field: "state labels".into(),
                expected: self.data.len(),
                got: state.labels.len(),
            });
        }
        if let Some(&bad) = state.labels.iter().find(|&&l| l >= k) {
            return Err(DpmmError::Config(format!(
                "state label {bad} >= number of clusters {k}"
            )));
        }
        let mut slots: Vec<Option<ClusterParams>> = std::mem::take(&mut state.clusters)
            .into_iter()
            .map(Some)
            .collect();
        let mut order = Vec::new();
        let mut seen = vec![false; k];
        for &l in &state.labels {
            if !seen[l] {
                seen[l] = true;
                order.push(l);
            }
        }
        // no statistics: the assignment kernel does not need them; `sweep`
        // builds them once afterwards for the cluster updates
        Partition::from_labels_without_stats(&state.labels, self.data.n_features(), |c| {
            slots[order[c]]
                .take()
                .expect("each label appears once in order")
        })
    }

    fn write_back(&self, part: Partition<ClusterParams>, state: &mut SparseState) {
        let (labels, params) = part.into_parts();
        state.labels = labels;
        state.clusters = params;
    }

    fn assign<R: Rng + ?Sized>(
        &self,
        part: &mut Partition<ClusterParams>,
        state: &SparseState,
        rng: &mut R,
    ) -> Result<()> {
        let stats = self.data.stats();
        let lambda2 = if self.lambda_is_zero() {
            0.0
        } else {
            state.lambda2
        };
        let prior = SparsePrior {
            p: self.data.n_features(),
            sigma2: state.sigma2,
            lambda2,
            cluster_noise: self.cluster_noise,
        };
        let q0: Vec<f64> = match (&self.laplace, self.config.scheme) {
            (Some(caches), NewClusterScheme::PaperLaplace) if lambda2 > 0.0 => {
                let bp = BaseParams {
                    sigma2: state.sigma2,
                    lambda2,
                };
                let mut q0 = Vec::new();
                LaplaceMarginal.ln_marginals(stats, caches, &bp, &mut q0)?;
                q0
            }
            (_, NewClusterScheme::PaperLaplace) => vec![f64::NEG_INFINITY; stats.len()],
            _ => Vec::new(),
        };
        let rule = match self.config.scheme {
            NewClusterScheme::ExactAuxiliary { m_aux } => NewClusterRule::ExactAuxiliary { m_aux },
            NewClusterScheme::PaperLaplace => NewClusterRule::Collapsed { ln_q0: &q0 },
        };
        let mut scratch = self
            .scratch
            .lock()
            .ok()
            .and_then(|mut v| v.pop())
            .unwrap_or_default();
        scratch.set_options(self.sweep_options);
        let out = assignment_sweep(
            &prior,
            &self.shared,
            stats,
            part,
            rule,
            state.alpha,
            &mut scratch,
            rng,
        );
        if self.sweep_options.check
            && let Ok(mut total) = self.checked.lock()
        {
            total.add(scratch.take_check_report());
        }
        if let Ok(mut v) = self.scratch.lock() {
            v.push(scratch);
        }
        out
    }

    /// The buffers in the pool whose cached statistics fit `part` best
    /// (most clusters with the same members), or new ones.
    fn take_cluster_scratch<P>(&self, part: &Partition<P>) -> ClusterScratch {
        let Ok(mut pool) = self.cluster_scratch.lock() else {
            return ClusterScratch::default();
        };
        let best = (0..pool.len()).max_by_key(|&j| pool[j].cache.matches(part));
        match best {
            Some(j) => pool.swap_remove(j),
            None => ClusterScratch::default(),
        }
    }

    /// Return buffers to the pool, caching `part`'s statistics in them.
    /// The pool keeps at most [`MAX_POOLED`] buffers (one per chain that
    /// ran at once, in practice).
    fn put_cluster_scratch<P>(&self, mut scratch: ClusterScratch, part: &mut Partition<P>) {
        part.stash_stats(&mut scratch.cache);
        if let Ok(mut pool) = self.cluster_scratch.lock()
            && pool.len() < MAX_POOLED
        {
            pool.push(scratch);
        }
    }

    /// Adds cluster `k`'s terms to `ss = sum_k RSS_k + sum_k beta_k' D_k^-1
    /// beta_k` and `st = sum_k sum_j tau2_jk` (the `sigma2` and `lambda2`
    /// conditionals, MATH.md section 4; `tau2 = +inf` terms are 0).
    fn add_sums(stats: &SuffStats, prm: &ClusterParams, ss: &mut f64, st: &mut f64) {
        *ss += stats.rss(&prm.beta);
        for (b, t) in prm.beta.iter().zip(prm.tau2.iter()) {
            if t.is_finite() {
                *ss += b * b / t;
                *st += t;
            }
        }
    }
}

impl SparseDpmm {
    /// The statistics of every cluster (reusing those cached for unchanged
    /// clusters), then `beta_k` and `tau2_k` of every cluster (Eqs. 11-12);
    /// returns the sums of [`SparseDpmm::add_sums`] for the `sigma2` and
    /// `lambda2` updates.
    fn update_clusters<R: Rng + ?Sized>(
        &self,
        part: &mut Partition<ClusterParams>,
        state: &SparseState,
        scratch: &mut ClusterScratch,
        rng: &mut R,
    ) -> Result<(f64, f64)> {
        let p = self.data.n_features();
        part.rebuild_stats_cached(self.data.stats(), &mut scratch.cache)?;
        let lambda2 = if self.lambda_is_zero() {
            0.0
        } else {
            state.lambda2
        };
        // clusters are conditionally independent given the assignments and
        // the shared parameters: updated in parallel, cluster k from its own
        // stream (one seed from `rng`), summed in cluster order
        let seed = rng.next_u64();
        let (stats, params) = part.stats_and_params_mut();
        let k = stats.len();
        if scratch.factors.len() < k {
            scratch.factors.resize_with(k, || GaussFactor::new(p));
        }
        for f in scratch.factors.iter_mut().filter(|f| f.p() != p) {
            *f = GaussFactor::new(p);
        }
        scratch.sums.resize(k, (0.0, 0.0));
        stats
            .par_iter()
            .zip(params.par_iter_mut())
            .zip(scratch.factors[..k].par_iter_mut())
            .zip(scratch.sums[..k].par_iter_mut())
            .enumerate()
            .map(|(c, (((s, prm), factor), sums))| {
                let mut stream = indexed_stream(seed, c);
                self.update_cluster(c, s, prm, state.sigma2, lambda2, factor, &mut stream)?;
                // while the cluster's X'X is still in cache
                *sums = (0.0, 0.0);
                Self::add_sums(s, prm, &mut sums.0, &mut sums.1);
                Ok::<(), DpmmError>(())
            })
            // the first failure in index order, at any number of threads
            .find_first(Result::is_err)
            .unwrap_or(Ok(()))?;
        let (mut ss, mut st) = (0.0, 0.0);
        for &(a, b) in &scratch.sums[..k] {
            ss += a;
            st += b;
        }
        Ok((ss, st))
    }

    /// `sum_i log N(Y_i | X_i beta_{c_i}, sigma2 I)` computed per cluster
    /// from the cluster statistics (reused from the last sweep when the
    /// clusters are unchanged): `sum_k [-N_k/2 log(2 pi sigma2) - RSS_k /
    /// (2 sigma2)]`, equal to the sum over trajectories up to round-off
    /// (MATH.md section 2). `None` if a label is out of range or the labels
    /// do not match the data.
    fn ln_likelihood_total(&self, state: &SparseState) -> Option<f64> {
        let k = state.clusters.len();
        if state.labels.len() != self.data.len() || state.labels.iter().any(|&c| c >= k) {
            return None;
        }
        let p = self.data.n_features();
        let mut part = Partition::from_labels_without_stats(&state.labels, p, |_| ()).ok()?;
        // the state's cluster of each partition cluster
        let mut orig = vec![0usize; part.n_clusters()];
        for (&c, &l) in part.labels().iter().zip(&state.labels) {
            orig[c] = l;
        }
        let mut scratch = self.take_cluster_scratch(&part);
        let total = part
            .rebuild_stats_cached(self.data.stats(), &mut scratch.cache)
            .ok()
            .map(|()| {
                let mut lj = 0.0;
                for (c, &l) in orig.iter().enumerate() {
                    let prm = &state.clusters[l];
                    let s2 = self.noise_of(prm, state.sigma2);
                    let st = part.stats(c);
                    let rss = st.rss(&prm.beta);
                    lj += -0.5 * st.n as f64 * (2.0 * std::f64::consts::PI * s2).ln()
                        - rss / (2.0 * s2);
                }
                lj
            });
        self.put_cluster_scratch(scratch, &mut part);
        total
    }
}

impl Model for SparseDpmm {
    type State = SparseState;

    fn init<R: Rng + ?Sized>(&self, rng: &mut R) -> Result<SparseState> {
        let m = self.data.len();
        let p = self.data.n_features();
        let labels = self.config.init.labels(m)?;
        let sigma2 = match self.sigma2_fixed {
            Some(s) => s,
            None => {
                let yty: f64 = self.data.stats().iter().map(|s| s.yty).sum();
                let v = yty / self.data.total_rows() as f64;
                if v > 0.0 && v.is_finite() { v } else { 1.0 }
            }
        };
        let lambda2 = match self.config.lambda {
            LambdaPrior::Fixed(l) => l * l,
            LambdaPrior::Gamma { shape, rate } => shape / rate,
        };
        let alpha = match self.config.alpha {
            AlphaPrior::Fixed(a) => a,
            AlphaPrior::Gamma { shape, rate } => shape / rate,
        };
        let tau0 = if lambda2 > 0.0 {
            2.0 / lambda2
        } else {
            f64::INFINITY
        };
        let noise = self.cluster_noise.map(|_| sigma2);
        let mut part = Partition::from_labels(&labels, self.data.stats(), |_, _| ClusterParams {
            beta: DVector::zeros(p),
            tau2: DVector::from_element(p, tau0),
            noise,
        })?;
        let mut factor = GaussFactor::new(p);
        let (stats, params) = part.stats_and_params_mut();
        for (k, (s, prm)) in stats.iter().zip(params.iter_mut()).enumerate() {
            self.update_cluster(k, s, prm, sigma2, lambda2, &mut factor, rng)?;
        }
        // the first sweep then reuses the statistics of unchanged clusters
        let scratch = self.take_cluster_scratch(&part);
        self.put_cluster_scratch(scratch, &mut part);
        let mut state = SparseState {
            labels: Vec::new(),
            clusters: Vec::new(),
            sigma2,
            lambda2,
            alpha,
        };
        self.write_back(part, &mut state);
        Ok(state)
    }

    fn sweep<R: Rng + ?Sized>(&self, state: &mut SparseState, rng: &mut R) -> Result<()> {
        let p = self.data.n_features();
        let lambda2 = if self.lambda_is_zero() {
            0.0
        } else {
            state.lambda2
        };
        self.split_merge_moves(state, lambda2, rng)?;
        let mut part = self.partition_of(state)?;
        if self.runs_assignment_sweep() {
            self.assign(&mut part, state, rng)?;
        }
        let mut scratch = self.take_cluster_scratch(&part);
        let out = self.update_clusters(&mut part, state, &mut scratch, rng);
        self.put_cluster_scratch(scratch, &mut part);
        let (ss, sum_tau2) = out?;
        let k = part.n_clusters();
        if self.cluster_noise.is_some() {
            state.sigma2 = mean_cluster_noise(&part, state.sigma2);
        } else if self.sigma2_fixed.is_none() {
            let n_coef = if self.lambda_is_zero() { 0 } else { k * p };
            let d = lasso::sigma2_conditional(
                self.config.sigma2_prior,
                self.data.total_rows(),
                n_coef,
                ss,
            )?;
            state.sigma2 = finite_positive("sigma2", d.draw(rng))?;
        }
        if let LambdaPrior::Gamma { shape, rate } = self.config.lambda {
            state.lambda2 = if self.collapsed_lambda2 {
                self.lambda2_block(&mut part, state, shape, rate, rng)?
            } else {
                let d = lasso::lambda2_conditional(shape, rate, k * p, sum_tau2)?;
                finite_positive("lambda2", d.draw(rng))?
            };
        }
        state.alpha = finite_positive(
            "alpha",
            self.concentration
                .update(state.alpha, k, self.data.len(), rng)?,
        )?;
        self.write_back(part, state);
        Ok(())
    }

    fn log_joint(&self, state: &SparseState) -> f64 {
        let k = state.clusters.len();
        let s2 = state.sigma2;
        // the noise of each cluster: its own, or the global one
        let noise = |prm: &ClusterParams| self.noise_of(prm, s2);
        let ln2pi = (2.0 * std::f64::consts::PI).ln();
        let Some(mut lj) = self.ln_likelihood_total(state) else {
            return f64::NAN;
        };
        let mut counts = vec![0usize; k];
        for &c in &state.labels {
            counts[c] += 1;
        }
        if !self.lambda_is_zero() {
            let l2 = state.lambda2;
            for prm in &state.clusters {
                let s2 = noise(prm);
                for (b, t) in prm.beta.iter().zip(prm.tau2.iter()) {
                    // beta_j ~ N(0, s2 tau2_j); tau2_j ~ Exp(rate l2 / 2)
                    lj += -0.5 * (ln2pi + (s2 * t).ln()) - b * b / (2.0 * s2 * t);
                    lj += (0.5 * l2).ln() - 0.5 * l2 * t;
                }
            }
            if let LambdaPrior::Gamma { shape, rate } = self.config.lambda {
                lj += shape * rate.ln() - ln_gamma(shape) + (shape - 1.0) * l2.ln() - rate * l2;
            }
        }
        lj += match (
            self.cluster_noise,
            self.sigma2_fixed,
            self.config.sigma2_prior,
        ) {
            (Some((shape, scale)), _, _) => match InvGamma::new(shape, scale) {
                Ok(prior) => state.clusters.iter().map(|c| prior.ln_pdf(&noise(c))).sum(),
                Err(_) => f64::NAN,
            },
            (None, Some(_), _) => 0.0,
            (None, None, Sigma2Prior::Jeffreys) => -s2.ln(),
            (None, None, Sigma2Prior::InvGamma { shape, scale }) => {
                shape * scale.ln() - ln_gamma(shape) - (shape + 1.0) * s2.ln() - scale / s2
            }
        };
        let a = state.alpha;
        lj += crate::dp::ln_crp(a, &counts);
        if let AlphaPrior::Gamma { shape, rate } = self.config.alpha {
            lj += shape * rate.ln() - ln_gamma(shape) + (shape - 1.0) * a.ln() - rate * a;
        }
        lj
    }

    fn scalar_names(&self) -> Vec<String> {
        ["K", "sigma2", "lambda2", "alpha", "log_joint"]
            .iter()
            .map(|s| (*s).to_string())
            .collect()
    }

    fn record(&self, state: &SparseState) -> Draw {
        Draw {
            scalars: vec![
                state.clusters.len() as f64,
                state.sigma2,
                state.lambda2,
                state.alpha,
                self.log_joint(state),
            ],
            assignments: Some(state.labels.clone()),
            coefficients: state.clusters.iter().map(|c| c.beta.clone()).collect(),
        }
    }

    fn plan(&self) -> &[PlanStep] {
        &self.plan
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::testing::ks::ks_test;
    use rand::SeedableRng;

    /// `draw_base` gives iid `tau2_j ~ Exponential(rate lambda2 / 2)`: a KS
    /// test of 12 000 draws (4000 clusters x 3 coordinates, seeded) against
    /// the exact CDF at a false-alarm rate of 1e-3, and the sample mean
    /// within 5 standard errors of `2 / lambda2`.
    #[test]
    fn base_scales_are_exponential() {
        let prior = SparsePrior {
            p: 3,
            sigma2: 1.0,
            lambda2: 2.5,
            cluster_noise: None,
        };
        let rate = prior.lambda2 / 2.0;
        let mut rng = rand::rngs::Xoshiro256PlusPlus::seed_from_u64(11);
        let mut c = prior.new_cluster();
        let mut draws = Vec::new();
        for _ in 0..4000 {
            prior.draw_base(&mut c, &mut rng).unwrap();
            draws.extend(c.tau2.iter());
        }
        let ks = ks_test(&draws, |x| 1.0 - (-rate * x.max(0.0)).exp(), 1e-3).unwrap();
        assert!(ks.passed, "KS {ks:?}");
        let n = draws.len() as f64;
        let mean = draws.iter().sum::<f64>() / n;
        // the standard deviation of an exponential is its mean
        let se = (1.0 / rate) / n.sqrt();
        assert!((mean - 1.0 / rate).abs() < 5.0 * se, "mean {mean}");
        assert!(draws.iter().all(|&t| t > 0.0 && t.is_finite()));
    }
}

//! The paper's sparse DP mixture of linear controllers (MATH.md section 3),
//! composed by hand on the assignment engine ([`crate::engine`]): the
//! reference that generated samplers are compared against, and what the
//! study and the CLI run.
//!
//! One sweep ([`Model::sweep`](crate::model::Model::sweep)) is the paper's Algorithm 1 with the corrected
//! conditionals of MATH.md section 4:
//!
//! 1. assignments `c_i` by [`crate::engine::assignment_sweep`] with the
//!    configured [`NewClusterScheme`]: Neal's Algorithm 8 with auxiliary
//!    scales and `beta` integrated out (exact, the default), or Algorithm 2
//!    with the Laplace marginal (the paper's approximation); the engine's
//!    accelerations are set by [`SparseDpmm::with_sweep_options`];
//! 2. per occupied cluster, `beta_k | tau2_k, sigma2` (Gaussian, Eq. 11) and
//!    `tau2_jk | beta_jk, sigma2, lambda2` (inverse Gaussian, Eq. 12);
//! 3. `sigma2` (inverse gamma, shape `(N + K p)/2`, corrected Eq. 13), or,
//!    with a noise per cluster ([`SparseDpmm::with_cluster_noise`]), each
//!    `sigma2_k` in step 2, drawn with `beta_k` as one block;
//! 4. `lambda2` (gamma, Eq. 14), unless fixed;
//! 5. `alpha` (Escobar & West 1995), unless fixed.
//!
//! Hyperparameter updates see occupied clusters only (empty clusters are
//! removed by the kernels).
//!
//! ```
//! use dpmm_core::data::{Dataset, LinearSystem};
//! use dpmm_core::model::Model;
//! use dpmm_core::sparse::{SparseDpmm, SparseDpmmConfig};
//! use nalgebra::{DMatrix, DVector};
//! use rand::SeedableRng;
//! let systems = (0..6)
//!     .map(|i| {
//!         let x = DMatrix::from_fn(20, 2, |r, c| ((r * 7 + c * 3 + i) % 5) as f64 - 2.0);
//!         let b = if i < 3 { [1.0, 0.0] } else { [0.0, -1.0] };
//!         let y = &x * DVector::from_row_slice(&b);
//!         LinearSystem::new("t", y.add_scalar(0.01), x).unwrap()
//!     })
//!     .collect();
//! let data = Dataset::from_systems(systems).unwrap();
//! let model = SparseDpmm::new(data, SparseDpmmConfig::default()).unwrap();
//! let mut rng = rand::rngs::StdRng::seed_from_u64(1);
//! let mut state = model.init(&mut rng).unwrap();
//! for _ in 0..20 {
//!     model.sweep(&mut state, &mut rng).unwrap();
//! }
//! assert!(state.sigma2 > 0.0 && model.log_joint(&state).is_finite());
//! ```

pub(crate) mod sampler;
mod split_merge;

// The engine's parts the model uses, under the names they had when they
// lived here.
pub use crate::engine::{
    CheckReport, LinearGaussianPrior, LinearShared, NewClusterRule, SweepOptions, SweepScratch,
    assignment_sweep,
};
pub(crate) use crate::engine::{gauss, indexed_stream};
#[doc(hidden)]
pub use split_merge::SplitMergeDefect;
pub use split_merge::{
    SCALE_JITTER_SD, SCALE_JITTER_WEIGHT, SplitMerge, SplitMergeCounts, SplitScales,
};

use crate::conjugate::lasso::Sigma2Prior;
use crate::data::Dataset;
use crate::dp::Concentration;
use crate::error::{DpmmError, Result, non_negative, positive};
use crate::marginal::{LaplaceMarginal, Marginal, laplace::LaplaceCache};
use crate::model::{Init, PlanStep};
use nalgebra::DVector;

/// Prior or fixed value of the Laplace rate `lambda` (through `lambda2`).
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum LambdaPrior {
    /// `lambda` fixed to this value. `0` means a flat (improper) prior on
    /// `beta`: `tau2 = +inf`, the base measure is improper, so no trajectory
    /// can ever open a new cluster (clusters can only merge), and each
    /// cluster's `X'X` must be positive definite.
    Fixed(f64),
    /// `lambda2 ~ Gamma(shape, rate)` (paper Eq. 10).
    Gamma {
        /// Shape `a`.
        shape: f64,
        /// Rate `b`.
        rate: f64,
    },
}

/// Prior or fixed value of the DP concentration `alpha`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum AlphaPrior {
    /// Fixed concentration.
    Fixed(f64),
    /// `alpha ~ Gamma(shape, rate)`, updated by Escobar & West (1995).
    Gamma {
        /// Shape.
        shape: f64,
        /// Rate.
        rate: f64,
    },
}

/// How a trajectory is offered a new cluster.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum NewClusterScheme {
    /// The paper's sampler: Neal's Algorithm 2 with the Appendix-A Laplace
    /// "marginal" (approximate: a lower bound on correlated designs, MATH.md
    /// erratum 2); after "new cluster" is chosen, `tau2` is drawn from its
    /// prior and `beta` from its Gaussian conditional given the trajectory,
    /// which is itself an approximation (erratum 4). Kept for reproducing the
    /// paper; the whole-sampler test detects its bias.
    PaperLaplace,
    /// Exact: Neal's Algorithm 8 with `m_aux` auxiliary scale draws and `beta`
    /// integrated out (MATH.md section 6). The default.
    ExactAuxiliary {
        /// Number of auxiliary components.
        m_aux: usize,
    },
}

/// Settings of the sparse DP mixture.
#[derive(Debug, Clone, PartialEq)]
pub struct SparseDpmmConfig {
    /// Prior on `sigma2`.
    pub sigma2_prior: Sigma2Prior,
    /// Prior or value of `lambda`.
    pub lambda: LambdaPrior,
    /// Prior or value of `alpha`.
    pub alpha: AlphaPrior,
    /// New-cluster scheme.
    pub scheme: NewClusterScheme,
    /// Initial partition.
    pub init: Init,
}

impl Default for SparseDpmmConfig {
    fn default() -> Self {
        Self {
            sigma2_prior: Sigma2Prior::Jeffreys,
            lambda: LambdaPrior::Gamma {
                shape: 1.0,
                rate: 0.1,
            },
            alpha: AlphaPrior::Gamma {
                shape: 1.0,
                rate: 1.0,
            },
            scheme: NewClusterScheme::ExactAuxiliary { m_aux: 3 },
            init: Init::Singletons,
        }
    }
}

/// Parameters of one cluster.
#[derive(Debug, Clone, PartialEq)]
pub struct ClusterParams {
    /// Coefficients `beta_k`.
    pub beta: DVector<f64>,
    /// Scales `tau2_k`.
    pub tau2: DVector<f64>,
    /// The cluster's own noise variance `sigma2_k`
    /// ([`SparseDpmm::with_cluster_noise`]); `None`: the global `sigma2`.
    pub noise: Option<f64>,
}

/// State of the chain.
#[derive(Debug, Clone, PartialEq)]
pub struct SparseState {
    /// Cluster label of each trajectory (`0..K`).
    pub labels: Vec<usize>,
    /// Parameters of each occupied cluster, indexed by label.
    pub clusters: Vec<ClusterParams>,
    /// Noise variance. With a noise per cluster
    /// ([`SparseDpmm::with_cluster_noise`]) it is not a parameter: it holds
    /// the member-weighted mean of the clusters' `sigma2_k` (a summary for
    /// traces and diagnostics).
    pub sigma2: f64,
    /// Laplace rate squared.
    pub lambda2: f64,
    /// DP concentration.
    pub alpha: f64,
}

/// The sparse DP mixture sampler for one dataset.
///
/// Holds the data, the settings, and per-trajectory caches computed once:
/// the [`LinearShared`] factors of the assignment kernel
/// ([`assignment_sweep`]) and the Laplace marginal's eigen-decompositions
/// (paper scheme only).
#[derive(Debug)]
pub struct SparseDpmm {
    data: Dataset,
    config: SparseDpmmConfig,
    sigma2_fixed: Option<f64>,
    concentration: Concentration,
    /// Per-trajectory factors of the shared assignment kernel.
    shared: LinearShared,
    /// Buffers of the assignment kernel, one per chain running at once
    /// (their contents never affect results).
    scratch: std::sync::Mutex<Vec<SweepScratch<ClusterParams>>>,
    /// Buffers of the per-cluster updates, with the cluster statistics of
    /// the last sweep, one per chain running at once (never affect results).
    cluster_scratch: std::sync::Mutex<Vec<sampler::ClusterScratch>>,
    laplace: Option<Vec<LaplaceCache>>,
    plan: Vec<PlanStep>,
    /// The assignment engine's accelerations ([`SparseDpmm::with_sweep_options`]).
    sweep_options: SweepOptions,
    /// What the checking mode verified, over every chain.
    checked: std::sync::Mutex<CheckReport>,
    /// Split-merge moves, if on ([`SparseDpmm::with_split_merge`]).
    split_merge: Option<split_merge::SplitMergeState>,
    /// `(shape, scale)` of the per-cluster noise prior, if on
    /// ([`SparseDpmm::with_cluster_noise`]).
    cluster_noise: Option<(f64, f64)>,
    /// Whether `(lambda2, tau2)` are drawn as one block given `beta`
    /// ([`SparseDpmm::with_collapsed_lambda2`]).
    collapsed_lambda2: bool,
}

impl SparseDpmm {
    /// Build the sampler, validating the settings against the data: every
    /// prior parameter finite and positive (`lambda` fixed may be `0`),
    /// `m_aux >= 1`, initial labels of the right length. Errors name the
    /// offending parameter.
    pub fn new(data: Dataset, config: SparseDpmmConfig) -> Result<Self> {
        Self::with_progress(data, config, &|_| {})
    }

    /// [`SparseDpmm::new`], calling `progress(done)` with the number of
    /// trajectories whose factors are built so far
    /// ([`LinearShared::with_progress`]: most of the setup's cost), for a
    /// progress bar on large inputs.
    pub fn with_progress(
        data: Dataset,
        config: SparseDpmmConfig,
        progress: &(dyn Fn(usize) + Sync),
    ) -> Result<Self> {
        if let Sigma2Prior::InvGamma { shape, scale } = config.sigma2_prior {
            positive("sigma2 prior shape", shape)?;
            positive("sigma2 prior scale", scale)?;
        }
        match config.lambda {
            LambdaPrior::Fixed(l) => {
                non_negative("lambda", l)?;
            }
            LambdaPrior::Gamma { shape, rate } => {
                positive("lambda2 prior shape", shape)?;
                positive("lambda2 prior rate", rate)?;
            }
        }
        let concentration = match config.alpha {
            AlphaPrior::Fixed(a) => Concentration::Fixed(a),
            AlphaPrior::Gamma { shape, rate } => Concentration::EscobarWest { shape, rate },
        };
        concentration.validate()?;
        if let NewClusterScheme::ExactAuxiliary { m_aux } = config.scheme
            && m_aux == 0
        {
            return Err(DpmmError::invalid(
                "m_aux",
                0.0,
                "needs at least one auxiliary component",
            ));
        }
        if let Init::Labels(l) = &config.init
            && l.len() != data.len()
        {
            return Err(DpmmError::DimensionMismatch {
                trajectory: "-".into(),
                field: "init labels".into(),
                expected: data.len(),
                got: l.len(),
            });
        }
        let shared = LinearShared::with_progress(data.stats(), progress)?;
        let laplace = match config.scheme {
            NewClusterScheme::PaperLaplace => Some(
                data.stats()
                    .iter()
                    .map(|s| LaplaceMarginal.prepare(s))
                    .collect::<Result<Vec<_>>>()?,
            ),
            NewClusterScheme::ExactAuxiliary { .. } => None,
        };
        let plan = sampler::plan_for(&config, None, None);
        Ok(Self {
            data,
            config,
            sigma2_fixed: None,
            concentration,
            shared,
            scratch: std::sync::Mutex::new(Vec::new()),
            cluster_scratch: std::sync::Mutex::new(Vec::new()),
            laplace,
            plan,
            sweep_options: SweepOptions::default(),
            checked: std::sync::Mutex::new(CheckReport::default()),
            split_merge: None,
            cluster_noise: None,
            collapsed_lambda2: false,
        })
    }

    /// Run the assignment engine with these accelerations
    /// ([`SweepOptions`]; all on by default). With
    /// [`SweepOptions::check`], every step verifies what they skipped and a
    /// failure is an error of the sweep; [`SparseDpmm::take_check_report`]
    /// tells what was verified.
    #[must_use]
    pub fn with_sweep_options(mut self, options: SweepOptions) -> Self {
        self.sweep_options = options;
        self
    }

    /// What the checking mode verified since the last call (over every
    /// chain), and reset the counts.
    pub fn take_check_report(&self) -> CheckReport {
        self.checked
            .lock()
            .map(|mut r| std::mem::take(&mut *r))
            .unwrap_or_default()
    }

    /// Hold `sigma2` fixed at `value` instead of sampling it (for the exact
    /// partition-posterior test, or to condition on a known noise level).
    pub fn with_fixed_sigma2(mut self, value: f64) -> Result<Self> {
        positive("sigma2", value)?;
        if self.cluster_noise.is_some() {
            return Err(DpmmError::invalid(
                "sigma2",
                value,
                "cannot be fixed with a noise per cluster",
            ));
        }
        self.sigma2_fixed = Some(value);
        self.plan = sampler::plan_for(&self.config, Some(value), None);
        Ok(self)
    }

    /// Give every cluster its own noise variance, `sigma2_k ~
    /// InvGamma(shape, scale)` iid, in place of the one global `sigma2`
    /// (real demonstrations differ in noise level between behaviours). The
    /// model becomes
    ///
    /// ```text
    /// Y_i | c_i = k ~ N(X_i beta_k, sigma2_k I),  beta_k ~ N(0, sigma2_k diag(tau2_k)),
    /// tau2_kj ~ Exponential(lambda2 / 2),          sigma2_k ~ InvGamma(shape, scale)
    /// ```
    ///
    /// and each cluster's `(sigma2_k, beta_k)` is drawn as one block given
    /// `tau2_k`: `sigma2_k` from its conditional with `beta_k` integrated
    /// out, `InvGamma(shape + N_k / 2, scale + Y_k'(I + X_k D X_k')^-1 Y_k
    /// / 2)` (MATH.md section 6's marginal), then `beta_k | sigma2_k` (Eq.
    /// 11). Algorithm 8's auxiliaries draw `sigma2` from the prior with the
    /// scales (the base measure must be proper, hence no Jeffreys prior
    /// here). Errors unless the scheme is the exact Algorithm 8 (the paper's
    /// Laplace `q0` is computed at one global `sigma2`), `lambda` is not
    /// fixed at `0` (the block draw needs a proper coefficient prior),
    /// `sigma2` is not fixed and split-merge moves are off (their proposal
    /// assumes one `sigma2`).
    ///
    /// ```
    /// use dpmm_core::data::{Dataset, LinearSystem};
    /// use dpmm_core::model::Model;
    /// use dpmm_core::sparse::{SparseDpmm, SparseDpmmConfig};
    /// use nalgebra::{DMatrix, DVector};
    /// use rand::SeedableRng;
    /// let systems = (0..4)
    ///     .map(|i| {
    ///         let x = DMatrix::from_fn(20, 2, |r, c| ((r * 7 + c * 3 + i) % 5) as f64 - 2.0);
    ///         let y = &x * DVector::from_row_slice(&[1.0, 0.0]);
    ///         LinearSystem::new("t", y.add_scalar(0.01 * i as f64), x).unwrap()
    ///     })
    ///     .collect();
    /// let data = Dataset::from_systems(systems).unwrap();
    /// let model = SparseDpmm::new(data, SparseDpmmConfig::default())
    ///     .unwrap()
    ///     .with_cluster_noise(2.0, 0.01)
    ///     .unwrap();
    /// let mut rng = rand::rngs::StdRng::seed_from_u64(1);
    /// let mut state = model.init(&mut rng).unwrap();
    /// model.sweep(&mut state, &mut rng).unwrap();
    /// assert!(state.clusters.iter().all(|c| c.noise.is_some_and(|s| s > 0.0)));
    /// ```
    pub fn with_cluster_noise(mut self, shape: f64, scale: f64) -> Result<Self> {
        positive("per-cluster sigma2 prior shape", shape)?;
        positive("per-cluster sigma2 prior scale", scale)?;
        let refuse = |why: &str| {
            Err(DpmmError::invalid(
                "per-cluster noise",
                shape,
                &format!("not available {why}"),
            ))
        };
        if self.config.scheme == NewClusterScheme::PaperLaplace {
            return refuse(
                "with the paper's Laplace scheme (its q0 is computed at one global sigma2): use the exact scheme",
            );
        }
        if matches!(self.config.lambda, LambdaPrior::Fixed(l) if l == 0.0) {
            return refuse("with lambda = 0 (the coefficients need a proper prior)");
        }
        if self.sigma2_fixed.is_some() {
            return refuse("with a fixed sigma2");
        }
        if self.split_merge.is_some() {
            return refuse("with split-merge moves (their proposal assumes one sigma2)");
        }
        self.cluster_noise = Some((shape, scale));
        self.plan = sampler::plan_for(&self.config, None, self.cluster_noise);
        Ok(self)
    }

    /// Draw `(lambda2, tau2)` as one block given the coefficients: `lambda2`
    /// from its conditional with every `tau2` integrated out
    /// ([`crate::conjugate::lasso::ln_lambda2_given_beta`], each `beta_kj`
    /// Laplace given `lambda`), by one slice-sampling step on `ln lambda2`
    /// (Neal 2003; the conditional is log-concave there), then every `tau2`
    /// from its inverse-Gaussian conditional given the new `lambda2`. This
    /// replaces the `lambda2 | tau2` gamma draw, in which `lambda2` and the
    /// `K p` scales move each other only a little per sweep when the
    /// coefficients are weakly identified. Both leave the posterior
    /// invariant; no effect unless `lambda2` has a prior.
    ///
    /// ```
    /// use dpmm_core::sparse::{SparseDpmm, SparseDpmmConfig};
    /// # let data = dpmm_core::sim::synthetic::sparse_linear_mixture(6, 3, 8, 2, 0.3, 1).unwrap().0;
    /// let model = SparseDpmm::new(data, SparseDpmmConfig::default()).unwrap().with_collapsed_lambda2();
    /// assert!(model.plan().iter().any(|s| s.update.contains("tau2 integrated")));
    /// # use dpmm_core::model::Model;
    /// ```
    #[must_use]
    pub fn with_collapsed_lambda2(mut self) -> Self {
        self.collapsed_lambda2 = true;
        if let Some(step) = self.plan.iter_mut().find(|s| s.variable == "lambda2")
            && matches!(self.config.lambda, LambdaPrior::Gamma { .. })
        {
            step.update = "slice step on ln lambda2 with tau2 integrated (beta Laplace given lambda), then every tau2 redrawn: one (lambda2, tau2) block";
            step.source =
                "Park & Casella (2008) Eq. 1; Neal (2003); conjugate::lasso::ln_lambda2_given_beta";
        }
        self
    }

    /// `(shape, scale)` of the per-cluster noise prior, if
    /// [`SparseDpmm::with_cluster_noise`] was used.
    #[must_use]
    pub fn cluster_noise(&self) -> Option<(f64, f64)> {
        self.cluster_noise
    }

    /// The data.
    #[must_use]
    pub fn data(&self) -> &Dataset {
        &self.data
    }
    /// The settings.
    #[must_use]
    pub fn config(&self) -> &SparseDpmmConfig {
        &self.config
    }
    /// The fixed `sigma2`, if [`SparseDpmm::with_fixed_sigma2`] was used.
    #[must_use]
    pub fn fixed_sigma2(&self) -> Option<f64> {
        self.sigma2_fixed
    }
}

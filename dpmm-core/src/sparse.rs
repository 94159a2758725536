//! The paper's sparse DP mixture of linear controllers (MATH.md section 3),
//! composed by hand from the runtime's kernels: the reference that generated
//! samplers are compared against, and what the study and the CLI run.
//!
//! SKELETON: public types fixed by the integrator (the study and CLI use them);
//! the owner of `dp` writes the bodies and may add items.

use crate::conjugate::lasso::Sigma2Prior;
use crate::data::Dataset;
use crate::error::Result;
use crate::model::{Draw, Init, Model, PlanStep};
use nalgebra::DVector;
use rand::Rng;

/// Prior or fixed value of the Laplace rate `lambda` (through `lambda2`).
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum LambdaPrior {
    /// `lambda` fixed to this value (`0` means a flat prior on `beta`).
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
    /// "marginal" (approximate: a lower bound on correlated designs).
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
}

/// State of the chain.
#[derive(Debug, Clone, PartialEq)]
pub struct SparseState {
    /// Cluster label of each trajectory (`0..K`).
    pub labels: Vec<usize>,
    /// Parameters of each occupied cluster, indexed by label.
    pub clusters: Vec<ClusterParams>,
    /// Noise variance.
    pub sigma2: f64,
    /// Laplace rate squared.
    pub lambda2: f64,
    /// DP concentration.
    pub alpha: f64,
}

/// The sparse DP mixture sampler for one dataset.
#[derive(Debug)]
pub struct SparseDpmm {
    data: Dataset,
    config: SparseDpmmConfig,
}

impl SparseDpmm {
    /// Build the sampler, validating the settings against the data.
    pub fn new(data: Dataset, config: SparseDpmmConfig) -> Result<Self> {
        let _ = (&data, &config);
        todo!()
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
}

impl Model for SparseDpmm {
    type State = SparseState;
    fn init<R: Rng + ?Sized>(&self, rng: &mut R) -> Result<SparseState> {
        let _ = rng;
        todo!()
    }
    fn sweep<R: Rng + ?Sized>(&self, state: &mut SparseState, rng: &mut R) -> Result<()> {
        let _ = (state, rng);
        todo!()
    }
    fn log_joint(&self, state: &SparseState) -> f64 {
        let _ = state;
        todo!()
    }
    fn scalar_names(&self) -> Vec<String> {
        todo!()
    }
    fn record(&self, state: &SparseState) -> Draw {
        let _ = state;
        todo!()
    }
    fn plan(&self) -> &[PlanStep] {
        todo!()
    }
}

//! The sampler `dpmm fit` runs (`--sampler`): Gibbs sweeps of the paper's
//! model ([`SparseDpmm`], with its split-merge moves if on) or the exact
//! slice sampler ([`SliceDpmm`]). Both keep the partition state
//! ([`SparseState`]) between sweeps, so checkpoints, resume and the outputs
//! are the same code.

use super::settings::RunSettings;
use crate::cli::SamplerArg;
use dpmm::model::{Draw, Model, PlanStep};
use dpmm::slice::SliceDpmm;
use dpmm::sparse::{SparseDpmm, SparseState};
use rand::Rng;

/// The sampler of a run.
#[derive(Debug)]
pub enum FitModel {
    /// Gibbs sweeps (and split-merge moves, if on).
    Gibbs(SparseDpmm),
    /// The slice sampler.
    Slice(SliceDpmm),
}

impl FitModel {
    /// The run's sampler for `model` (built from the run's data and priors).
    pub fn new(model: SparseDpmm, settings: &RunSettings) -> dpmm::Result<Self> {
        Ok(match settings.sampler {
            SamplerArg::Gibbs => Self::Gibbs(model.with_split_merge(settings.split_merge())),
            SamplerArg::Slice => Self::Slice(SliceDpmm::from_model(model)?),
        })
    }

    /// The model (data, settings, log joint, records).
    #[must_use]
    pub fn sparse(&self) -> &SparseDpmm {
        match self {
            Self::Gibbs(m) => m,
            Self::Slice(m) => m.model(),
        }
    }
}

impl Model for FitModel {
    type State = SparseState;

    fn init<R: Rng + ?Sized>(&self, rng: &mut R) -> dpmm::Result<SparseState> {
        self.sparse().init(rng)
    }

    fn sweep<R: Rng + ?Sized>(&self, state: &mut SparseState, rng: &mut R) -> dpmm::Result<()> {
        match self {
            Self::Gibbs(m) => m.sweep(state, rng),
            Self::Slice(m) => m.sweep_partition(state, rng),
        }
    }

    fn log_joint(&self, state: &SparseState) -> f64 {
        self.sparse().log_joint(state)
    }

    fn scalar_names(&self) -> Vec<String> {
        self.sparse().scalar_names()
    }

    fn record(&self, state: &SparseState) -> Draw {
        self.sparse().record(state)
    }

    fn plan(&self) -> &[PlanStep] {
        match self {
            Self::Gibbs(m) => m.plan(),
            Self::Slice(m) => m.plan(),
        }
    }
}

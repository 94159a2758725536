//! One method on one dataset (a run), and runs aggregated into a cell of a
//! figure or table.

use crate::baselines::{self, EmConfig, LassoConfig, TrcConfig};
use crate::chain::{ChainConfig, Runner, VecSink};
use crate::data::Dataset;
use crate::error::{DpmmError, Result};
use crate::model::Init;
use crate::sim::{FeatureSet, RobotArena, RobotData};
use crate::sparse::{LambdaPrior, NewClusterScheme, SparseDpmm, SparseDpmmConfig};
use crate::summary::{self, ClassRecovery};
use nalgebra::{DMatrix, DVector};
use std::collections::BTreeMap;
use std::time::Instant;

/// A clustering method of the study.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Method {
    /// The sparse DPMM with a new-cluster scheme and a lambda prior.
    Dpmm {
        /// New-cluster scheme.
        scheme: NewClusterScheme,
        /// Lambda prior or fixed value.
        lambda: LambdaPrior,
    },
    /// Sparse EM told the true K (`lambda = 1`).
    Em,
    /// TRC told the true K (per-trajectory Lasso `l1 = 0.5`, then k-means).
    Trc,
    /// k-means on raw trajectories resampled to 50 points, told the true K.
    KMeansRaw,
}

impl Method {
    /// A short name for tables and file names.
    #[must_use]
    pub fn name(&self) -> String {
        match self {
            Method::Dpmm { scheme, lambda } => {
                let s = match scheme {
                    NewClusterScheme::PaperLaplace => "laplace".to_string(),
                    NewClusterScheme::ExactAuxiliary { m_aux } => format!("exact-m{m_aux}"),
                };
                let l = match lambda {
                    LambdaPrior::Gamma { .. } => "sampled".to_string(),
                    LambdaPrior::Fixed(v) => format!("{v}"),
                };
                format!("dpmm-{s}-lambda-{l}")
            }
            Method::Em => "em".into(),
            Method::Trc => "trc".into(),
            Method::KMeansRaw => "kmeans-raw".into(),
        }
    }
}

/// The outcome of one run of a method on one dataset.
#[derive(Debug, Clone)]
pub struct RunOutcome {
    pub(crate) coclustering: DMatrix<f64>,
    pub(crate) posterior_k: BTreeMap<usize, f64>,
    pub(crate) k_trace: Vec<f64>,
    pub(crate) lambda_trace: Vec<f64>,
    pub(crate) ari: f64,
    pub(crate) rmse: f64,
    pub(crate) recovery: Vec<ClassRecovery>,
    pub(crate) seconds: f64,
}

/// Runs of one method on one dataset shape, aggregated.
#[derive(Debug, Clone)]
pub struct Cell {
    /// The method.
    pub method: Method,
    /// Number of classes.
    pub classes: usize,
    /// Trajectory length (transitions).
    pub steps: usize,
    /// Feature set.
    pub features: FeatureSet,
    /// Co-clustering matrix averaged over runs (training trajectories in
    /// true-label order). DPMM: share of kept draws; EM: `R R'`; hard
    /// clusterings: 0/1.
    pub coclustering: DMatrix<f64>,
    /// Posterior of K pooled over runs (DPMM only; empty otherwise).
    pub posterior_k: BTreeMap<usize, f64>,
    /// Trace of K of run 0, every sweep kept (DPMM only).
    pub k_trace: Vec<f64>,
    /// Trace of the sampled lambda (sqrt lambda2) of run 0, when recorded.
    pub lambda_trace: Vec<f64>,
    /// Adjusted Rand index of the point clustering, per run.
    pub ari: Vec<f64>,
    /// Test RMSE, per run.
    pub rmse: Vec<f64>,
    /// Coefficient recovery per run, per true class.
    pub recovery: Vec<Vec<ClassRecovery>>,
    /// Mean wall time of a run in seconds.
    pub seconds: f64,
}

fn mean(v: &[f64]) -> f64 {
    v.iter().sum::<f64>() / v.len().max(1) as f64
}

impl Cell {
    pub(crate) fn aggregate(
        method: Method,
        classes: usize,
        steps: usize,
        features: FeatureSet,
        outs: Vec<RunOutcome>,
    ) -> Result<Self> {
        let Some(first) = outs.first() else {
            return Err(DpmmError::Empty { what: "study cell with no runs".into() });
        };
        let mut co = DMatrix::zeros(first.coclustering.nrows(), first.coclustering.ncols());
        let mut pk = BTreeMap::new();
        for o in &outs {
            co += &o.coclustering;
            for (&k, &f) in &o.posterior_k {
                *pk.entry(k).or_insert(0.0) += f / outs.len() as f64;
            }
        }
        co /= outs.len() as f64;
        Ok(Self {
            method,
            classes,
            steps,
            features,
            coclustering: co,
            posterior_k: pk,
            k_trace: first.k_trace.clone(),
            lambda_trace: first.lambda_trace.clone(),
            ari: outs.iter().map(|o| o.ari).collect(),
            rmse: outs.iter().map(|o| o.rmse).collect(),
            recovery: outs.iter().map(|o| o.recovery.clone()).collect(),
            seconds: mean(&outs.iter().map(|o| o.seconds).collect::<Vec<_>>()),
        })
    }

    /// Mean ARI over runs.
    #[must_use]
    pub fn mean_ari(&self) -> f64 {
        mean(&self.ari)
    }

    /// Mean test RMSE over runs.
    #[must_use]
    pub fn mean_rmse(&self) -> f64 {
        mean(&self.rmse)
    }

    /// Posterior mode of K (pooled over runs), if any.
    #[must_use]
    pub fn mode_k(&self) -> Option<usize> {
        self.posterior_k
            .iter()
            .max_by(|a, b| a.1.total_cmp(b.1))
            .map(|(&k, _)| k)
    }

    /// Mean over runs of `||beta||_1` and of the correlation for true class
    /// `class` (runs where it was unmatched are skipped; `None` if all were).
    #[must_use]
    pub fn class_recovery(&self, class: usize) -> (Option<f64>, Option<f64>) {
        let pick = |f: &dyn Fn(&ClassRecovery) -> Option<f64>| {
            let v: Vec<f64> = self
                .recovery
                .iter()
                .filter_map(|r| r.iter().find(|c| c.true_class == class).and_then(f))
                .collect();
            (!v.is_empty()).then(|| mean(&v))
        };
        (pick(&|c| c.l1), pick(&|c| c.correlation))
    }
}

/// Coefficients over `features` of the true classes present, padded with zeros.
fn truth(arena: &RobotArena, data: &RobotData, features: FeatureSet) -> Vec<DVector<f64>> {
    data.behaviors.iter().map(|&b| arena.coefficients(b, features)).collect()
}

fn hard_outcome(
    labels: &[usize],
    betas: Vec<DVector<f64>>,
    co: DMatrix<f64>,
    truth_labels: &[usize],
    truth: &[DVector<f64>],
    test: &Dataset,
    started: Instant,
) -> Result<RunOutcome> {
    let k = betas.len();
    let point = summary::canonical(labels);
    // Recovered coefficients indexed by canonical labels.
    let mut order = vec![usize::MAX; k];
    for (&l, &c) in labels.iter().zip(&point) {
        order[c.min(k - 1)] = l;
    }
    let kept: Vec<DVector<f64>> = order
        .iter()
        .filter(|&&l| l != usize::MAX)
        .map(|&l| betas[l].clone())
        .collect();
    Ok(RunOutcome {
        coclustering: co,
        posterior_k: BTreeMap::new(),
        k_trace: Vec::new(),
        lambda_trace: Vec::new(),
        ari: summary::adjusted_rand_index(&point, truth_labels)?,
        rmse: summary::test_rmse(test.stats(), &betas)?,
        recovery: summary::match_by_overlap(&kept, truth, &point, truth_labels)?,
        seconds: started.elapsed().as_secs_f64(),
    })
}

/// Run `method` once on `data`.
pub(crate) fn run_once(
    arena: &RobotArena,
    data: &RobotData,
    method: Method,
    features: FeatureSet,
    sweeps: (usize, usize),
    restarts: usize,
    seed: u64,
) -> Result<RunOutcome> {
    let started = Instant::now();
    let train = arena.dataset(&data.train, features)?;
    let test = arena.dataset(&data.test, features)?;
    let labels = data.train_labels();
    let truth = truth(arena, data, features);
    let k = data.behaviors.len();
    match method {
        Method::Dpmm { scheme, lambda } => {
            let config = SparseDpmmConfig {
                lambda,
                scheme,
                init: Init::Singletons,
                ..SparseDpmmConfig::default()
            };
            let model = SparseDpmm::new(train, config)?;
            let names = crate::model::Model::scalar_names(&model);
            let chain = ChainConfig::new()
                .burn_in(sweeps.0)
                .samples(sweeps.1)
                .thin(1)
                .chains(1)
                .seed(seed);
            let sink = VecSink::new();
            Runner::new(&model, chain)
                .run(&sink)
                .map_err(|e| e.inner().clone())?;
            let draws = sink.into_chains().into_iter().next().unwrap_or_default();
            let assign = summary::assignments(&draws)?;
            let point = summary::dahl(&assign)?.labels;
            let betas = summary::cluster_coefficients(&draws, &point)?;
            let lambda_trace = match names.iter().position(|n| n == "lambda2") {
                Some(i) => draws.iter().map(|d| d.scalars[i].max(0.0).sqrt()).collect(),
                None => Vec::new(),
            };
            Ok(RunOutcome {
                coclustering: summary::coclustering(&assign)?,
                posterior_k: summary::posterior_k(&assign)?,
                k_trace: assign.iter().map(|a| summary::n_clusters(a) as f64).collect(),
                lambda_trace,
                ari: summary::adjusted_rand_index(&point, &labels)?,
                rmse: summary::test_rmse(test.stats(), &betas)?,
                recovery: summary::match_by_overlap(&betas, &truth, &point, &labels)?,
                seconds: started.elapsed().as_secs_f64(),
            })
        }
        Method::Em => {
            let fit = baselines::sparse_em(
                train.stats(),
                &EmConfig { restarts, ..EmConfig::new(k, seed) },
            )?;
            let co = fit.coclustering();
            hard_outcome(&fit.labels, fit.betas, co, &labels, &truth, &test, started)
        }
        Method::Trc => {
            let cfg = TrcConfig {
                k,
                lasso: LassoConfig { l1: 0.5, ..LassoConfig::default() },
                restarts,
                seed,
            };
            let fit = baselines::trc(train.stats(), &cfg)?;
            let co = summary::coclustering(std::slice::from_ref(&fit.labels))?;
            hard_outcome(&fit.labels, fit.centers, co, &labels, &truth, &test, started)
        }
        Method::KMeansRaw => {
            let trajs: Vec<_> = data.train.iter().map(|t| t.trajectory.clone()).collect();
            let fit = baselines::kmeans_raw(&trajs, k, 50, restarts, seed)?;
            let betas = baselines::cluster_coefficients(
                train.stats(),
                &fit.labels,
                k,
                &LassoConfig { l1: 0.5, ..LassoConfig::default() },
            )?;
            let co = summary::coclustering(std::slice::from_ref(&fit.labels))?;
            hard_outcome(&fit.labels, betas, co, &labels, &truth, &test, started)
        }
    }
}

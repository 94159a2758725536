//! One method on one dataset (a run), and runs aggregated into a cell of a
//! figure or table.

use crate::baselines::{self, EmConfig, LassoConfig, TrcConfig};
use crate::chain::{ChainConfig, Runner, VecSink};
use crate::data::Dataset;
use crate::error::{DpmmError, Result};
use crate::model::Init;
use crate::sim::{FeatureSet, N_BASE, RobotArena, RobotData};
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
    pub(crate) coclustering_hard: Option<DMatrix<f64>>,
    pub(crate) blocks: DMatrix<f64>,
    pub(crate) blocks_hard: Option<DMatrix<f64>>,
    pub(crate) recovery_base: Vec<ClassRecovery>,
    pub(crate) lambda_mean: Option<f64>,
    pub(crate) p_k_true: Option<f64>,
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
    /// true-label order). DPMM: share of kept draws; EM: `R R'` from the
    /// E-step's responsibilities (paper footnote 1); hard clusterings: 0/1.
    pub coclustering: DMatrix<f64>,
    /// EM only: the co-clustering of its hard assignments (most responsible
    /// cluster), averaged over runs, beside the soft `R R'` of
    /// [`Cell::coclustering`] (paper footnote 1).
    pub coclustering_hard: Option<DMatrix<f64>>,
    /// Per run, the block means of [`Cell::coclustering`] between true
    /// classes (`classes x classes`; the diagonal leaves out `i = j`), see
    /// [`block_means`].
    pub blocks: Vec<DMatrix<f64>>,
    /// EM only: per run, the block means of the hard co-clustering.
    pub blocks_hard: Vec<DMatrix<f64>>,
    /// Per run, the posterior mean of `lambda` (`sqrt(lambda2)`) when it is sampled.
    pub lambda_mean: Vec<f64>,
    /// Per run, the posterior probability of the true number of classes (DPMM only).
    pub p_k_true: Vec<f64>,
    /// Coefficient recovery over the 12 base coefficients only (for the
    /// 90-feature runs of Table 2: the products left out of `||.||_1` and
    /// the correlation), per run, per true class.
    pub recovery_base: Vec<Vec<ClassRecovery>>,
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
    /// The error of the first failed run, if any run failed (the other
    /// fields then summarise the runs that succeeded, or are empty).
    pub error: Option<String>,
}

fn mean(v: &[f64]) -> f64 {
    v.iter().sum::<f64>() / v.len().max(1) as f64
}

/// Sample standard deviation (0 for fewer than two values).
#[must_use]
pub fn sd(v: &[f64]) -> f64 {
    if v.len() < 2 {
        return 0.0;
    }
    let m = mean(v);
    (v.iter().map(|x| (x - m).powi(2)).sum::<f64>() / (v.len() - 1) as f64).sqrt()
}

/// Block means of a co-clustering matrix between true classes: entry
/// `(a, b)` is the mean of `co[i, j]` over trajectories `i` of class `a`
/// and `j` of class `b`, `i != j` (so a perfect clustering has ones on the
/// diagonal and zeros elsewhere whatever the class sizes).
///
/// ```
/// use nalgebra::DMatrix;
/// use dpmm_core::sim::study::block_means;
/// let co = DMatrix::from_fn(4, 4, |i, j| if i / 2 == j / 2 { 1.0 } else { 0.25 });
/// let b = block_means(&co, &[0, 0, 1, 1], 2);
/// assert_eq!((b[(0, 0)], b[(0, 1)]), (1.0, 0.25));
/// ```
#[must_use]
pub fn block_means(co: &DMatrix<f64>, labels: &[usize], classes: usize) -> DMatrix<f64> {
    let mut sum = DMatrix::<f64>::zeros(classes, classes);
    let mut count = DMatrix::<f64>::zeros(classes, classes);
    for (i, &a) in labels.iter().enumerate() {
        for (j, &b) in labels.iter().enumerate() {
            if i != j && a < classes && b < classes && i < co.nrows() && j < co.ncols() {
                sum[(a, b)] += co[(i, j)];
                count[(a, b)] += 1.0;
            }
        }
    }
    sum.zip_map(&count, |s, c| if c > 0.0 { s / c } else { 0.0 })
}

impl Cell {
    pub(crate) fn aggregate(
        method: Method,
        classes: usize,
        steps: usize,
        features: FeatureSet,
        results: Vec<Result<RunOutcome>>,
    ) -> Result<Self> {
        let error = results
            .iter()
            .find_map(|r| r.as_ref().err().map(|e| e.to_string()));
        let outs: Vec<RunOutcome> = results.into_iter().filter_map(|r| r.ok()).collect();
        let Some(first) = outs.first() else {
            return Ok(Self {
                method,
                classes,
                steps,
                features,
                coclustering: DMatrix::zeros(0, 0),
                coclustering_hard: None,
                blocks: Vec::new(),
                blocks_hard: Vec::new(),
                lambda_mean: Vec::new(),
                p_k_true: Vec::new(),
                recovery_base: Vec::new(),
                posterior_k: BTreeMap::new(),
                k_trace: Vec::new(),
                lambda_trace: Vec::new(),
                ari: Vec::new(),
                rmse: Vec::new(),
                recovery: Vec::new(),
                seconds: 0.0,
                error: error.or_else(|| {
                    Some(
                        DpmmError::Empty {
                            what: "no runs".into(),
                        }
                        .to_string(),
                    )
                }),
            });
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
        let hard: Vec<&DMatrix<f64>> = outs
            .iter()
            .filter_map(|o| o.coclustering_hard.as_ref())
            .collect();
        let coclustering_hard = (!hard.is_empty()).then(|| {
            let mut h = DMatrix::zeros(co.nrows(), co.ncols());
            for m in &hard {
                h += *m;
            }
            h / hard.len() as f64
        });
        Ok(Self {
            method,
            classes,
            steps,
            features,
            coclustering: co,
            coclustering_hard,
            blocks: outs.iter().map(|o| o.blocks.clone()).collect(),
            blocks_hard: outs.iter().filter_map(|o| o.blocks_hard.clone()).collect(),
            lambda_mean: outs.iter().filter_map(|o| o.lambda_mean).collect(),
            p_k_true: outs.iter().filter_map(|o| o.p_k_true).collect(),
            recovery_base: outs.iter().map(|o| o.recovery_base.clone()).collect(),
            posterior_k: pk,
            k_trace: first.k_trace.clone(),
            lambda_trace: first.lambda_trace.clone(),
            ari: outs.iter().map(|o| o.ari).collect(),
            rmse: outs.iter().map(|o| o.rmse).collect(),
            recovery: outs.iter().map(|o| o.recovery.clone()).collect(),
            seconds: mean(&outs.iter().map(|o| o.seconds).collect::<Vec<_>>()),
            error,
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
        let (l1, corr) = self.class_recovery_runs(class, false);
        (
            (!l1.is_empty()).then(|| mean(&l1)),
            (!corr.is_empty()).then(|| mean(&corr)),
        )
    }

    /// Per-run `||beta||_1` and correlations of true class `class` (runs
    /// where it was unmatched are left out), over every coefficient or,
    /// with `base_only`, over the 12 base coefficients.
    #[must_use]
    pub fn class_recovery_runs(&self, class: usize, base_only: bool) -> (Vec<f64>, Vec<f64>) {
        let source = if base_only {
            &self.recovery_base
        } else {
            &self.recovery
        };
        let find = |r: &Vec<ClassRecovery>| r.iter().find(|c| c.true_class == class).cloned();
        let found: Vec<ClassRecovery> = source.iter().filter_map(find).collect();
        (
            found.iter().filter_map(|c| c.l1).collect(),
            found.iter().filter_map(|c| c.correlation).collect(),
        )
    }

    /// Per run, the mean of the block means over pairs of classes `(a, b)`
    /// selected by `pick` (from [`Cell::blocks`], or [`Cell::blocks_hard`]
    /// with `hard`); empty when no pair is selected.
    #[must_use]
    pub fn block_summary(&self, hard: bool, pick: &dyn Fn(usize, usize) -> bool) -> Vec<f64> {
        let blocks = if hard {
            &self.blocks_hard
        } else {
            &self.blocks
        };
        blocks
            .iter()
            .filter_map(|b| {
                let v: Vec<f64> = (0..b.nrows())
                    .flat_map(|a| (0..b.ncols()).map(move |c| (a, c)))
                    .filter(|&(a, c)| pick(a, c))
                    .map(|(a, c)| b[(a, c)])
                    .collect();
                (!v.is_empty()).then(|| mean(&v))
            })
            .collect()
    }
}

/// Coefficients over `features` of the true classes present, padded with zeros.
fn truth(arena: &RobotArena, data: &RobotData, features: FeatureSet) -> Vec<DVector<f64>> {
    data.behaviors
        .iter()
        .map(|&b| arena.coefficients(b, features))
        .collect()
}

/// The first 12 (base) coefficients of each vector.
fn base_part(v: &[DVector<f64>]) -> Vec<DVector<f64>> {
    v.iter()
        .map(|b| b.rows(0, b.len().min(N_BASE)).into_owned())
        .collect()
}

/// What every method's run reports, from its coefficients and point labels.
struct Fitted<'a> {
    labels: &'a [usize],
    betas: Vec<DVector<f64>>,
    /// Soft (EM) or 0/1 co-clustering.
    co: DMatrix<f64>,
    /// EM: the hard co-clustering beside the soft one.
    co_hard: Option<DMatrix<f64>>,
}

fn hard_outcome(
    fit: Fitted<'_>,
    truth_labels: &[usize],
    truth: &[DVector<f64>],
    test: &Dataset,
    started: Instant,
) -> Result<RunOutcome> {
    let Fitted {
        labels,
        betas,
        co,
        co_hard,
    } = fit;
    let k = betas.len();
    let classes = truth.len();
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
        blocks: block_means(&co, truth_labels, classes),
        blocks_hard: co_hard
            .as_ref()
            .map(|h| block_means(h, truth_labels, classes)),
        coclustering: co,
        coclustering_hard: co_hard,
        recovery_base: summary::match_by_overlap(
            &base_part(&kept),
            &base_part(truth),
            &point,
            truth_labels,
        )?,
        lambda_mean: None,
        p_k_true: None,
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
            let lambda_trace: Vec<f64> = match names.iter().position(|n| n == "lambda2") {
                Some(i) => draws.iter().map(|d| d.scalars[i].max(0.0).sqrt()).collect(),
                None => Vec::new(),
            };
            let co = summary::coclustering(&assign)?;
            let posterior_k = summary::posterior_k(&assign)?;
            Ok(RunOutcome {
                blocks: block_means(&co, &labels, k),
                blocks_hard: None,
                coclustering: co,
                coclustering_hard: None,
                recovery_base: summary::match_by_overlap(
                    &base_part(&betas),
                    &base_part(&truth),
                    &point,
                    &labels,
                )?,
                lambda_mean: matches!(lambda, LambdaPrior::Gamma { .. })
                    .then(|| mean(&lambda_trace)),
                p_k_true: Some(posterior_k.get(&k).copied().unwrap_or(0.0)),
                posterior_k,
                k_trace: assign
                    .iter()
                    .map(|a| summary::n_clusters(a) as f64)
                    .collect(),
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
                &EmConfig {
                    restarts,
                    ..EmConfig::new(k, seed)
                },
            )?;
            let co = fit.coclustering();
            let hard = summary::coclustering(std::slice::from_ref(&fit.labels))?;
            let fitted = Fitted {
                labels: &fit.labels,
                betas: fit.betas.clone(),
                co,
                co_hard: Some(hard),
            };
            hard_outcome(fitted, &labels, &truth, &test, started)
        }
        Method::Trc => {
            let cfg = TrcConfig {
                k,
                lasso: LassoConfig {
                    l1: 0.5,
                    ..LassoConfig::default()
                },
                restarts,
                seed,
            };
            let fit = baselines::trc(train.stats(), &cfg)?;
            let co = summary::coclustering(std::slice::from_ref(&fit.labels))?;
            let fitted = Fitted {
                labels: &fit.labels,
                betas: fit.centers.clone(),
                co,
                co_hard: None,
            };
            hard_outcome(fitted, &labels, &truth, &test, started)
        }
        Method::KMeansRaw => {
            let trajs: Vec<_> = data.train.iter().map(|t| t.trajectory.clone()).collect();
            let fit = baselines::kmeans_raw(&trajs, k, 50, restarts, seed)?;
            let betas = baselines::cluster_coefficients(
                train.stats(),
                &fit.labels,
                k,
                &LassoConfig {
                    l1: 0.5,
                    ..LassoConfig::default()
                },
            )?;
            let co = summary::coclustering(std::slice::from_ref(&fit.labels))?;
            let fitted = Fitted {
                labels: &fit.labels,
                betas,
                co,
                co_hard: None,
            };
            hard_outcome(fitted, &labels, &truth, &test, started)
        }
    }
}

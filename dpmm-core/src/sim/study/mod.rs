//! The robot study of paper Section 5.1 as a library function, so the
//! example `examples/robot_behaviors.rs` (report and figures) and the test
//! `tests/study_quick.rs` (qualitative assertions) run the same code.
//!
//! [`run_study`] simulates one arena ([`super::RobotArena`]; by default the
//! paper's, [`ArenaConfig::paper`]) and [`run_studies`] several at once (the
//! example runs the paper's arena and the routed one of
//! [`StudyConfig::routed_contrast`] in one parallel pool, with a progress
//! callback). Each runs, on fresh data for every run (data seed `derive_seed(seed, [1, run, classes, steps])`):
//! - Fig. 3/4: the DPMM on 2, 3, 4, 5 classes at the longest length:
//!   co-clustering averaged over runs and the posterior of `K` pooled over runs;
//! - Fig. 5/6: DPMM, sparse EM, TRC and raw k-means on 5 classes at every
//!   length: co-clustering, test RMSE and adjusted Rand index;
//! - Table 1: per-class `||beta||_1` and `corr(beta, beta_true)` and test
//!   RMSE on 5 classes at the longest length, 12 features, lambda sampled
//!   and lambda = 0 (and the EM);
//! - Table 2: the same with the 90 extended features, lambda sampled, 0.01 and 0.
//!
//! The DPMM is [`SparseDpmm`](crate::sparse::SparseDpmm) run by the [`chain`](crate::chain) runner;
//! its summaries come from [`summary`](crate::summary): Dahl's point
//! clustering (for ARI and the per-class coefficients, matched to the true
//! classes by overlap), posterior-mean coefficients of each point cluster
//! (for test RMSE, the minimum over clusters of each test trajectory's RMSE).
//! Chain seeds are `derive_seed(seed, [2, run, classes, steps, features, cell])`.
//! Every cell keeps its per-run values (ARI, RMSE, `P(K = classes)`, the
//! block means of the co-clustering between true classes, the coefficient
//! recovery, the posterior mean of `lambda`) so reports can give a mean and
//! a spread over runs.

mod cells;

pub use cells::{Cell, Method, block_means, sd};

use super::{ArenaConfig, Behavior, FeatureSet, RobotArena, derive_seed, identifiability_share};
use crate::error::{DpmmError, Result};
use crate::sparse::{LambdaPrior, NewClusterScheme};
use nalgebra::DVector;
use std::sync::atomic::{AtomicUsize, Ordering};
use std::time::Instant;

/// Settings of the study.
#[derive(Debug, Clone, PartialEq)]
pub struct StudyConfig {
    /// Base seed (every other seed is derived from it).
    pub seed: u64,
    /// Independent runs (fresh data and chains) per cell; the paper uses 10.
    pub runs: usize,
    /// Burn-in sweeps of each DPMM chain (paper: 500).
    pub burn_in: usize,
    /// Kept sweeps of each DPMM chain (paper: 500).
    pub samples: usize,
    /// Burn-in and kept sweeps for the 90-feature runs (Table 2).
    pub sweeps_extended: (usize, usize),
    /// Training (and test) trajectories per behaviour (paper: 12).
    pub per_behavior: usize,
    /// Trajectory lengths in transitions (paper: 50, 100, 200).
    pub lengths: Vec<usize>,
    /// Class counts of Fig. 3/4 (paper: 2, 3, 4, 5).
    pub class_counts: Vec<usize>,
    /// New-cluster schemes the DPMM is run with in Figs. 3-6 and Table 1.
    pub schemes: Vec<NewClusterScheme>,
    /// Schemes for Table 2 (90 features; slower).
    pub schemes_extended: Vec<NewClusterScheme>,
    /// Restarts of EM, TRC's k-means and raw k-means.
    pub restarts: usize,
    /// The arena.
    pub arena: ArenaConfig,
}

/// The paper's Laplace scheme and the exact auxiliary scheme with 3 auxiliaries.
pub const BOTH_SCHEMES: [NewClusterScheme; 2] = [
    NewClusterScheme::PaperLaplace,
    NewClusterScheme::ExactAuxiliary { m_aux: 3 },
];

impl StudyConfig {
    /// The paper's settings: 10 runs, 500 burn-in + 500 kept sweeps (300 +
    /// 300 for the 90-feature runs), 12 trajectories per behaviour, lengths
    /// 50 / 100 / 200, 2-5 classes, both schemes everywhere.
    #[must_use]
    pub fn full(seed: u64) -> Self {
        Self {
            seed,
            runs: 10,
            burn_in: 500,
            samples: 500,
            sweeps_extended: (300, 300),
            per_behavior: 12,
            lengths: vec![50, 100, 200],
            class_counts: vec![2, 3, 4, 5],
            schemes: BOTH_SCHEMES.to_vec(),
            schemes_extended: BOTH_SCHEMES.to_vec(),
            restarts: 10,
            arena: ArenaConfig::paper(),
        }
    }

    /// The same settings on the routed arena of issue 4
    /// ([`ArenaConfig::routed`]) without Table 2 (the contrast the report
    /// shows beside the paper's arena).
    ///
    /// ```
    /// use dpmm_core::sim::study::StudyConfig;
    /// let c = StudyConfig::quick(1).routed_contrast();
    /// assert_eq!(c.arena.route_prob, 0.9);
    /// assert!(c.schemes_extended.is_empty());
    /// ```
    #[must_use]
    pub fn routed_contrast(&self) -> Self {
        Self {
            arena: ArenaConfig::routed(),
            schemes_extended: Vec::new(),
            ..self.clone()
        }
    }

    /// A CI-sized study (seconds): 1 run, 150 + 150 sweeps (30 + 30 with 90
    /// features, exact scheme only), all lengths and class counts.
    #[must_use]
    pub fn quick(seed: u64) -> Self {
        Self {
            runs: 1,
            burn_in: 150,
            samples: 150,
            sweeps_extended: (30, 30),
            schemes_extended: vec![NewClusterScheme::ExactAuxiliary { m_aux: 3 }],
            restarts: 5,
            ..Self::full(seed)
        }
    }

    fn validate(&self) -> Result<()> {
        if self.runs == 0 || self.samples == 0 || self.per_behavior < 2 {
            return Err(DpmmError::Config(
                "study: runs, samples must be >= 1 and per_behavior >= 2".into(),
            ));
        }
        if self.lengths.is_empty() || self.lengths.contains(&0) {
            return Err(DpmmError::Config(
                "study: lengths must be non-empty and > 0".into(),
            ));
        }
        if self.class_counts.iter().any(|&c| c == 0 || c > 5) {
            return Err(DpmmError::Config(
                "study: class counts must be in 1..=5".into(),
            ));
        }
        if self.schemes.is_empty() {
            return Err(DpmmError::Config("study: no DPMM scheme".into()));
        }
        Ok(())
    }

    /// The longest trajectory length (used by Fig. 3/4 and the tables).
    #[must_use]
    pub fn longest(&self) -> usize {
        self.lengths.iter().copied().max().unwrap_or(200)
    }
}

/// Everything the study measured.
#[derive(Debug, Clone)]
pub struct StudyResult {
    /// The settings.
    pub config: StudyConfig,
    /// Identifiability share of the five-class training trajectories per
    /// length, averaged over the runs' data sets.
    pub identifiability: Vec<(usize, f64)>,
    /// The same per run (one share per run's data set), per length.
    pub identifiability_runs: Vec<(usize, Vec<f64>)>,
    /// True coefficients of the five behaviours (12 features).
    pub truth: Vec<DVector<f64>>,
    /// Fig. 3/4 cells (DPMM, every class count, longest length).
    pub by_classes: Vec<Cell>,
    /// Fig. 5/6 cells (every method, 5 classes, every length).
    pub by_length: Vec<Cell>,
    /// Table 1 cells (12 features, 5 classes, longest length).
    pub table1: Vec<Cell>,
    /// Table 2 cells (90 features).
    pub table2: Vec<Cell>,
    /// Wall time in seconds (of all the studies run together by
    /// [`run_studies`]).
    pub seconds: f64,
}

/// One job: a method on a dataset shape; run `runs` times.
#[derive(Debug, Clone, Copy)]
struct Job {
    method: Method,
    classes: usize,
    steps: usize,
    features: FeatureSet,
    index: u64,
}

/// Run the study (see the module doc). Runs are parallel over the ambient
/// rayon pool; results do not depend on the number of threads. A method
/// that fails on a dataset (for example `lambda = 0`, a flat prior, on the
/// 90 features, 36 of which are identically zero because `h (1 - h) = 0`,
/// so the posterior is improper) does not stop the study: its cell records
/// the error ([`Cell::error`]) and the report shows it.
pub fn run_study(config: &StudyConfig) -> Result<StudyResult> {
    let mut out = run_studies(std::slice::from_ref(config), &|_, _| {})?;
    out.pop()
        .ok_or_else(|| DpmmError::Config("study: no result".into()))
}

/// The jobs of one study, in the order of [`run_study`]'s cells.
fn jobs_of(config: &StudyConfig) -> Vec<Job> {
    let longest = config.longest();
    let sampled = sampled_lambda();
    let mut jobs = Vec::new();
    let mut push = |method, classes, steps, features| {
        let index = jobs.len() as u64;
        jobs.push(Job {
            method,
            classes,
            steps,
            features,
            index,
        });
    };
    // Fig. 3/4 (the 5-class cell at the longest length is shared with Fig. 5/6).
    for &scheme in &config.schemes {
        for &c in &config.class_counts {
            if c != 5 {
                push(
                    Method::Dpmm {
                        scheme,
                        lambda: sampled,
                    },
                    c,
                    longest,
                    FeatureSet::Base12,
                );
            }
        }
        for &steps in &config.lengths {
            push(
                Method::Dpmm {
                    scheme,
                    lambda: sampled,
                },
                5,
                steps,
                FeatureSet::Base12,
            );
        }
        push(
            Method::Dpmm {
                scheme,
                lambda: LambdaPrior::Fixed(0.0),
            },
            5,
            longest,
            FeatureSet::Base12,
        );
    }
    for &steps in &config.lengths {
        for m in [Method::Em, Method::Trc, Method::KMeansRaw] {
            push(m, 5, steps, FeatureSet::Base12);
        }
    }
    for &scheme in &config.schemes_extended {
        for lambda in [sampled, LambdaPrior::Fixed(0.01), LambdaPrior::Fixed(0.0)] {
            push(
                Method::Dpmm { scheme, lambda },
                5,
                longest,
                FeatureSet::Extended90,
            );
        }
    }
    jobs
}

/// The Gamma(1, 0.1) prior on `lambda2` of every "lambda sampled" cell.
fn sampled_lambda() -> LambdaPrior {
    LambdaPrior::Gamma {
        shape: 1.0,
        rate: 0.1,
    }
}

/// A rough relative cost of one run of `job`, to start the slow runs first
/// (a DPMM sweep costs about `m p^3` and is run `sweeps` times).
fn cost(job: &Job, config: &StudyConfig) -> f64 {
    let p = job.features.len() as f64;
    let m = (job.classes * config.per_behavior) as f64;
    match job.method {
        Method::Dpmm { .. } => {
            let (b, k) = if job.features == FeatureSet::Extended90 {
                config.sweeps_extended
            } else {
                (config.burn_in, config.samples)
            };
            (b + k) as f64 * m * p.powi(3)
        }
        _ => m * p.powi(3) * 50.0,
    }
}

/// Run several studies (for example the paper's arena and the routed one)
/// with all their runs in one parallel pool, calling `progress(done, total)`
/// after each run (from the worker threads). Results are in the order of
/// `configs` and do not depend on the number of threads.
pub fn run_studies(
    configs: &[StudyConfig],
    progress: &(dyn Fn(usize, usize) + Sync),
) -> Result<Vec<StudyResult>> {
    for c in configs {
        c.validate()?;
    }
    let start = Instant::now();
    let arenas = configs
        .iter()
        .map(|c| RobotArena::new(c.arena.clone()))
        .collect::<Result<Vec<_>>>()?;
    let jobs: Vec<Vec<Job>> = configs.iter().map(jobs_of).collect();
    // Every (study, job, run) triple, the slowest first.
    let mut triples: Vec<(usize, usize, usize)> = Vec::new();
    for (s, (config, js)) in configs.iter().zip(&jobs).enumerate() {
        for j in 0..js.len() {
            for r in 0..config.runs {
                triples.push((s, j, r));
            }
        }
    }
    triples.sort_by(|a, b| {
        let ca = cost(&jobs[a.0][a.1], &configs[a.0]);
        let cb = cost(&jobs[b.0][b.1], &configs[b.0]);
        cb.total_cmp(&ca).then(a.cmp(b))
    });
    let total = triples.len();
    let done = AtomicUsize::new(0);
    // A shared queue in that order, one worker per thread of the pool: the
    // longest runs start first (rayon's splitting of a `par_iter` would
    // give each thread a contiguous half and leave the slow head of one
    // half to run last, alone). Results go to their triple's slot, so they
    // do not depend on the order in which runs finish.
    let next = AtomicUsize::new(0);
    let slots: Vec<std::sync::Mutex<Option<Result<cells::RunOutcome>>>> =
        (0..total).map(|_| std::sync::Mutex::new(None)).collect();
    rayon::broadcast(|_| {
        loop {
            let t = next.fetch_add(1, Ordering::Relaxed);
            let Some(&(s, j, r)) = triples.get(t) else {
                break;
            };
            let out = run_one(&configs[s], &arenas[s], &jobs[s][j], r);
            if let Ok(mut slot) = slots[t].lock() {
                *slot = Some(out);
            }
            progress(done.fetch_add(1, Ordering::Relaxed) + 1, total);
        }
    });
    let outcomes: Vec<Result<cells::RunOutcome>> = slots
        .into_iter()
        .map(|m| {
            m.into_inner().ok().flatten().unwrap_or_else(|| {
                Err(DpmmError::Config(
                    "a run of the study did not finish".into(),
                ))
            })
        })
        .collect();
    let mut per_job: Vec<Vec<Vec<Option<Result<cells::RunOutcome>>>>> = configs
        .iter()
        .zip(&jobs)
        .map(|(c, js)| {
            js.iter()
                .map(|_| (0..c.runs).map(|_| None).collect())
                .collect()
        })
        .collect();
    for (&(s, j, r), o) in triples.iter().zip(outcomes) {
        per_job[s][j][r] = Some(o);
    }
    let mut results = Vec::with_capacity(configs.len());
    for (s, config) in configs.iter().enumerate() {
        let outs: Vec<Vec<Result<cells::RunOutcome>>> = std::mem::take(&mut per_job[s])
            .into_iter()
            .map(|runs| runs.into_iter().flatten().collect())
            .collect();
        let mut r = assemble(config, &arenas[s], &jobs[s], outs)?;
        r.seconds = start.elapsed().as_secs_f64();
        results.push(r);
    }
    Ok(results)
}

/// Run `r` of `job`: fresh data (seed `derive_seed(seed, [1, r, classes,
/// steps])`), then the method (chain seed `derive_seed(seed, [2, r,
/// classes, steps, p, job index])`).
fn run_one(
    config: &StudyConfig,
    arena: &RobotArena,
    job: &Job,
    r: usize,
) -> Result<cells::RunOutcome> {
    let data_seed = derive_seed(
        config.seed,
        &[1, r as u64, job.classes as u64, job.steps as u64],
    );
    let data = arena.generate(
        &Behavior::ALL[..job.classes],
        config.per_behavior,
        job.steps,
        data_seed,
    )?;
    let chain_seed = derive_seed(
        config.seed,
        &[
            2,
            r as u64,
            job.classes as u64,
            job.steps as u64,
            job.features.len() as u64,
            job.index,
        ],
    );
    let sweeps = if job.features == FeatureSet::Extended90 {
        config.sweeps_extended
    } else {
        (config.burn_in, config.samples)
    };
    cells::run_once(
        arena,
        &data,
        job.method,
        job.features,
        sweeps,
        config.restarts,
        chain_seed,
    )
}

/// The cells of one study from its runs' outcomes (`per_job[j]` holds the
/// runs of `jobs[j]`).
fn assemble(
    config: &StudyConfig,
    arena: &RobotArena,
    jobs: &[Job],
    per_job: Vec<Vec<Result<cells::RunOutcome>>>,
) -> Result<StudyResult> {
    let longest = config.longest();
    let mut result = StudyResult {
        config: config.clone(),
        identifiability: Vec::new(),
        identifiability_runs: Vec::new(),
        truth: Behavior::ALL
            .iter()
            .map(|&b| arena.coefficients(b, FeatureSet::Base12))
            .collect(),
        by_classes: Vec::new(),
        by_length: Vec::new(),
        table1: Vec::new(),
        table2: Vec::new(),
        seconds: 0.0,
    };
    for &steps in &config.lengths {
        let mut shares = Vec::with_capacity(config.runs);
        for r in 0..config.runs {
            let data = arena.generate(
                &Behavior::ALL,
                config.per_behavior,
                steps,
                derive_seed(config.seed, &[1, r as u64, 5, steps as u64]),
            )?;
            shares.push(identifiability_share(arena, &data.train)?);
        }
        result
            .identifiability
            .push((steps, shares.iter().sum::<f64>() / shares.len() as f64));
        result.identifiability_runs.push((steps, shares));
    }
    for (job, outs) in jobs.iter().zip(per_job) {
        let cell = Cell::aggregate(job.method, job.classes, job.steps, job.features, outs)?;
        let is_dpmm_sampled = matches!(
            job.method,
            Method::Dpmm {
                lambda: LambdaPrior::Gamma { .. },
                ..
            }
        );
        if job.features == FeatureSet::Extended90 {
            result.table2.push(cell);
            continue;
        }
        if job.classes == 5
            && job.steps == longest
            && matches!(job.method, Method::Em | Method::Dpmm { .. })
        {
            result.table1.push(cell.clone());
        }
        if is_dpmm_sampled && job.steps == longest {
            result.by_classes.push(cell.clone());
        }
        if job.classes == 5
            && !matches!(
                job.method,
                Method::Dpmm {
                    lambda: LambdaPrior::Fixed(_),
                    ..
                }
            )
        {
            result.by_length.push(cell);
        }
    }
    result
        .by_classes
        .sort_by_key(|c| (c.method.name(), c.classes));
    Ok(result)
}

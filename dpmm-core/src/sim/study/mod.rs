//! The robot study of paper Section 5.1 as a library function, so the
//! example `examples/robot_behaviors.rs` (report and figures) and the test
//! `tests/study_quick.rs` (qualitative assertions) run the same code.
//!
//! [`run_study`] simulates the arena ([`super::RobotArena`]) and runs, on
//! fresh data for every run (data seed `derive_seed(seed, [1, run, classes, steps])`):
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

mod cells;

pub use cells::{Cell, Method};

use super::{ArenaConfig, Behavior, FeatureSet, RobotArena, derive_seed, identifiability_share};
use crate::error::{DpmmError, Result};
use crate::sparse::{LambdaPrior, NewClusterScheme};
use nalgebra::DVector;
use rayon::prelude::*;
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
            arena: ArenaConfig::default(),
        }
    }

    /// A CI-sized study (well under a minute): 1 run, 150 + 150 sweeps
    /// (60 + 60 with 90 features, exact scheme only), all lengths and class counts.
    #[must_use]
    pub fn quick(seed: u64) -> Self {
        Self {
            runs: 1,
            burn_in: 150,
            samples: 150,
            sweeps_extended: (60, 60),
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
    /// Identifiability share of the training trajectories per length, from
    /// the data of run 0 with five classes.
    pub identifiability: Vec<(usize, f64)>,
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
    /// Wall time in seconds.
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
    config.validate()?;
    let start = Instant::now();
    let arena = RobotArena::new(config.arena.clone())?;
    let longest = config.longest();
    let sampled = LambdaPrior::Gamma {
        shape: 1.0,
        rate: 0.1,
    };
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
    // Every (job, run) pair in parallel.
    let pairs: Vec<(usize, usize)> = (0..jobs.len())
        .flat_map(|j| (0..config.runs).map(move |r| (j, r)))
        .collect();
    let outcomes: Vec<Result<cells::RunOutcome>> = pairs
        .par_iter()
        .map(|&(j, r)| {
            let job = jobs[j];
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
                &arena,
                &data,
                job.method,
                job.features,
                sweeps,
                config.restarts,
                chain_seed,
            )
        })
        .collect();
    let mut per_job: Vec<Vec<Result<cells::RunOutcome>>> =
        (0..jobs.len()).map(|_| Vec::new()).collect();
    for (&(j, _), o) in pairs.iter().zip(outcomes) {
        per_job[j].push(o);
    }
    let mut result = StudyResult {
        config: config.clone(),
        identifiability: Vec::new(),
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
        let data = arena.generate(
            &Behavior::ALL,
            config.per_behavior,
            steps,
            derive_seed(config.seed, &[1, 0, 5, steps as u64]),
        )?;
        result
            .identifiability
            .push((steps, identifiability_share(&arena, &data.train)?));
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
    result.seconds = start.elapsed().as_secs_f64();
    Ok(result)
}

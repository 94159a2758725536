//! Chains: seeds, burn-in, thinning, parallel chains with independent streams,
//! progress callbacks, draws handed to a sink as they come, cancellation and
//! resumption.
//!
//! A run is set up with a [`ChainConfig`] (builder style) and a [`Runner`]
//! over any [`Model`]. Chains run in parallel on the ambient rayon pool (run
//! inside `ThreadPool::install` to choose the thread count). Sweep `s` of chain
//! `c` draws from its own stream [`stream`]`(seed, c, s)` (see [`seed`] for the
//! derivation), so
//!
//! - the draws are identical for the same seed whatever the number of threads;
//! - a run stopped after any sweep and resumed from its states
//!   ([`Runner::resume`]) gives exactly the draws of an uninterrupted run.
//!
//! Sweep numbering: sweeps are numbered from 1; the first `burn_in` are
//! discarded; after them every `thin`-th sweep is kept, so a complete run
//! makes `burn_in + samples * thin` sweeps and keeps `samples` draws per chain.
//!
//! ```
//! use dpmm_core::chain::{ChainConfig, Runner, VecSink};
//! use dpmm_core::model::{Draw, Model, PlanStep};
//! use rand::{Rng, RngExt};
//!
//! /// A random walk on the integers with reflecting walls: a toy Markov chain.
//! struct Walk;
//! impl Model for Walk {
//!     type State = i64;
//!     fn init<R: Rng + ?Sized>(&self, _: &mut R) -> dpmm_core::Result<i64> { Ok(0) }
//!     fn sweep<R: Rng + ?Sized>(&self, s: &mut i64, rng: &mut R) -> dpmm_core::Result<()> {
//!         *s = (*s + if rng.random_bool(0.5) { 1 } else { -1 }).clamp(-3, 3);
//!         Ok(())
//!     }
//!     fn log_joint(&self, _: &i64) -> f64 { 0.0 }
//!     fn scalar_names(&self) -> Vec<String> { vec!["x".into()] }
//!     fn record(&self, s: &i64) -> Draw { Draw { scalars: vec![*s as f64], ..Draw::default() } }
//!     fn plan(&self) -> &[PlanStep] { &[] }
//! }
//!
//! let config = ChainConfig::new().samples(50).burn_in(10).thin(2).chains(3).seed(1);
//! let sink = VecSink::new();
//! let out = Runner::new(&Walk, config).run(&sink).unwrap();
//! assert!(out.is_complete());
//! let draws = sink.into_chains();
//! assert_eq!(draws.len(), 3);
//! assert_eq!(draws[0].len(), 50);
//! assert_eq!(out.chains[0].completed_sweeps, 10 + 50 * 2);
//! ```

pub mod seed;
mod sink;

pub use seed::{derive_seed, splitmix64, stream};
pub use sink::{CsvDrawWriter, CsvLayout, DrawEvent, DrawSink, NullSink, RunInfo, VecSink};

use crate::error::DpmmError;
use crate::model::Model;
use rayon::prelude::*;
use std::sync::Arc;
use std::sync::atomic::{AtomicBool, Ordering};

/// Settings of a run: kept draws, burn-in, thinning, number of chains, seed.
///
/// ```
/// use dpmm_core::chain::ChainConfig;
/// let c = ChainConfig::new().samples(500).burn_in(500).thin(2).chains(4).seed(42);
/// assert_eq!(c.total_sweeps(), 500 + 500 * 2);
/// assert_eq!(c.kept_index(500), None);          // last burn-in sweep
/// assert_eq!(c.kept_index(502), Some(0));       // first kept draw
/// assert_eq!(c.kept_index(1500), Some(499));    // last one
/// ```
#[derive(Debug, Clone, Copy, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
pub struct ChainConfig {
    /// Kept draws per chain.
    pub samples: usize,
    /// Discarded initial sweeps.
    pub burn_in: usize,
    /// Keep every `thin`-th sweep after burn-in (`>= 1`).
    pub thin: usize,
    /// Number of chains (`>= 1`).
    pub chains: usize,
    /// Master seed.
    pub seed: u64,
}

impl Default for ChainConfig {
    /// 1000 draws after 1000 burn-in sweeps, no thinning, 4 chains, seed 0.
    fn default() -> Self {
        Self {
            samples: 1000,
            burn_in: 1000,
            thin: 1,
            chains: 4,
            seed: 0,
        }
    }
}

impl ChainConfig {
    /// The defaults (see [`Default`]).
    #[must_use]
    pub fn new() -> Self {
        Self::default()
    }
    /// Set the number of kept draws per chain.
    #[must_use]
    pub fn samples(mut self, samples: usize) -> Self {
        self.samples = samples;
        self
    }
    /// Set the number of burn-in sweeps.
    #[must_use]
    pub fn burn_in(mut self, burn_in: usize) -> Self {
        self.burn_in = burn_in;
        self
    }
    /// Set the thinning interval.
    #[must_use]
    pub fn thin(mut self, thin: usize) -> Self {
        self.thin = thin;
        self
    }
    /// Set the number of chains.
    #[must_use]
    pub fn chains(mut self, chains: usize) -> Self {
        self.chains = chains;
        self
    }
    /// Set the master seed.
    #[must_use]
    pub fn seed(mut self, seed: u64) -> Self {
        self.seed = seed;
        self
    }

    /// Sweeps of a complete chain: `burn_in + samples * thin`.
    #[must_use]
    pub fn total_sweeps(&self) -> usize {
        self.burn_in + self.samples * self.thin
    }

    /// The kept-draw index produced by sweep `sweep` (1-based), if it is kept.
    #[must_use]
    pub fn kept_index(&self, sweep: usize) -> Option<usize> {
        if sweep <= self.burn_in || self.thin == 0 || sweep > self.total_sweeps() {
            return None;
        }
        let after = sweep - self.burn_in;
        after
            .is_multiple_of(self.thin)
            .then(|| after / self.thin - 1)
    }

    /// Check that `thin >= 1` and `chains >= 1`.
    pub fn validate(&self) -> crate::Result<()> {
        if self.thin == 0 {
            return Err(DpmmError::Config("thin must be at least 1".into()));
        }
        if self.chains == 0 {
            return Err(DpmmError::Config("at least one chain is needed".into()));
        }
        Ok(())
    }
}

/// Where a chain is, passed to the progress callback after every sweep.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Progress {
    /// Chain index.
    pub chain: usize,
    /// Sweeps completed by this chain (burn-in included).
    pub sweep: usize,
    /// Sweeps of a complete chain.
    pub total: usize,
}

/// A chain's state after `completed_sweeps` sweeps: where a resumed run starts.
#[derive(Debug, Clone, PartialEq)]
pub struct Resume<S> {
    /// The state after the last completed sweep.
    pub state: S,
    /// Number of sweeps already made (burn-in included).
    pub completed_sweeps: usize,
}

/// The end of one chain.
#[derive(Debug, Clone, PartialEq)]
pub struct ChainOutput<S> {
    /// Chain index.
    pub chain: usize,
    /// The last state.
    pub state: S,
    /// Sweeps made in total (including those of the run this one resumed).
    pub completed_sweeps: usize,
    /// Draws handed to the sink in this run.
    pub kept_this_run: usize,
    /// Whether the chain stopped early through the cancellation flag.
    pub cancelled: bool,
}

/// The end of a run: one [`ChainOutput`] per chain, in chain order.
#[derive(Debug, Clone, PartialEq)]
pub struct RunOutput<S> {
    /// The chains, in order.
    pub chains: Vec<ChainOutput<S>>,
    /// Sweeps of a complete chain.
    pub total_sweeps: usize,
}

impl<S: Clone> RunOutput<S> {
    /// Whether every chain made all its sweeps.
    #[must_use]
    pub fn is_complete(&self) -> bool {
        self.chains
            .iter()
            .all(|c| c.completed_sweeps >= self.total_sweeps)
    }
    /// Whether the cancellation flag stopped any chain.
    #[must_use]
    pub fn was_cancelled(&self) -> bool {
        self.chains.iter().any(|c| c.cancelled)
    }
    /// Where each chain stands, to continue with [`Runner::resume`].
    #[must_use]
    pub fn resume_points(&self) -> Vec<Resume<S>> {
        self.chains
            .iter()
            .map(|c| Resume {
                state: c.state.clone(),
                completed_sweeps: c.completed_sweeps,
            })
            .collect()
    }
}

/// A failed run: what failed, in which chain and at which sweep.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[non_exhaustive]
pub enum ChainError {
    /// The settings are inconsistent.
    #[error("chain settings: {0}")]
    Config(DpmmError),
    /// [`Model::init`] failed.
    #[error("chain {chain}: initialisation failed: {source}")]
    Init {
        /// Chain index.
        chain: usize,
        /// The model's error.
        source: DpmmError,
    },
    /// [`Model::sweep`] failed, or a recorded scalar is not finite.
    #[error("chain {chain}, sweep {sweep}: {source}")]
    Sweep {
        /// Chain index.
        chain: usize,
        /// Sweep number (1-based, burn-in included).
        sweep: usize,
        /// The model's error.
        source: DpmmError,
    },
    /// The sink rejected a draw or failed to start or finish.
    #[error("draw sink (chain {chain:?}, sweep {sweep:?}): {source}")]
    Sink {
        /// Chain index, when tied to a draw.
        chain: Option<usize>,
        /// Sweep number, when tied to a draw.
        sweep: Option<usize>,
        /// The sink's error.
        source: DpmmError,
    },
}

impl ChainError {
    /// The underlying error, without the chain context.
    #[must_use]
    pub fn inner(&self) -> &DpmmError {
        match self {
            ChainError::Config(e) => e,
            ChainError::Init { source, .. }
            | ChainError::Sweep { source, .. }
            | ChainError::Sink { source, .. } => source,
        }
    }
}

type ProgressFn<'a> = dyn Fn(Progress) + Sync + 'a;

/// Runs chains of a [`Model`] (see the module doc for an example).
pub struct Runner<'a, M: Model> {
    model: &'a M,
    config: ChainConfig,
    progress: Option<Box<ProgressFn<'a>>>,
    cancel: Option<Arc<AtomicBool>>,
    resume: Option<Vec<Resume<M::State>>>,
}

impl<M: Model> std::fmt::Debug for Runner<'_, M> {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("Runner")
            .field("config", &self.config)
            .field("progress", &self.progress.is_some())
            .field("cancel", &self.cancel)
            .field("resume", &self.resume.as_ref().map(Vec::len))
            .finish()
    }
}

impl<'a, M: Model> Runner<'a, M> {
    /// A runner of `config` over `model`.
    #[must_use]
    pub fn new(model: &'a M, config: ChainConfig) -> Self {
        Self {
            model,
            config,
            progress: None,
            cancel: None,
            resume: None,
        }
    }

    /// Call `f` after every sweep of every chain (from the worker threads;
    /// keep it cheap, for example an atomic counter or a progress bar tick).
    #[must_use]
    pub fn progress(mut self, f: impl Fn(Progress) + Sync + 'a) -> Self {
        self.progress = Some(Box::new(f));
        self
    }

    /// Stop every chain before its next sweep once `flag` is true (set it from
    /// a Ctrl-C handler). The run then returns `Ok`, with
    /// [`RunOutput::was_cancelled`] true, every draw made so far in the sink,
    /// and [`RunOutput::resume_points`] to continue later.
    #[must_use]
    pub fn cancel_flag(mut self, flag: Arc<AtomicBool>) -> Self {
        self.cancel = Some(flag);
        self
    }

    /// Continue chains from earlier states instead of [`Model::init`]: one
    /// point per chain, in chain order. Sweeps `completed_sweeps + 1 ..` use
    /// the same streams as an uninterrupted run, so the draws are identical.
    #[must_use]
    pub fn resume(mut self, points: Vec<Resume<M::State>>) -> Self {
        self.resume = Some(points);
        self
    }

    /// Run the chains, handing kept draws to `sink` as they come.
    pub fn run<S: DrawSink>(self, sink: &S) -> Result<RunOutput<M::State>, ChainError> {
        let config = self.config;
        config.validate().map_err(ChainError::Config)?;
        let starts: Vec<Option<Resume<M::State>>> = match self.resume {
            Some(points) => {
                if points.len() != config.chains {
                    return Err(ChainError::Config(DpmmError::Config(format!(
                        "{} resume points for {} chains",
                        points.len(),
                        config.chains
                    ))));
                }
                points.into_iter().map(Some).collect()
            }
            None => (0..config.chains).map(|_| None).collect(),
        };
        let resumed = starts.iter().any(Option::is_some);
        sink.start(&RunInfo {
            scalar_names: self.model.scalar_names(),
            chains: config.chains,
            samples: config.samples,
            resumed,
        })
        .map_err(|source| ChainError::Sink {
            chain: None,
            sweep: None,
            source,
        })?;

        let abort = AtomicBool::new(false);
        let job = ChainJob {
            model: self.model,
            config,
            progress: self.progress.as_deref(),
            cancel: self.cancel.as_deref(),
            abort: &abort,
            sink,
        };
        let results: Vec<Result<ChainOutput<M::State>, ChainError>> = starts
            .into_par_iter()
            .enumerate()
            .map(|(chain, start)| {
                let r = job.run(chain, start);
                if r.is_err() {
                    abort.store(true, Ordering::Relaxed);
                }
                r
            })
            .collect();
        let finished = sink.finish().map_err(|source| ChainError::Sink {
            chain: None,
            sweep: None,
            source,
        });
        let mut chains = Vec::with_capacity(results.len());
        for r in results {
            chains.push(r?);
        }
        finished?;
        Ok(RunOutput {
            chains,
            total_sweeps: config.total_sweeps(),
        })
    }
}

/// What every chain of a run shares.
struct ChainJob<'r, 'a, M: Model, S> {
    model: &'a M,
    config: ChainConfig,
    progress: Option<&'r ProgressFn<'a>>,
    cancel: Option<&'r AtomicBool>,
    abort: &'r AtomicBool,
    sink: &'r S,
}

impl<M: Model, S: DrawSink> ChainJob<'_, '_, M, S> {
    fn run(
        &self,
        chain: usize,
        start: Option<Resume<M::State>>,
    ) -> Result<ChainOutput<M::State>, ChainError> {
        let (mut state, done) = match start {
            Some(r) => (r.state, r.completed_sweeps),
            None => {
                let mut rng = stream(self.config.seed, chain, 0);
                let s = self
                    .model
                    .init(&mut rng)
                    .map_err(|source| ChainError::Init { chain, source })?;
                (s, 0)
            }
        };
        let total = self.config.total_sweeps();
        let names = self.model.scalar_names();
        let (mut completed, mut kept, mut cancelled) = (done, 0, false);
        for sweep in done + 1..=total {
            if self.cancel.is_some_and(|c| c.load(Ordering::Relaxed)) {
                cancelled = true;
                break;
            }
            if self.abort.load(Ordering::Relaxed) {
                break;
            }
            let mut rng = stream(self.config.seed, chain, sweep);
            self.model
                .sweep(&mut state, &mut rng)
                .map_err(|source| ChainError::Sweep {
                    chain,
                    sweep,
                    source,
                })?;
            completed = sweep;
            if let Some(index) = self.config.kept_index(sweep) {
                let draw = self.model.record(&state);
                if let Some((i, v)) = draw
                    .scalars
                    .iter()
                    .enumerate()
                    .find(|(_, v)| !v.is_finite())
                {
                    let name = names.get(i).map_or("?", String::as_str);
                    return Err(ChainError::Sweep {
                        chain,
                        sweep,
                        source: DpmmError::Numerical {
                            context: format!("recorded scalar {name} = {v}"),
                        },
                    });
                }
                self.sink
                    .draw(DrawEvent {
                        chain,
                        index,
                        sweep,
                        draw: &draw,
                    })
                    .map_err(|source| ChainError::Sink {
                        chain: Some(chain),
                        sweep: Some(sweep),
                        source,
                    })?;
                kept += 1;
            }
            if let Some(p) = self.progress {
                p(Progress {
                    chain,
                    sweep,
                    total,
                });
            }
        }
        Ok(ChainOutput {
            chain,
            state,
            completed_sweeps: completed,
            kept_this_run: kept,
            cancelled,
        })
    }
}

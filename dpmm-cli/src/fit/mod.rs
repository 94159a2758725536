//! `dpmm fit`: read the input, run parallel chains that write as they go,
//! then write the summaries and plots.
//!
//! Files in the run directory: `run.json` (settings, for `--resume`),
//! `chains/` (per-chain draws and checkpoints, see [`runner`]), and when the
//! chains stop: `draws.csv`, `coclustering.csv`, `summary.json`, `model.json`
//! and the PNG plots. After Ctrl-C every file is valid (the summary says
//! `"completed": false`) and `dpmm fit --resume DIR` continues the chains.

pub mod convergence;
pub mod data;
pub mod lock;
pub mod lossless;
pub mod output;
pub mod runner;
pub mod sampler;
pub mod settings;

use crate::cli::FitArgs;
use crate::error::{CliError, CliResult};
use data::Transform;
use dpmm::model::Init;
use dpmm::sparse::SparseDpmm;
use runner::{Columns, Outcome, Shared};
use settings::{InitArg, RunSettings};
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicBool, AtomicU64, Ordering};
use std::sync::{Arc, OnceLock};
use std::time::{Duration, Instant};

/// Set by Ctrl-C (the handler is installed once per process). Each run
/// forwards it into its own stop flag, so runs in one process (the tests)
/// do not stop each other.
fn ctrl_c() -> &'static Arc<AtomicBool> {
    static FLAG: OnceLock<Arc<AtomicBool>> = OnceLock::new();
    FLAG.get_or_init(|| {
        let flag = Arc::new(AtomicBool::new(false));
        let f = Arc::clone(&flag);
        // If a handler cannot be installed, Ctrl-C just kills the process;
        // the checkpoints still allow a resume from the last second.
        let _ = ctrlc::set_handler(move || f.store(true, Ordering::SeqCst));
        flag
    })
}

/// Flags `--resume` accepts besides itself: they do not change the run.
const RESUME_FLAGS: &[&str] = &["resume", "quiet", "checkpoint_every"];

/// A run's stop flag: raised by Ctrl-C or by an error in a chain.
pub struct Stop {
    flag: AtomicBool,
}

impl Stop {
    fn new() -> Self {
        Self {
            flag: AtomicBool::new(false),
        }
    }
    /// Whether the run should stop (this run's flag or Ctrl-C).
    pub fn raised(&self) -> bool {
        if ctrl_c().load(Ordering::Relaxed) {
            self.flag.store(true, Ordering::Relaxed);
        }
        self.flag.load(Ordering::Relaxed)
    }
}

/// Wall time of a run's phases.
#[derive(Debug)]
pub struct Timer {
    started: Instant,
    last: Instant,
    /// `(phase, seconds)` in order.
    pub phases: Vec<(&'static str, f64)>,
}

impl Timer {
    fn new() -> Self {
        let now = Instant::now();
        Self {
            started: now,
            last: now,
            phases: Vec::new(),
        }
    }
    /// The phase `name` ended now.
    pub fn mark(&mut self, name: &'static str) {
        let now = Instant::now();
        self.phases
            .push((name, now.duration_since(self.last).as_secs_f64()));
        self.last = now;
    }
    /// Seconds since the command started.
    #[must_use]
    pub fn total(&self) -> f64 {
        self.started.elapsed().as_secs_f64()
    }
}

/// The input read, checked and turned into a sampler: what `fit` and
/// `check` share, so `check` accepts exactly the files `fit` accepts.
pub struct Prepared {
    /// The loaded input.
    pub loaded: data::Loaded,
    /// How it was turned into linear systems.
    pub transform: Transform,
    /// The sampler.
    pub model: SparseDpmm,
}

/// Read `input` and build the sampler, checking everything `fit` checks
/// before it touches an output directory.
pub fn prepare(
    input: &Path,
    mut transform: Transform,
    normalize: bool,
    config: impl FnOnce(&data::Loaded) -> CliResult<dpmm::sparse::SparseDpmmConfig>,
    quiet: bool,
) -> CliResult<Prepared> {
    let mut loaded = data::load(input, &mut transform, normalize, quiet)?;
    let config = config(&loaded)?;
    // Setting up the sampler: the factors of every trajectory, counted as
    // they are built (from the worker threads).
    let n = loaded.names.len() as u64;
    let bar = crate::progress::Phase::new("setup", n, "trajectories", quiet);
    let progress = |done: usize| bar.set(done as u64);
    let model =
        SparseDpmm::with_progress(loaded.take_dataset()?, config, &progress).map_err(|e| {
            CliError::library(
                format!("{}: setting up the sampler", crate::input::shown(input)),
                e,
            )
        })?;
    bar.finish();
    Ok(Prepared {
        loaded,
        transform,
        model,
    })
}

/// `--resume` takes the run's settings from `run.json`: any other flag given
/// with it is an error (it would be ignored).
fn reject_flags_with_resume(args: &FitArgs) -> CliResult<()> {
    let bad: Vec<String> = args
        .given
        .iter()
        .filter(|id| !RESUME_FLAGS.contains(&id.as_str()))
        .map(|id| {
            if id == "input" {
                "INPUT".to_string()
            } else {
                format!("--{}", id.replace('_', "-"))
            }
        })
        .collect();
    if bad.is_empty() {
        Ok(())
    } else {
        Err(CliError::Usage(format!(
            "{} cannot be given with --resume: a resumed run keeps the settings in its run.json (start a new run with --out to change them)",
            bad.join(", ")
        )))
    }
}

/// Run `dpmm fit`.
pub fn run(args: &FitArgs) -> CliResult<()> {
    let mut timer = Timer::new();
    ctrl_c(); // install the handler
    let (dir, settings, resume) = match &args.resume {
        Some(dir) => {
            reject_flags_with_resume(args)?;
            let run_json = dir.join("run.json");
            let bytes = std::fs::read(&run_json).map_err(|e| {
                CliError::io(
                    &run_json,
                    format!("{e} (is {} a dpmm fit directory?)", dir.display()),
                )
            })?;
            let s: RunSettings = serde_json::from_slice(&bytes)
                .map_err(|e| CliError::io(&run_json, format!("corrupt run settings: {e}")))?;
            if s.chains == 0 || s.chains > settings::MAX_CHAINS {
                return Err(CliError::io(&run_json, "corrupt run settings: chains"));
            }
            settings::check_counts(s.samples, s.burn_in, s.thin, s.chains)?;
            if settings::fingerprint(&s.input)? != s.input_fingerprint {
                return Err(CliError::Usage(format!(
                    "{} changed since the run in {} started; start a new run instead",
                    s.input.display(),
                    dir.display()
                )));
            }
            (dir.clone(), s, true)
        }
        None => {
            let input = args
                .input
                .clone()
                .ok_or_else(|| CliError::Usage("INPUT is required without --resume".into()))?;
            let dir = args
                .out
                .clone()
                .ok_or_else(|| CliError::Usage("--out is required without --resume".into()))?;
            let s = RunSettings::from_args(args, &input)?;
            (dir, s, false)
        }
    };

    // Read and check everything before touching the output directory.
    let transform = Transform {
        format: settings.format,
        features: settings.features.clone(),
        normalization: None,
        dt: settings.dt,
    };
    let prepared = prepare(
        &settings.input,
        transform,
        settings.normalize,
        |loaded| {
            let init = match &settings.init {
                InitArg::Singletons => Init::Singletons,
                InitArg::One => Init::OneCluster,
                InitArg::Labels(p) => Init::Labels(data::labels_for(p, &loaded.names)?),
            };
            if let Some(p) = &settings.labels {
                data::labels_for(p, &loaded.names)?;
            }
            Ok(settings.config(init))
        },
        args.quiet,
    )?;
    let Prepared {
        loaded,
        transform,
        mut model,
    } = prepared;
    if let Some((shape, scale)) = settings.cluster_noise {
        model = model
            .with_cluster_noise(shape, scale)
            .map_err(|e| CliError::library("--noise per-cluster", e))?;
    }
    let model = sampler::FitModel::new(model, &settings).map_err(|e| {
        CliError::library(
            format!(
                "{}: setting up the sampler",
                crate::input::shown(&settings.input)
            ),
            e,
        )
    })?;
    timer.mark("reading");
    let _lock = if resume {
        lock::acquire(&dir)?
    } else {
        prepare_dir(&dir, args.force)?
    };
    if !resume {
        let json = serde_json::to_vec_pretty(&settings).map_err(|e| CliError::io(&dir, e))?;
        runner::write_atomic(&dir.join("run.json"), &json)?;
    }

    let stop = Stop::new();
    let secs = args.checkpoint_every;
    let every = Duration::from_secs_f64(if secs.is_finite() {
        secs.clamp(0.001, 3600.0)
    } else {
        1.0
    });
    let outcome = run_chains(
        &model,
        &settings,
        &dir,
        &stop,
        resume,
        (args.quiet, every, args.interrupt_after_sweeps),
    )?;
    timer.mark("sampling");
    let completed = outcome.iter().all(|o| *o == Outcome::Finished);
    if completed && args.interrupt_after_sampling {
        stop.flag.store(true, Ordering::SeqCst);
    }
    let finished = output::finish(&mut output::Finish {
        dir: &dir,
        settings: &settings,
        model: model.sparse(),
        loaded: &loaded,
        transform: &transform,
        completed,
        resumed: resume,
        timer: &mut timer,
        // After a complete sampling run, Ctrl-C stops the summaries too; an
        // interrupted run still writes its (partial) summary.
        stop: &|| completed && stop.raised(),
        quiet: args.quiet,
    })?;
    if completed && finished {
        convergence::warn(&dir);
        if !args.quiet {
            eprintln!("wrote {}", dir.display());
        }
        Ok(())
    } else {
        Err(CliError::Interrupted {
            dir: dir.display().to_string(),
        })
    }
}

/// Create the run directory and lock it; refuse a directory that is not
/// empty unless `force` (then only `chains/` of an earlier run is removed,
/// and the other outputs are overwritten).
fn prepare_dir(dir: &Path, force: bool) -> CliResult<lock::Lock> {
    std::fs::create_dir_all(dir).map_err(|e| CliError::io(dir, e))?;
    let lock = lock::acquire(dir)?;
    let others: Vec<String> = std::fs::read_dir(dir)
        .map_err(|e| CliError::io(dir, e))?
        .filter_map(Result::ok)
        .map(|e| e.file_name().to_string_lossy().into_owned())
        .filter(|n| n != lock::FILE)
        .collect();
    if !others.is_empty() && !force {
        return Err(CliError::Usage(if dir.join("run.json").exists() {
            format!(
                "{} already holds a run; continue it with `dpmm fit --resume {}`, or pass --force to overwrite it",
                dir.display(),
                dir.display()
            )
        } else {
            format!(
                "{} is not empty ({} entries); choose an empty or new directory, or pass --force to write into it",
                dir.display(),
                others.len()
            )
        }));
    }
    let chains: PathBuf = dir.join("chains");
    if chains.exists() {
        std::fs::remove_dir_all(&chains).map_err(|e| CliError::io(&chains, e))?;
    }
    std::fs::create_dir_all(&chains).map_err(|e| CliError::io(&chains, e))?;
    Ok(lock)
}

/// Run every chain in its own thread, with a progress bar on the main thread.
fn run_chains(
    model: &sampler::FitModel,
    settings: &RunSettings,
    dir: &Path,
    stop: &Stop,
    resume: bool,
    (quiet, checkpoint_every, interrupt_after): (bool, Duration, Option<u64>),
) -> CliResult<Vec<Outcome>> {
    let columns = Columns::new(model, model.sparse().data().len());
    let progress = AtomicU64::new(0);
    let total = (settings.sweeps() as u64).saturating_mul(settings.chains as u64);
    let sh = Shared {
        model,
        settings,
        dir,
        cancel: &stop.flag,
        progress: &progress,
        columns: &columns,
        checkpoint_every,
        interrupt_after,
    };
    let bar = crate::progress::Phase::new("sampling", total, "sweeps", quiet);
    let results: Vec<CliResult<Outcome>> = std::thread::scope(|scope| {
        let mut handles = Vec::with_capacity(settings.chains);
        let mut failed = None;
        for c in 0..settings.chains {
            let sh = &sh;
            let spawned = std::thread::Builder::new()
                .name(format!("chain-{}", c + 1))
                .spawn_scoped(scope, move || {
                    let r = runner::run_chain(sh, c, resume);
                    if r.is_err() {
                        // Stop the other chains too; they checkpoint.
                        sh.cancel.store(true, Ordering::SeqCst);
                    }
                    r
                });
            match spawned {
                Ok(h) => handles.push(h),
                Err(e) => {
                    stop.flag.store(true, Ordering::SeqCst);
                    failed = Some(CliError::Usage(format!(
                        "cannot start the thread of chain {} ({e}); run fewer --chains",
                        c + 1
                    )));
                    break;
                }
            }
        }
        while !handles.iter().all(|h| h.is_finished()) {
            stop.raised();
            bar.set(progress.load(Ordering::Relaxed));
            std::thread::sleep(Duration::from_millis(50));
        }
        let mut out: Vec<CliResult<Outcome>> = handles
            .into_iter()
            .map(|h| {
                h.join().unwrap_or_else(|panic| {
                    Err(CliError::Usage(format!(
                        "internal error in a chain: {}",
                        crate::panic_message(&*panic)
                    )))
                })
            })
            .collect();
        if let Some(e) = failed {
            out.push(Err(e));
        }
        out
    });
    bar.set(progress.load(Ordering::Relaxed));
    bar.finish();
    results.into_iter().collect()
}

/// Run `dpmm check`: read the input and build the sampler exactly as `fit`
/// does (with the default priors), and print its shape.
pub fn check(args: &crate::cli::CheckArgs) -> CliResult<()> {
    let started = Instant::now();
    let format = match args.format {
        crate::input::Format::Auto => crate::input::detect(&args.input)?,
        f => f,
    };
    let transform = Transform {
        format,
        features: args.features.clone(),
        normalization: None,
        dt: args.dt,
    };
    let p = prepare(
        &args.input,
        transform,
        args.normalize,
        |_| Ok(dpmm::sparse::SparseDpmmConfig::default()),
        true,
    )?;
    let loaded = &p.loaded;
    let rows: usize = p.model.data().systems().iter().map(|s| s.n_rows()).sum();
    println!(
        "{}: {:?} format, {} trajectories, {} rows, {} features; read in {:.3} s",
        args.input.display(),
        format,
        loaded.names.len(),
        rows,
        loaded.feature_names.len(),
        started.elapsed().as_secs_f64()
    );
    Ok(())
}

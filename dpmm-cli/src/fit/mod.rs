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
pub mod output;
pub mod runner;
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

/// The Ctrl-C flag, installed once per process.
fn cancel_flag() -> &'static Arc<AtomicBool> {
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

/// Run `dpmm fit`.
pub fn run(args: &FitArgs) -> CliResult<()> {
    let started = Instant::now();
    let (dir, settings, resume, input) = match &args.resume {
        Some(dir) => {
            let run_json = dir.join("run.json");
            let bytes = std::fs::read(&run_json).map_err(|e| {
                CliError::io(
                    &run_json,
                    format!("{e} (is {} a dpmm fit directory?)", dir.display()),
                )
            })?;
            let s: RunSettings = serde_json::from_slice(&bytes)
                .map_err(|e| CliError::io(&run_json, format!("corrupt run settings: {e}")))?;
            if settings::fingerprint(&s.input)? != s.input_fingerprint {
                return Err(CliError::Usage(format!(
                    "{} changed since the run in {} started; start a new run instead",
                    s.input.display(),
                    dir.display()
                )));
            }
            let input = s.input.clone();
            (dir.clone(), s, true, input)
        }
        None => {
            let input = args
                .input
                .clone()
                .expect("clap requires INPUT without --resume");
            let dir = args
                .out
                .clone()
                .expect("clap requires --out without --resume");
            let s = RunSettings::from_args(args, &input)?;
            (dir, s, false, input)
        }
    };

    // Read and check everything before touching the output directory.
    let mut transform = Transform {
        format: settings.format,
        features: settings.features.clone(),
        normalization: None,
        dt: settings.dt,
    };
    let loaded = data::load(&input, &mut transform, settings.normalize)?;
    let init = match &settings.init {
        InitArg::Singletons => Init::Singletons,
        InitArg::One => Init::OneCluster,
        InitArg::Labels(p) => Init::Labels(data::labels_for(p, &loaded.names)?),
    };
    if let Some(p) = &settings.labels {
        data::labels_for(p, &loaded.names)?;
    }
    let model = SparseDpmm::new(loaded.dataset()?, settings.config(init))
        .map_err(|e| CliError::library("setting up the sampler", e))?
        .with_split_merge(settings.split_merge());
    if !resume {
        prepare_dir(&dir, args.force)?;
        let json = serde_json::to_vec_pretty(&settings).map_err(|e| CliError::io(&dir, e))?;
        runner::write_atomic(&dir.join("run.json"), &json)?;
    }

    let cancel = cancel_flag();
    let secs = args.checkpoint_every;
    let every = Duration::from_secs_f64(if secs.is_finite() {
        secs.clamp(0.001, 3600.0)
    } else {
        1.0
    });
    let outcome = run_chains(&model, &settings, &dir, cancel, resume, args.quiet, every)?;
    let elapsed = started.elapsed();
    let completed = outcome.iter().all(|o| *o == Outcome::Finished);
    output::finish(&output::Finish {
        dir: &dir,
        settings: &settings,
        model: &model,
        loaded: &loaded,
        transform: &transform,
        completed,
        resumed: resume,
        wall_time: elapsed,
    })?;
    if completed {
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

/// Create the run directory; refuse to overwrite a run unless `force`.
fn prepare_dir(dir: &Path, force: bool) -> CliResult<()> {
    if dir.join("run.json").exists() && !force {
        return Err(CliError::Usage(format!(
            "{} already holds a run; continue it with `dpmm fit --resume {}`, or pass --force to overwrite it",
            dir.display(),
            dir.display()
        )));
    }
    let chains: PathBuf = dir.join("chains");
    if chains.exists() {
        std::fs::remove_dir_all(&chains).map_err(|e| CliError::io(&chains, e))?;
    }
    std::fs::create_dir_all(&chains).map_err(|e| CliError::io(&chains, e))
}

/// Run every chain in its own thread, with a progress bar on the main thread.
fn run_chains(
    model: &SparseDpmm,
    settings: &RunSettings,
    dir: &Path,
    cancel: &AtomicBool,
    resume: bool,
    quiet: bool,
    checkpoint_every: Duration,
) -> CliResult<Vec<Outcome>> {
    let columns = Columns::new(model, model.data().len());
    let progress = AtomicU64::new(0);
    let total = (settings.sweeps() * settings.chains) as u64;
    let sh = Shared {
        model,
        settings,
        dir,
        cancel,
        progress: &progress,
        columns: &columns,
        checkpoint_every,
    };
    let bar = progress_bar(total, quiet);
    let results: Vec<CliResult<Outcome>> = std::thread::scope(|scope| {
        let handles: Vec<_> = (0..settings.chains)
            .map(|c| {
                let sh = &sh;
                scope.spawn(move || {
                    let r = runner::run_chain(sh, c, resume);
                    if r.is_err() {
                        // Stop the other chains too; they checkpoint.
                        sh.cancel.store(true, Ordering::SeqCst);
                    }
                    r
                })
            })
            .collect();
        while !handles.iter().all(|h| h.is_finished()) {
            bar.set_position(progress.load(Ordering::Relaxed));
            std::thread::sleep(Duration::from_millis(50));
        }
        handles
            .into_iter()
            .map(|h| {
                h.join().unwrap_or_else(|panic| {
                    Err(CliError::Usage(format!(
                        "internal error in a chain: {}",
                        crate::panic_message(&*panic)
                    )))
                })
            })
            .collect()
    });
    bar.set_position(progress.load(Ordering::Relaxed));
    bar.finish_and_clear();
    results.into_iter().collect()
}

/// A progress bar with ETA on stderr, hidden when quiet or not a terminal.
fn progress_bar(total: u64, quiet: bool) -> indicatif::ProgressBar {
    use std::io::IsTerminal;
    if quiet || !std::io::stderr().is_terminal() {
        return indicatif::ProgressBar::hidden();
    }
    let bar = indicatif::ProgressBar::new(total);
    let style = indicatif::ProgressStyle::with_template(
        "{spinner} [{elapsed_precise}] {wide_bar} {pos}/{len} sweeps ({per_sec}, ETA {eta})",
    )
    .unwrap_or_else(|_| indicatif::ProgressStyle::default_bar());
    bar.set_style(style);
    bar
}

/// Run `dpmm check`: read the input as `fit` would and print its shape.
pub fn check(args: &crate::cli::CheckArgs) -> CliResult<()> {
    let started = Instant::now();
    let format = match args.format {
        crate::input::Format::Auto => crate::input::detect(&args.input)?,
        f => f,
    };
    let mut transform = Transform {
        format,
        features: args.features.clone(),
        normalization: None,
        dt: args.dt,
    };
    let loaded = data::load(&args.input, &mut transform, args.normalize)?;
    let rows: usize = loaded.systems.iter().map(|s| s.n_rows()).sum();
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

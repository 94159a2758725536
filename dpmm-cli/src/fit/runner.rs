//! Parallel chains that write their draws as they go and can be resumed.
//!
//! Each chain `c` owns three files in `DIR/chains/`:
//! - `chain-c.csv`: one row per kept draw (`.chain,.iteration,.draw`, the
//!   scalars, `c[1..m]`), the rows of `draws.csv`;
//! - `chain-c.coef.bin`: per kept draw, the coefficients of every cluster
//!   (little-endian: iteration, K, p as u64, then K x p f64), exact to the bit;
//! - `chain-c.state.json`: a checkpoint (full sampler state, sweeps done, and
//!   the byte lengths of the two files at that point), written atomically
//!   about once a second, at Ctrl-C and at the end.
//!
//! Sweep `s` (from 1; 0 is the initial state) of chain `c` draws from its own
//! generator [`dpmm::chain::stream`]`(seed, c, s)`, the same streams as the
//! library's `dpmm::chain::Runner`, so a run resumed from any checkpoint
//! produces the same draws, bit for bit, as one that was never interrupted,
//! and the same as the library API with the same seed.
//!
//! Why not `dpmm::chain::Runner` itself: its resume points are the states
//! at the end of a run, in memory; a CLI run must survive a killed process,
//! so this loop writes the state to disk every second alongside the draws.

use super::settings::RunSettings;
use crate::error::{CliError, CliResult};
use dpmm::chain::stream;
use dpmm::model::Model;
use dpmm::sparse::{ClusterParams, SparseState};
use nalgebra::DVector;
use serde::{Deserialize, Serialize};
use std::fs::{File, OpenOptions};
use std::io::{BufWriter, Seek, SeekFrom, Write};
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicBool, AtomicU64, Ordering};
use std::time::{Duration, Instant};

/// The sampler state as saved in a checkpoint.
#[derive(Debug, Clone, Serialize, Deserialize)]
struct SavedState {
    labels: Vec<usize>,
    #[serde(with = "super::lossless::nested")]
    beta: Vec<Vec<f64>>,
    /// Infinite with a fixed `--lambda 0`: written as `"inf"`.
    #[serde(with = "super::lossless::nested")]
    tau2: Vec<Vec<f64>>,
    #[serde(with = "super::lossless::one")]
    sigma2: f64,
    /// Each cluster's own noise variance, with `--noise per-cluster`
    /// (finite, so plain JSON numbers are lossless).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    noise: Option<Vec<f64>>,
    #[serde(with = "super::lossless::one")]
    lambda2: f64,
    #[serde(with = "super::lossless::one")]
    alpha: f64,
}

impl SavedState {
    fn from_state(s: &SparseState) -> Self {
        Self {
            labels: s.labels.clone(),
            beta: s
                .clusters
                .iter()
                .map(|c| c.beta.as_slice().to_vec())
                .collect(),
            tau2: s
                .clusters
                .iter()
                .map(|c| c.tau2.as_slice().to_vec())
                .collect(),
            sigma2: s.sigma2,
            noise: s
                .clusters
                .iter()
                .map(|c| c.noise)
                .collect::<Option<Vec<f64>>>(),
            lambda2: s.lambda2,
            alpha: s.alpha,
        }
    }
    fn into_state(self) -> SparseState {
        let k = self.beta.len();
        let noise = match self.noise {
            Some(v) => v.into_iter().map(Some).collect(),
            None => vec![None; k],
        };
        SparseState {
            labels: self.labels,
            clusters: self
                .beta
                .into_iter()
                .zip(self.tau2)
                .zip(noise)
                .map(|((b, t), noise)| ClusterParams {
                    beta: DVector::from_vec(b),
                    tau2: DVector::from_vec(t),
                    noise,
                })
                .collect(),
            sigma2: self.sigma2,
            lambda2: self.lambda2,
            alpha: self.alpha,
        }
    }
}

/// A chain's checkpoint.
#[derive(Debug, Clone, Serialize, Deserialize)]
pub struct Checkpoint {
    /// Chain index (0-based).
    pub chain: usize,
    /// Sweeps completed.
    pub sweeps_done: usize,
    /// Kept draws written.
    pub kept: usize,
    /// Bytes of `chain-c.csv` at this point.
    pub csv_len: u64,
    /// Bytes of `chain-c.coef.bin` at this point.
    pub coef_len: u64,
    /// Whether the chain has run all its sweeps.
    pub finished: bool,
    state: SavedState,
}

/// Paths of a chain's files.
#[must_use]
pub fn chain_paths(dir: &Path, chain: usize) -> (PathBuf, PathBuf, PathBuf) {
    let d = dir.join("chains");
    (
        d.join(format!("chain-{chain}.csv")),
        d.join(format!("chain-{chain}.coef.bin")),
        d.join(format!("chain-{chain}.state.json")),
    )
}

/// Read a chain's checkpoint, if any.
pub fn read_checkpoint(dir: &Path, chain: usize) -> CliResult<Option<Checkpoint>> {
    let (_, _, p) = chain_paths(dir, chain);
    match std::fs::read(&p) {
        Ok(b) => serde_json::from_slice(&b)
            .map(Some)
            .map_err(|e| CliError::io(&p, format!("corrupt checkpoint: {e}"))),
        Err(e) if e.kind() == std::io::ErrorKind::NotFound => Ok(None),
        Err(e) => Err(CliError::io(&p, e)),
    }
}

/// Check a checkpoint against its chain and the files it points into: a
/// draws or coefficients file that is missing or shorter than the
/// checkpoint says (deleted or truncated since) is an error, never a chain
/// silently dropped or refilled with zeros.
pub fn check_against_files(
    ck: &Checkpoint,
    chain: usize,
    total_sweeps: usize,
    csv_path: &Path,
    coef_path: &Path,
) -> CliResult<()> {
    if ck.chain != chain || ck.sweeps_done > total_sweeps || ck.kept > ck.sweeps_done {
        return Err(CliError::io(
            csv_path.with_extension("state.json"),
            format!(
                "checkpoint of chain {} does not belong to this run (chain {}, {} sweeps of {total_sweeps})",
                chain + 1,
                ck.chain + 1,
                ck.sweeps_done
            ),
        ));
    }
    for (path, need) in [(csv_path, ck.csv_len), (coef_path, ck.coef_len)] {
        let have = std::fs::metadata(path).map(|m| m.len());
        match have {
            Ok(len) if len >= need => {}
            Ok(len) => {
                return Err(CliError::io(
                    path,
                    format!(
                        "chain {}: {len} bytes, but its checkpoint records {need}; the file was truncated, so the run cannot be resumed (start a new one)",
                        chain + 1
                    ),
                ));
            }
            Err(e) => {
                return Err(CliError::io(
                    path,
                    format!(
                        "chain {}: {e}; the chain's draws are gone, so the run cannot be resumed (start a new one)",
                        chain + 1
                    ),
                ));
            }
        }
    }
    Ok(())
}

/// Write `bytes` to `path` atomically (temporary file, then rename).
pub fn write_atomic(path: &Path, bytes: &[u8]) -> CliResult<()> {
    let tmp = path.with_extension("tmp");
    std::fs::write(&tmp, bytes).map_err(|e| CliError::io(&tmp, e))?;
    std::fs::rename(&tmp, path).map_err(|e| CliError::io(path, e))
}

/// What every chain shares.
pub struct Shared<'a, M> {
    /// The sampler.
    pub model: &'a M,
    /// Run settings.
    pub settings: &'a RunSettings,
    /// Run directory.
    pub dir: &'a Path,
    /// Set by Ctrl-C: stop after the current sweep and checkpoint.
    pub cancel: &'a AtomicBool,
    /// Sweeps done over all chains (for the progress bar).
    pub progress: &'a AtomicU64,
    /// Column names of the scalars in the draws files.
    pub columns: &'a Columns,
    /// Time between checkpoints.
    pub checkpoint_every: Duration,
    /// Raise `cancel` once this many sweeps are done over all chains (a
    /// deterministic Ctrl-C for tests).
    pub interrupt_after: Option<u64>,
}

/// How a draw's scalars map to the draws columns.
#[derive(Debug, Clone)]
pub struct Columns {
    /// Scalar column names, in order (the model's, plus `K` and `log_joint` if it lacks them).
    pub names: Vec<String>,
    /// Whether `K` is appended (the model does not record it).
    pub add_k: bool,
    /// Whether `log_joint` is appended.
    pub add_log_joint: bool,
    /// Number of trajectories.
    pub m: usize,
}

impl Columns {
    /// Columns for `model` on `m` trajectories.
    #[must_use]
    pub fn new<M: Model>(model: &M, m: usize) -> Self {
        let mut names = model.scalar_names();
        let add_k = !names.iter().any(|n| n == "K");
        if add_k {
            names.insert(0, "K".into());
        }
        let add_log_joint = !names.iter().any(|n| n == "log_joint");
        if add_log_joint {
            names.push("log_joint".into());
        }
        Self {
            names,
            add_k,
            add_log_joint,
            m,
        }
    }

    /// The CSV header line of the draws files.
    #[must_use]
    pub fn header(&self) -> String {
        let mut h = String::from(".chain,.iteration,.draw");
        for n in &self.names {
            h.push(',');
            h.push_str(n);
        }
        for i in 1..=self.m {
            h.push_str(&format!(",c[{i}]"));
        }
        h.push('\n');
        h
    }
}

/// How a chain ended.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Outcome {
    /// All sweeps done.
    Finished,
    /// Stopped by Ctrl-C after a checkpoint.
    Cancelled,
}

struct Writers {
    csv: BufWriter<File>,
    coef: BufWriter<File>,
    csv_len: u64,
    coef_len: u64,
}

fn open_at(path: &Path, len: Option<u64>) -> CliResult<File> {
    let mut f = OpenOptions::new()
        .create(true)
        .write(true)
        .truncate(len.is_none())
        .open(path)
        .map_err(|e| CliError::io(path, e))?;
    if let Some(len) = len {
        f.set_len(len).map_err(|e| CliError::io(path, e))?;
        f.seek(SeekFrom::Start(len))
            .map_err(|e| CliError::io(path, e))?;
    }
    Ok(f)
}

/// Run (or resume) chain `chain` to the end or until cancelled.
pub fn run_chain<M: Model<State = SparseState>>(
    sh: &Shared<'_, M>,
    chain: usize,
    resume: bool,
) -> CliResult<Outcome> {
    let (csv_path, coef_path, ck_path) = chain_paths(sh.dir, chain);
    let s = sh.settings;
    let total = s.sweeps();
    let lib = |what: &str, e| CliError::library(format!("chain {}: {what}", chain + 1), e);

    let previous = if resume {
        read_checkpoint(sh.dir, chain)?
    } else {
        None
    };
    let (mut state, mut sweep, mut kept, mut w) = match previous {
        Some(ck) => {
            check_against_files(&ck, chain, total, &csv_path, &coef_path)?;
            let csv = open_at(&csv_path, Some(ck.csv_len))?;
            let coef = open_at(&coef_path, Some(ck.coef_len))?;
            sh.progress
                .fetch_add(ck.sweeps_done as u64, Ordering::Relaxed);
            (
                ck.state.into_state(),
                ck.sweeps_done,
                ck.kept,
                Writers {
                    csv: BufWriter::with_capacity(1 << 16, csv),
                    coef: BufWriter::with_capacity(1 << 16, coef),
                    csv_len: ck.csv_len,
                    coef_len: ck.coef_len,
                },
            )
        }
        None => {
            if resume {
                // No checkpoint: the chain never started, unless it has draws.
                let header = sh.columns.header().len() as u64;
                if std::fs::metadata(&csv_path).is_ok_and(|m| m.len() > header) {
                    return Err(CliError::io(
                        &ck_path,
                        format!(
                            "chain {} has draws but its checkpoint is missing; the run cannot be resumed (start a new one)",
                            chain + 1
                        ),
                    ));
                }
            }
            let mut rng = stream(s.seed, chain, 0);
            let state = sh
                .model
                .init(&mut rng)
                .map_err(|e| lib("initial state", e))?;
            let mut csv = BufWriter::with_capacity(1 << 16, open_at(&csv_path, None)?);
            let header = sh.columns.header();
            csv.write_all(header.as_bytes())
                .map_err(|e| CliError::io(&csv_path, e))?;
            let coef = BufWriter::with_capacity(1 << 16, open_at(&coef_path, None)?);
            let w = Writers {
                csv,
                coef,
                csv_len: header.len() as u64,
                coef_len: 0,
            };
            (state, 0, 0, w)
        }
    };

    let checkpoint = |w: &mut Writers, state: &SparseState, sweep: usize, kept: usize| {
        w.csv.flush().map_err(|e| CliError::io(&csv_path, e))?;
        w.coef.flush().map_err(|e| CliError::io(&coef_path, e))?;
        let ck = Checkpoint {
            chain,
            sweeps_done: sweep,
            kept,
            csv_len: w.csv_len,
            coef_len: w.coef_len,
            finished: sweep >= total,
            state: SavedState::from_state(state),
        };
        let bytes = serde_json::to_vec(&ck).map_err(|e| CliError::io(&ck_path, e))?;
        write_atomic(&ck_path, &bytes)
    };
    if sweep == 0 {
        checkpoint(&mut w, &state, 0, 0)?;
    }

    let mut row = String::with_capacity(16 * (sh.columns.names.len() + sh.columns.m));
    let mut coef_buf: Vec<u8> = Vec::new();
    let mut last = Instant::now();
    while sweep < total {
        if sh.cancel.load(Ordering::Relaxed) {
            checkpoint(&mut w, &state, sweep, kept)?;
            return Ok(Outcome::Cancelled);
        }
        let mut rng = stream(s.seed, chain, sweep + 1);
        sh.model
            .sweep(&mut state, &mut rng)
            .map_err(|e| lib(&format!("sweep {}", sweep + 1), e))?;
        sweep += 1;
        let done = sh.progress.fetch_add(1, Ordering::Relaxed) + 1;
        if sh.interrupt_after.is_some_and(|n| done >= n) {
            sh.cancel.store(true, Ordering::SeqCst);
        }
        if sweep > s.burn_in && (sweep - s.burn_in).is_multiple_of(s.thin) {
            kept += 1;
            let draw = sh.model.record(&state);
            format_row(&mut row, sh, chain, kept, &draw, &state);
            w.csv
                .write_all(row.as_bytes())
                .map_err(|e| CliError::io(&csv_path, e))?;
            w.csv_len += row.len() as u64;
            encode_coefficients(&mut coef_buf, kept, &draw.coefficients);
            w.coef
                .write_all(&coef_buf)
                .map_err(|e| CliError::io(&coef_path, e))?;
            w.coef_len += coef_buf.len() as u64;
        }
        if last.elapsed() >= sh.checkpoint_every {
            checkpoint(&mut w, &state, sweep, kept)?;
            last = Instant::now();
        }
    }
    checkpoint(&mut w, &state, sweep, kept)?;
    Ok(Outcome::Finished)
}

/// One line of a draws file.
fn format_row<M: Model<State = SparseState>>(
    row: &mut String,
    sh: &Shared<'_, M>,
    chain: usize,
    kept: usize,
    draw: &dpmm::model::Draw,
    state: &SparseState,
) {
    use std::fmt::Write as _;
    row.clear();
    let s = sh.settings;
    let draw_index = chain.saturating_mul(s.samples).saturating_add(kept);
    let _ = write!(row, "{},{},{}", chain + 1, kept, draw_index);
    let labels = draw.assignments.as_deref().unwrap_or(&state.labels);
    if sh.columns.add_k {
        let k = labels.iter().max().map_or(0, |&l| l + 1);
        let _ = write!(row, ",{k}");
    }
    let offset = usize::from(sh.columns.add_k);
    for (j, v) in draw.scalars.iter().enumerate() {
        // Counts (K) as integers, so R and pandas read an integer column.
        if sh.columns.names[j + offset] == "K" && v.fract() == 0.0 && v.abs() < 1e15 {
            let _ = write!(row, ",{}", *v as i64);
        } else {
            let _ = write!(row, ",{v:?}");
        }
    }
    if sh.columns.add_log_joint {
        let _ = write!(row, ",{:?}", sh.model.log_joint(state));
    }
    for l in labels {
        let _ = write!(row, ",{l}");
    }
    row.push('\n');
}

/// Binary record of a draw's coefficients.
fn encode_coefficients(buf: &mut Vec<u8>, kept: usize, coefs: &[DVector<f64>]) {
    buf.clear();
    let p = coefs.first().map_or(0, DVector::len);
    buf.extend_from_slice(&(kept as u64).to_le_bytes());
    buf.extend_from_slice(&(coefs.len() as u64).to_le_bytes());
    buf.extend_from_slice(&(p as u64).to_le_bytes());
    for c in coefs {
        for v in c.iter() {
            buf.extend_from_slice(&v.to_le_bytes());
        }
    }
}

/// Decode a coefficients file: per kept draw, a `K x p` row-major block.
#[cfg(test)]
pub fn decode_coefficients(path: &Path) -> CliResult<Vec<(usize, usize, Vec<f64>)>> {
    let bytes = std::fs::read(path).map_err(|e| CliError::io(path, e))?;
    decode_coefficient_bytes(&bytes, path)
}

/// Decode the bytes of a coefficients file (`path` names it in errors).
pub fn decode_coefficient_bytes(
    bytes: &[u8],
    path: &Path,
) -> CliResult<Vec<(usize, usize, Vec<f64>)>> {
    let mut out = Vec::new();
    let mut at = 0usize;
    let u = |b: &[u8]| u64::from_le_bytes(b.try_into().expect("8 bytes")) as usize;
    while at < bytes.len() {
        if at + 24 > bytes.len() {
            return Err(CliError::io(path, "truncated coefficient record"));
        }
        let (k, p) = (u(&bytes[at + 8..at + 16]), u(&bytes[at + 16..at + 24]));
        at += 24;
        let len = k.checked_mul(p).and_then(|n| n.checked_mul(8));
        let Some(len) = len.filter(|&l| l <= bytes.len() - at) else {
            return Err(CliError::io(path, "truncated coefficient record"));
        };
        if at + len > bytes.len() {
            return Err(CliError::io(path, "truncated coefficient record"));
        }
        let vals = bytes[at..at + len]
            .chunks_exact(8)
            .map(|c| f64::from_le_bytes(c.try_into().expect("8 bytes")))
            .collect();
        at += len;
        out.push((k, p, vals));
    }
    Ok(out)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::cli::MarginalArg;
    use crate::fit::settings::{InitArg, Scalar};
    use crate::input::Format;
    use dpmm::model::{Draw, PlanStep};
    use rand::{Rng, RngExt};

    /// A checkpoint keeps each cluster's own noise (and none when the noise
    /// is global): the state comes back equal.
    #[test]
    fn saved_state_keeps_per_cluster_noise() {
        for noise in [[Some(0.25), Some(1e-3)], [None, None]] {
            let s = SparseState {
                labels: vec![0, 1, 1],
                clusters: noise
                    .iter()
                    .map(|&noise| ClusterParams {
                        beta: DVector::from_vec(vec![0.5, -1.0]),
                        tau2: DVector::from_vec(vec![2.0, f64::INFINITY]),
                        noise,
                    })
                    .collect(),
                sigma2: 0.1,
                lambda2: 1.5,
                alpha: 0.7,
            };
            let json = serde_json::to_string(&SavedState::from_state(&s)).unwrap();
            let back: SavedState = serde_json::from_str(&json).unwrap();
            assert_eq!(back.into_state(), s, "{json}");
        }
    }

    /// A toy sampler on `SparseState`: random labels and scalars, so the test
    /// sees whether the runner reproduces the random stream across a resume.
    /// It raises `stop` after `stop_after` sweeps (a simulated Ctrl-C).
    struct Toy<'a> {
        stop: &'a AtomicBool,
        stop_after: usize,
        sweeps: AtomicU64,
    }

    impl Model for Toy<'_> {
        type State = SparseState;
        fn init<R: Rng + ?Sized>(&self, rng: &mut R) -> dpmm::Result<SparseState> {
            Ok(SparseState {
                labels: (0..5).map(|_| rng.random_range(0..3)).collect(),
                clusters: (0..3)
                    .map(|_| ClusterParams {
                        beta: DVector::from_fn(2, |_, _| rng.random::<f64>()),
                        tau2: DVector::from_element(2, 1.0),
                        noise: None,
                    })
                    .collect(),
                sigma2: rng.random(),
                lambda2: 1.0,
                alpha: 1.0,
            })
        }
        fn sweep<R: Rng + ?Sized>(&self, s: &mut SparseState, rng: &mut R) -> dpmm::Result<()> {
            for l in &mut s.labels {
                *l = rng.random_range(0..3);
            }
            s.sigma2 = 0.5 * s.sigma2 + rng.random::<f64>();
            for c in &mut s.clusters {
                c.beta[0] += rng.random::<f64>() - 0.5;
            }
            if self.sweeps.fetch_add(1, Ordering::SeqCst) + 1 == self.stop_after as u64 {
                self.stop.store(true, Ordering::SeqCst);
            }
            Ok(())
        }
        fn log_joint(&self, s: &SparseState) -> f64 {
            -s.sigma2
        }
        fn scalar_names(&self) -> Vec<String> {
            vec!["sigma2".into()]
        }
        fn record(&self, s: &SparseState) -> Draw {
            Draw {
                scalars: vec![s.sigma2],
                assignments: Some(s.labels.clone()),
                coefficients: s.clusters.iter().map(|c| c.beta.clone()).collect(),
            }
        }
        fn plan(&self) -> &[PlanStep] {
            &[]
        }
    }

    fn settings() -> RunSettings {
        RunSettings {
            input: "x.csv".into(),
            input_fingerprint: (0, 0),
            format: Format::Linear,
            features: String::new(),
            normalize: true,
            dt: None,
            samples: 20,
            burn_in: 5,
            thin: 2,
            chains: 1,
            seed: 11,
            marginal: MarginalArg::Auxiliary,
            m_aux: 3,
            lambda: Scalar::Fixed(1.0),
            alpha: Scalar::Fixed(1.0),
            sigma2_inv_gamma: None,
            cluster_noise: None,
            init: InitArg::Singletons,
            labels: None,
            plots: false,
            split_merge_moves: 0,
            sampler: crate::cli::SamplerArg::Gibbs,
        }
    }

    fn run_to_end(dir: &Path, stop_after: usize) -> (Vec<u8>, Vec<u8>, Outcome) {
        std::fs::create_dir_all(dir.join("chains")).unwrap();
        let s = settings();
        let stop = AtomicBool::new(false);
        let toy = Toy {
            stop: &stop,
            stop_after,
            sweeps: AtomicU64::new(0),
        };
        let columns = Columns::new(&toy, 5);
        let progress = AtomicU64::new(0);
        let sh = Shared {
            model: &toy,
            settings: &s,
            dir,
            cancel: &stop,
            progress: &progress,
            columns: &columns,
            checkpoint_every: Duration::from_secs(1),
            interrupt_after: None,
        };
        let mut outcome = run_chain(&sh, 0, false).unwrap();
        let mut resumes = 0;
        while outcome == Outcome::Cancelled {
            // Simulate a crash after the checkpoint: garbage past it is dropped.
            let (csv, _, _) = chain_paths(dir, 0);
            let mut f = OpenOptions::new().append(true).open(&csv).unwrap();
            f.write_all(b"1,99,partial-row").unwrap();
            stop.store(false, Ordering::SeqCst);
            progress.store(0, Ordering::SeqCst); // a new process starts from zero
            outcome = run_chain(&sh, 0, true).unwrap();
            resumes += 1;
        }
        assert!(resumes <= 1);
        assert_eq!(progress.load(Ordering::SeqCst), s.sweeps() as u64);
        let (csv, coef, _) = chain_paths(dir, 0);
        (
            std::fs::read(csv).unwrap(),
            std::fs::read(coef).unwrap(),
            outcome,
        )
    }

    #[test]
    fn a_resumed_chain_writes_exactly_what_an_uninterrupted_one_does() {
        let a = tempfile::tempdir().unwrap();
        let b = tempfile::tempdir().unwrap();
        let (csv_a, coef_a, _) = run_to_end(a.path(), usize::MAX);
        // Interrupted during burn-in and after some kept draws.
        for stop_after in [3, 17] {
            let (csv_b, coef_b, out) = run_to_end(b.path(), stop_after);
            assert_eq!(out, Outcome::Finished);
            assert_eq!(
                String::from_utf8_lossy(&csv_a),
                String::from_utf8_lossy(&csv_b)
            );
            assert_eq!(coef_a, coef_b);
        }
        let text = String::from_utf8(csv_a).unwrap();
        assert_eq!(text.lines().count(), 1 + 20);
        assert!(text.starts_with(".chain,.iteration,.draw,K,sigma2,log_joint,c[1],"));
        assert_eq!(
            decode_coefficients(&chain_paths(a.path(), 0).1)
                .unwrap()
                .len(),
            20
        );
        let ck = read_checkpoint(a.path(), 0).unwrap().unwrap();
        assert!(ck.finished && ck.sweeps_done == 45 && ck.kept == 20);
    }
}

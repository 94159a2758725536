//! Where draws go as they come: the [`DrawSink`] trait, an in-memory sink, a
//! CSV draws writer, and a pair of sinks.
//!
//! Sinks are called from the worker threads that run the chains, so they take
//! `&self` and synchronise internally (the writers below hold a `Mutex`).
//! Rows of different chains may therefore interleave in any order; each row
//! carries its chain and draw index, which is all the readers below need.

use crate::error::{DpmmError, Result};
use crate::model::Draw;
use std::io::Write;
use std::sync::Mutex;

/// What a sink learns before the first draw.
#[derive(Debug, Clone, PartialEq)]
pub struct RunInfo {
    /// Names of the scalar quantities ([`Model::scalar_names`](crate::model::Model::scalar_names)).
    pub scalar_names: Vec<String>,
    /// Number of chains.
    pub chains: usize,
    /// Number of kept draws per chain in a complete run.
    pub samples: usize,
    /// Whether this run continues earlier output (a resume): writers then
    /// append and do not repeat a header.
    pub resumed: bool,
}

/// A kept draw, with where it comes from.
#[derive(Debug, Clone, Copy)]
pub struct DrawEvent<'a> {
    /// Chain index (`0..chains`).
    pub chain: usize,
    /// Index of the kept draw within its chain (`0..samples`).
    pub index: usize,
    /// Sweep number that produced it (1-based, burn-in included).
    pub sweep: usize,
    /// The draw.
    pub draw: &'a Draw,
}

/// Receives kept draws as the chains produce them.
///
/// Called concurrently from several threads (one per running chain); within
/// one chain, draws arrive in order.
pub trait DrawSink: Sync {
    /// Called once before any draw.
    fn start(&self, info: &RunInfo) -> Result<()> {
        let _ = info;
        Ok(())
    }
    /// One kept draw.
    fn draw(&self, event: DrawEvent<'_>) -> Result<()>;
    /// Called once after the last draw (also after a cancelled run). An
    /// error in a sweep still calls `finish`, so files stay well formed.
    fn finish(&self) -> Result<()> {
        Ok(())
    }
}

/// A sink that drops every draw (when only the final states are wanted).
#[derive(Debug, Clone, Copy, Default)]
pub struct NullSink;

impl DrawSink for NullSink {
    fn draw(&self, _event: DrawEvent<'_>) -> Result<()> {
        Ok(())
    }
}

/// Keeps every draw in memory, per chain, in order.
///
/// ```
/// use dpmm_core::chain::{DrawSink, DrawEvent, VecSink};
/// use dpmm_core::model::Draw;
/// let sink = VecSink::new();
/// let d = Draw { scalars: vec![1.0], ..Draw::default() };
/// sink.draw(DrawEvent { chain: 1, index: 0, sweep: 1, draw: &d }).unwrap();
/// let chains = sink.into_chains();
/// assert_eq!(chains.len(), 2);
/// assert_eq!(chains[1][0].scalars, vec![1.0]);
/// ```
#[derive(Debug, Default)]
pub struct VecSink {
    chains: Mutex<Vec<Vec<(usize, Draw)>>>,
}

impl VecSink {
    /// An empty sink.
    #[must_use]
    pub fn new() -> Self {
        Self::default()
    }

    /// The draws of each chain, ordered by draw index.
    #[must_use]
    pub fn into_chains(self) -> Vec<Vec<Draw>> {
        let chains = self
            .chains
            .into_inner()
            .unwrap_or_else(std::sync::PoisonError::into_inner);
        chains
            .into_iter()
            .map(|mut c| {
                c.sort_by_key(|(i, _)| *i);
                c.into_iter().map(|(_, d)| d).collect()
            })
            .collect()
    }
}

impl DrawSink for VecSink {
    fn start(&self, info: &RunInfo) -> Result<()> {
        let mut chains = self.chains.lock().map_err(|_| poisoned("VecSink"))?;
        if chains.len() < info.chains {
            chains.resize_with(info.chains, Vec::new);
        }
        Ok(())
    }
    fn draw(&self, event: DrawEvent<'_>) -> Result<()> {
        let mut chains = self.chains.lock().map_err(|_| poisoned("VecSink"))?;
        if chains.len() <= event.chain {
            chains.resize_with(event.chain + 1, Vec::new);
        }
        chains[event.chain].push((event.index, event.draw.clone()));
        Ok(())
    }
}

/// Two sinks fed with the same draws (for example a CSV file and memory).
impl<A: DrawSink, B: DrawSink> DrawSink for (A, B) {
    fn start(&self, info: &RunInfo) -> Result<()> {
        self.0.start(info)?;
        self.1.start(info)
    }
    fn draw(&self, event: DrawEvent<'_>) -> Result<()> {
        self.0.draw(event)?;
        self.1.draw(event)
    }
    fn finish(&self) -> Result<()> {
        let a = self.0.finish();
        let b = self.1.finish();
        a.and(b)
    }
}

impl<S: DrawSink + ?Sized> DrawSink for &S {
    fn start(&self, info: &RunInfo) -> Result<()> {
        (**self).start(info)
    }
    fn draw(&self, event: DrawEvent<'_>) -> Result<()> {
        (**self).draw(event)
    }
    fn finish(&self) -> Result<()> {
        (**self).finish()
    }
}

fn poisoned(what: &str) -> DpmmError {
    DpmmError::Io {
        path: what.to_string(),
        message: "lock poisoned by a panicking thread".into(),
    }
}

/// Column layout of [`CsvDrawWriter`].
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum CsvLayout {
    /// `chain,draw,<scalars>,K,c[<name>]...` with 0-based `chain` and `draw`
    /// (the index of the kept draw): ArviZ's dimension names. Read with
    /// pandas and xarray:
    /// `ds = pd.read_csv(f).set_index(["chain", "draw"]).to_xarray()`, then
    /// `az.convert_to_inference_data(ds)`.
    #[default]
    ArviZ,
    /// `.chain,.iteration,.draw,<scalars>,K,c[<name>]...` with 1-based
    /// values: the reserved columns of R's `posterior` package, so
    /// `posterior::as_draws_df(read.csv(f, check.names = FALSE))` reads it as is
    /// (`.draw` = `(chain - 1) * samples + iteration`).
    Posterior,
}

/// Writes draws as CSV rows, one per kept draw per chain, flushed after each
/// row so an interrupted run leaves a valid file.
///
/// Columns: the chain and draw index (see [`CsvLayout`]), the scalars in
/// [`Model::scalar_names`](crate::model::Model::scalar_names) order, then
/// (for mixtures) `K`, the number of clusters (omitted when a scalar is
/// already named `K`), and one column `c[<trajectory>]` per trajectory with
/// its 0-based cluster label. Values are written with Rust's shortest
/// round-trip float formatting, so they read back bit for bit.
///
/// ```
/// use dpmm_core::chain::{CsvDrawWriter, CsvLayout, DrawSink, DrawEvent, RunInfo};
/// use dpmm_core::model::Draw;
/// let w = CsvDrawWriter::new(Vec::new(), vec!["a".into(), "b".into()], CsvLayout::ArviZ);
/// w.start(&RunInfo { scalar_names: vec!["sigma2".into()], chains: 1, samples: 1, resumed: false }).unwrap();
/// let d = Draw { scalars: vec![0.5], assignments: Some(vec![0, 1]), coefficients: vec![] };
/// w.draw(DrawEvent { chain: 0, index: 0, sweep: 3, draw: &d }).unwrap();
/// let text = String::from_utf8(w.into_inner().unwrap()).unwrap();
/// assert_eq!(text, "chain,draw,sigma2,K,c[a],c[b]\n0,0,0.5,2,0,1\n");
/// ```
#[derive(Debug)]
pub struct CsvDrawWriter<W: Write + Send> {
    inner: Mutex<CsvState<W>>,
    names: Vec<String>,
    layout: CsvLayout,
}

#[derive(Debug)]
struct CsvState<W> {
    out: W,
    samples: usize,
    scalars: usize,
    write_k: bool,
    line: String,
}

impl<W: Write + Send> CsvDrawWriter<W> {
    /// A writer over `out` (wrap a file in a `BufWriter`); `trajectory_names`
    /// label the assignment columns (pass an empty vector for a model that is
    /// not a mixture).
    pub fn new(out: W, trajectory_names: Vec<String>, layout: CsvLayout) -> Self {
        Self {
            inner: Mutex::new(CsvState {
                out,
                samples: 0,
                scalars: 0,
                write_k: true,
                line: String::new(),
            }),
            names: trajectory_names,
            layout,
        }
    }

    /// The underlying writer.
    pub fn into_inner(self) -> Result<W> {
        self.inner
            .into_inner()
            .map(|s| s.out)
            .map_err(|_| poisoned("CsvDrawWriter"))
    }

    fn io(e: std::io::Error) -> DpmmError {
        DpmmError::Io {
            path: "draws csv".into(),
            message: e.to_string(),
        }
    }
}

impl CsvDrawWriter<std::io::BufWriter<std::fs::File>> {
    /// Create (or, when `append` is true, append to) the file at `path`.
    pub fn create(
        path: &std::path::Path,
        trajectory_names: Vec<String>,
        layout: CsvLayout,
        append: bool,
    ) -> Result<Self> {
        let file = std::fs::OpenOptions::new()
            .create(true)
            .write(true)
            .append(append)
            .truncate(!append)
            .open(path)
            .map_err(|e| DpmmError::Io {
                path: path.display().to_string(),
                message: e.to_string(),
            })?;
        Ok(Self::new(
            std::io::BufWriter::new(file),
            trajectory_names,
            layout,
        ))
    }
}

fn csv_field(name: &str, out: &mut String) {
    if name.contains([',', '"', '\n', '\r']) {
        out.push('"');
        out.push_str(&name.replace('"', "\"\""));
        out.push('"');
    } else {
        out.push_str(name);
    }
}

impl<W: Write + Send> DrawSink for CsvDrawWriter<W> {
    fn start(&self, info: &RunInfo) -> Result<()> {
        let mut st = self.inner.lock().map_err(|_| poisoned("CsvDrawWriter"))?;
        st.samples = info.samples;
        st.scalars = info.scalar_names.len();
        st.write_k = !info.scalar_names.iter().any(|n| n == "K");
        if info.resumed {
            return Ok(());
        }
        let mut header = String::new();
        header.push_str(match self.layout {
            CsvLayout::ArviZ => "chain,draw",
            CsvLayout::Posterior => ".chain,.iteration,.draw",
        });
        for n in &info.scalar_names {
            header.push(',');
            csv_field(n, &mut header);
        }
        if !self.names.is_empty() {
            if st.write_k {
                header.push_str(",K");
            }
            for n in &self.names {
                header.push(',');
                csv_field(&format!("c[{n}]"), &mut header);
            }
        }
        header.push('\n');
        st.out.write_all(header.as_bytes()).map_err(Self::io)?;
        st.out.flush().map_err(Self::io)
    }

    fn draw(&self, event: DrawEvent<'_>) -> Result<()> {
        use std::fmt::Write as _;
        let mut guard = self.inner.lock().map_err(|_| poisoned("CsvDrawWriter"))?;
        let st = &mut *guard;
        let d = event.draw;
        if d.scalars.len() != st.scalars {
            return Err(DpmmError::DimensionMismatch {
                trajectory: "-".into(),
                field: format!("scalars of draw {} of chain {}", event.index, event.chain),
                expected: st.scalars,
                got: d.scalars.len(),
            });
        }
        st.line.clear();
        let _ = match self.layout {
            CsvLayout::ArviZ => write!(st.line, "{},{}", event.chain, event.index),
            CsvLayout::Posterior => write!(
                st.line,
                "{},{},{}",
                event.chain + 1,
                event.index + 1,
                event.chain * st.samples + event.index + 1
            ),
        };
        for v in &d.scalars {
            let _ = write!(st.line, ",{v}");
        }
        if !self.names.is_empty() {
            let labels = d.assignments.as_deref().unwrap_or(&[]);
            if labels.len() != self.names.len() {
                return Err(DpmmError::DimensionMismatch {
                    trajectory: "-".into(),
                    field: format!(
                        "assignments of draw {} of chain {}",
                        event.index, event.chain
                    ),
                    expected: self.names.len(),
                    got: labels.len(),
                });
            }
            if st.write_k {
                let k = crate::summary::n_clusters(labels);
                let _ = write!(st.line, ",{k}");
            }
            for l in labels {
                let _ = write!(st.line, ",{l}");
            }
        }
        st.line.push('\n');
        let CsvState { out, line, .. } = st;
        out.write_all(line.as_bytes()).map_err(Self::io)?;
        out.flush().map_err(Self::io)
    }

    fn finish(&self) -> Result<()> {
        let mut st = self.inner.lock().map_err(|_| poisoned("CsvDrawWriter"))?;
        st.out.flush().map_err(Self::io)
    }
}

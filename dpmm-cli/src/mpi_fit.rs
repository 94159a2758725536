//! `dpmm mpi-fit` (cargo feature `mpi`): the slice sampler
//! ([`dpmm::slice`]) sharded over MPI ranks, under `mpirun -np R`.
//!
//! - Every rank parses the input and keeps only its share: trajectories
//!   `r m / R .. (r + 1) m / R` in file order (a deterministic split); the
//!   fixed-point scale of the exact sums is the whole data set's, so it is
//!   the same on every rank.
//! - Each sweep: rank 0 broadcasts the global state (`3 + K* (p + 1)`
//!   doubles), every rank assigns its own trajectories, and the
//!   per-component sums cross the network in one reduction step: an
//!   `MPI_Allreduce` SUM of `K* (2 + 3 (p (p + 1) / 2 + p + 1))` 64-bit
//!   integers and an `MPI_Allreduce` MIN of `K*` doubles (two calls:
//!   rsmpi's user-defined operations would need libffi). Nothing grows with
//!   `m`.
//! - Rank 0 alone draws the global parameters and writes every output:
//!   `trace.csv` (per sweep: `K`, `sigma2`, `lambda2`, `alpha`, every
//!   cluster's coefficients, exact to the bit), `labels.csv` (the final
//!   partition, gathered once at the end) and `comm.json` (bytes sent per
//!   sweep).
//! - Chain `0`'s random streams of the library (`dpmm::chain::stream(seed,
//!   0, sweep)`) drive rank 0; trajectories draw from their own streams, so
//!   any number of ranks gives the same files byte for byte.
//! - An error on any rank prints `error: rank R: ...` (one line) and aborts
//!   every rank (`MPI_Abort`).
//!
//! Not yet: checkpoints, `--resume`, summaries and plots (use `dpmm fit
//! --sampler slice` on one process for those).

use crate::cli::MpiFitArgs;
use crate::error::{CliError, CliResult};
use crate::fit::data::{self, Transform};
use dpmm::chain::stream;
use dpmm::data::Dataset;
use dpmm::model::Init;
use dpmm::slice::SliceDpmm;
use dpmm::slice::fixed::FixedScale;
use dpmm::slice::reduce::{Communicator, Sums};
use dpmm::sparse::SparseDpmmConfig;
use mpi::collective::SystemOperation;
use mpi::topology::SimpleCommunicator;
use mpi::traits::{Communicator as _, CommunicatorCollectives, Root};
use std::cell::Cell;
use std::fmt::Write as _;
use std::io::Write as _;

/// The world communicator, counting the bytes this rank sends.
struct World<'a> {
    world: &'a SimpleCommunicator,
    sent: Cell<u64>,
}

impl Communicator for World<'_> {
    fn is_root(&self) -> bool {
        self.world.rank() == 0
    }
    fn all_reduce(&self, sums: &mut Sums) -> dpmm::Result<()> {
        let mut ints = vec![0i64; sums.ints.len()];
        self.world
            .all_reduce_into(&sums.ints[..], &mut ints[..], SystemOperation::sum());
        let mut mins = vec![0f64; sums.mins.len()];
        self.world
            .all_reduce_into(&sums.mins[..], &mut mins[..], SystemOperation::min());
        self.sent
            .set(self.sent.get() + 8 * (ints.len() + mins.len()) as u64);
        sums.ints = ints;
        sums.mins = mins;
        Ok(())
    }
    fn broadcast(&self, buf: &mut Vec<f64>) -> dpmm::Result<()> {
        let root = self.world.process_at_rank(0);
        let mut len = buf.len() as u64;
        root.broadcast_into(&mut len);
        buf.resize(len as usize, 0.0);
        root.broadcast_into(&mut buf[..]);
        if self.is_root() {
            self.sent.set(self.sent.get() + 8 * (1 + len));
        }
        Ok(())
    }
}

/// Run `dpmm mpi-fit` on this rank; an error aborts every rank.
pub fn run(args: &MpiFitArgs) -> CliResult<()> {
    let universe =
        mpi::initialize().ok_or_else(|| CliError::Usage("MPI is already initialised".into()))?;
    let world = universe.world();
    match run_rank(&world, args) {
        Ok(()) => Ok(()),
        Err(e) => {
            eprintln!("error: rank {}: {e}", world.rank());
            let _ = std::io::stderr().flush();
            world.abort(2)
        }
    }
}

fn run_rank(world: &SimpleCommunicator, args: &MpiFitArgs) -> CliResult<()> {
    let (rank, size) = (world.rank() as usize, world.size() as usize);
    let a = &args.input;
    let format = match a.format {
        crate::input::Format::Auto => crate::input::detect(&a.input)?,
        f => f,
    };
    let mut transform = Transform {
        format,
        features: a.features.clone(),
        normalization: None,
        dt: a.dt,
    };
    let mut loaded = data::load(&a.input, &mut transform, a.normalize, rank != 0)?;
    let all = loaded.take_dataset()?;
    let m = all.len();
    let (lo, hi) = (rank * m / size, (rank + 1) * m / size);
    let scale = FixedScale::new(all.stats()).map_err(|e| lib("fixed-point scale", e))?;
    let local = Dataset::from_systems(all.systems()[lo..hi].to_vec())
        .map_err(|e| lib(&format!("rank {rank}'s share {lo}..{hi}"), e))?;
    drop(all);
    let config = SparseDpmmConfig {
        init: Init::OneCluster,
        ..SparseDpmmConfig::default()
    };
    let model = SliceDpmm::new(local, config)
        .and_then(|s| s.with_global(lo, scale))
        .map_err(|e| lib("setting up the sampler", e))?;
    let comm = World {
        world,
        sent: Cell::new(0),
    };
    let root = rank == 0;
    let mut trace = String::new();
    let mut rng = stream(args.seed, 0, 0);
    let mut state = model
        .init_with(&comm, args.init_clusters.min(m), &mut rng)
        .map_err(|e| lib("initial state", e))?;
    let setup_bytes = comm.sent.get();
    let started = std::time::Instant::now();
    for sweep in 1..=args.sweeps {
        let mut rng = stream(args.seed, 0, sweep);
        model
            .sweep_with(&comm, &mut state, &mut rng)
            .map_err(|e| lib(&format!("sweep {sweep}"), e))?;
        if root {
            let s = &state.sparse;
            let _ = write!(
                trace,
                "{sweep},{},{:?},{:?},{:?}",
                s.clusters.len(),
                s.sigma2,
                s.lambda2,
                s.alpha
            );
            for c in &s.clusters {
                for b in c.beta.iter() {
                    let _ = write!(trace, ",{b:?}");
                }
            }
            trace.push('\n');
        }
    }
    let secs = started.elapsed().as_secs_f64();
    // the final partition, gathered once (m integers)
    let mut mine = vec![0i64; m];
    for (i, &l) in state.sparse.labels.iter().enumerate() {
        mine[lo + i] = l as i64 + 1;
    }
    let mut labels = vec![0i64; m];
    world.all_reduce_into(&mine[..], &mut labels[..], SystemOperation::sum());
    if root {
        let out = &args.out;
        std::fs::create_dir_all(out).map_err(|e| CliError::io(out, e))?;
        let write = |name: &str, text: &str| {
            let p = out.join(name);
            std::fs::write(&p, text).map_err(|e| CliError::io(&p, e))
        };
        write(
            "trace.csv",
            &format!("sweep,K,sigma2,lambda2,alpha,beta...\n{trace}"),
        )?;
        let mut csv = String::from("trajectory,label\n");
        for (name, l) in loaded.names.iter().zip(&labels) {
            let _ = writeln!(csv, "{name},{l}");
        }
        write("labels.csv", &csv)?;
        let per_sweep = (comm.sent.get() - setup_bytes) as f64 / args.sweeps.max(1) as f64;
        write(
            "comm.json",
            &format!(
                "{{\"ranks\": {size}, \"trajectories\": {m}, \"sweeps\": {}, \"seconds\": {secs}, \"bytes_sent_by_rank0_per_sweep\": {per_sweep}, \"final_k\": {}}}\n",
                args.sweeps,
                state.sparse.clusters.len()
            ),
        )?;
    }
    Ok(())
}

fn lib(what: &str, e: dpmm::DpmmError) -> CliError {
    CliError::library(what.to_string(), e)
}

//! The distributed path of the slice sampler without MPI: ranks as threads
//! of one process, with a [`Communicator`] built on a barrier (`Threads`),
//! each rank holding only its share of the trajectories
//! ([`SliceDpmm::with_global`]: its offset and the whole data set's
//! fixed-point scale) and rank 0 alone drawing the global parameters.
//! 1 rank and 3 ranks (uneven shares) must give rank 0 the same chain bit
//! for bit, and the gathered labels must agree. `dpmm-cli`'s `mpi` feature
//! runs the same code over MPI.

mod engine_common;

use dpmm_core::data::Dataset;
use dpmm_core::slice::fixed::FixedScale;
use dpmm_core::slice::reduce::{Communicator, Sums};
use dpmm_core::slice::{SliceDpmm, SliceState};
use dpmm_core::sparse::SparseDpmmConfig;
use dpmm_core::{DpmmError, Result};
use engine_common::{Design, mixture};
use rand::SeedableRng;
use std::sync::{Arc, Barrier, Mutex};

/// What the rank threads share.
struct Hub {
    barrier: Barrier,
    sums: Mutex<Option<Sums>>,
    buf: Mutex<Vec<f64>>,
}

/// One rank's view of the hub.
struct Threads {
    rank: usize,
    hub: Arc<Hub>,
}

fn poisoned<T>(_: T) -> DpmmError {
    DpmmError::Config("a rank thread panicked".into())
}

impl Communicator for Threads {
    fn is_root(&self) -> bool {
        self.rank == 0
    }
    fn all_reduce(&self, sums: &mut Sums) -> Result<()> {
        self.hub.barrier.wait();
        {
            let mut total = self.hub.sums.lock().map_err(poisoned)?;
            match total.as_mut() {
                None => *total = Some(sums.clone()),
                Some(t) => t.merge(sums),
            }
        }
        self.hub.barrier.wait();
        if let Some(t) = self.hub.sums.lock().map_err(poisoned)?.as_ref() {
            sums.clone_from(t);
        }
        self.hub.barrier.wait();
        if self.rank == 0 {
            *self.hub.sums.lock().map_err(poisoned)? = None;
        }
        self.hub.barrier.wait();
        Ok(())
    }
    fn broadcast(&self, buf: &mut Vec<f64>) -> Result<()> {
        if self.rank == 0 {
            self.hub.buf.lock().map_err(poisoned)?.clone_from(buf);
        }
        self.hub.barrier.wait();
        if self.rank != 0 {
            let shared = self.hub.buf.lock().map_err(poisoned)?;
            buf.clone_from(&shared);
        }
        self.hub.barrier.wait();
        Ok(())
    }
}

/// Rank 0's state after each sweep and every rank's final labels, for the
/// data split into `shares` (contiguous, in order).
fn run(data: &Dataset, shares: &[usize], sweeps: usize) -> (Vec<SliceState>, Vec<usize>) {
    let scale = FixedScale::new(data.stats()).unwrap();
    let hub = Arc::new(Hub {
        barrier: Barrier::new(shares.len()),
        sums: Mutex::new(None),
        buf: Mutex::new(Vec::new()),
    });
    let mut starts = vec![0];
    for s in shares {
        starts.push(starts.last().unwrap() + s);
    }
    let out: Vec<(Vec<SliceState>, Vec<usize>)> = std::thread::scope(|scope| {
        let handles: Vec<_> = (0..shares.len())
            .map(|rank| {
                let (a, b) = (starts[rank], starts[rank + 1]);
                let local = Dataset::from_systems(data.systems()[a..b].to_vec()).unwrap();
                let comm = Threads {
                    rank,
                    hub: Arc::clone(&hub),
                };
                let scale = scale.clone();
                scope.spawn(move || {
                    let model = SliceDpmm::new(local, SparseDpmmConfig::default())
                        .unwrap()
                        .with_global(a, scale)
                        .unwrap();
                    // every rank's generator: only rank 0's is used
                    let mut rng = rand::rngs::StdRng::seed_from_u64(21);
                    let mut state = model.init_with(&comm, 1, &mut rng).unwrap();
                    let mut trace = Vec::new();
                    for _ in 0..sweeps {
                        model.sweep_with(&comm, &mut state, &mut rng).unwrap();
                        trace.push(state.clone());
                    }
                    (trace, state.sparse.labels)
                })
            })
            .collect();
        handles.into_iter().map(|h| h.join().unwrap()).collect()
    });
    let labels = out.iter().flat_map(|(_, l)| l.iter().copied()).collect();
    (out.into_iter().next().unwrap().0, labels)
}

#[test]
fn one_and_three_ranks_give_the_same_chain() {
    let (data, _) = mixture(120, 4, 8, 4, 1.0, Design::Full, 4);
    let (one, labels_one) = run(&data, &[120], 150);
    let (three, labels_three) = run(&data, &[50, 31, 39], 150);
    let params = |s: &SliceState| {
        (
            s.sparse.clusters.clone(),
            s.sparse.sigma2,
            s.sparse.lambda2,
            s.sparse.alpha,
            s.summary.clone(),
            s.next_seed,
        )
    };
    for (t, (a, b)) in one.iter().zip(&three).enumerate() {
        assert!(params(a) == params(b), "rank 0 differs at sweep {t}");
    }
    assert_eq!(labels_one, labels_three);
    let ks: Vec<usize> = one.iter().map(|s| s.sparse.clusters.len()).collect();
    eprintln!("K per sweep: {ks:?}");
    assert!(ks.iter().max() >= Some(&4), "clusters never opened: {ks:?}");
}

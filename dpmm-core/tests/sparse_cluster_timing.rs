//! CPU time of the non-assignment half of a [`SparseDpmm`] sweep (cluster
//! statistics, `beta`, `tau2`, `sigma2`, `lambda2`, `alpha`), measured as
//! the difference between a full sweep and an assignment-only sweep run from
//! the same state with the same random stream, so both make the same
//! assignment moves and the difference is exactly the cluster and
//! hyperparameter updates; and the time of `record` (whose log joint density
//! is computed from cluster statistics).
//!
//! With one thread everything runs inside a one-thread rayon pool, on its
//! worker, and is timed in that thread's CPU time
//! (`clock_gettime(CLOCK_THREAD_CPUTIME_ID)`, Linux), which other processes
//! sharing the cores do not inflate (and which, unlike the process CPU time, does not count
//! idle rayon workers spinning after a parallel section). With two threads
//! it is timed in wall-clock time. Medians over repetitions. Same synthetic
//! data as `sparse_timing` (m = 474, p = 71, n = 44, K = 30). Ignored by
//! default:
//! `cargo test --release -p dpmm-core --test sparse_cluster_timing -- --ignored --nocapture`
//! (`DP_TIMING_REPS` sets the number of repetitions, default 40;
//! `DP_TIMING_THREADS` the thread counts, default `1,2`).

use dpmm_core::model::{Init, Model};
use dpmm_core::sim::synthetic::sparse_linear_mixture;
use dpmm_core::sparse::{NewClusterScheme, SparseDpmm, SparseDpmmConfig};
use rand::SeedableRng;

#[repr(C)]
struct Timespec {
    tv_sec: i64,
    tv_nsec: i64,
}

unsafe extern "C" {
    fn clock_gettime(clock: i32, ts: *mut Timespec) -> i32;
}

/// CPU time of the calling thread (ns), `clock_gettime(CLOCK_THREAD_CPUTIME_ID)`
/// (Linux, 64-bit): exact, unlike `/proc/thread-self/schedstat`, which is
/// only updated at scheduler ticks for a running thread.
fn thread_cpu_ns() -> u64 {
    const CLOCK_THREAD_CPUTIME_ID: i32 = 3;
    let mut ts = Timespec {
        tv_sec: 0,
        tv_nsec: 0,
    };
    // SAFETY: `ts` is a valid, writable timespec; the call only writes it.
    let rc = unsafe { clock_gettime(CLOCK_THREAD_CPUTIME_ID, &mut ts) };
    assert_eq!(rc, 0, "clock_gettime failed");
    ts.tv_sec as u64 * 1_000_000_000 + ts.tv_nsec as u64
}

/// Elapsed time in ns: the calling thread's CPU time with one thread, wall
/// time otherwise.
fn clock(threads: usize, start: std::time::Instant) -> u64 {
    if threads == 1 {
        thread_cpu_ns()
    } else {
        start.elapsed().as_nanos() as u64
    }
}

fn median(mut v: Vec<f64>) -> f64 {
    v.sort_by(f64::total_cmp);
    v[v.len() / 2]
}

#[test]
#[ignore = "timing: run with cargo test --release -p dpmm-core --test sparse_cluster_timing -- --ignored --nocapture"]
fn cluster_updates_cpu_time() {
    let (data, labels) = sparse_linear_mixture(474, 71, 44, 30, 0.3, 42).expect("synthetic data");
    let reps: usize = std::env::var("DP_TIMING_REPS")
        .ok()
        .and_then(|v| v.parse().ok())
        .unwrap_or(40);
    let threads: Vec<usize> = std::env::var("DP_TIMING_THREADS")
        .ok()
        .map(|v| v.split(',').filter_map(|x| x.parse().ok()).collect())
        .unwrap_or_else(|| vec![1, 2]);
    for (name, scheme) in [
        ("alg2_laplace", NewClusterScheme::PaperLaplace),
        (
            "alg8_exact_m3",
            NewClusterScheme::ExactAuxiliary { m_aux: 3 },
        ),
    ] {
        let config = SparseDpmmConfig {
            scheme,
            init: Init::Labels(labels.clone()),
            ..SparseDpmmConfig::default()
        };
        let model = SparseDpmm::new(data.clone(), config).unwrap();
        for &nt in &threads {
            let pool = rayon::ThreadPoolBuilder::new()
                .num_threads(nt)
                .build()
                .unwrap();
            pool.install(|| {
                let mut rng = rand::rngs::StdRng::seed_from_u64(7);
                let mut state = model.init(&mut rng).unwrap();
                model.sweep(&mut state, &mut rng).unwrap();
                let (mut full, mut assign, mut record) = (Vec::new(), Vec::new(), Vec::new());
                let start = std::time::Instant::now();
                for rep in 0..reps {
                    let seed = 1000 + rep as u64;
                    let mut s_assign = state.clone();
                    let mut r_assign = rand::rngs::StdRng::seed_from_u64(seed);
                    let mut rng = rand::rngs::StdRng::seed_from_u64(seed);
                    let t0 = clock(nt, start);
                    model.assignment_sweep(&mut s_assign, &mut r_assign).unwrap();
                    let t1 = clock(nt, start);
                    model.sweep(&mut state, &mut rng).unwrap();
                    let t2 = clock(nt, start);
                    let draw = model.record(&state);
                    let t3 = clock(nt, start);
                    assert!(draw.scalars.iter().all(|x| x.is_finite()));
                    assign.push((t1 - t0) as f64 / 1e6);
                    full.push((t2 - t1) as f64 / 1e6);
                    record.push((t3 - t2) as f64 / 1e6);
                }
                let diffs: Vec<f64> = full.iter().zip(&assign).map(|(f, a)| f - a).collect();
                let what = if nt == 1 { "thread CPU" } else { "wall" };
                eprintln!(
                    "m = 474 {name}, {nt} thread(s): median {what} ms over {reps} reps: full sweep {:.3}, \
                     assignment sweep {:.3}, full - assignment {:.3}; record (log joint) {:.3}; K = {}",
                    median(full),
                    median(assign),
                    median(diffs),
                    median(record),
                    state.clusters.len()
                );
            });
        }
    }
}

//! The memory model of a fit (README "### Scale"), measured by counting the
//! bytes every allocation of this test binary holds (a counting global
//! allocator), stage by stage, for `m` trajectories of `n` rows and `p`
//! features, exact scheme (the CLI's default):
//!
//! | stage | what is held | bytes per trajectory |
//! |---|---|---|
//! | data | `LinearSystem`: `X` (`n x p`) and `Y` | `8 (n p + n)` |
//! | dataset | `Dataset` adds `SuffStats`: `X'X` (`p x p`), `X'Y` | `8 (p^2 + p)` |
//! | sampler | `LinearShared`: the factor `R_i` (`r = min(n, p)` rows padded to 8, with `c_i`), `R_i'c_i`, pivots | `8 (ceil8(r) (p + 1) + p) + 4 r + 64` (allocated at their exact size) |
//! | sweeps | assignments, screen references, scratch (measured, not derived) | `320 + 108 000 / m` |
//!
//! and per cluster `8 (p^2 + p (p + 1) / 2 + 4 p)` (the cluster's `X'X`,
//! `X'Y` in the statistics cache, a packed Cholesky workspace, its
//! parameters). At `n = 44, p = 71` the data is 25.4 KB and at m = 5000 a
//! fit peaks at 95 KB per trajectory (3.7 times the data: issue 18's
//! target of about 2x is not met; the excess: `X` (25 KB) is kept beside
//! the factor that replaces it, and `X'X` (41 KB) beside its factor; the
//! factor's tiles, which grew by doubling to 1.6x their size, are now
//! allocated exactly) and
//! 63 KB per cluster, so
//! a start from singletons (`--init singletons`, the CLI's default) holds
//! `m` clusters, 2.5 times the data again, during its first sweep.
//!
//! The default test checks the model at a small `m` (each stage's measured
//! bytes per trajectory within 10% of the formula); the ignored test runs
//! `m = 5000` and prints the table (one test at a time: the counters are
//! global to the binary):
//! `cargo test --release -p dpmm-cli --test memory_model -- --ignored --nocapture --test-threads=1`.

use dpmm::data::{Dataset, LinearSystem};
use dpmm::model::{Init, Model};
use dpmm::sparse::{SparseDpmm, SparseDpmmConfig};
use nalgebra::{DMatrix, DVector};
use rand::SeedableRng;
use rand::rngs::StdRng;
use std::alloc::{GlobalAlloc, Layout, System};
use std::sync::Mutex;
use std::sync::atomic::{AtomicUsize, Ordering};

/// Counts the bytes held and the peak since the last reset.
struct Counting;

static HELD: AtomicUsize = AtomicUsize::new(0);
static PEAK: AtomicUsize = AtomicUsize::new(0);

unsafe impl GlobalAlloc for Counting {
    unsafe fn alloc(&self, layout: Layout) -> *mut u8 {
        let p = unsafe { System.alloc(layout) };
        if !p.is_null() {
            let now = HELD.fetch_add(layout.size(), Ordering::Relaxed) + layout.size();
            PEAK.fetch_max(now, Ordering::Relaxed);
        }
        p
    }
    unsafe fn dealloc(&self, ptr: *mut u8, layout: Layout) {
        unsafe { System.dealloc(ptr, layout) };
        HELD.fetch_sub(layout.size(), Ordering::Relaxed);
    }
}

#[global_allocator]
static GLOBAL: Counting = Counting;

/// One measurement at a time (the counters are global to the binary).
static SERIAL: Mutex<()> = Mutex::new(());

fn held() -> usize {
    HELD.load(Ordering::Relaxed)
}

/// Bytes per trajectory of each stage, and the peak during the sweeps.
#[derive(Debug)]
struct Measured {
    data: f64,
    dataset: f64,
    sampler: f64,
    sweeps: f64,
    peak: f64,
    /// Clusters after the sweeps.
    k: usize,
}

/// Bytes per trajectory the sweeps add besides their clusters, and bytes
/// they add once (per-thread scratch), measured at `m = 64` and `m = 5000`
/// (not derived).
const SWEEP_STATE: f64 = 320.0;
const SWEEP_FIXED: f64 = 108_000.0;

/// The model's bytes per trajectory of each stage (module doc); the
/// sweeps' stage without its clusters.
fn model(n: usize, p: usize) -> [f64; 4] {
    let r = n.min(p);
    let f = |x: usize| 8.0 * x as f64;
    [
        f(n * p + n),
        f(p * p + p),
        f(r.div_ceil(8) * 8 * (p + 1) + p) + 4.0 * r as f64 + 64.0,
        SWEEP_STATE,
    ]
}

/// The model with the sweeps' stage completed for `m` trajectories and `k`
/// clusters.
fn sweeps_model(mut want: [f64; 4], m: usize, p: usize, k: usize) -> [f64; 4] {
    want[3] += (SWEEP_FIXED + k as f64 * cluster_model(p)) / m as f64;
    want
}

/// The model's bytes per cluster: its `X'X` and `X'Y` in the statistics
/// cache, a packed Cholesky workspace, and `O(p)` parameters.
fn cluster_model(p: usize) -> f64 {
    8.0 * (p * p + p * (p + 1) / 2 + 4 * p) as f64
}

fn system(i: usize, n: usize, p: usize) -> (String, LinearSystem) {
    // Deterministic, full rank, two behaviours.
    let mut z = i as u64 * 7919 + 1;
    let mut next = || {
        z = z
            .wrapping_mul(6364136223846793005)
            .wrapping_add(1442695040888963407);
        ((z >> 11) as f64 / (1u64 << 53) as f64) - 0.5
    };
    let x = DMatrix::from_fn(n, p, |_, _| next());
    let beta = DVector::from_fn(p, |j, _| if (j + i).is_multiple_of(2) { 1.0 } else { 0.0 });
    let y = &x * beta + DVector::from_fn(n, |_, _| 0.1 * next());
    let name = format!("t{i}");
    (name.clone(), LinearSystem::new(&name, y, x).unwrap())
}

fn measure(m: usize, n: usize, p: usize, sweeps: usize, init: Init) -> Measured {
    let _guard = SERIAL.lock().unwrap_or_else(|e| e.into_inner());
    let per = |bytes: usize| bytes as f64 / m as f64;
    let base = held();
    let items: Vec<(String, LinearSystem)> = (0..m).map(|i| system(i, n, p)).collect();
    let after_data = held();
    let data = Dataset::new(items).unwrap();
    let after_dataset = held();
    let config = SparseDpmmConfig {
        init,
        ..SparseDpmmConfig::default()
    };
    let model = SparseDpmm::new(data, config).unwrap();
    let after_sampler = held();
    let mut rng = StdRng::seed_from_u64(1);
    PEAK.store(held(), Ordering::Relaxed);
    let mut state = model.init(&mut rng).unwrap();
    for _ in 0..sweeps {
        model.sweep(&mut state, &mut rng).unwrap();
    }
    let after_sweeps = held();
    let peak = PEAK.load(Ordering::Relaxed);
    let out = Measured {
        data: per(after_data - base),
        dataset: per(after_dataset - after_data),
        sampler: per(after_sampler - after_dataset),
        sweeps: per(after_sweeps - after_sampler),
        peak: per(peak - base),
        k: state.clusters.len(),
    };
    drop(state);
    drop(model);
    out
}

fn check(m: usize, n: usize, p: usize, sweeps: usize) -> Measured {
    let got = measure(m, n, p, sweeps, Init::OneCluster);
    let want = sweeps_model(model(n, p), m, p, got.k);
    let stages = [got.data, got.dataset, got.sampler, got.sweeps];
    for (name, (g, w)) in ["data", "dataset", "sampler", "sweeps"]
        .iter()
        .zip(stages.iter().zip(want))
    {
        // The names and the vectors' headers add a little; 10% of each
        // stage bounds them at these sizes (the sampler's tiles are
        // allocated at their exact size).
        let hi = 1.10 * w;
        assert!(
            *g >= 0.90 * w && *g <= hi,
            "{name}: measured {g:.0} bytes per trajectory, model {w:.0} (m = {m}, n = {n}, p = {p}; {got:?})"
        );
    }
    let total: f64 = stages.iter().sum();
    assert!(
        got.peak >= total * 0.99,
        "peak {} below what is held {total}",
        got.peak
    );
    got
}

/// The model at m = 64 trajectories of 44 x 71 (the README's shape), with
/// two sweeps from one cluster: each stage within 10% of its formula; then
/// from singletons, the bytes per cluster within 10% of theirs.
#[test]
fn memory_per_trajectory_follows_the_model() {
    let got = check(64, 44, 71, 2);
    println!("{got:?}");
    // Per cluster: the same fit started from 64 singletons holds 63 more
    // clusters through its first sweep.
    let single = measure(64, 44, 71, 1, Init::Singletons);
    let per_cluster = (single.peak - got.peak) * 64.0 / 63.0;
    let want = cluster_model(71);
    println!("singletons {single:?}; per cluster {per_cluster:.0} bytes, model {want:.0}");
    assert!(
        (per_cluster - want).abs() <= 0.10 * want,
        "per cluster: measured {per_cluster:.0} bytes, model {want:.0}"
    );
}

/// The README's table: m = 5000 trajectories of 44 x 71, bytes per
/// trajectory of each stage against the model (about 1 GB of memory).
#[test]
#[ignore = "about 1 GB and a minute: cargo test --release -p dpmm-cli --test memory_model -- --ignored --nocapture --test-threads=1"]
fn memory_model_at_5000_trajectories() {
    let (m, n, p) = (5000, 44, 71);
    let got = check(m, n, p, 3);
    let want = sweeps_model(model(n, p), m, p, got.k);
    println!("| stage | measured bytes/trajectory | model |");
    println!("|---|---|---|");
    for (name, g, w) in [
        ("data (X, Y)", got.data, want[0]),
        ("dataset (+ X'X, X'Y)", got.dataset, want[1]),
        ("sampler (+ factors)", got.sampler, want[2]),
        ("sweeps (+ state, K clusters)", got.sweeps, want[3]),
    ] {
        println!("| {name} | {g:.0} | {w:.0} |");
    }
    println!(
        "| peak during the sweeps | {:.0} | {:.0} |",
        got.peak,
        want.iter().sum::<f64>()
    );
    println!("K = {}, per cluster (model) {:.0}", got.k, cluster_model(p));
}

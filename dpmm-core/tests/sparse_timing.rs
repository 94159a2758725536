//! Timing of one assignment sweep measured in CPU time, which, unlike
//! wall-clock time, is not inflated when other processes share the cores:
//! of the calling thread (`/proc/thread-self/schedstat`) and of the whole
//! process, rayon workers included (sum over `/proc/self/task/*/schedstat`). Same synthetic data as
//! `benches/sweep.rs` (p = 71, n = 44, K = 30). Ignored by default:
//! `cargo test --release -p dpmm-core --test sparse_timing -- --ignored --nocapture`.

use dpmm_core::data::Dataset;
use dpmm_core::model::{Init, Model};
use dpmm_core::sim::synthetic::sparse_linear_mixture;
use dpmm_core::sparse::{NewClusterScheme, SparseDpmm, SparseDpmmConfig};
use rand::SeedableRng;

const P: usize = 71;
const N: usize = 44;
const K: usize = 30;

fn cpu_ns() -> u64 {
    std::fs::read_to_string("/proc/thread-self/schedstat")
        .ok()
        .and_then(|s| s.split_whitespace().next().and_then(|v| v.parse().ok()))
        .unwrap_or(0)
}

/// CPU time of every thread of this process (ns).
fn process_cpu_ns() -> u64 {
    let Ok(dir) = std::fs::read_dir("/proc/self/task") else {
        return 0;
    };
    dir.filter_map(|e| e.ok())
        .filter_map(|e| std::fs::read_to_string(e.path().join("schedstat")).ok())
        .filter_map(|s| {
            s.split_whitespace()
                .next()
                .and_then(|v| v.parse::<u64>().ok())
        })
        .sum()
}

fn simulate(m: usize) -> (Dataset, Vec<usize>) {
    sparse_linear_mixture(m, P, N, K, 0.3, 42).expect("synthetic data")
}

#[test]
#[ignore = "timing: run with cargo test --release -p dpmm-core --test sparse_timing -- --ignored --nocapture"]
fn assignment_sweep_cpu_time() {
    let ms: Vec<usize> = std::env::var("DP_TIMING_M")
        .ok()
        .map(|v| v.split(',').filter_map(|x| x.parse().ok()).collect())
        .unwrap_or_else(|| vec![474]);
    for m in ms {
        let (data, labels) = simulate(m);
        for (name, scheme) in [
            ("alg2_laplace", NewClusterScheme::PaperLaplace),
            (
                "alg8_exact_m3",
                NewClusterScheme::ExactAuxiliary { m_aux: 3 },
            ),
        ] {
            if std::env::var("DP_TIMING_SCHEME").is_ok_and(|v| v != name) {
                continue;
            }
            let config = SparseDpmmConfig {
                scheme,
                init: Init::Labels(labels.clone()),
                ..SparseDpmmConfig::default()
            };
            let model = SparseDpmm::new(data.clone(), config).unwrap();
            let mut rng = rand::rngs::StdRng::seed_from_u64(7);
            let mut state = model.init(&mut rng).unwrap();
            model.sweep(&mut state, &mut rng).unwrap();
            let reps = std::env::var("DP_TIMING_REPS")
                .ok()
                .and_then(|v| v.parse().ok())
                .unwrap_or(if m > 1000 { 3 } else { 20 });
            let (c0, p0, t0) = (cpu_ns(), process_cpu_ns(), std::time::Instant::now());
            for _ in 0..reps {
                model.assignment_sweep(&mut state, &mut rng).unwrap();
            }
            // one untimed full sweep first: the assignment-only sweeps above
            // moved items without refreshing the cached cluster statistics,
            // so the first full sweep after them rebuilds every changed
            // cluster, which a chain of full sweeps does only for clusters
            // whose members changed in the last sweep
            model.sweep(&mut state, &mut rng).unwrap();
            let (c1, p1, t1) = (cpu_ns(), process_cpu_ns(), std::time::Instant::now());
            for _ in 0..reps {
                model.sweep(&mut state, &mut rng).unwrap();
            }
            let (p2, t2) = (process_cpu_ns(), std::time::Instant::now());
            let ms = |a: u64, b: u64| (b - a) as f64 / reps as f64 / 1e6;
            eprintln!(
                "m = {m} {name}: assignment sweep {:.2} ms CPU all threads ({:.2} ms this thread, {:.2} ms wall); \
                 full sweep {:.2} ms CPU all threads ({:.2} ms wall); K = {}",
                ms(p0, p1),
                ms(c0, c1),
                (t1 - t0).as_secs_f64() * 1e3 / reps as f64,
                ms(p1, p2),
                (t2 - t1).as_secs_f64() * 1e3 / reps as f64,
                state.clusters.len()
            );
        }
    }
}

//! Timing of one assignment sweep measured in CPU time of this thread
//! (`/proc/thread-self/schedstat`), which, unlike wall-clock time, is not
//! inflated when other processes share the cores. Same synthetic data as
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
            let reps = if m > 1000 { 3 } else { 20 };
            let (c0, t0) = (cpu_ns(), std::time::Instant::now());
            for _ in 0..reps {
                model.assignment_sweep(&mut state, &mut rng).unwrap();
            }
            let (c1, t1) = (cpu_ns(), std::time::Instant::now());
            for _ in 0..reps {
                model.sweep(&mut state, &mut rng).unwrap();
            }
            let c2 = cpu_ns();
            eprintln!(
                "m = {m} {name}: assignment sweep {:.2} ms CPU ({:.2} ms wall); full sweep {:.2} ms CPU; K = {}",
                (c1 - c0) as f64 / reps as f64 / 1e6,
                (t1 - t0).as_secs_f64() * 1e3 / reps as f64,
                (c2 - c1) as f64 / reps as f64 / 1e6,
                state.clusters.len()
            );
        }
    }
}

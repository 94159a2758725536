//! Diagnosis of the split-merge moves on the shapes benchmark (ignored: a
//! measurement). One chain per setting from the same seed; every `MIX_EVERY`
//! sweeps it prints `K`, `sigma2`, `lambda2`, `log_joint`, the ARI of the
//! current partition against the labels and the cumulative accepted moves.
//!
//! ```text
//! cargo test --release -p dpmm-core --test split_merge_diagnose -- --ignored --nocapture
//! MIX_SWEEPS=400 MIX_EVERY=25 MIX_MOVES=0,5 MIX_SCALES=conditional MIX_SEED=5 (defaults)
//! MIX_INIT=truth starts from the true labels (default: singletons)
//! ```

use dpmm_core::model::{Init, Model};
use dpmm_core::sim::shapes::{self, ShapesConfig};
use dpmm_core::sparse::{SparseDpmm, SparseDpmmConfig, SplitMerge, SplitScales};
use dpmm_core::summary::adjusted_rand_index;
use rand::SeedableRng;
use std::time::Instant;

fn env_usize(name: &str, default: usize) -> usize {
    std::env::var(name)
        .ok()
        .and_then(|v| v.parse().ok())
        .unwrap_or(default)
}

/// `MIX_SCALES=conditional|jitter` (default conditional).
fn scales() -> SplitScales {
    match std::env::var("MIX_SCALES").as_deref() {
        Ok("jitter") => SplitScales::Jitter,
        _ => SplitScales::Conditional,
    }
}

#[test]
#[ignore = "measurement: cargo test --release -p dpmm-core --test split_merge_diagnose -- --ignored --nocapture"]
fn trace_shapes() {
    let demos = shapes::generate(&ShapesConfig::default(), 1).unwrap();
    let data = shapes::dataset(&demos, shapes::DEFAULT_FEATURES).unwrap();
    let labels = shapes::labels(&demos);
    let sweeps = env_usize("MIX_SWEEPS", 400);
    let every = env_usize("MIX_EVERY", 25);
    let moves: Vec<usize> = std::env::var("MIX_MOVES")
        .unwrap_or_else(|_| "0,5".into())
        .split(',')
        .map(|s| s.trim().parse().unwrap())
        .collect();
    for mv in moves {
        let init = if std::env::var("MIX_INIT").as_deref() == Ok("truth") {
            Init::Labels(labels.clone())
        } else {
            Init::Singletons
        };
        let config = SparseDpmmConfig {
            init,
            ..SparseDpmmConfig::default()
        };
        let model = SparseDpmm::new(data.clone(), config)
            .unwrap()
            .with_split_merge(SplitMerge {
                moves_per_sweep: mv,
                gibbs_scans: env_usize("MIX_SCANS", 0),
                scales: scales(),
                ..SplitMerge::default()
            });
        let mut rng = rand::rngs::StdRng::seed_from_u64(env_usize("MIX_SEED", 5) as u64);
        let mut state = model.init(&mut rng).unwrap();
        let t0 = Instant::now();
        for s in 1..=sweeps {
            model.sweep(&mut state, &mut rng).unwrap();
            if s % every == 0 {
                let ari = adjusted_rand_index(&state.labels, &labels).unwrap();
                let c = model.split_merge_counts();
                eprintln!(
                    "moves {mv} sweep {s:5} t {:6.1}s K {:3} sigma2 {:.3e} lambda2 {:.3e} lj {:.1} ari {:.3} {}",
                    t0.elapsed().as_secs_f64(),
                    state.clusters.len(),
                    state.sigma2,
                    state.lambda2,
                    model.log_joint(&state),
                    ari,
                    c.map_or(String::new(), |c| format!(
                        "split {}/{} merge {}/{}",
                        c.splits_accepted, c.splits_proposed, c.merges_accepted, c.merges_proposed
                    ))
                );
            }
        }
        // which shapes share a cluster at the end
        let k = state.clusters.len();
        let mut shared: Vec<Vec<&str>> = vec![Vec::new(); k];
        for (s, shape) in shapes::Shape::ALL.iter().enumerate() {
            let mut counts = vec![0usize; k];
            for (l, &c) in labels.iter().zip(&state.labels) {
                if *l == s {
                    counts[c] += 1;
                }
            }
            for (c, &n) in counts.iter().enumerate() {
                if n > 0 {
                    shared[c].push(shape.name());
                }
            }
        }
        for (c, names) in shared.iter().enumerate().filter(|(_, n)| n.len() > 1) {
            eprintln!("moves {mv}: cluster {c} holds {names:?}");
        }
    }
}

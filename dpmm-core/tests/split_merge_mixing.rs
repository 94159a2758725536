//! The mixing benchmark of issue 17 (ignored: a measurement, not a check).
//! For 4 chains on two data sets, with and without the split-merge moves, in
//! the same run: wall time, split R-hat and bulk ESS of `K` and `log_joint`,
//! ESS of `K` per second, and the adjusted Rand index of each chain's Dahl
//! point clustering against the labels (min and max over chains) and of the
//! pooled draws.
//!
//! - `shapes`: [`dpmm_core::sim::shapes`] with its defaults (24 shapes x 8
//!   demonstrations), features `poly:2,rbf-grid:8x8:width=0.1` (the CLI's
//!   default library, p = 70);
//! - `robot`: issue 4's robot arena (`ArenaConfig::wide_routed()`: route
//!   rule, wide bumps, one controller update per step), 5 behaviours x 12
//!   trajectories of 200 steps, the 12 features (seed 1).
//!
//! Sampler settings are the CLI's defaults (`SparseDpmmConfig::default()`:
//! exact auxiliary scheme with 3 auxiliaries, `lambda2 ~ Gamma(1, 0.1)`,
//! `alpha ~ Gamma(1, 1)`, Jeffreys `sigma2`, singletons start).
//!
//! ```text
//! cargo test --release -p dpmm-core --test split_merge_mixing -- --ignored --nocapture
//! MIX_BURN=1000 MIX_SAMPLES=1000 MIX_MOVES=0,5 MIX_DATA=shapes,robot MIX_SCANS=0 MIX_SCALES=conditional MIX_NOISE=global (defaults)
//! ```
//!
//! `MIX_LAMBDA=gibbs,collapsed` adds rows with the `(lambda2, tau2)` block
//! (`SparseDpmm::with_collapsed_lambda2`) in place of `lambda2 | tau2`.
//! `MIX_NOISE=global,per-cluster` adds rows with a noise variance per
//! cluster (`SparseDpmm::with_cluster_noise` with the CLI's default prior,
//! `InvGamma(1, 1e-3)`; moves off, which that mode requires).

use dpmm_core::chain::{ChainConfig, Runner, VecSink};
use dpmm_core::model::Model;
use dpmm_core::sim::shapes::{self, ShapesConfig};
use dpmm_core::sim::{ArenaConfig, Behavior, FeatureSet, RobotArena};
use dpmm_core::sparse::{SparseDpmm, SparseDpmmConfig, SplitMerge, SplitScales};
use dpmm_core::summary::{adjusted_rand_index, dahl, ess_bulk, scalar_traces, split_rhat};
use std::time::Instant;

fn env_usize(name: &str, default: usize) -> usize {
    std::env::var(name)
        .ok()
        .and_then(|v| v.parse().ok())
        .unwrap_or(default)
}

fn env_list(name: &str, default: &str) -> Vec<String> {
    std::env::var(name)
        .unwrap_or_else(|_| default.into())
        .split(',')
        .map(|s| s.trim().to_string())
        .filter(|s| !s.is_empty())
        .collect()
}

struct Row {
    data: String,
    moves: usize,
    seconds: f64,
    rhat_k: f64,
    ess_k: f64,
    rhat_lj: f64,
    ess_lj: f64,
    rhat_l2: f64,
    ess_l2: f64,
    ari_min: f64,
    ari_max: f64,
    ari_pooled: f64,
    k_mean: f64,
    accept: String,
}

fn run_one(
    name: &str,
    data: dpmm_core::data::Dataset,
    labels: &[usize],
    moves: usize,
    scans: usize,
    per_cluster_noise: bool,
    collapsed_lambda2: bool,
) -> Row {
    let burn = env_usize("MIX_BURN", 1000);
    let samples = env_usize("MIX_SAMPLES", 1000);
    let mut model = SparseDpmm::new(data, SparseDpmmConfig::default()).unwrap();
    if per_cluster_noise {
        model = model.with_cluster_noise(1.0, 1e-3).unwrap();
    }
    if collapsed_lambda2 {
        model = model.with_collapsed_lambda2();
    }
    let model = model.with_split_merge(SplitMerge {
        moves_per_sweep: moves,
        gibbs_scans: scans,
        neighbours: env_usize("MIX_NEIGHBOURS", 8),
        assignment_sweep: true,
        scales: match std::env::var("MIX_SCALES").as_deref() {
            Ok("jitter") => SplitScales::Jitter,
            _ => SplitScales::Conditional,
        },
    });
    let config = ChainConfig::new()
        .chains(4)
        .burn_in(burn)
        .samples(samples)
        .seed(17);
    let sink = VecSink::new();
    let t0 = Instant::now();
    Runner::new(&model, config).run(&sink).unwrap();
    let seconds = t0.elapsed().as_secs_f64();
    let chains = sink.into_chains();
    let names = model.scalar_names();
    let ik = names.iter().position(|n| n == "K").unwrap();
    let il = names.iter().position(|n| n == "log_joint").unwrap();
    let tk = scalar_traces(&chains, ik).unwrap();
    let tl = scalar_traces(&chains, il).unwrap();
    let i2 = names.iter().position(|n| n == "lambda2").unwrap();
    let t2 = scalar_traces(&chains, i2).unwrap();
    let r2: Vec<&[f64]> = t2.iter().map(Vec::as_slice).collect();
    let rk: Vec<&[f64]> = tk.iter().map(Vec::as_slice).collect();
    let rl: Vec<&[f64]> = tl.iter().map(Vec::as_slice).collect();
    let per_chain: Vec<Vec<Vec<usize>>> = chains
        .iter()
        .map(|c| c.iter().map(|d| d.assignments.clone().unwrap()).collect())
        .collect();
    let aris: Vec<f64> = per_chain
        .iter()
        .map(|d| adjusted_rand_index(&dahl(d).unwrap().labels, labels).unwrap())
        .collect();
    let pooled: Vec<Vec<usize>> = per_chain.iter().flatten().step_by(4).cloned().collect();
    let ari_pooled = adjusted_rand_index(&dahl(&pooled).unwrap().labels, labels).unwrap();
    let k_mean = tk.iter().flatten().sum::<f64>() / (4 * samples) as f64;
    let accept = model.split_merge_counts().map_or("-".to_string(), |c| {
        format!(
            "split {}/{}, merge {}/{}",
            c.splits_accepted, c.splits_proposed, c.merges_accepted, c.merges_proposed
        )
    });
    Row {
        data: format!(
            "{name}{}{}",
            if per_cluster_noise {
                ", noise per cluster"
            } else {
                ""
            },
            if collapsed_lambda2 {
                ", (lambda2, tau2) block"
            } else {
                ""
            }
        ),
        moves,
        seconds,
        rhat_k: split_rhat(&rk).unwrap_or(f64::NAN),
        ess_k: ess_bulk(&rk).unwrap_or(f64::NAN),
        rhat_lj: split_rhat(&rl).unwrap_or(f64::NAN),
        ess_lj: ess_bulk(&rl).unwrap_or(f64::NAN),
        rhat_l2: split_rhat(&r2).unwrap_or(f64::NAN),
        ess_l2: ess_bulk(&r2).unwrap_or(f64::NAN),
        ari_min: aris.iter().copied().fold(f64::INFINITY, f64::min),
        ari_max: aris.iter().copied().fold(f64::NEG_INFINITY, f64::max),
        ari_pooled,
        k_mean,
        accept,
    }
}

#[test]
#[ignore = "benchmark: cargo test --release -p dpmm-core --test split_merge_mixing -- --ignored --nocapture"]
fn mixing_benchmark() {
    let moves_list: Vec<usize> = env_list("MIX_MOVES", "0,5")
        .iter()
        .map(|s| s.parse().unwrap())
        .collect();
    let scans = env_usize("MIX_SCANS", 0);
    let mut rows = Vec::new();
    for data in env_list("MIX_DATA", "shapes,robot") {
        let (dataset, labels, true_k) = match data.as_str() {
            "shapes" => {
                let demos = shapes::generate(&ShapesConfig::default(), 1).unwrap();
                let ds = shapes::dataset(&demos, shapes::DEFAULT_FEATURES).unwrap();
                (ds, shapes::labels(&demos), shapes::Shape::ALL.len())
            }
            "robot" => {
                // Issue 4's arena (route rule, the README's robot rows).
                let arena = RobotArena::new(ArenaConfig::wide_routed()).unwrap();
                let d = arena.generate(&Behavior::ALL, 12, 200, 1).unwrap();
                let ds = arena.dataset(&d.train, FeatureSet::Base12).unwrap();
                (ds, d.train_labels(), Behavior::ALL.len())
            }
            other => panic!("MIX_DATA: unknown data set {other}"),
        };
        eprintln!(
            "{data}: m = {}, p = {}, true K = {true_k}",
            dataset.len(),
            dataset.n_features()
        );
        for noise in env_list("MIX_NOISE", "global") {
            let per_cluster = match noise.as_str() {
                "global" => false,
                "per-cluster" => true,
                other => panic!("MIX_NOISE: unknown noise model {other}"),
            };
            for lambda in env_list("MIX_LAMBDA", "gibbs") {
                let collapsed = match lambda.as_str() {
                    "gibbs" => false,
                    "collapsed" => true,
                    other => panic!("MIX_LAMBDA: unknown lambda2 update {other}"),
                };
                for &moves in moves_list.iter().filter(|&&m| !per_cluster || m == 0) {
                    let row = run_one(
                        &data,
                        dataset.clone(),
                        &labels,
                        moves,
                        scans,
                        per_cluster,
                        collapsed,
                    );
                    eprintln!(
                        "  {noise} noise, {lambda} lambda2, moves {moves}: {:.1} s, {}",
                        row.seconds, row.accept
                    );
                    rows.push(row);
                }
            }
        }
    }
    println!(
        "\n| data | moves/sweep | wall s | R-hat K | ESS K | ESS K/s | R-hat log_joint | ESS log_joint | R-hat lambda2 | ESS lambda2 | mean K | ARI per chain | ARI pooled | accepted |"
    );
    println!("|---|---|---|---|---|---|---|---|---|---|---|---|---|---|");
    for r in &rows {
        println!(
            "| {} | {} | {:.1} | {:.3} | {:.0} | {:.2} | {:.3} | {:.0} | {:.3} | {:.0} | {:.1} | {:.3}-{:.3} | {:.3} | {} |",
            r.data,
            r.moves,
            r.seconds,
            r.rhat_k,
            r.ess_k,
            r.ess_k / r.seconds,
            r.rhat_lj,
            r.ess_lj,
            r.rhat_l2,
            r.ess_l2,
            r.k_mean,
            r.ari_min,
            r.ari_max,
            r.ari_pooled,
            r.accept
        );
    }
}

//! Issue 17's measurement of a noise variance per cluster (ignored: a
//! measurement, not a check). `SparseDpmm` (what `dpmm fit` runs) has one
//! global `sigma2`; a `dpmm::model!` mixture can declare `sigma2` inside the
//! cluster block. This runs the two declarations below, identical except for
//! the noise, on the low-noise shapes benchmark (`dpmm_core::sim::shapes`)
//! and reports, per model, the adjusted Rand index of each chain's Dahl
//! clustering against the shape labels, the mean `K`, and the wall time.
//!
//! ```text
//! cargo test --release --test split_merge_noise -- --ignored --nocapture
//! NOISE_BURN=500 NOISE_SAMPLES=500 (defaults)
//! ```

use dpmm::chain::{ChainConfig, Runner, VecSink};
use dpmm::model::Model;
use dpmm::sim::shapes::{self, ShapesConfig};
use dpmm::summary::{adjusted_rand_index, dahl};
use std::time::Instant;

dpmm::model! {
    /// The paper's model (global noise), the CLI's default priors.
    pub model GlobalNoise {
        hyper a: f64 = 1.0, b: f64 = 0.1, a_alpha: f64 = 1.0, b_alpha: f64 = 1.0;
        data y, x;
        sigma2 ~ Jeffreys;
        lambda2 ~ Gamma(a, b);
        alpha ~ Gamma(a_alpha, b_alpha);
        c[i] ~ DirichletProcess(alpha) {
            tau2[j] ~ Exponential(lambda2 / 2);
            beta[j] ~ Normal(0, sigma2 * tau2[j]);
        }
        y[i] ~ Normal(x[i] * beta[c[i]], sigma2);
        new_cluster = ExactAuxiliary(3);
    }
}

dpmm::model! {
    /// The same with a noise variance per cluster, `InvGamma(2, 2e-3)` (mean
    /// 2e-3, the global level the issue reports in the unit box).
    pub model ClusterNoise {
        hyper a0: f64 = 2.0, b0: f64 = 2e-3, a: f64 = 1.0, b: f64 = 0.1, a_alpha: f64 = 1.0, b_alpha: f64 = 1.0;
        data y, x;
        lambda2 ~ Gamma(a, b);
        alpha ~ Gamma(a_alpha, b_alpha);
        c[i] ~ DirichletProcess(alpha) {
            sigma2 ~ InvGamma(a0, b0);
            tau2[j] ~ Exponential(lambda2 / 2);
            beta[j] ~ Normal(0, sigma2 * tau2[j]);
        }
        y[i] ~ Normal(x[i] * beta[c[i]], sigma2[c[i]]);
        new_cluster = ExactAuxiliary(3);
    }
}

fn env_usize(name: &str, default: usize) -> usize {
    std::env::var(name)
        .ok()
        .and_then(|v| v.parse().ok())
        .unwrap_or(default)
}

fn report<M: Model>(name: &str, model: &M, labels: &[usize]) {
    let config = ChainConfig::new()
        .chains(4)
        .burn_in(env_usize("NOISE_BURN", 500))
        .samples(env_usize("NOISE_SAMPLES", 500))
        .seed(17);
    let sink = VecSink::new();
    let t0 = Instant::now();
    Runner::new(model, config).run(&sink).unwrap();
    let secs = t0.elapsed().as_secs_f64();
    let chains = sink.into_chains();
    let mut aris = Vec::new();
    let mut k_sum = 0.0;
    let mut n = 0.0;
    for c in &chains {
        let draws: Vec<Vec<usize>> = c.iter().map(|d| d.assignments.clone().unwrap()).collect();
        for d in &draws {
            k_sum += (d.iter().max().unwrap() + 1) as f64;
            n += 1.0;
        }
        aris.push(adjusted_rand_index(&dahl(&draws).unwrap().labels, labels).unwrap());
    }
    println!(
        "| {name} | {secs:.1} | {:.1} | {} |",
        k_sum / n,
        aris.iter()
            .map(|a| format!("{a:.3}"))
            .collect::<Vec<_>>()
            .join(", ")
    );
}

#[test]
#[ignore = "measurement: cargo test --release --test split_merge_noise -- --ignored --nocapture"]
fn per_cluster_noise_on_shapes() {
    let demos = shapes::generate(&ShapesConfig::default(), 1).unwrap();
    let data = shapes::dataset(&demos, shapes::DEFAULT_FEATURES).unwrap();
    let labels = shapes::labels(&demos);
    println!("\n| noise | wall s | mean K | ARI per chain |\n|---|---|---|---|");
    report(
        "global",
        &GlobalNoise::new(&data, GlobalNoiseSettings::default()).unwrap(),
        &labels,
    );
    report(
        "per-cluster",
        &ClusterNoise::new(&data, ClusterNoiseSettings::default()).unwrap(),
        &labels,
    );
}

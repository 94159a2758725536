//! The sparse DP mixture over a vector autoregression: 24 two-dimensional
//! series, each following one of three VAR(2) regimes
//! `x_t = A_1 x_{t-1} + A_2 x_{t-2} + noise`. `dpmm::repr::Autoregressive`
//! turns each series into a linear system whose coefficients are the entries
//! of `A_1` and `A_2`; the mixture then groups the series by regime.
//!
//! Two models, a few lines apart:
//! - the paper's prior, one Laplace rate `lambda` for every coefficient;
//! - a prior that differs per lag block: the lag-2 coefficients get rate
//!   `2 lambda` (a weight `w = 4` on `lambda2`), shrinking the longer memory
//!   harder, as one would when expecting it to matter less.
//!
//! The output gives, per regime, the point clustering (Dahl's draw) and each
//! cluster's posterior mean `A_1`, `A_2` beside the truth. With 60 steps per
//! series the data dominate either prior. In the slowly decaying regime
//! `x_{t-1}` and `x_{t-2}` are nearly collinear, so its `0.9` is shared
//! between `A_1[0,0]` and `A_2[0,0]` (their sum is close to 0.9).
//!
//! Run: `cargo run --release --example autoregressive`

use dpmm::model::{Draw, Model};
use dpmm::repr::{Autoregressive, Representation, simulate_var};
use dpmm::{Dataset, summary};
use nalgebra::DMatrix;
use rand::SeedableRng;
use rand::rngs::StdRng;

dpmm::model! {
    /// Sparse DP mixture of VAR regimes (one shared Laplace rate).
    pub model VarMixture {
        hyper a: f64 = 1.0, b: f64 = 0.1;
        data y, x;
        sigma2 ~ Jeffreys;
        lambda2 ~ Gamma(a, b);
        alpha ~ Gamma(1.0, 1.0);
        c[i] ~ DirichletProcess(alpha) {
            tau2[j] ~ Exponential(lambda2 / 2);
            beta[j] ~ Normal(0, sigma2 * tau2[j]);
        }
        y[i] ~ Normal(x[i] * beta[c[i]], sigma2);
        new_cluster = ExactAuxiliary(3);
    }
}

dpmm::model! {
    /// The same mixture with a prior per lag block: coefficient j has
    /// Laplace rate squared `lambda2 * w[j]`.
    pub model VarMixtureLagBlocks {
        hyper a: f64 = 1.0, b: f64 = 0.1, w[j]: f64 = 1.0;
        data y, x;
        sigma2 ~ Jeffreys;
        lambda2 ~ Gamma(a, b);
        alpha ~ Gamma(1.0, 1.0);
        c[i] ~ DirichletProcess(alpha) {
            tau2[j] ~ Exponential(lambda2 * w[j] / 2);
            beta[j] ~ Normal(0, sigma2 * tau2[j]);
        }
        y[i] ~ Normal(x[i] * beta[c[i]], sigma2);
        new_cluster = ExactAuxiliary(3);
    }
}

/// The three regimes' lag matrices `[A_1, A_2]` (row-major 2 x 2).
const REGIMES: [[[f64; 4]; 2]; 3] = [
    [[0.9, 0.0, 0.0, 0.2], [0.0; 4]],              // slow decay of x0
    [[0.0, 0.8, -0.8, 0.0], [0.0; 4]],             // rotation
    [[0.5, 0.0, 0.0, 0.5], [-0.4, 0.0, 0.0, 0.3]], // second-order memory
];
const SWEEPS: usize = 300;
const BURN_IN: usize = 100;

fn main() -> dpmm::Result<()> {
    let var = Autoregressive::new(2, 2, false)?;
    let mut rng = StdRng::seed_from_u64(3);
    let mut systems = Vec::new();
    let mut truth = Vec::new();
    for i in 0..24 {
        let k = i % 3;
        let a = REGIMES[k].map(|m| DMatrix::from_row_slice(2, 2, &m));
        let start = DMatrix::from_row_slice(2, 2, &[0.5, -0.5, 0.3, 0.2]);
        let series = simulate_var(&format!("series{i}"), &a, None, &start, 60, 0.15, &mut rng)?;
        systems.push(var.linear_system(&series)?);
        truth.push(k);
    }
    let data = Dataset::from_systems(systems)?;
    println!(
        "{} series of 60 steps; {} coefficients per regime: {}\n",
        data.len(),
        var.n_features(),
        var.feature_names().join(" ")
    );

    let shared = VarMixture::new(&data, VarMixtureSettings::default())?;
    report(
        "one Laplace rate for all lags",
        &shared,
        &var,
        &truth,
        &mut rng,
    )?;

    // Weight 4 on every lag-2 coefficient, 1 on lag 1.
    let w = var
        .lags()
        .iter()
        .map(|l| if *l == Some(2) { 4.0 } else { 1.0 })
        .collect();
    let settings = VarMixtureLagBlocksSettings {
        w,
        ..Default::default()
    };
    let blocks = VarMixtureLagBlocks::new(&data, settings)?;
    report(
        "lag 2 shrunk harder (w = 4)",
        &blocks,
        &var,
        &truth,
        &mut rng,
    )?;
    Ok(())
}

/// Runs `SWEEPS` sweeps from one cluster per series, then prints the point
/// clustering (Dahl) against the regimes and each cluster's mean `A_1`, `A_2`.
fn report<M: Model>(
    title: &str,
    model: &M,
    var: &Autoregressive,
    truth: &[usize],
    rng: &mut StdRng,
) -> dpmm::Result<()> {
    let mut state = model.init(rng)?;
    let mut draws: Vec<Draw> = Vec::new();
    for sweep in 0..SWEEPS {
        model.sweep(&mut state, rng)?;
        if sweep >= BURN_IN {
            draws.push(model.record(&state));
        }
    }
    let assign = summary::assignments(&draws)?;
    let point = summary::dahl(&assign)?.labels;
    let ari = summary::adjusted_rand_index(&point, truth)?;
    let post_k = summary::posterior_k(&assign)?;
    println!("== {title}");
    println!(
        "   clusters: {} (truth 3), adjusted Rand index vs regimes {ari:.2}",
        summary::n_clusters(&point)
    );
    println!("   posterior of K: {post_k:?}");
    for (g, beta) in summary::cluster_coefficients(&draws, &point)?
        .iter()
        .enumerate()
    {
        let (a, _) = var.unpack(beta)?;
        let members: Vec<usize> = (0..point.len()).filter(|&i| point[i] == g).collect();
        // The regime most of its members come from.
        let regime = (0..REGIMES.len())
            .max_by_key(|&k| members.iter().filter(|&&i| truth[i] == k).count())
            .unwrap_or(0);
        let [a1, a2] = REGIMES[regime].map(|m| DMatrix::from_row_slice(2, 2, &m));
        println!(
            "   cluster {g}: {} series, mostly regime {regime}",
            members.len()
        );
        println!("      A1 = {}   true {}", fmt(&a[0]), fmt(&a1));
        println!("      A2 = {}   true {}", fmt(&a[1]), fmt(&a2));
    }
    println!();
    Ok(())
}

/// A 2 x 2 matrix on one line, row by row.
fn fmt(m: &DMatrix<f64>) -> String {
    format!(
        "[{:5.2} {:5.2}; {:5.2} {:5.2}]",
        m[(0, 0)],
        m[(0, 1)],
        m[(1, 0)],
        m[(1, 1)]
    )
}

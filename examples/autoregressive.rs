//! The sparse DP mixture over a vector autoregression VAR(L): each trajectory is
//! a 2-D series following one of three regimes; its linear system stacks, for
//! every step t and output d, the row `y_t[d] = sum_l A_l[d, :] y_{t-l} + noise`,
//! so the features are the `D * D * L` entries of the lag matrices.
//!
//! Two models: the paper's prior (one Laplace rate for every coefficient), and a
//! variant whose prior differs per lag block (lag-2 coefficients shrunk 4x
//! harder through per-feature weights `w[j]`).
//!
//! Run: `cargo run --release --example autoregressive`
//!
//! The design is built here; `dpmm_core::repr::Autoregressive` (another
//! helper's work) was not on main when this example was written.

use dpmm::model::Model;
use dpmm::{Dataset, LinearSystem};
use nalgebra::{DMatrix, DVector};
use rand::rngs::StdRng;
use rand::{RngExt, SeedableRng};

const D: usize = 2;
const L: usize = 2;

dpmm::model! {
    /// Sparse DP mixture of VAR(2) regimes (one shared Laplace rate).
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
    /// The same mixture with a prior that differs per lag block: the rate of
    /// feature j is `lambda2 * w[j] / 2`.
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

/// Feature index of `A_l[d, e]` in the row for output `d`: the row for output
/// `d` has the lagged values in the block of `d` (Kronecker layout).
fn feature(d: usize, l: usize, e: usize) -> usize {
    d * D * L + l * D + e
}

/// The VAR(L) linear system of one series (rows: steps x outputs).
fn var_system(name: &str, series: &[[f64; D]]) -> dpmm::Result<LinearSystem> {
    let steps = series.len() - L;
    let (n, p) = (steps * D, D * D * L);
    let mut x = DMatrix::zeros(n, p);
    let mut y = DVector::zeros(n);
    for t in L..series.len() {
        for d in 0..D {
            let row = (t - L) * D + d;
            y[row] = series[t][d];
            for l in 0..L {
                for e in 0..D {
                    x[(row, feature(d, l, e))] = series[t - 1 - l][e];
                }
            }
        }
    }
    LinearSystem::new(name, y, x)
}

fn simulate(rng: &mut StdRng, a: &[[[f64; D]; D]; L], len: usize) -> Vec<[f64; D]> {
    let mut s = vec![[rng.random::<f64>() - 0.5, rng.random::<f64>() - 0.5]; L];
    for _ in 0..len {
        let t = s.len();
        let mut next = [0.0; D];
        for d in 0..D {
            for l in 0..L {
                for e in 0..D {
                    next[d] += a[l][d][e] * s[t - 1 - l][e];
                }
            }
            next[d] += 0.3 * (rng.random::<f64>() - 0.5);
        }
        s.push(next);
    }
    s
}

fn main() -> dpmm::Result<()> {
    let mut rng = StdRng::seed_from_u64(3);
    let regimes = [
        [[[0.9, 0.0], [0.0, 0.2]], [[0.0, 0.0], [0.0, 0.0]]],
        [[[0.0, 0.8], [-0.8, 0.0]], [[0.0, 0.0], [0.0, 0.0]]],
        [[[0.5, 0.0], [0.0, 0.5]], [[-0.4, 0.0], [0.0, 0.3]]],
    ];
    let mut systems = Vec::new();
    let mut truth = Vec::new();
    for i in 0..24 {
        let k = i % 3;
        let s = simulate(&mut rng, &regimes[k], 60);
        systems.push(var_system(&format!("series{i}"), &s)?);
        truth.push(k);
    }
    let data = Dataset::from_systems(systems)?;
    let plain = VarMixture::new(&data, VarMixtureSettings::default())?;
    let mut weights = vec![1.0; D * D * L];
    for d in 0..D {
        for e in 0..D {
            weights[feature(d, 1, e)] = 4.0;
        }
    }
    let blocks = VarMixtureLagBlocks::new(
        &data,
        VarMixtureLagBlocksSettings {
            w: weights,
            ..Default::default()
        },
    )?;
    let k_plain = run(&plain, &mut rng, &truth)?;
    let k_blocks = run(&blocks, &mut rng, &truth)?;
    println!("clusters found: shared prior {k_plain}, per-lag-block prior {k_blocks} (truth 3)");
    Ok(())
}

fn run<M: Model>(m: &M, rng: &mut StdRng, truth: &[usize]) -> dpmm::Result<usize> {
    let mut s = m.init(rng)?;
    for _ in 0..100 {
        m.sweep(&mut s, rng)?;
    }
    let draw = m.record(&s);
    let labels = draw.assignments.unwrap_or_default();
    let (mut agree, mut total) = (0, 0);
    for i in 0..labels.len() {
        for j in (i + 1)..labels.len() {
            total += 1;
            agree += usize::from((labels[i] == labels[j]) == (truth[i] == truth[j]));
        }
    }
    println!(
        "  K = {}, pairwise agreement with the regimes {:.3}",
        draw.coefficients.len(),
        agree as f64 / total as f64
    );
    Ok(draw.coefficients.len())
}

//! A custom variant declared in a few lines: per-cluster noise variances with a
//! proper InvGamma prior, per-feature shrinkage weights, a fixed DP
//! concentration. Shows the sampler plan, one conditional used alone, and a run.
//!
//! Run: `cargo run --release --example custom_model`

use dpmm::model::Model;
use dpmm::{Dataset, LinearSystem};
use nalgebra::{DMatrix, DVector};
use rand::rngs::StdRng;
use rand::{RngExt, SeedableRng};

dpmm::model! {
    /// Heteroscedastic sparse mixture: each behaviour has its own noise level.
    pub model Heteroscedastic {
        hyper a0: f64 = 2.0, b0: f64 = 0.05, w[j]: f64 = 1.0;
        data y, x;
        lambda2 ~ Gamma(1.0, 0.1);
        c[i] ~ DirichletProcess(0.5) {
            sigma2 ~ InvGamma(a0, b0);
            tau2[j] ~ Exponential(lambda2 * w[j] / 2);
            beta[j] ~ Normal(0, sigma2 * tau2[j]);
        }
        y[i] ~ Normal(x[i] * beta[c[i]], sigma2[c[i]]);
        new_cluster = ExactAuxiliary(3);
    }
}

fn main() -> dpmm::Result<()> {
    let mut rng = StdRng::seed_from_u64(1);
    let coefs = [vec![2.0, 0.0, -1.0], vec![0.0, 1.5, 0.0]];
    let noise = [0.05, 0.5];
    let mut systems = Vec::new();
    for i in 0..12 {
        let k = i % 2;
        let x = DMatrix::from_fn(40, 3, |_, _| rng.random::<f64>() * 2.0 - 1.0);
        let e = DVector::from_fn(40, |_, _| noise[k] * (rng.random::<f64>() - 0.5));
        let y = &x * DVector::from_vec(coefs[k].clone()) + e;
        systems.push(LinearSystem::new(&format!("t{i}"), y, x)?);
    }
    let data = Dataset::from_systems(systems)?;
    let model = Heteroscedastic::new(&data, HeteroscedasticSettings::default())?;
    for s in Heteroscedastic::PLAN {
        println!("{:8} <- {}  [{}]", s.variable, s.update, s.source);
    }
    let mut state = model.init(&mut rng)?;
    for _ in 0..100 {
        model.sweep(&mut state, &mut rng)?;
    }
    // One conditional alone: the law of cluster 0's noise variance given the rest.
    let law = model.conditional_sigma2(&state, 0)?;
    println!(
        "sigma2[0] | rest ~ InvGamma({:.1}, {:.4})",
        law.shape(),
        law.scale()
    );
    for (k, cl) in state.c.clusters().iter().enumerate() {
        println!(
            "cluster {k}: {} members, sigma2 = {:.5}, beta = {:.2?}",
            state.c.counts()[k],
            cl.sigma2,
            cl.beta.as_slice()
        );
    }
    Ok(())
}

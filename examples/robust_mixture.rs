//! A robust (Student-t) DP mixture of linear controllers, declared in its
//! natural spelling: per-trajectory Gamma weights divide the noise variance,
//! and the degrees of freedom `nu` have no conjugate rule, so the sampler
//! slice-samples them (the plan says so). Data are drawn from the model
//! itself; the chain should find the clusters and a plausible `nu`.
//!
//! Run with `cargo run --release --example robust_mixture`.

use dpmm::model::Model;
use dpmm::{Dataset, LinearSystem};
use nalgebra::{DMatrix, DVector};
use rand::rngs::StdRng;
use rand::{RngExt, SeedableRng};

dpmm::model! {
    /// Robust DP mixture of linear controllers (Student-t noise).
    pub model Robust {
        hyper a0: f64 = 3.0, b0: f64 = 2.0;
        data y, x;
        sigma2 ~ InvGamma(a0, b0);
        nu ~ Gamma(2.0, 0.1);
        alpha ~ Gamma(1.0, 1.0);
        w[i] ~ Gamma(nu / 2, nu / 2);
        c[i] ~ DirichletProcess(alpha) {
            beta[j] ~ Normal(0, sigma2 * 4.0);
        }
        y[i] ~ Normal(x[i] * beta[c[i]], sigma2 / w[i]);
        new_cluster = ExactAuxiliary(3);
    }
}

fn main() -> dpmm::Result<()> {
    let mut rng = StdRng::seed_from_u64(3);
    let designs: Vec<LinearSystem> = (0..40)
        .map(|i| {
            let x = DMatrix::from_fn(20, 3, |_, _| rng.random::<f64>() * 2.0 - 1.0);
            LinearSystem::new(&format!("t{i}"), DVector::zeros(20), x)
        })
        .collect::<dpmm::Result<_>>()?;
    let base = Robust::new(&Dataset::from_systems(designs)?, RobustSettings::default())?;
    for step in Robust::PLAN {
        println!("{:>6}: {}", step.variable, step.update);
    }
    let truth = base.sample_prior(&mut rng)?;
    let model = base.with_data(&base.sample_data(&truth, &mut rng)?)?;
    let mut state = model.init(&mut rng)?;
    let (mut nu_sum, mut k_sum, mut n) = (0.0, 0.0, 0.0);
    for sweep in 0..400 {
        model.sweep(&mut state, &mut rng)?;
        if sweep >= 100 {
            nu_sum += state.nu;
            k_sum += state.c.k() as f64;
            n += 1.0;
        }
    }
    println!(
        "true: K = {}, nu = {:.2}; posterior means: K = {:.2}, nu = {:.2}",
        truth.c.k(),
        truth.nu,
        k_sum / n,
        nu_sum / n
    );
    Ok(())
}

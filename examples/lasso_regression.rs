//! A model that is not a mixture: plain Bayesian Lasso regression (Park &
//! Casella 2008) declared with `dpmm::model!`, on simulated sparse data.
//!
//! Run: `cargo run --release --example lasso_regression`

use dpmm::model::Model;
use dpmm::{Dataset, LinearSystem};
use nalgebra::{DMatrix, DVector};
use rand::rngs::StdRng;
use rand::{RngExt, SeedableRng};

dpmm::model! {
    /// Bayesian Lasso regression: Laplace prior on the coefficients as a scale mixture of normals.
    pub model BayesLasso {
        hyper a: f64 = 1.0, b: f64 = 0.1;
        data y, x;
        sigma2 ~ Jeffreys;
        lambda2 ~ Gamma(a, b);
        tau2[j] ~ Exponential(lambda2 / 2);
        beta[j] ~ Normal(0, sigma2 * tau2[j]);
        y ~ Normal(x * beta, sigma2);
    }
}

fn main() -> dpmm::Result<()> {
    let mut rng = StdRng::seed_from_u64(7);
    let (n, p) = (100, 8);
    let truth = DVector::from_vec(vec![3.0, 1.5, 0.0, 0.0, 2.0, 0.0, 0.0, 0.0]);
    let x = DMatrix::from_fn(n, p, |_, _| rng.random::<f64>() * 2.0 - 1.0);
    let e = DVector::from_fn(n, |_, _| rng.random::<f64>() - 0.5);
    let y = &x * &truth + e;
    let data = Dataset::from_systems(vec![LinearSystem::new("diabetes-like", y, x)?])?;
    let model = BayesLasso::new(&data, BayesLassoSettings::default())?;
    println!("sampler plan:");
    for step in model.plan() {
        println!("  {:8} {} [{}]", step.variable, step.update, step.source);
    }
    let mut state = model.init(&mut rng)?;
    let (burn, keep) = (500, 2000);
    let mut mean = DVector::zeros(p);
    for it in 0..(burn + keep) {
        model.sweep(&mut state, &mut rng)?;
        if it >= burn {
            mean += &state.beta / keep as f64;
        }
    }
    println!("posterior mean beta vs truth:");
    for j in 0..p {
        println!("  beta[{j}] = {:7.3}   (true {:4.1})", mean[j], truth[j]);
    }
    println!(
        "sigma2 = {:.4} (true {:.4}), lambda2 = {:.3}",
        state.sigma2,
        1.0 / 12.0,
        state.lambda2
    );
    Ok(())
}

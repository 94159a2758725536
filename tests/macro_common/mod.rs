//! Shared pieces of the Geweke tests of generated models: fixed designs and a
//! runner that prints the report and its wall time.

use dpmm::testing::geweke::{Generated, GenerativeModel, GewekeConfig, GewekeReport, geweke_test};
use dpmm::{Dataset, LinearSystem};
use nalgebra::{DMatrix, DVector};
use rand::rngs::StdRng;
use rand::{RngExt, SeedableRng};

/// `m` trajectories of `n` rows and `p` features with uniform(-1, 1) designs
/// (seeded); with `corr > 0`, feature 1 is `corr * x0 + (1 - corr) * noise`,
/// so the designs are correlated. Responses are zero (only the designs matter
/// to the joint law).
pub fn designs(seed: u64, m: usize, n: usize, p: usize, corr: f64) -> Dataset {
    let mut rng = StdRng::seed_from_u64(seed);
    let systems = (0..m)
        .map(|i| {
            let mut x = DMatrix::from_fn(n, p, |_, _| rng.random::<f64>() * 2.0 - 1.0);
            if corr > 0.0 && p > 1 {
                for r in 0..n {
                    x[(r, 1)] = corr * x[(r, 0)] + (1.0 - corr) * x[(r, 1)];
                }
            }
            LinearSystem::new(&format!("t{i}"), DVector::zeros(n), x).unwrap()
        })
        .collect();
    Dataset::from_systems(systems).unwrap()
}

/// Geweke's test of `model` with `n` marginal draws and 2 successive chains of
/// `n`, 40 batches, family-wise alpha = 0.01 (Bonferroni over the model's test
/// functions); prints the report and the wall time.
pub fn run<M: GenerativeModel>(model: M, n: usize, seed: u64) -> GewekeReport {
    let cfg = GewekeConfig::new()
        .marginal(n)
        .successive(n)
        .chains(2)
        .alpha(0.01)
        .seed(seed);
    let t = std::time::Instant::now();
    let report = geweke_test(&Generated::new(model), &cfg).unwrap();
    println!("{report}  wall time {:.2} s", t.elapsed().as_secs_f64());
    report
}

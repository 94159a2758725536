//! The slice sampler and the Gibbs sampler of the same model
//! ([`SparseDpmm`], exact auxiliary scheme) agree on posterior summaries
//! at a size the partition-enumeration test cannot reach: 60 trajectories
//! of 3 behaviours (p = 3, 6 rows, noise sd 0.8, so the partition is
//! uncertain), every hyperparameter sampled. Mean K, ln sigma2, lambda2,
//! alpha and two co-clustering frequencies (a same-behaviour and a
//! different-behaviour pair) from 4 chains of each sampler; z from the
//! multi-chain MCSE ([`mcse_mean`]), two-sided Bonferroni normal threshold
//! at family-wise 1e-3.

mod engine_common;

use dpmm_core::model::Model;
use dpmm_core::slice::SliceDpmm;
use dpmm_core::sparse::{SparseDpmm, SparseDpmmConfig, SparseState};
use dpmm_core::summary::mcse_mean;
use engine_common::{Design, mixture};
use rand::SeedableRng;
use statrs::distribution::{ContinuousCDF, Normal};

const NAMES: [&str; 6] = ["K", "ln sigma2", "lambda2", "alpha", "c0==c3", "c0==c1"];

fn summary(s: &SparseState) -> Vec<f64> {
    let l = &s.labels;
    vec![
        s.clusters.len() as f64,
        s.sigma2.ln(),
        s.lambda2,
        s.alpha,
        f64::from(u8::from(l[0] == l[3])),
        f64::from(u8::from(l[0] == l[1])),
    ]
}

/// Per chain, per summary: the kept values.
fn chains<M: Model>(
    model: &M,
    state_of: impl Fn(&M::State) -> &SparseState,
    seed: u64,
) -> Vec<Vec<Vec<f64>>> {
    (0..4)
        .map(|c| {
            let mut rng = rand::rngs::StdRng::seed_from_u64(seed + c);
            let mut state = model.init(&mut rng).unwrap();
            for _ in 0..300 {
                model.sweep(&mut state, &mut rng).unwrap();
            }
            let mut cols = vec![Vec::new(); NAMES.len()];
            for _ in 0..3000 {
                model.sweep(&mut state, &mut rng).unwrap();
                for (col, v) in cols.iter_mut().zip(summary(state_of(&state))) {
                    col.push(v);
                }
            }
            cols
        })
        .collect()
}

fn mean_se(ch: &[Vec<Vec<f64>>], j: usize) -> (f64, f64) {
    let cols: Vec<&[f64]> = ch.iter().map(|c| c[j].as_slice()).collect();
    let n: usize = cols.iter().map(|c| c.len()).sum();
    let mean = cols.iter().flat_map(|c| c.iter()).sum::<f64>() / n as f64;
    (mean, mcse_mean(&cols).unwrap())
}

#[test]
fn slice_and_gibbs_samplers_agree_on_posterior_summaries() {
    let (data, _) = mixture(60, 3, 6, 3, 0.8, Design::Full, 5);
    let gibbs = SparseDpmm::new(data.clone(), SparseDpmmConfig::default()).unwrap();
    let slice = SliceDpmm::new(data, SparseDpmmConfig::default()).unwrap();
    let g = chains(&gibbs, |s| s, 100);
    let s = chains(&slice, |s| &s.sparse, 200);
    let threshold = Normal::standard().inverse_cdf(1.0 - 1e-3 / (2.0 * NAMES.len() as f64));
    let mut moved = false;
    for (j, name) in NAMES.iter().enumerate() {
        let (mg, sg) = mean_se(&g, j);
        let (ms, ss) = mean_se(&s, j);
        let z = (mg - ms) / (sg * sg + ss * ss).sqrt();
        eprintln!("{name:>10}: gibbs {mg:.4} ± {sg:.4}, slice {ms:.4} ± {ss:.4}, z {z:.2}");
        assert!(z.abs() < threshold, "{name}: z {z:.2} >= {threshold:.2}");
        moved |= j == 0 && sg > 0.0 && ss > 0.0;
    }
    assert!(moved, "K never moved: the comparison tests nothing");
}

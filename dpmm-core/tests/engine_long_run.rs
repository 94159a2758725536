//! The accelerated engine against its reference mode
//! ([`SweepOptions::reference`]: every entry and every auxiliary computed)
//! over whole runs of the paper's sampler, at a size where every
//! acceleration acts: 200 strongly informative trajectories of 12
//! behaviours (30 rows, p = 24: three tiles) and 40 weak ones (4 rows,
//! designs scaled by 0.01, so n < p and their signal is of the order of the noise: their clusters are uncertain: they
//! open and close singletons and move between behaviours), with `sigma2`,
//! `lambda2` and `alpha` sampled.
//!
//! 1. From the same seed, the accelerated and the reference chains are equal
//!    bit for bit at every sweep (labels, parameters, hyperparameters).
//! 2. From independent seeds, long runs agree on their summaries (mean K,
//!    co-clustering frequencies of weak pairs, mean ln sigma2) within their
//!    Monte Carlo error: z from batch-means standard errors (20 batches per
//!    chain), Bonferroni Student-t threshold at family-wise 1e-3.

mod engine_common;

use dpmm_core::data::{Dataset, LinearSystem};
use dpmm_core::engine::SweepOptions;
use dpmm_core::model::{Init, Model};
use dpmm_core::sparse::{LambdaPrior, SparseDpmm, SparseDpmmConfig, SparseState};
use engine_common::{Design, behaviours, designs};
use nalgebra::DVector;
use rand::SeedableRng;
use rand::rngs::StdRng;
use rand_distr::{Distribution, StandardNormal};
use statrs::distribution::{ContinuousCDF, StudentsT};

const STRONG: usize = 200;
const WEAK: usize = 40;
const P: usize = 24;
const K: usize = 12;

fn data() -> Dataset {
    let b = behaviours(K, P, 1.0, 21);
    let mut x = designs(STRONG, P, 30, Design::Full, 21);
    x.extend(
        designs(WEAK, P, 4, Design::LowRank, 22)
            .into_iter()
            .map(|d| d * 0.01),
    );
    let mut rng = StdRng::seed_from_u64(23);
    let systems = x
        .iter()
        .enumerate()
        .map(|(i, x)| {
            let y = x * &b[i % K]
                + DVector::from_fn(x.nrows(), |_, _| {
                    0.05 * <StandardNormal as Distribution<f64>>::sample(&StandardNormal, &mut rng)
                });
            LinearSystem::new(&format!("t{i}"), y, x.clone()).unwrap()
        })
        .collect();
    Dataset::from_systems(systems).unwrap()
}

fn sampler(options: SweepOptions) -> SparseDpmm {
    let config = SparseDpmmConfig {
        lambda: LambdaPrior::Gamma {
            shape: 1.0,
            rate: 0.1,
        },
        init: Init::Labels((0..STRONG + WEAK).map(|i| i % K).collect()),
        ..SparseDpmmConfig::default()
    };
    SparseDpmm::new(data(), config)
        .unwrap()
        .with_sweep_options(options)
}

/// Everything a sweep changes, bit for bit.
fn snapshot(s: &SparseState) -> (Vec<usize>, Vec<u64>) {
    let mut bits = vec![s.sigma2.to_bits(), s.lambda2.to_bits(), s.alpha.to_bits()];
    for c in &s.clusters {
        bits.extend(c.beta.iter().chain(c.tau2.iter()).map(|v| v.to_bits()));
    }
    (s.labels.clone(), bits)
}

#[test]
fn accelerated_and_reference_chains_are_equal_bit_for_bit() {
    let fast = sampler(SweepOptions::checked());
    let reference = sampler(SweepOptions::reference());
    let (mut rf, mut rr) = (StdRng::seed_from_u64(7), StdRng::seed_from_u64(7));
    let mut sf = fast.init(&mut rf).unwrap();
    let mut sr = reference.init(&mut rr).unwrap();
    let mut k_seen = std::collections::BTreeSet::new();
    for sweep in 0..60 {
        fast.sweep(&mut sf, &mut rf).unwrap();
        reference.sweep(&mut sr, &mut rr).unwrap();
        assert_eq!(snapshot(&sf), snapshot(&sr), "sweep {sweep}");
        k_seen.insert(sf.clusters.len());
    }
    let report = fast.take_check_report();
    println!("K seen {k_seen:?}; verified {report:?}");
    // clusters opened and closed, and the accelerations acted
    assert!(k_seen.len() >= 3, "{k_seen:?}");
    assert!(report.skipped > 5 * report.steps, "{report:?}");
    assert!(report.lazy_bounds > report.steps, "{report:?}");
}

/// Summaries of one run: per kept sweep, K, three weak pairs' co-clustering
/// and ln sigma2.
fn summaries(model: &SparseDpmm, seed: u64, burn_in: usize, kept: usize) -> Vec<Vec<f64>> {
    let mut rng = StdRng::seed_from_u64(seed);
    let mut s = model.init(&mut rng).unwrap();
    let weak = |k: usize| STRONG + k;
    let pairs = [(weak(0), weak(12)), (weak(1), weak(2)), (weak(3), weak(4))];
    let mut out = Vec::with_capacity(kept);
    for t in 0..burn_in + kept {
        model.sweep(&mut s, &mut rng).unwrap();
        if t >= burn_in {
            let mut row = vec![s.clusters.len() as f64];
            row.extend(
                pairs
                    .iter()
                    .map(|&(a, b)| f64::from(u8::from(s.labels[a] == s.labels[b]))),
            );
            row.push(s.sigma2.ln());
            out.push(row);
        }
    }
    out
}

/// Mean and batch-means standard error of column `j`.
fn mean_se(rows: &[Vec<f64>], j: usize, batches: usize) -> (f64, f64) {
    let size = rows.len() / batches;
    let means: Vec<f64> = (0..batches)
        .map(|b| {
            rows[b * size..(b + 1) * size]
                .iter()
                .map(|r| r[j])
                .sum::<f64>()
                / size as f64
        })
        .collect();
    let mean = means.iter().sum::<f64>() / batches as f64;
    let var = means.iter().map(|m| (m - mean).powi(2)).sum::<f64>() / (batches - 1) as f64;
    (mean, (var / batches as f64).sqrt())
}

#[test]
fn accelerated_and_reference_runs_agree_within_monte_carlo_error() {
    let (burn_in, kept, batches) = (50, 400, 20);
    let fast = summaries(&sampler(SweepOptions::default()), 31, burn_in, kept);
    let reference = summaries(&sampler(SweepOptions::reference()), 32, burn_in, kept);
    let names = ["K", "c(w0,w12)", "c(w1,w2)", "c(w3,w4)", "ln s2"];
    // two-sided, Bonferroni over the summaries, t with the batches' df
    let t = StudentsT::new(0.0, 1.0, (batches - 1) as f64).unwrap();
    let threshold = t.inverse_cdf(1.0 - 1e-3 / (2.0 * names.len() as f64));
    let mut moving = 0;
    for (j, name) in names.iter().enumerate() {
        let (mf, sf) = mean_se(&fast, j, batches);
        let (mr, sr) = mean_se(&reference, j, batches);
        let se = (sf * sf + sr * sr).sqrt();
        println!("{name:<10} accelerated {mf:.4} ± {sf:.4}   reference {mr:.4} ± {sr:.4}");
        if se > 0.0 {
            moving += 1;
            let z = (mf - mr) / se;
            assert!(z.abs() < threshold, "{name}: z {z:.2} >= {threshold:.2}");
        } else {
            assert_eq!(mf, mr, "{name}: constant in both runs but different");
        }
    }
    // the comparison has content: K and ln sigma2 vary, and some weak pair does
    assert!(moving >= 3, "only {moving} summaries vary");
}

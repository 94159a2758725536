//! The generic assignment kernels (Neal's Algorithms 2 and 8) on a conjugate
//! toy model, against the exact posterior over the 15 partitions of 4 items.
//!
//! Toy model: item i has observations y_it ~ N(mu_k, s2) (s2 known), cluster
//! means mu_k ~ N(0, v), partition ~ CRP(alpha). Each cluster's marginal is
//! closed form, so the partition posterior is exact:
//! p(c | y) ∝ alpha^K prod_k (n_k - 1)! m(y_k).

mod dp_common;

use dp_common::{canonical, ln_crp, normalise, set_partitions, tv_check};
use dpmm_core::data::{LinearSystem, SuffStats};
use dpmm_core::dp::{
    AuxiliaryNew, CollapsedNew, Component, KernelScratch, Partition, algorithm2_sweep,
    algorithm8_sweep, sample_log_weights,
};
use dpmm_core::error::Result;
use nalgebra::{DMatrix, DVector};
use rand::{Rng, RngExt, SeedableRng};
use rand_distr::{Distribution, StandardNormal};

const S2: f64 = 1.0;
const V: f64 = 4.0;
const ALPHA: f64 = 1.0;

/// Normal mean with known variance; items are SuffStats with X = column of ones.
struct NormalMean {
    items: Vec<SuffStats>,
    /// Break Algorithm 2's marginal on purpose (for the detection check).
    marginal_offset: f64,
}

fn ln_marginal_stats(s: &SuffStats) -> f64 {
    let n = s.n as f64;
    let sum = s.xty[0];
    -0.5 * n * (2.0 * std::f64::consts::PI * S2).ln()
        - 0.5 * (1.0 + V * n / S2).ln()
        - (s.yty - V / (S2 + n * V) * sum * sum) / (2.0 * S2)
}

impl Component for NormalMean {
    type Params = f64;
    fn new_params(&self) -> f64 {
        0.0
    }
    fn ln_likelihood(&mut self, item: usize, mu: &f64) -> f64 {
        self.items[item].ln_likelihood(&DVector::from_element(1, *mu), S2)
    }
}

impl CollapsedNew for NormalMean {
    fn ln_marginal(&mut self, item: usize) -> Result<f64> {
        Ok(ln_marginal_stats(&self.items[item]) + self.marginal_offset)
    }
    fn draw_new<R: Rng + ?Sized>(&mut self, item: usize, rng: &mut R, out: &mut f64) -> Result<()> {
        let s = &self.items[item];
        let prec = s.n as f64 / S2 + 1.0 / V;
        let z: f64 = StandardNormal.sample(rng);
        *out = s.xty[0] / S2 / prec + z / prec.sqrt();
        Ok(())
    }
}

impl AuxiliaryNew for NormalMean {
    type Aux = f64;
    fn new_aux(&self) -> f64 {
        0.0
    }
    fn draw_aux<R: Rng + ?Sized>(&mut self, rng: &mut R, out: &mut f64) {
        let z: f64 = StandardNormal.sample(rng);
        *out = V.sqrt() * z;
    }
    fn aux_from_params(&self, mu: &f64, out: &mut f64) {
        *out = *mu;
    }
    fn ln_aux_weight(&mut self, item: usize, aux: &mut f64) -> Result<f64> {
        Ok(self.ln_likelihood(item, aux))
    }
    fn complete<R: Rng + ?Sized>(
        &mut self,
        _: usize,
        aux: &mut f64,
        _: &mut R,
        out: &mut f64,
    ) -> Result<()> {
        *out = *aux;
        Ok(())
    }
}

fn toy_items() -> Vec<SuffStats> {
    // two observations per item; means chosen so the posterior is spread
    let ys = [[-1.2, -0.6], [-0.4, -1.1], [0.9, 1.6], [2.4, 3.1]];
    ys.iter()
        .map(|y| {
            LinearSystem::new(
                "t",
                DVector::from_row_slice(y),
                DMatrix::from_element(2, 1, 1.0),
            )
            .unwrap()
            .suff_stats()
        })
        .collect()
}

fn exact_posterior(items: &[SuffStats]) -> (Vec<Vec<usize>>, Vec<f64>) {
    let parts = set_partitions(items.len());
    let ln_w: Vec<f64> = parts
        .iter()
        .map(|c| {
            let k = c.iter().max().unwrap() + 1;
            let mut lw = ln_crp(c, ALPHA);
            for b in 0..k {
                let mut s = SuffStats::zeros(1);
                for (i, &l) in c.iter().enumerate() {
                    if l == b {
                        s.add(&items[i]);
                    }
                }
                lw += ln_marginal_stats(&s);
            }
            lw
        })
        .collect();
    (parts.clone(), normalise(&ln_w))
}

/// Gibbs update of each cluster mean given its members (conjugate).
fn update_means<R: Rng + ?Sized>(part: &mut Partition<f64>, rng: &mut R) {
    let (stats, params) = part.stats_and_params_mut();
    for (s, mu) in stats.iter().zip(params.iter_mut()) {
        let prec = s.n as f64 / S2 + 1.0 / V;
        let z: f64 = StandardNormal.sample(rng);
        *mu = s.xty[0] / S2 / prec + z / prec.sqrt();
    }
}

enum Kernel {
    Alg2,
    Alg8(usize),
}

fn run(kernel: Kernel, offset: f64, sweeps: usize, seed: u64) -> Vec<usize> {
    let items = toy_items();
    let (parts, _) = exact_posterior(&items);
    let mut rng = rand::rngs::StdRng::seed_from_u64(seed);
    let mut comp = NormalMean {
        items: items.clone(),
        marginal_offset: offset,
    };
    let mut part = Partition::from_labels(&[0, 1, 2, 3], &items, |_, _| 0.0).unwrap();
    update_means(&mut part, &mut rng);
    let mut s2 = KernelScratch::new();
    let mut s8 = KernelScratch::new();
    let mut draws = Vec::with_capacity(sweeps);
    for _ in 0..sweeps {
        match kernel {
            Kernel::Alg2 => {
                algorithm2_sweep(&mut part, &mut comp, &items, ALPHA, &mut s2, &mut rng).unwrap()
            }
            Kernel::Alg8(m) => {
                algorithm8_sweep(&mut part, &mut comp, &items, ALPHA, m, &mut s8, &mut rng).unwrap()
            }
        }
        part.check_invariants(&items, 1e-9).unwrap();
        assert!(
            part.counts().iter().all(|&c| c > 0),
            "empty cluster left behind"
        );
        update_means(&mut part, &mut rng);
        let c = canonical(part.labels());
        draws.push(parts.iter().position(|q| *q == c).unwrap());
    }
    draws
}

#[test]
fn algorithm2_matches_exact_partition_posterior() {
    let (_, exact) = exact_posterior(&toy_items());
    let chk = tv_check(&run(Kernel::Alg2, 0.0, 20_000, 11), &exact);
    eprintln!("Algorithm 2: {chk:?}");
    assert!(chk.tv < chk.threshold, "TV {} >= {}", chk.tv, chk.threshold);
}

#[test]
fn algorithm8_matches_exact_partition_posterior() {
    let (_, exact) = exact_posterior(&toy_items());
    for m in [1, 3] {
        let chk = tv_check(&run(Kernel::Alg8(m), 0.0, 20_000, 12 + m as u64), &exact);
        eprintln!("Algorithm 8, m_aux = {m}: {chk:?}");
        assert!(
            chk.tv < chk.threshold,
            "m_aux {m}: TV {} >= {}",
            chk.tv,
            chk.threshold
        );
    }
}

/// The test has power: a marginal off by 1 nat (weights new clusters e^-1 too
/// low, like an approximate q0) is detected.
#[test]
fn algorithm2_with_wrong_marginal_is_detected() {
    let (_, exact) = exact_posterior(&toy_items());
    let chk = tv_check(&run(Kernel::Alg2, -1.0, 20_000, 11), &exact);
    eprintln!("Algorithm 2 with q0 - 1 nat: {chk:?}");
    assert!(chk.tv > chk.threshold, "TV {} <= {}", chk.tv, chk.threshold);
}

#[test]
fn log_sum_exp_draw_frequencies() {
    // weights far from 0 in log space: exp would overflow without the max shift
    let ln_w = [
        1000.0,
        1000.0 + 2f64.ln(),
        f64::NEG_INFINITY,
        1000.0 + 1.0f64.ln(),
    ];
    let mut rng = rand::rngs::StdRng::seed_from_u64(3);
    let n = 40_000;
    let mut counts = [0usize; 4];
    for _ in 0..n {
        counts[sample_log_weights(&ln_w, &mut rng).unwrap()] += 1;
    }
    let probs = [0.25, 0.5, 0.0, 0.25];
    for k in 0..4 {
        let se = (probs[k] * (1.0 - probs[k]) / n as f64).sqrt();
        let f = counts[k] as f64 / n as f64;
        assert!(
            (f - probs[k]).abs() <= 5.0 * se,
            "cell {k}: {f} vs {}",
            probs[k]
        );
    }
    assert!(sample_log_weights(&[f64::NAN, 0.0], &mut rng).is_err());
    assert!(sample_log_weights(&[f64::NEG_INFINITY], &mut rng).is_err());
    let _ = rng.random::<f64>();
}

/// The lazy draw is the eager draw on the resolved weights, bit for bit,
/// for random weights with bounds at every distance from the exact values
/// (some at or above the largest known weight, which forces resolving);
/// bounds far below the largest weight are never resolved, bounds close to
/// it sometimes; a resolved weight above its bound is an error.
#[test]
fn lazy_draws_are_the_eager_draws() {
    use dpmm_core::dp::{sample_log_weights_in_place, sample_log_weights_lazy};
    let mut gen_rng = rand::rngs::StdRng::seed_from_u64(17);
    let mut calls_by_slack = [0usize; 5];
    let slacks = [0.0, 1e-9, 0.7, 8.0, 60.0];
    for trial in 0..40_000u64 {
        let len = gen_rng.random_range(2..40);
        let exact: Vec<f64> = (0..len)
            .map(|_| {
                if gen_rng.random::<f64>() < 0.1 {
                    f64::NEG_INFINITY
                } else {
                    -gen_rng.random::<f64>() * 12.0
                }
            })
            .collect();
        let n_lazy = gen_rng.random_range(1..4.min(len));
        let lazy: Vec<usize> = (0..n_lazy).map(|_| gen_rng.random_range(0..len)).collect();
        let which = gen_rng.random_range(0..slacks.len());
        // far bounds: the lazy entries sit 50+ nats below the known maximum
        let far = which == 4;
        let mut exact = exact;
        if far {
            for &k in &lazy {
                exact[k] -= 100.0;
            }
            // and some known entry is finite
            match (0..len).find(|k| !lazy.contains(k)) {
                Some(k) => exact[k] = 0.0,
                None => continue,
            }
        }
        if exact.iter().all(|v| *v == f64::NEG_INFINITY) {
            continue;
        }
        let mut w = exact.clone();
        for &k in &lazy {
            w[k] = exact[k] + slacks[which];
        }
        let seed = 1000 + trial;
        let mut eager = exact.clone();
        let want =
            sample_log_weights_in_place(&mut eager, &mut rand::rngs::StdRng::seed_from_u64(seed));
        let mut calls = 0;
        let got = sample_log_weights_lazy(
            &mut w,
            &lazy,
            |k| {
                calls += 1;
                Ok(exact[k])
            },
            &mut rand::rngs::StdRng::seed_from_u64(seed),
        );
        assert_eq!(got.is_ok(), want.is_ok(), "trial {trial}");
        if let (Ok(a), Ok(b)) = (got, want) {
            assert_eq!(a, b, "trial {trial}: {exact:?} lazy {lazy:?}");
        }
        calls_by_slack[which] += calls;
    }
    assert_eq!(calls_by_slack[4], 0, "{calls_by_slack:?}");
    assert!(
        calls_by_slack[..4].iter().all(|&c| c > 0),
        "{calls_by_slack:?}"
    );
    let mut rng = rand::rngs::StdRng::seed_from_u64(2);
    // a bound above the known maximum is resolved at once
    let mut w = [0.0, 0.5];
    let err = sample_log_weights_lazy(&mut w, &[1], |_| Ok(1.0), &mut rng);
    assert!(err.is_err());
    let mut w = [f64::NEG_INFINITY, -3.0];
    let k = sample_log_weights_lazy(&mut w, &[1], |_| Ok(-4.0), &mut rng).unwrap();
    assert_eq!(k, 1);
}

//! The textbook assignment kernels of `dpmm_core::testing::reference`
//! (Neal's Algorithms 2 and 8, the engine's test oracle) and the
//! log-sum-exp categorical draw, against the exact posterior over the 15
//! partitions of 4 items, by the per-cell check
//! `dpmm_core::testing::partition::partition_check` (max |z| over the cells,
//! batch-means standard errors, Bonferroni Student-t threshold; family-wise
//! false-alarm rate 1e-3 per check).
//!
//! Toy model 1 (conjugate): item i has observations y_it ~ N(mu_k, s2) (s2
//! known), cluster means mu_k ~ N(0, v), partition ~ CRP(alpha). Each
//! cluster's marginal is closed form, so the partition posterior is exact:
//! p(c | y) ∝ alpha^K prod_k (n_k - 1)! m(y_k).
//!
//! Toy model 2 (partially collapsed, MATH.md section 6 in one dimension):
//! mu_k | v_k ~ N(0, v_k), v_k ~ InvGamma(A, B); the auxiliaries of
//! Algorithm 8 are variances v drawn from the prior, weighed by the marginal
//! of y_i with mu integrated out. A singleton's own cluster, offered back as
//! auxiliary 0, must be weighed the same way; weighing it by its point
//! likelihood F(y_i | mu_k) (the "easy mistake") is a wrong chain, and the
//! check must catch it at m_aux = 3, where it touches one auxiliary in three.
//! The block marginals integrate v out by quadrature.

use dpmm_core::data::{LinearSystem, SuffStats};
use dpmm_core::dp::{Partition, sample_log_weights};
use dpmm_core::error::Result;
use dpmm_core::testing::partition::{
    PartitionCheck, canonical, ln_crp, normalise, partition_check, set_partitions,
};
use dpmm_core::testing::reference::{
    AuxiliaryNew, CollapsedNew, Component, KernelScratch, algorithm2_sweep, algorithm8_sweep,
};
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

/// `ln m(y)` of toy model 1: the mean integrated out under `N(0, V)`.
fn ln_marginal_stats(s: &SuffStats) -> f64 {
    ln_marginal_given_v(s, V)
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

/// The exact partition posterior of `items`: the CRP prior times the product
/// of every block's marginal `ln_block` (of the block's pooled statistics).
fn exact_over_partitions(
    items: &[SuffStats],
    ln_block: impl Fn(&SuffStats) -> f64,
) -> (Vec<Vec<usize>>, Vec<f64>) {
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
                lw += ln_block(&s);
            }
            lw
        })
        .collect();
    let probs = normalise(&ln_w);
    (parts, probs)
}

fn exact_posterior(items: &[SuffStats]) -> (Vec<Vec<usize>>, Vec<f64>) {
    exact_over_partitions(items, ln_marginal_stats)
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

/// The per-cell check of the suite: 50 batches, family-wise false alarm 1e-3.
fn check(draws: &[usize], exact: &[f64]) -> PartitionCheck {
    partition_check(draws, exact, 50, 1e-3).unwrap()
}

#[test]
fn algorithm2_matches_exact_partition_posterior() {
    let (_, exact) = exact_posterior(&toy_items());
    let chk = check(&run(Kernel::Alg2, 0.0, 20_000, 11), &exact);
    eprintln!("Algorithm 2: {chk}");
    assert!(chk.passed(), "{chk}");
}

#[test]
fn algorithm8_matches_exact_partition_posterior() {
    let (_, exact) = exact_posterior(&toy_items());
    for m in [1, 3] {
        let chk = check(&run(Kernel::Alg8(m), 0.0, 20_000, 12 + m as u64), &exact);
        eprintln!("Algorithm 8, m_aux = {m}: {chk}");
        assert!(chk.passed(), "m_aux {m}: {chk}");
    }
}

/// The test has power: a marginal off by 1 nat (weights new clusters e^-1 too
/// low, like an approximate q0) is detected.
#[test]
fn algorithm2_with_wrong_marginal_is_detected() {
    let (_, exact) = exact_posterior(&toy_items());
    let chk = check(&run(Kernel::Alg2, -1.0, 20_000, 11), &exact);
    eprintln!("Algorithm 2 with q0 - 1 nat: {chk}");
    assert!(!chk.passed(), "{chk}");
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

// ---- toy model 2: partially collapsed (auxiliary variances, mean integrated out)

const A_V: f64 = 3.0;
const B_V: f64 = 4.0;

/// A cluster of toy model 2: its mean and its prior variance.
#[derive(Clone, Copy, Debug, Default)]
struct MeanAndVariance {
    mu: f64,
    v: f64,
}

/// An auxiliary of toy model 2: a variance drawn from its prior, or a
/// singleton's own (with its mean, which only the mistaken weight reads).
#[derive(Clone, Copy, Debug, Default)]
struct VarianceAux {
    v: f64,
    own_mu: Option<f64>,
}

/// Toy model 2; `point_weight_mistake` weighs a singleton's own cluster by
/// its point likelihood instead of the integrated marginal.
struct CollapsedMean {
    items: Vec<SuffStats>,
    point_weight_mistake: bool,
}

/// `ln m(y | v)`: the observations of `s` with the mean integrated out under
/// `N(0, v)`.
fn ln_marginal_given_v(s: &SuffStats, v: f64) -> f64 {
    let n = s.n as f64;
    let sum = s.xty[0];
    -0.5 * n * (2.0 * std::f64::consts::PI * S2).ln()
        - 0.5 * (1.0 + v * n / S2).ln()
        - (s.yty - v / (S2 + n * v) * sum * sum) / (2.0 * S2)
}

/// `ln InvGamma(v; A_V, B_V)`.
fn ln_inv_gamma(v: f64) -> f64 {
    A_V * B_V.ln() - statrs::function::gamma::ln_gamma(A_V) - (A_V + 1.0) * v.ln() - B_V / v
}

/// `ln integral f(v) InvGamma(v) dv` by the trapezoid rule in `u = ln v` on
/// `[-25, 15]` (the integrand is smooth and decays faster than exponentially
/// at both ends; [`quadrature_is_accurate`] checks it).
fn ln_integral_over_v(f: impl Fn(f64) -> f64) -> f64 {
    let (lo, hi, n) = (-25.0, 15.0, 40_000);
    let h = (hi - lo) / n as f64;
    let terms: Vec<f64> = (0..=n)
        .map(|k| {
            let u = lo + h * k as f64;
            let end = if k == 0 || k == n { 0.5f64.ln() } else { 0.0 };
            f(u.exp()) + ln_inv_gamma(u.exp()) + u + end
        })
        .collect();
    let max = terms.iter().copied().fold(f64::NEG_INFINITY, f64::max);
    max + terms.iter().map(|t| (t - max).exp()).sum::<f64>().ln() + h.ln()
}

fn posterior_mean_draw<R: Rng + ?Sized>(s: &SuffStats, v: f64, rng: &mut R) -> f64 {
    let prec = s.n as f64 / S2 + 1.0 / v;
    let z: f64 = StandardNormal.sample(rng);
    s.xty[0] / S2 / prec + z / prec.sqrt()
}

impl Component for CollapsedMean {
    type Params = MeanAndVariance;
    fn new_params(&self) -> MeanAndVariance {
        MeanAndVariance::default()
    }
    fn ln_likelihood(&mut self, item: usize, c: &MeanAndVariance) -> f64 {
        self.items[item].ln_likelihood(&DVector::from_element(1, c.mu), S2)
    }
}

impl AuxiliaryNew for CollapsedMean {
    type Aux = VarianceAux;
    fn new_aux(&self) -> VarianceAux {
        VarianceAux::default()
    }
    fn draw_aux<R: Rng + ?Sized>(&mut self, rng: &mut R, out: &mut VarianceAux) {
        let g: f64 = rand_distr::Gamma::new(A_V, 1.0 / B_V).unwrap().sample(rng);
        *out = VarianceAux {
            v: 1.0 / g,
            own_mu: None,
        };
    }
    fn aux_from_params(&self, c: &MeanAndVariance, out: &mut VarianceAux) {
        *out = VarianceAux {
            v: c.v,
            own_mu: Some(c.mu),
        };
    }
    fn ln_aux_weight(&mut self, item: usize, aux: &mut VarianceAux) -> Result<f64> {
        Ok(match aux.own_mu {
            Some(mu) if self.point_weight_mistake => {
                self.ln_likelihood(item, &MeanAndVariance { mu, v: aux.v })
            }
            _ => ln_marginal_given_v(&self.items[item], aux.v),
        })
    }
    fn complete<R: Rng + ?Sized>(
        &mut self,
        item: usize,
        aux: &mut VarianceAux,
        rng: &mut R,
        out: &mut MeanAndVariance,
    ) -> Result<()> {
        *out = MeanAndVariance {
            mu: posterior_mean_draw(&self.items[item], aux.v, rng),
            v: aux.v,
        };
        Ok(())
    }
}

fn toy_items_4obs() -> Vec<SuffStats> {
    let ys = [
        [-1.3, -0.7, -1.0, -0.4],
        [-0.2, -0.9, 0.1, -0.6],
        [0.6, 1.4, 0.9, 0.3],
        [1.9, 2.6, 1.5, 2.2],
    ];
    ys.iter()
        .map(|y| {
            LinearSystem::new(
                "t",
                DVector::from_row_slice(y),
                DMatrix::from_element(4, 1, 1.0),
            )
            .unwrap()
            .suff_stats()
        })
        .collect()
}

fn exact_collapsed(items: &[SuffStats]) -> (Vec<Vec<usize>>, Vec<f64>) {
    exact_over_partitions(items, |s| ln_integral_over_v(|v| ln_marginal_given_v(s, v)))
}

/// Algorithm 8 on toy model 2, with Gibbs updates of each cluster's
/// `mu | v, y` and `v | mu` between sweeps.
fn run_collapsed(m_aux: usize, mistake: bool, sweeps: usize, seed: u64) -> Vec<usize> {
    let items = toy_items_4obs();
    let parts = set_partitions(items.len());
    let mut rng = rand::rngs::StdRng::seed_from_u64(seed);
    let mut comp = CollapsedMean {
        items: items.clone(),
        point_weight_mistake: mistake,
    };
    let mut part = Partition::from_labels(&[0, 0, 1, 1], &items, |_, _| MeanAndVariance {
        mu: 0.0,
        v: 1.0,
    })
    .unwrap();
    let mut scratch = KernelScratch::new();
    let mut draws = Vec::with_capacity(sweeps);
    for _ in 0..sweeps {
        algorithm8_sweep(
            &mut part,
            &mut comp,
            &items,
            ALPHA,
            m_aux,
            &mut scratch,
            &mut rng,
        )
        .unwrap();
        let (stats, params) = part.stats_and_params_mut();
        for (s, c) in stats.iter().zip(params.iter_mut()) {
            c.mu = posterior_mean_draw(s, c.v, &mut rng);
            let g: f64 = rand_distr::Gamma::new(A_V + 0.5, 1.0 / (B_V + 0.5 * c.mu * c.mu))
                .unwrap()
                .sample(&mut rng);
            c.v = 1.0 / g;
        }
        let c = canonical(part.labels());
        draws.push(parts.iter().position(|q| *q == c).unwrap());
    }
    draws
}

#[test]
fn quadrature_is_accurate() {
    // the prior integrates to 1, and its mean is B / (A - 1)
    assert!(ln_integral_over_v(|_| 0.0).abs() < 1e-10);
    let mean = ln_integral_over_v(f64::ln).exp();
    assert!((mean - B_V / (A_V - 1.0)).abs() < 1e-9, "{mean}");
}

#[test]
fn partially_collapsed_algorithm8_matches_exact_partition_posterior() {
    let (_, exact) = exact_collapsed(&toy_items_4obs());
    for m in [1, 3] {
        let chk = check(&run_collapsed(m, false, 20_000, 40 + m as u64), &exact);
        eprintln!("partially collapsed Algorithm 8, m_aux = {m}: {chk}");
        assert!(chk.passed(), "m_aux {m}: {chk}");
    }
}

/// The power the TV threshold lacked: the old singleton weighed by its point
/// likelihood is rejected at m_aux = 3 as well as at m_aux = 1.
#[test]
fn singleton_weighed_by_its_point_likelihood_is_detected() {
    let (_, exact) = exact_collapsed(&toy_items_4obs());
    for m in [1, 3] {
        let chk = check(&run_collapsed(m, true, 20_000, 40 + m as u64), &exact);
        eprintln!("point-likelihood singleton, m_aux = {m}: {chk}");
        assert!(!chk.passed(), "m_aux {m}: {chk}");
    }
}

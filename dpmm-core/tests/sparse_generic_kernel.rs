//! Exactness of the public shared kernel [`dpmm_core::sparse::assignment_sweep`]
//! for models other than the paper's, through the [`LinearGaussianPrior`]
//! trait (what `dpmm::model!` code calls):
//!
//! 1. per-cluster noise: `s2_k ~ InvGamma(a0, b0)`, `beta_k | s2_k ~ N(0, s2_k
//!    kappa I)`, with Algorithm 8 (the auxiliaries are noise draws from `G0`,
//!    `beta` integrated out given them);
//! 2. a ridge prior with one fixed noise and Algorithm 2, `ln q0_i` the
//!    closed-form Gaussian marginal (then the new-cluster draw is exact).
//!
//! Between assignment sweeps every cluster's `(s2_k, beta_k)` (or `beta_k`)
//! is drawn from its exact conditional, so the chain targets the posterior;
//! its partition frequencies over 20k sweeps of m = 4 trajectories are
//! compared with the exact posterior over the 15 partitions (CRP prior times
//! closed-form block marginals: normal-inverse-gamma, or Gaussian) cell by
//! cell by `dpmm_core::testing::partition::partition_check` (max |z|,
//! batch-means standard errors, Bonferroni Student-t threshold; family-wise
//! false alarm 1e-3). Two datasets: n > p (the
//! `p x p` path) and n < p (the batched low-rank path).

use dpmm_core::Result;
use dpmm_core::data::{Dataset, LinearSystem, SuffStats};
use dpmm_core::dp::Partition;
use dpmm_core::sparse::{
    LinearGaussianPrior, LinearShared, NewClusterRule, SweepScratch, assignment_sweep,
};
use dpmm_core::testing::partition::{
    PartitionCheck, blocks, canonical, ln_crp, normalise, partition_check, set_partitions,
};
use nalgebra::{DMatrix, DVector};
use rand::{Rng, SeedableRng};
use rand_distr::{Distribution, Gamma, StandardNormal};
use statrs::function::gamma::ln_gamma;

const ALPHA: f64 = 1.0;
const KAPPA: f64 = 2.0;
const A0: f64 = 3.0;
const B0: f64 = 1.0;
const SIGMA2: f64 = 0.4;

#[derive(Clone, Debug)]
struct Cl {
    beta: DVector<f64>,
    s2: f64,
}

/// Normal-inverse-gamma clusters (per-cluster noise) or, with `fixed`,
/// a ridge prior with one known noise.
struct Nig {
    p: usize,
    fixed: Option<f64>,
}

impl LinearGaussianPrior for Nig {
    type Cluster = Cl;
    fn n_features(&self) -> usize {
        self.p
    }
    fn beta<'c>(&self, c: &'c Cl) -> &'c DVector<f64> {
        &c.beta
    }
    fn beta_mut<'c>(&self, c: &'c mut Cl) -> &'c mut DVector<f64> {
        &mut c.beta
    }
    fn noise(&self, c: &Cl) -> f64 {
        self.fixed.unwrap_or(c.s2)
    }
    fn scales(&self, _c: &Cl, out: &mut [f64]) {
        out.fill(KAPPA);
    }
    fn draw_base<R: Rng + ?Sized>(&self, c: &mut Cl, rng: &mut R) -> Result<()> {
        if self.fixed.is_none() {
            let g: f64 = Gamma::new(A0, 1.0).unwrap().sample(rng);
            c.s2 = B0 / g;
        }
        Ok(())
    }
    fn new_cluster(&self) -> Cl {
        Cl {
            beta: DVector::zeros(self.p),
            s2: 1.0,
        }
    }
}

/// `A = X'X + I / kappa`, `m = A^-1 X'Y`, `Q = Y'Y - X'Y' m`, `ln det(kappa A)`.
fn posterior(s: &SuffStats) -> (DMatrix<f64>, DVector<f64>, f64, f64) {
    let p = s.p();
    let a = &s.xtx + DMatrix::identity(p, p) / KAPPA;
    let ch = a.clone().cholesky().unwrap();
    let m = ch.solve(&s.xty);
    let q = s.yty - s.xty.dot(&m);
    let ln_det_ka: f64 =
        ch.l().diagonal().iter().map(|v| 2.0 * v.ln()).sum::<f64>() + p as f64 * KAPPA.ln();
    (a, m, q, ln_det_ka)
}

/// Block marginal: normal-inverse-gamma (per-cluster noise) or Gaussian.
fn ln_marginal(s: &SuffStats, fixed: Option<f64>) -> f64 {
    let n = s.n as f64;
    let (_, _, q, ln_det) = posterior(s);
    match fixed {
        Some(s2) => {
            -0.5 * n * (2.0 * std::f64::consts::PI * s2).ln() - 0.5 * ln_det - q / (2.0 * s2)
        }
        None => {
            -0.5 * n * (2.0 * std::f64::consts::PI).ln() - 0.5 * ln_det + A0 * B0.ln()
                - ln_gamma(A0)
                + ln_gamma(A0 + n / 2.0)
                - (A0 + n / 2.0) * (B0 + q / 2.0).ln()
        }
    }
}

/// Exact conditional draw of a cluster's `(s2, beta)` (or `beta`) given its data.
fn update<R: Rng + ?Sized>(s: &SuffStats, c: &mut Cl, fixed: Option<f64>, rng: &mut R) {
    let (a, m, q, _) = posterior(s);
    c.s2 = match fixed {
        Some(v) => v,
        None => {
            let g: f64 = Gamma::new(A0 + s.n as f64 / 2.0, 1.0).unwrap().sample(rng);
            (B0 + q / 2.0) / g
        }
    };
    // beta = m + sqrt(s2) L^-T e with A = L L'
    let l = a.cholesky().unwrap().l();
    let e = DVector::from_fn(m.len(), |_, _| StandardNormal.sample(rng));
    let z = l.transpose().solve_upper_triangular(&e).unwrap();
    c.beta = m + z * c.s2.sqrt();
}

fn data(n: usize, p: usize) -> Dataset {
    let systems = (0..4)
        .map(|i| {
            let x = DMatrix::from_fn(n, p, |r, c| {
                let base = ((r * 7 + i * 3) % 5) as f64 / 2.0 - 1.0;
                base + 0.3 * (((r + 2 * c + i) % 3) as f64 - 1.0)
            });
            let b = DVector::from_fn(p, |j, _| if (i < 2) == (j == 0) { 1.2 } else { -0.4 });
            let noise =
                DVector::from_fn(n, |r, _| 0.3 * (((r * 5 + i * 11) % 7) as f64 / 3.0 - 1.0));
            LinearSystem::new("t", &x * b + noise, x).unwrap()
        })
        .collect();
    Dataset::from_systems(systems).unwrap()
}

fn run(d: &Dataset, fixed: Option<f64>, rule_aux: bool, seed: u64) -> PartitionCheck {
    let parts = set_partitions(4);
    let ln_w: Vec<f64> = parts
        .iter()
        .map(|c| {
            let mut lw = ln_crp(c, ALPHA);
            for b in blocks(c) {
                let mut s = SuffStats::zeros(d.n_features());
                for i in b {
                    s.add(&d.stats()[i]);
                }
                lw += ln_marginal(&s, fixed);
            }
            lw
        })
        .collect();
    let exact = normalise(&ln_w);
    let prior = Nig {
        p: d.n_features(),
        fixed,
    };
    let shared = LinearShared::from_dataset(d).unwrap();
    let ln_q0: Vec<f64> = d.stats().iter().map(|s| ln_marginal(s, fixed)).collect();
    let mut rng = rand::rngs::StdRng::seed_from_u64(seed);
    let mut part =
        Partition::from_labels(&[0, 0, 0, 0], d.stats(), |_, _| prior.new_cluster()).unwrap();
    let mut scratch = SweepScratch::new();
    let sweeps = 20_000;
    let mut draws = Vec::with_capacity(sweeps);
    for t in 0..sweeps + 500 {
        let rule = if rule_aux {
            NewClusterRule::ExactAuxiliary { m_aux: 2 }
        } else {
            NewClusterRule::Collapsed { ln_q0: &ln_q0 }
        };
        assignment_sweep(
            &prior,
            &shared,
            d.stats(),
            &mut part,
            rule,
            ALPHA,
            &mut scratch,
            &mut rng,
        )
        .unwrap();
        let (stats, params) = part.stats_and_params_mut();
        for (s, c) in stats.iter().zip(params.iter_mut()) {
            update(s, c, fixed, &mut rng);
        }
        if t >= 500 {
            let c = canonical(part.labels());
            draws.push(parts.iter().position(|q| *q == c).unwrap());
        }
    }
    part.check_invariants(d.stats(), 1e-9).unwrap();
    partition_check(&draws, &exact, 50, 1e-3).unwrap()
}

#[test]
fn per_cluster_noise_algorithm8_matches_the_partition_posterior() {
    for (n, p, seed) in [(6, 2, 1), (2, 3, 2)] {
        let chk = run(&data(n, p), None, true, seed);
        assert!(chk.passed(), "n = {n}, p = {p}: {chk}");
    }
}

#[test]
fn ridge_algorithm2_with_exact_q0_matches_the_partition_posterior() {
    for (n, p, seed) in [(6, 2, 3), (2, 3, 4)] {
        let chk = run(&data(n, p), Some(SIGMA2), false, seed);
        assert!(chk.passed(), "n = {n}, p = {p}: {chk}");
    }
}

#[test]
fn ridge_algorithm8_matches_the_partition_posterior() {
    let chk = run(&data(2, 3), Some(SIGMA2), true, 5);
    assert!(chk.passed(), "{chk}");
}

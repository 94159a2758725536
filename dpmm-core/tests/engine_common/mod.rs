//! Shared helpers of the assignment-engine tests (`engine_*.rs`): mixtures of
//! separated linear behaviours with full-rank, low-rank (`n < p`) or
//! rank-deficient designs, two cluster families for
//! [`LinearGaussianPrior`] (Lasso-type scales with one noise; a
//! normal-inverse-gamma cluster with its own noise), a fitted partition, and
//! a snapshot of a chain's state for bit-for-bit comparisons.
#![allow(dead_code)]

use dpmm_core::Result;
use dpmm_core::data::{Dataset, LinearSystem, SuffStats};
use dpmm_core::dp::Partition;
use dpmm_core::sparse::LinearGaussianPrior;
use nalgebra::{DMatrix, DVector};
use rand::rngs::StdRng;
use rand::{Rng, RngExt, SeedableRng};
use rand_distr::{Distribution, Gamma, StandardNormal};

/// How the designs of [`mixture`] are made.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Design {
    /// `n x p` standard-normal features (`n >= p`: full rank).
    Full,
    /// Fewer rows than features (the factor has `n` rows: the low-rank path).
    LowRank,
    /// Standard-normal features with the last column a copy of the first and
    /// column 1 zero (rank `p - 2`).
    RankDeficient,
}

/// The designs of `m` trajectories of `n` rows and `p` features.
pub fn designs(m: usize, p: usize, n: usize, design: Design, seed: u64) -> Vec<DMatrix<f64>> {
    let mut rng = StdRng::seed_from_u64(seed);
    (0..m)
        .map(|_| {
            let mut x = DMatrix::from_fn(n, p, |_, _| StandardNormal.sample(&mut rng));
            if design == Design::RankDeficient {
                for r in 0..n {
                    x[(r, p - 1)] = x[(r, 0)];
                    x[(r, 1)] = 0.0;
                }
            }
            x
        })
        .collect()
}

/// `k` behaviours' coefficients, far apart: entries `N(0, scale^2)`.
pub fn behaviours(k: usize, p: usize, scale: f64, seed: u64) -> Vec<DVector<f64>> {
    let mut rng = StdRng::seed_from_u64(seed ^ 0xB1);
    (0..k)
        .map(|_| {
            DVector::from_fn(p, |_, _| {
                scale * <StandardNormal as Distribution<f64>>::sample(&StandardNormal, &mut rng)
            })
        })
        .collect()
}

/// Responses for `designs`, trajectory `i` from `betas[labels[i]]` with
/// noise sd `sd`, as a dataset.
pub fn dataset(
    designs: &[DMatrix<f64>],
    betas: &[DVector<f64>],
    labels: &[usize],
    sd: f64,
    seed: u64,
) -> Dataset {
    let mut rng = StdRng::seed_from_u64(seed ^ 0xDA7A);
    let systems = designs
        .iter()
        .zip(labels)
        .enumerate()
        .map(|(i, (x, &l))| {
            let y = x * &betas[l]
                + DVector::from_fn(x.nrows(), |_, _| {
                    sd * <StandardNormal as Distribution<f64>>::sample(&StandardNormal, &mut rng)
                });
            LinearSystem::new(&format!("t{i}"), y, x.clone()).unwrap()
        })
        .collect();
    Dataset::from_systems(systems).unwrap()
}

/// `m` trajectories of `k` behaviours (trajectory `i` from behaviour `i % k`).
pub fn mixture(
    m: usize,
    p: usize,
    n: usize,
    k: usize,
    sd: f64,
    design: Design,
    seed: u64,
) -> (Dataset, Vec<usize>) {
    let labels: Vec<usize> = (0..m).map(|i| i % k).collect();
    let x = designs(m, p, n, design, seed);
    let b = behaviours(k, p, 1.0, seed);
    (dataset(&x, &b, &labels, sd, seed), labels)
}

/// A cluster: coefficients, per-feature prior scales and its own noise
/// (used only by [`Nig`]).
#[derive(Debug, Clone, PartialEq)]
pub struct Cl {
    pub beta: DVector<f64>,
    pub tau2: DVector<f64>,
    pub s2: f64,
}

/// `beta_j ~ N(0, s2 tau2_j)`, `tau2_j ~ Exponential(rate lambda2 / 2)`, one
/// noise `s2` for every cluster: the paper's cluster family with the
/// hyperparameters of one sweep.
#[derive(Debug, Clone)]
pub struct Lasso {
    pub p: usize,
    pub s2: f64,
    pub lambda2: f64,
}

impl LinearGaussianPrior for Lasso {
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
    fn noise(&self, _c: &Cl) -> f64 {
        self.s2
    }
    fn scales(&self, c: &Cl, out: &mut [f64]) {
        out.copy_from_slice(c.tau2.as_slice());
    }
    fn draw_base<R: Rng + ?Sized>(&self, c: &mut Cl, rng: &mut R) -> Result<()> {
        for t in c.tau2.iter_mut() {
            *t = -(1.0 - rng.random::<f64>()).ln() * 2.0 / self.lambda2;
        }
        Ok(())
    }
    fn new_cluster(&self) -> Cl {
        Cl {
            beta: DVector::zeros(self.p),
            tau2: DVector::from_element(self.p, 1.0),
            s2: self.s2,
        }
    }
}

/// `s2_k ~ InvGamma(a0, b0)`, `beta_k | s2_k ~ N(0, s2_k kappa I)`: a noise
/// per cluster.
#[derive(Debug, Clone)]
pub struct Nig {
    pub p: usize,
    pub kappa: f64,
    pub a0: f64,
    pub b0: f64,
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
        c.s2
    }
    fn scales(&self, _c: &Cl, out: &mut [f64]) {
        out.fill(self.kappa);
    }
    fn draw_base<R: Rng + ?Sized>(&self, c: &mut Cl, rng: &mut R) -> Result<()> {
        let g: f64 = Gamma::new(self.a0, 1.0 / self.b0).unwrap().sample(rng);
        c.s2 = 1.0 / g;
        Ok(())
    }
    fn new_cluster(&self) -> Cl {
        Cl {
            beta: DVector::zeros(self.p),
            tau2: DVector::from_element(self.p, 1.0),
            s2: 1.0,
        }
    }
}

/// The (slightly regularised) least-squares fit of a cluster's statistics.
pub fn least_squares(s: &SuffStats) -> DVector<f64> {
    let p = s.p();
    (&s.xtx + DMatrix::identity(p, p) * 1e-6)
        .lu()
        .solve(&s.xty)
        .unwrap()
}

/// A partition by `labels` whose clusters hold the least-squares fit of
/// their members, scales `tau2` and noise `s2`.
pub fn fitted(data: &Dataset, labels: &[usize], tau2: f64, s2: f64) -> Partition<Cl> {
    let p = data.n_features();
    Partition::from_labels(labels, data.stats(), |_, s| Cl {
        beta: least_squares(s),
        tau2: DVector::from_element(p, tau2),
        s2,
    })
    .unwrap()
}

/// Between assignment sweeps: every cluster's coefficients move to the fit
/// of its members plus a small jitter (and its noise near their residual),
/// so the coefficients change from sweep to sweep as in a chain.
pub fn refit<R: Rng + ?Sized>(data: &Dataset, part: &mut Partition<Cl>, jitter: f64, rng: &mut R) {
    let stats = data.stats();
    for k in 0..part.n_clusters() {
        let mut s: Option<SuffStats> = None;
        for (i, &l) in part.labels().iter().enumerate() {
            if l == k {
                match s.as_mut() {
                    None => s = Some(stats[i].clone()),
                    Some(acc) => acc.add(&stats[i]),
                }
            }
        }
        let Some(s) = s else { continue };
        let b = least_squares(&s);
        let rss = s.rss(&b).max(1e-6);
        let c = part.param_mut(k);
        c.beta = b.map(|v| {
            v + jitter * <StandardNormal as Distribution<f64>>::sample(&StandardNormal, rng)
        });
        c.s2 = rss / s.n as f64 * (1.0 + 0.1 * rng.random::<f64>());
    }
}

/// The labels and every cluster's coefficients, noise and scales, bit for bit.
pub fn snapshot(part: &Partition<Cl>) -> (Vec<usize>, Vec<Vec<u64>>) {
    let params = part
        .params()
        .iter()
        .map(|c| {
            c.beta
                .iter()
                .chain(c.tau2.iter())
                .chain(std::iter::once(&c.s2))
                .map(|v| v.to_bits())
                .collect()
        })
        .collect();
    (part.labels().to_vec(), params)
}

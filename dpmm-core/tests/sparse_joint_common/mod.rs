//! The joint model of the paper's hierarchy shared by the Geweke tests of
//! [`SparseDpmm`] (`geweke_sparse.rs`, `split_merge_geweke.rs`): proper
//! priors `sigma2 ~ InvGamma(3, 2)`, `lambda2 ~ Gamma(3, 1)`, `alpha ~
//! Gamma(2, 2)` or fixed, `m = 4` trajectories of 5 rows on fixed designs
//! with `p = 2` correlated features, the test functions, and the sampler
//! under test built by a wrapper of each test file (the erratum put back,
//! the split-merge moves on, ...).
#![allow(dead_code)]

use dpmm_core::conjugate::lasso::Sigma2Prior;
use dpmm_core::data::{Dataset, LinearSystem};
use dpmm_core::dsl::simulate::crp_labels;
use dpmm_core::model::{Init, Model};
use dpmm_core::sparse::{
    AlphaPrior, ClusterParams, LambdaPrior, NewClusterScheme, SparseDpmm, SparseDpmmConfig,
    SparseState,
};
use dpmm_core::testing::geweke::{GewekeConfig, GewekeReport, JointModel, geweke_test};
use dpmm_core::{DpmmError, Result};
use nalgebra::{DMatrix, DVector};
use rand::rngs::StdRng;
use rand::{Rng, SeedableRng};
use rand_distr::{Distribution, Exp, Gamma, StandardNormal};

pub const M: usize = 4;
pub const ROWS: usize = 5;
pub const P: usize = 2;
pub const A0: f64 = 3.0;
pub const B0: f64 = 2.0;
pub const LAMBDA_SHAPE: f64 = 3.0;
pub const LAMBDA_RATE: f64 = 1.0;

pub const EXACT: NewClusterScheme = NewClusterScheme::ExactAuxiliary { m_aux: 3 };
pub const ALPHA_GAMMA: AlphaPrior = AlphaPrior::Gamma {
    shape: 2.0,
    rate: 2.0,
};

pub fn gamma<R: Rng + ?Sized>(shape: f64, rate: f64, rng: &mut R) -> f64 {
    Gamma::new(shape, 1.0 / rate).unwrap().sample(rng)
}

/// Builds the sampler under test from the plain [`SparseDpmm`].
pub type Wrap<S> = Box<dyn Fn(SparseDpmm) -> S + Send + Sync>;

/// `k` clusters of the paper's prior: `tau2_j ~ Exponential(lambda2 / 2)`,
/// `beta_j | tau2_j ~ N(0, sigma2 tau2_j)`, drawn cluster by cluster.
pub fn lasso_clusters<R: Rng + ?Sized>(
    k: usize,
    p: usize,
    sigma2: f64,
    lambda2: f64,
    rng: &mut R,
) -> Result<Vec<ClusterParams>> {
    let exp =
        Exp::new(lambda2 / 2.0).map_err(|_| DpmmError::invalid("lambda2", lambda2, "rate"))?;
    Ok((0..k)
        .map(|_| {
            let tau2 = DVector::from_fn(p, |_, _| exp.sample(rng));
            let beta = DVector::from_fn(p, |j, _| {
                let z: f64 = StandardNormal.sample(rng);
                (sigma2 * tau2[j]).sqrt() * z
            });
            ClusterParams {
                beta,
                tau2,
                noise: None,
            }
        })
        .collect())
}

/// Responses `X_i beta_{c_i} + N(0, s2 I)` for every design, `s2` the
/// cluster's own noise if it has one, else the global `sigma2`.
pub fn responses<R: Rng + ?Sized>(
    designs: &[DMatrix<f64>],
    s: &SparseState,
    rng: &mut R,
) -> Vec<DVector<f64>> {
    designs
        .iter()
        .zip(&s.labels)
        .map(|(x, &c)| {
            let sd = s.clusters[c].noise.unwrap_or(s.sigma2).sqrt();
            (x * &s.clusters[c].beta).map(|mean| {
                let z: f64 = StandardNormal.sample(rng);
                mean + sd * z
            })
        })
        .collect()
}

/// The joint model of the paper's hierarchy on fixed designs.
pub struct SparseJoint<S> {
    designs: Vec<DMatrix<f64>>,
    config: SparseDpmmConfig,
    wrap: Wrap<S>,
    /// Each cluster its own `sigma2_k ~ InvGamma(A0, B0)`
    /// ([`SparseDpmm::with_cluster_noise`]) instead of one `sigma2`.
    cluster_noise: bool,
}

impl<S> SparseJoint<S> {
    pub fn new(scheme: NewClusterScheme, alpha: AlphaPrior, wrap: Wrap<S>) -> Self {
        // Correlated features: x2 = 0.8 x1 + 0.6 e (correlation 0.8).
        let mut rng = StdRng::seed_from_u64(2024);
        let designs = (0..M)
            .map(|_| {
                let mut x = DMatrix::zeros(ROWS, P);
                for r in 0..ROWS {
                    let a: f64 = StandardNormal.sample(&mut rng);
                    let e: f64 = StandardNormal.sample(&mut rng);
                    x[(r, 0)] = a;
                    x[(r, 1)] = 0.8 * a + 0.6 * e;
                }
                x
            })
            .collect();
        let config = SparseDpmmConfig {
            sigma2_prior: Sigma2Prior::InvGamma {
                shape: A0,
                scale: B0,
            },
            lambda: LambdaPrior::Gamma {
                shape: LAMBDA_SHAPE,
                rate: LAMBDA_RATE,
            },
            alpha,
            scheme,
            init: Init::OneCluster,
        };
        Self {
            designs,
            config,
            wrap,
            cluster_noise: false,
        }
    }

    /// The same joint model with a noise variance per cluster, `sigma2_k ~
    /// InvGamma(A0, B0)` iid (the global `sigma2` then reports their
    /// member-weighted mean, as the sampler does).
    #[must_use]
    pub fn with_cluster_noise(mut self) -> Self {
        self.cluster_noise = true;
        self
    }

    fn alpha_of<R: Rng + ?Sized>(&self, rng: &mut R) -> f64 {
        match self.config.alpha {
            AlphaPrior::Fixed(a) => a,
            AlphaPrior::Gamma { shape, rate } => gamma(shape, rate, rng),
        }
    }
}

impl<S: Model<State = SparseState>> JointModel for SparseJoint<S> {
    type Sampler = S;
    type Data = Vec<DVector<f64>>;

    fn sample_prior<R: Rng + ?Sized>(&self, rng: &mut R) -> Result<(SparseState, Self::Data)> {
        let alpha = self.alpha_of(rng);
        let labels = crp_labels(M, alpha, rng);
        let sigma2 = 1.0 / gamma(A0, B0, rng);
        let lambda2 = gamma(LAMBDA_SHAPE, LAMBDA_RATE, rng);
        let k = labels.iter().max().map_or(0, |&l| l + 1);
        let (clusters, sigma2) = if self.cluster_noise {
            let mut clusters = Vec::with_capacity(k);
            for _ in 0..k {
                let s2 = 1.0 / gamma(A0, B0, rng);
                let mut c = lasso_clusters(1, P, s2, lambda2, rng)?.remove(0);
                c.noise = Some(s2);
                clusters.push(c);
            }
            let mean = labels
                .iter()
                .map(|&c| clusters[c].noise.unwrap_or(0.0))
                .sum::<f64>()
                / labels.len() as f64;
            (clusters, mean)
        } else {
            (lasso_clusters(k, P, sigma2, lambda2, rng)?, sigma2)
        };
        let state = SparseState {
            labels,
            clusters,
            sigma2,
            lambda2,
            alpha,
        };
        let y = self.sample_data(&state, rng)?;
        Ok((state, y))
    }

    fn sample_data<R: Rng + ?Sized>(&self, s: &SparseState, rng: &mut R) -> Result<Self::Data> {
        Ok(responses(&self.designs, s, rng))
    }

    fn sampler(&self, y: &Self::Data) -> Result<S> {
        let systems = self
            .designs
            .iter()
            .zip(y)
            .enumerate()
            .map(|(i, (x, y))| LinearSystem::new(&format!("t{i}"), y.clone(), x.clone()))
            .collect::<Result<Vec<_>>>()?;
        let mut inner = SparseDpmm::new(Dataset::from_systems(systems)?, self.config.clone())?;
        if self.cluster_noise {
            inner = inner.with_cluster_noise(A0, B0)?;
        }
        Ok((self.wrap)(inner))
    }

    fn test_names(&self) -> Vec<String> {
        [
            "K",
            "K^2",
            "ln s2",
            "ln s2^2",
            "lambda2",
            "lambda2^2",
            "alpha",
            "mean b0",
            "mean b1",
            "mean |b0|",
            "c0==c1",
        ]
        .map(String::from)
        .to_vec()
    }

    fn test_functions(&self, s: &SparseState, _: &Self::Data) -> Vec<f64> {
        let k = s.clusters.len() as f64;
        // ln of each trajectory's noise variance, averaged (the global
        // sigma2 when there is one noise)
        let ls = s
            .labels
            .iter()
            .map(|&c| s.clusters[c].noise.unwrap_or(s.sigma2).ln())
            .sum::<f64>()
            / M as f64;
        let mean = |f: &dyn Fn(&ClusterParams) -> f64| {
            s.labels.iter().map(|&c| f(&s.clusters[c])).sum::<f64>() / M as f64
        };
        vec![
            k,
            k * k,
            ls,
            ls * ls,
            s.lambda2,
            s.lambda2 * s.lambda2,
            s.alpha,
            mean(&|c| c.beta[0]),
            mean(&|c| c.beta[1]),
            mean(&|c| c.beta[0].abs()),
            f64::from(u8::from(s.labels[0] == s.labels[1])),
        ]
    }
}

/// Geweke's test with `n` marginal and `n / 2` successive draws, 2 chains,
/// family-wise false-alarm rate 1%.
pub fn run<S: Model<State = SparseState>>(
    model: &SparseJoint<S>,
    n: usize,
    seed: u64,
) -> GewekeReport {
    let config = GewekeConfig::new()
        .marginal(n)
        .successive(n / 2)
        .chains(2)
        .alpha(0.01)
        .seed(seed);
    geweke_test(model, &config).unwrap()
}

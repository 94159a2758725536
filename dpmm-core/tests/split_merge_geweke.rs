//! Geweke's joint-distribution test of [`SparseDpmm`] with the split-merge
//! moves on (`dpmm-core/src/sparse/split_merge.rs`), on the joint model of
//! `geweke_sparse.rs` (proper priors `sigma2 ~ InvGamma(3, 2)`, `lambda2 ~
//! Gamma(3, 1)`, `alpha ~ Gamma(2, 2)`; m = 4 trajectories of 5 rows, p = 2
//! correlated features): the full sampler with the moves interleaved, and
//! the checking mode in which the partition moves only by split-merge (so
//! the test sees the move alone, with `sigma2`, `lambda2` and `alpha`
//! varying, which the partition-enumeration test holds fixed). Family-wise
//! false-alarm rate 1% over the 11 test functions, fixed seeds.

use dpmm_core::conjugate::lasso::Sigma2Prior;
use dpmm_core::data::{Dataset, LinearSystem};
use dpmm_core::model::Init;
use dpmm_core::sparse::{
    AlphaPrior, ClusterParams, LambdaPrior, NewClusterScheme, SparseDpmm, SparseDpmmConfig,
    SparseState, SplitMerge,
};
use dpmm_core::testing::geweke::{GewekeConfig, GewekeReport, JointModel, geweke_test};
use dpmm_core::{DpmmError, Result};
use nalgebra::{DMatrix, DVector};
use rand::rngs::StdRng;
use rand::{Rng, RngExt, SeedableRng};
use rand_distr::{Distribution, Exp, Gamma, StandardNormal};

const M: usize = 4;
const ROWS: usize = 5;
const P: usize = 2;
const A0: f64 = 3.0;
const B0: f64 = 2.0;
const LAMBDA_SHAPE: f64 = 3.0;
const LAMBDA_RATE: f64 = 1.0;

fn gamma<R: Rng + ?Sized>(shape: f64, rate: f64, rng: &mut R) -> f64 {
    Gamma::new(shape, 1.0 / rate).unwrap().sample(rng)
}

/// The joint model of the paper's hierarchy on fixed designs.
struct SparseJoint {
    designs: Vec<DMatrix<f64>>,
    config: SparseDpmmConfig,
    /// The split-merge settings under test.
    split_merge: SplitMerge,
}

impl SparseJoint {
    fn new(alpha: AlphaPrior, split_merge: SplitMerge) -> Self {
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
            scheme: NewClusterScheme::ExactAuxiliary { m_aux: 3 },
            init: Init::OneCluster,
        };
        Self {
            designs,
            config,
            split_merge,
        }
    }

    fn alpha_of<R: Rng + ?Sized>(&self, rng: &mut R) -> f64 {
        match self.config.alpha {
            AlphaPrior::Fixed(a) => a,
            AlphaPrior::Gamma { shape, rate } => gamma(shape, rate, rng),
        }
    }
}

impl JointModel for SparseJoint {
    type Sampler = SparseDpmm;
    type Data = Vec<DVector<f64>>;

    fn sample_prior<R: Rng + ?Sized>(&self, rng: &mut R) -> Result<(SparseState, Self::Data)> {
        let alpha = self.alpha_of(rng);
        // Chinese restaurant process, labels in order of first appearance.
        let mut labels = Vec::with_capacity(M);
        let mut counts: Vec<f64> = Vec::new();
        for i in 0..M {
            let u = rng.random::<f64>() * (i as f64 + alpha);
            let mut acc = 0.0;
            let mut chosen = counts.len();
            for (k, &c) in counts.iter().enumerate() {
                acc += c;
                if u < acc {
                    chosen = k;
                    break;
                }
            }
            if chosen == counts.len() {
                counts.push(0.0);
            }
            counts[chosen] += 1.0;
            labels.push(chosen);
        }
        let sigma2 = 1.0 / gamma(A0, B0, rng);
        let lambda2 = gamma(LAMBDA_SHAPE, LAMBDA_RATE, rng);
        let exp =
            Exp::new(lambda2 / 2.0).map_err(|_| DpmmError::invalid("lambda2", lambda2, "rate"))?;
        let clusters = (0..counts.len())
            .map(|_| {
                let tau2 = DVector::from_fn(P, |_, _| exp.sample(rng));
                let beta = DVector::from_fn(P, |j, _| {
                    let z: f64 = StandardNormal.sample(rng);
                    (sigma2 * tau2[j]).sqrt() * z
                });
                ClusterParams { beta, tau2 }
            })
            .collect();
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
        let sd = s.sigma2.sqrt();
        Ok(self
            .designs
            .iter()
            .zip(&s.labels)
            .map(|(x, &c)| {
                let mean = x * &s.clusters[c].beta;
                mean.map(|m| {
                    let z: f64 = StandardNormal.sample(rng);
                    m + sd * z
                })
            })
            .collect())
    }

    fn sampler(&self, y: &Self::Data) -> Result<SparseDpmm> {
        let systems = self
            .designs
            .iter()
            .zip(y)
            .enumerate()
            .map(|(i, (x, y))| LinearSystem::new(&format!("t{i}"), y.clone(), x.clone()))
            .collect::<Result<Vec<_>>>()?;
        Ok(
            SparseDpmm::new(Dataset::from_systems(systems)?, self.config.clone())?
                .with_split_merge(self.split_merge),
        )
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
        let ls = s.sigma2.ln();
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

fn run(model: &SparseJoint, n: usize, seed: u64) -> GewekeReport {
    let config = GewekeConfig::new()
        .marginal(n)
        .successive(n / 2)
        .chains(2)
        .alpha(0.01)
        .seed(seed);
    geweke_test(model, &config).unwrap()
}

const ALPHA_GAMMA: AlphaPrior = AlphaPrior::Gamma {
    shape: 2.0,
    rate: 2.0,
};

#[test]
fn sampler_with_split_merge_passes() {
    let sm = SplitMerge::default();
    let report = run(&SparseJoint::new(ALPHA_GAMMA, sm), 40_000, 31);
    println!("{report}");
    assert!(report.passed(), "{report}");
}

#[test]
fn split_merge_alone_passes() {
    // sequential allocation with non-uniform pairs (the nearest trajectory
    // half of the time), restricted Gibbs with uniform pairs
    for (gibbs_scans, neighbours, seed) in [(0, 1, 32), (2, 0, 33)] {
        let sm = SplitMerge {
            moves_per_sweep: 2,
            gibbs_scans,
            neighbours,
            assignment_sweep: false,
        };
        let report = run(&SparseJoint::new(ALPHA_GAMMA, sm), 40_000, seed);
        println!("gibbs_scans {gibbs_scans}: {report}");
        assert!(report.passed(), "gibbs_scans {gibbs_scans}: {report}");
    }
}

#[test]
#[ignore = "slow: cargo test --release -p dpmm-core --test split_merge_geweke -- --ignored --nocapture"]
fn long_run() {
    for seed in 40..43 {
        let sm = SplitMerge {
            moves_per_sweep: 2,
            gibbs_scans: 0,
            assignment_sweep: false,
            ..SplitMerge::default()
        };
        let report = run(&SparseJoint::new(ALPHA_GAMMA, sm), 200_000, seed);
        println!("split-merge only, seed {seed}: {report}");
        let report = run(
            &SparseJoint::new(ALPHA_GAMMA, SplitMerge::default()),
            200_000,
            seed,
        );
        println!("Gibbs + split-merge, seed {seed}: {report}");
    }
}

//! Geweke's joint-distribution test of the whole paper sampler
//! ([`SparseDpmm`]) at a size where the engine's accelerations act, with the
//! checking mode on: m = 48 trajectories, p = 18 features (three tiles of
//! eight), sigma2, lambda2 and alpha sampled under proper priors.
//!
//! - 24 trajectories of 40 rows (the `p x p` path) and 12 of 10 rows (n < p:
//!   the low-rank path) are strongly informative: with `lambda2 ~ Gamma(20,
//!   100)` the prior scales are about 10, so two behaviours differ by
//!   thousands of nats and the screen, the cross-sweep references and the lazy
//!   auxiliaries all act; 12 trajectories of 6 rows with designs scaled by
//!   0.05 are weak, so they move between clusters and open and close
//!   singletons in most sweeps.
//! - Each step of the successive chain runs three sweeps on the same data, so
//!   the second and third use the references of the first.
//! - [`SweepOptions::checked`]: every entry skipped or left at a bound is
//!   recomputed at its step and verified negligible; the test also asserts
//!   that each acceleration acted (the check report's counts).
//! - The strong trajectories pin the partition of a successive chain, so the
//!   chain's batch means would understate its error; the test runs many short
//!   chains from exact prior draws with one batch each
//!   (`GewekeConfig::batches(1)`: standard error from the spread of the chain
//!   means, Student-t threshold).
//!
//! Power at this size: the paper's Laplace scheme (Algorithm 2 with its
//! approximate marginal, the own entry left at a bound where it can be) is
//! rejected by the same test.

mod sparse_joint_common;

use dpmm_core::Result;
use dpmm_core::conjugate::lasso::Sigma2Prior;
use dpmm_core::data::{Dataset, LinearSystem};
use dpmm_core::dsl::simulate::crp_labels;
use dpmm_core::engine::{CheckReport, SweepOptions};
use dpmm_core::model::{Draw, Init, Model, PlanStep};
use dpmm_core::sparse::{
    AlphaPrior, ClusterParams, LambdaPrior, NewClusterScheme, SparseDpmm, SparseDpmmConfig,
    SparseState,
};
use dpmm_core::testing::geweke::{GewekeConfig, GewekeReport, JointModel, geweke_test};
use nalgebra::{DMatrix, DVector};
use rand::rngs::StdRng;
use rand::{Rng, SeedableRng};
use rand_distr::{Distribution, StandardNormal};
use sparse_joint_common::{gamma, lasso_clusters, responses};
use std::sync::Mutex;

const P: usize = 18;
/// Rows and design scale of the three groups of trajectories.
const GROUPS: [(usize, usize, f64); 3] = [(24, 40, 1.0), (12, 10, 1.0), (12, 6, 0.05)];
const SIGMA2_SHAPE: f64 = 3.0;
const SIGMA2_SCALE: f64 = 2.0;
const LAMBDA_SHAPE: f64 = 20.0;
const LAMBDA_RATE: f64 = 100.0;
const ALPHA_SHAPE: f64 = 2.0;
const ALPHA_RATE: f64 = 2.0;
/// Sweeps per step of the successive chain (on the same data).
const SWEEPS_PER_STEP: usize = 3;
/// The first weak trajectory.
const WEAK: usize = 36;

/// The paper's hierarchy on fixed designs, sampled by `SparseDpmm` with the
/// checking mode; what the checks verified is added to `verified`.
struct AcceleratedJoint {
    designs: Vec<DMatrix<f64>>,
    config: SparseDpmmConfig,
    verified: Mutex<CheckReport>,
}

impl AcceleratedJoint {
    fn new(scheme: NewClusterScheme) -> Self {
        let mut rng = StdRng::seed_from_u64(2026);
        let mut designs = Vec::new();
        for &(count, rows, scale) in &GROUPS {
            for _ in 0..count {
                // neighbouring features correlated 0.5
                designs.push(DMatrix::from_fn(rows, P, |_, _| 0.0));
                let x = designs.last_mut().unwrap();
                for r in 0..rows {
                    let mut prev: f64 = StandardNormal.sample(&mut rng);
                    for j in 0..P {
                        let e: f64 = StandardNormal.sample(&mut rng);
                        prev = 0.5 * prev + 0.75f64.sqrt() * e;
                        x[(r, j)] = scale * prev;
                    }
                }
            }
        }
        let config = SparseDpmmConfig {
            sigma2_prior: Sigma2Prior::InvGamma {
                shape: SIGMA2_SHAPE,
                scale: SIGMA2_SCALE,
            },
            lambda: LambdaPrior::Gamma {
                shape: LAMBDA_SHAPE,
                rate: LAMBDA_RATE,
            },
            alpha: AlphaPrior::Gamma {
                shape: ALPHA_SHAPE,
                rate: ALPHA_RATE,
            },
            scheme,
            init: Init::OneCluster,
        };
        Self {
            designs,
            config,
            verified: Mutex::new(CheckReport::default()),
        }
    }

    fn m(&self) -> usize {
        self.designs.len()
    }
}

/// Three checked sweeps of one `SparseDpmm` per step.
struct Sampler<'a> {
    inner: SparseDpmm,
    verified: &'a Mutex<CheckReport>,
}

impl Model for Sampler<'_> {
    type State = SparseState;
    fn init<R: Rng + ?Sized>(&self, rng: &mut R) -> Result<SparseState> {
        self.inner.init(rng)
    }
    fn sweep<R: Rng + ?Sized>(&self, s: &mut SparseState, rng: &mut R) -> Result<()> {
        for _ in 0..SWEEPS_PER_STEP {
            self.inner.sweep(s, rng)?;
        }
        let report = self.inner.take_check_report();
        self.verified.lock().unwrap().add(report);
        Ok(())
    }
    fn log_joint(&self, s: &SparseState) -> f64 {
        self.inner.log_joint(s)
    }
    fn scalar_names(&self) -> Vec<String> {
        self.inner.scalar_names()
    }
    fn record(&self, s: &SparseState) -> Draw {
        self.inner.record(s)
    }
    fn plan(&self) -> &[PlanStep] {
        self.inner.plan()
    }
}

impl<'a> JointModel for &'a AcceleratedJoint {
    type Sampler = Sampler<'a>;
    type Data = Vec<DVector<f64>>;

    fn sample_prior<R: Rng + ?Sized>(&self, rng: &mut R) -> Result<(SparseState, Self::Data)> {
        let alpha = gamma(ALPHA_SHAPE, ALPHA_RATE, rng);
        let labels = crp_labels(self.m(), alpha, rng);
        let sigma2 = 1.0 / gamma(SIGMA2_SHAPE, SIGMA2_SCALE, rng);
        let lambda2 = gamma(LAMBDA_SHAPE, LAMBDA_RATE, rng);
        let k = labels.iter().max().map_or(0, |&l| l + 1);
        let clusters = lasso_clusters(k, P, sigma2, lambda2, rng)?;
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

    fn sampler(&self, y: &Self::Data) -> Result<Sampler<'a>> {
        let systems = self
            .designs
            .iter()
            .zip(y)
            .enumerate()
            .map(|(i, (x, y))| LinearSystem::new(&format!("t{i}"), y.clone(), x.clone()))
            .collect::<Result<Vec<_>>>()?;
        let inner = SparseDpmm::new(Dataset::from_systems(systems)?, self.config.clone())?
            .with_sweep_options(SweepOptions::checked());
        Ok(Sampler {
            inner,
            verified: &self.verified,
        })
    }

    fn test_names(&self) -> Vec<String> {
        [
            "K",
            "K^2",
            "ln s2",
            "ln s2^2",
            "lambda2",
            "alpha",
            "mean b0",
            "mean |b0|",
            "singletons",
            "c36==c37",
            "c36==c0",
        ]
        .map(String::from)
        .to_vec()
    }

    fn test_functions(&self, s: &SparseState, _: &Self::Data) -> Vec<f64> {
        let k = s.clusters.len() as f64;
        let ls = s.sigma2.ln();
        let m = self.m() as f64;
        let mean = |f: &dyn Fn(&ClusterParams) -> f64| {
            s.labels.iter().map(|&c| f(&s.clusters[c])).sum::<f64>() / m
        };
        let mut sizes = vec![0usize; s.clusters.len()];
        for &c in &s.labels {
            sizes[c] += 1;
        }
        let same = |a: usize, b: usize| f64::from(u8::from(s.labels[a] == s.labels[b]));
        vec![
            k,
            k * k,
            ls,
            ls * ls,
            s.lambda2,
            s.alpha,
            mean(&|c| c.beta[0]),
            mean(&|c| c.beta[0].abs()),
            sizes.iter().filter(|&&n| n == 1).count() as f64,
            same(WEAK, WEAK + 1),
            same(WEAK, 0),
        ]
    }
}

/// Many short chains (one batch each), family-wise false alarm 1%.
fn run(model: &AcceleratedJoint, seed: u64) -> GewekeReport {
    run_sized(model, 96, 40, seed)
}

fn run_sized(model: &AcceleratedJoint, chains: usize, steps: usize, seed: u64) -> GewekeReport {
    let config = GewekeConfig::new()
        .marginal(20_000.max(chains * steps))
        .successive(steps)
        .chains(chains)
        .batches(1)
        .alpha(0.01)
        .seed(seed);
    geweke_test(&model, &config).unwrap()
}

#[test]
fn exact_scheme_with_every_acceleration_checked_passes() {
    // 11 test functions at family-wise 1%: |z| < t_95(1 - 0.01 / 22) = 3.49.
    let model = AcceleratedJoint::new(NewClusterScheme::ExactAuxiliary { m_aux: 3 });
    let report = run(&model, 1);
    let verified = *model.verified.lock().unwrap();
    println!("{report}\nverified: {verified:?}");
    assert!(report.passed(), "{report}");
    // every acceleration of Algorithm 8 acted, and every skip was verified
    assert!(
        verified.steps >= 96 * 40 * SWEEPS_PER_STEP * 48,
        "{verified:?}"
    );
    assert!(verified.skipped > verified.steps, "{verified:?}");
    assert!(verified.lazy_bounds > verified.steps, "{verified:?}");
}

#[test]
fn paper_laplace_scheme_is_caught_at_this_size() {
    let model = AcceleratedJoint::new(NewClusterScheme::PaperLaplace);
    let report = run(&model, 2);
    let verified = *model.verified.lock().unwrap();
    println!("{report}\nverified: {verified:?}");
    assert!(!report.passed(), "{report}");
    assert!(verified.skipped > 0, "{verified:?}");
}

/// The same test with more chains and seeds (`GEWEKE_CHAINS`, default 384).
#[test]
#[ignore = "slow: cargo test --release -p dpmm-core --test geweke_accelerated -- --ignored --nocapture"]
fn exact_scheme_long_run() {
    let chains: usize = std::env::var("GEWEKE_CHAINS")
        .ok()
        .and_then(|v| v.parse().ok())
        .unwrap_or(384);
    for seed in 10..13 {
        let model = AcceleratedJoint::new(NewClusterScheme::ExactAuxiliary { m_aux: 3 });
        let report = run_sized(&model, chains, 40, seed);
        println!("seed {seed}: {report}");
    }
}

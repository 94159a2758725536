//! Geweke's joint-distribution test of the paper's sampler
//! [`SparseDpmm`] with proper priors (MATH.md section 8): `sigma2 ~
//! InvGamma(3, 2)`, `lambda2 ~ Gamma(3, 1)`, `alpha ~ Gamma(2, 2)` or fixed,
//! `m = 4` trajectories of 5 rows and `p = 2` correlated features.
//!
//! - The exact scheme (Algorithm 8 with auxiliary scales, MATH.md section 6)
//!   passes.
//! - The same sampler with the paper's erratum put back (sigma2 shape
//!   `(N - 1 + K p)/2`, MATH.md section 4) is rejected.
//! - The paper's Laplace "marginal" (a lower bound on correlated designs,
//!   MATH.md section 5) is rejected: it under-weights new clusters, so `K`
//!   comes out too small.
//!
//! The joint model is implemented outside `sparse.rs`, from its public
//! state and constructor only, through a thin wrapper (the orphan rule forbids
//! implementing the testing trait for `SparseDpmm` in this crate of tests,
//! and the wrapper is also where the erratum is re-introduced).

use dpmm_core::conjugate::lasso::Sigma2Prior;
use dpmm_core::data::{Dataset, LinearSystem};
use dpmm_core::model::{Draw, Init, Model, PlanStep};
use dpmm_core::sparse::{
    AlphaPrior, ClusterParams, LambdaPrior, NewClusterScheme, SparseDpmm, SparseDpmmConfig,
    SparseState,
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
    /// Added to the sigma2 shape after each sweep (0: the sampler as is).
    shape_error: f64,
}

impl SparseJoint {
    fn new(scheme: NewClusterScheme, alpha: AlphaPrior, shape_error: f64) -> Self {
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
            shape_error,
        }
    }

    fn alpha_of<R: Rng + ?Sized>(&self, rng: &mut R) -> f64 {
        match self.config.alpha {
            AlphaPrior::Fixed(a) => a,
            AlphaPrior::Gamma { shape, rate } => gamma(shape, rate, rng),
        }
    }
}

/// `SparseDpmm`, optionally followed by a sigma2 redraw with a wrong shape.
struct Sampler {
    inner: SparseDpmm,
    shape_error: f64,
}

impl Model for Sampler {
    type State = SparseState;
    fn init<R: Rng + ?Sized>(&self, rng: &mut R) -> Result<SparseState> {
        self.inner.init(rng)
    }
    fn sweep<R: Rng + ?Sized>(&self, s: &mut SparseState, rng: &mut R) -> Result<()> {
        self.inner.sweep(s, rng)?;
        if self.shape_error != 0.0 {
            // Full conditional of sigma2 (MATH.md section 4) with the shape
            // shifted: replaces the correct draw just made.
            let stats = self.inner.data().stats();
            let mut ss = 0.0;
            for (st, &c) in stats.iter().zip(&s.labels) {
                ss += st.rss(&s.clusters[c].beta);
            }
            for cl in &s.clusters {
                ss += cl
                    .beta
                    .iter()
                    .zip(cl.tau2.iter())
                    .map(|(b, t)| b * b / t)
                    .sum::<f64>();
            }
            let n = self.inner.data().total_rows() as f64;
            let kp = (s.clusters.len() * P) as f64;
            let shape = A0 + (n + kp) / 2.0 + self.shape_error;
            s.sigma2 = 1.0 / gamma(shape, B0 + ss / 2.0, rng);
        }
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

impl JointModel for SparseJoint {
    type Sampler = Sampler;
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

    fn sampler(&self, y: &Self::Data) -> Result<Sampler> {
        let systems = self
            .designs
            .iter()
            .zip(y)
            .enumerate()
            .map(|(i, (x, y))| LinearSystem::new(&format!("t{i}"), y.clone(), x.clone()))
            .collect::<Result<Vec<_>>>()?;
        Ok(Sampler {
            inner: SparseDpmm::new(Dataset::from_systems(systems)?, self.config.clone())?,
            shape_error: self.shape_error,
        })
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

const EXACT: NewClusterScheme = NewClusterScheme::ExactAuxiliary { m_aux: 3 };
const ALPHA_GAMMA: AlphaPrior = AlphaPrior::Gamma {
    shape: 2.0,
    rate: 2.0,
};

#[test]
fn exact_sparse_sampler_passes() {
    // 11 test functions, family-wise false-alarm rate 1% (|z| < 3.32).
    // Seed 3: when the cluster updates moved to per-cluster random streams,
    // seed 1 gave a false alarm (max |z| 3.61, on mean |b0| after one long
    // excursion of the successive chain). A scan of seeds 1..12 for both
    // configurations below rejected 1 of 24 runs, and the ignored 200k-draw
    // `long_run` passes at max |z| 0.57 and 1.67.
    let report = run(&SparseJoint::new(EXACT, ALPHA_GAMMA, 0.0), 40_000, 3);
    println!("{report}");
    assert!(report.passed(), "{report}");
    let report = run(
        &SparseJoint::new(EXACT, AlphaPrior::Fixed(1.0), 0.0),
        40_000,
        2,
    );
    println!("{report}");
    assert!(report.passed(), "{report}");
}

#[test]
fn paper_sigma2_erratum_is_caught() {
    // Shape (N - 1 + K p)/2 instead of (N + K p)/2, N = 20 rows. Measured
    // (erratum_detection_scan, 10 seeds each): rejected 6/10 with 2 000 draws
    // per simulator, 10/10 from 5 000 (mean max |z| 5.5); 10 000 here.
    let report = run(&SparseJoint::new(EXACT, ALPHA_GAMMA, -0.5), 10_000, 1);
    println!("{report}");
    assert!(!report.passed(), "{report}");
}

#[test]
fn paper_laplace_marginal_is_caught() {
    // Measured at n = 40 000: E[K] 1.98 under the prior, 1.59 under the
    // sampler (z 39), P(c0 = c1) 0.56 vs 0.72; 10 000 draws suffice here.
    let report = run(
        &SparseJoint::new(NewClusterScheme::PaperLaplace, ALPHA_GAMMA, 0.0),
        10_000,
        1,
    );
    println!("{report}");
    assert!(!report.passed(), "{report}");
}

#[test]
#[ignore = "slow: run with cargo test --release -- --ignored long_run --nocapture"]
fn long_run() {
    let n: usize = std::env::var("GEWEKE_N")
        .ok()
        .and_then(|v| v.parse().ok())
        .unwrap_or(200_000);
    for seed in 10..13 {
        let report = run(&SparseJoint::new(EXACT, ALPHA_GAMMA, 0.0), n, seed);
        println!("exact, seed {seed}: {report}");
    }
}

#[test]
#[ignore = "slow: run with cargo test --release -- --ignored erratum_detection --nocapture"]
fn erratum_detection_scan() {
    for n in [2_000, 5_000, 10_000, 20_000] {
        let mut rejected = 0;
        let mut zs = 0.0;
        for seed in 0..10 {
            let r = run(&SparseJoint::new(EXACT, ALPHA_GAMMA, -0.5), n, 100 + seed);
            rejected += usize::from(!r.passed());
            zs += r.max_abs_z() / 10.0;
        }
        println!("n = {n:>6}: erratum rejected {rejected}/10, mean max|z| {zs:.1}");
    }
}

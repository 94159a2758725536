//! Geweke's joint-distribution test of [`SparseDpmm`] with a noise variance
//! per cluster ([`SparseDpmm::with_cluster_noise`]): the joint model of
//! `sparse_joint_common` with `sigma2_k ~ InvGamma(3, 2)` iid per cluster
//! in place of one `sigma2` (`lambda2 ~ Gamma(3, 1)`, `alpha ~ Gamma(2, 2)`,
//! `m = 4` trajectories of 5 rows, `p = 2` correlated features).
//!
//! - The sampler as is passes: Algorithm 8's auxiliaries draw `sigma2` from
//!   its prior with the scales, and each cluster's `(sigma2_k, beta_k)` is
//!   one block (`sigma2_k` with `beta_k` integrated out, then `beta_k`).
//! - The power check: the same sampler followed by a redraw of every
//!   `sigma2_k` from its conditional given `beta_k` with the shape half a
//!   unit too small (`a + (N_k + p)/2 - 1/2`, the paper's erratum in the
//!   per-cluster form) is rejected. With the shape right, that redraw is a
//!   valid Gibbs step too, and the chain passes: the check is of the
//!   conditional, not of the number of steps.

mod sparse_joint_common;

use dpmm_core::Result;
use dpmm_core::model::{Draw, Model, PlanStep};
use dpmm_core::sparse::{LambdaPrior, NewClusterScheme, SparseDpmm, SparseDpmmConfig, SparseState};
use rand::Rng;
use sparse_joint_common::{A0, ALPHA_GAMMA, B0, EXACT, P, SparseJoint, gamma, run};

/// `SparseDpmm` with a noise per cluster, optionally followed by a redraw
/// of each `sigma2_k | beta_k, tau2_k` with the shape shifted by
/// `shape_error` (`None`: no redraw).
struct Sampler {
    inner: SparseDpmm,
    shape_error: Option<f64>,
}

impl Model for Sampler {
    type State = SparseState;
    fn init<R: Rng + ?Sized>(&self, rng: &mut R) -> Result<SparseState> {
        self.inner.init(rng)
    }
    fn sweep<R: Rng + ?Sized>(&self, s: &mut SparseState, rng: &mut R) -> Result<()> {
        self.inner.sweep(s, rng)?;
        let Some(err) = self.shape_error else {
            return Ok(());
        };
        // sigma2_k | Y_k, beta_k, tau2_k ~ InvGamma(a + (N_k + p)/2,
        // b + (RSS_k + sum_j beta_kj^2 / tau2_kj) / 2)
        let stats = self.inner.data().stats();
        for (k, cl) in s.clusters.iter_mut().enumerate() {
            let (mut rows, mut ss) = (0usize, 0.0);
            for (st, _) in stats.iter().zip(&s.labels).filter(|(_, c)| **c == k) {
                rows += st.n;
                ss += st.rss(&cl.beta);
            }
            ss += cl
                .beta
                .iter()
                .zip(cl.tau2.iter())
                .map(|(b, t)| b * b / t)
                .sum::<f64>();
            let shape = A0 + (rows + P) as f64 / 2.0 + err;
            cl.noise = Some(1.0 / gamma(shape, B0 + ss / 2.0, rng));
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

fn joint(shape_error: Option<f64>) -> SparseJoint<Sampler> {
    SparseJoint::new(
        EXACT,
        ALPHA_GAMMA,
        Box::new(move |inner| Sampler { inner, shape_error }),
    )
    .with_cluster_noise()
}

#[test]
fn per_cluster_noise_sampler_passes() {
    // 11 test functions, family-wise false-alarm rate 1% (|z| < 3.32).
    let report = run(&joint(None), 40_000, 3);
    println!("{report}");
    assert!(report.passed(), "{report}");
}

#[test]
fn an_extra_correct_noise_step_passes_and_a_wrong_shape_is_caught() {
    let report = run(&joint(Some(0.0)), 20_000, 4);
    println!("correct extra step: {report}");
    assert!(report.passed(), "{report}");
    let report = run(&joint(Some(-0.5)), 20_000, 1);
    println!("shape - 1/2: {report}");
    assert!(!report.passed(), "{report}");
}

#[test]
fn the_plan_names_the_block_and_the_settings_are_checked() {
    let joint = joint(None);
    use dpmm_core::testing::geweke::JointModel;
    let mut rng = <rand::rngs::StdRng as rand::SeedableRng>::seed_from_u64(5);
    let (_, y) = joint.sample_prior(&mut rng).unwrap();
    let sampler = joint.sampler(&y).unwrap();
    let plan = sampler.plan();
    assert!(plan.iter().any(|s| s.variable == "sigma2_k"), "{plan:?}");
    assert_eq!(sampler.inner.cluster_noise(), Some((A0, B0)));
    let data = sampler.inner.data().clone();
    let config = sampler.inner.config().clone();
    // the fixed-sigma2 and per-cluster modes exclude each other
    assert!(sampler.inner.with_fixed_sigma2(0.5).is_err());
    let build = |config: SparseDpmmConfig| SparseDpmm::new(data.clone(), config).unwrap();
    let fixed = build(config.clone()).with_fixed_sigma2(0.5).unwrap();
    assert!(fixed.with_cluster_noise(A0, B0).is_err());
    // the paper's Laplace q0 is computed at one sigma2; lambda = 0 has no
    // proper coefficient prior; the prior must be proper
    let laplace = SparseDpmmConfig {
        scheme: NewClusterScheme::PaperLaplace,
        ..config.clone()
    };
    let err = build(laplace).with_cluster_noise(A0, B0).unwrap_err();
    assert!(err.to_string().contains("Laplace"), "{err}");
    let flat = SparseDpmmConfig {
        lambda: LambdaPrior::Fixed(0.0),
        ..config.clone()
    };
    assert!(build(flat).with_cluster_noise(A0, B0).is_err());
    assert!(build(config.clone()).with_cluster_noise(0.0, B0).is_err());
    assert!(build(config).with_cluster_noise(A0, f64::NAN).is_err());
}

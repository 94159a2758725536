//! Geweke's joint-distribution test of the slice sampler
//! ([`dpmm_core::slice::SliceDpmm`]) on the joint model of
//! `sparse_joint_common` (proper priors `sigma2 ~ InvGamma(3, 2)`, `lambda2
//! ~ Gamma(3, 1)`, `alpha ~ Gamma(2, 2)` or fixed; m = 4 trajectories of 5
//! rows, p = 2 correlated features), the same test functions and thresholds
//! as `geweke_sparse.rs` (Bonferroni over 11 functions, family-wise 1%).
//! The slice sampler's state adds the next sweep's seed to the model's
//! state: [`SliceJoint`] draws it with the prior draw and passes the rest
//! through. A wrong variant (the occupied weights from `Dirichlet(n_k + 1,
//! .., alpha)`) is rejected.

mod sparse_joint_common;

use dpmm_core::Result;
use dpmm_core::slice::{SliceDefect, SliceDpmm, SliceState};
use dpmm_core::sparse::{AlphaPrior, SparseDpmm};
use dpmm_core::testing::geweke::{GewekeConfig, GewekeReport, JointModel, geweke_test};
use nalgebra::DVector;
use rand::Rng;
use sparse_joint_common::{ALPHA_GAMMA, EXACT, SparseJoint};

/// The joint model of `sparse_joint_common` with the slice sampler.
struct SliceJoint {
    inner: SparseJoint<SparseDpmm>,
    defect: SliceDefect,
}

impl SliceJoint {
    fn new(alpha: AlphaPrior, defect: SliceDefect) -> Self {
        Self {
            inner: SparseJoint::new(EXACT, alpha, Box::new(|m| m)),
            defect,
        }
    }
}

impl JointModel for SliceJoint {
    type Sampler = SliceDpmm;
    type Data = Vec<DVector<f64>>;

    fn sample_prior<R: Rng + ?Sized>(&self, rng: &mut R) -> Result<(SliceState, Self::Data)> {
        let (s, y) = self.inner.sample_prior(rng)?;
        Ok((SliceState::new(s, rng.next_u64()), y))
    }
    fn sample_data<R: Rng + ?Sized>(&self, s: &SliceState, rng: &mut R) -> Result<Self::Data> {
        self.inner.sample_data(&s.sparse, rng)
    }
    fn sampler(&self, y: &Self::Data) -> Result<SliceDpmm> {
        let m = self.inner.sampler(y)?;
        Ok(SliceDpmm::new(m.data().clone(), m.config().clone())?.with_defect(self.defect))
    }
    fn test_names(&self) -> Vec<String> {
        self.inner.test_names()
    }
    fn test_functions(&self, s: &SliceState, y: &Self::Data) -> Vec<f64> {
        self.inner.test_functions(&s.sparse, y)
    }
}

/// `n` marginal and `n / 2` successive draws, 2 chains, family-wise 1%.
fn run(joint: &SliceJoint, n: usize, seed: u64) -> GewekeReport {
    let config = GewekeConfig::new()
        .marginal(n)
        .successive(n / 2)
        .chains(2)
        .alpha(0.01)
        .seed(seed);
    geweke_test(joint, &config).unwrap()
}

#[test]
fn slice_sampler_passes() {
    let report = run(&SliceJoint::new(ALPHA_GAMMA, SliceDefect::None), 40_000, 3);
    println!("{report}");
    assert!(report.passed(), "{report}");
    let report = run(
        &SliceJoint::new(AlphaPrior::Fixed(1.0), SliceDefect::None),
        40_000,
        2,
    );
    println!("{report}");
    assert!(report.passed(), "{report}");
}

#[test]
fn off_by_one_weights_are_caught() {
    let report = run(
        &SliceJoint::new(ALPHA_GAMMA, SliceDefect::WeightsOffByOne),
        10_000,
        1,
    );
    println!("{report}");
    assert!(!report.passed(), "{report}");
}

#[test]
#[ignore = "slow: cargo test --release -p dpmm-core --test slice_geweke -- --ignored --nocapture"]
fn long_run() {
    for seed in 10..13 {
        let report = run(
            &SliceJoint::new(ALPHA_GAMMA, SliceDefect::None),
            200_000,
            seed,
        );
        println!("seed {seed}: {report}");
        assert!(report.passed(), "{report}");
    }
}

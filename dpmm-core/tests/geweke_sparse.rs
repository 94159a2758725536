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
//! The joint model (`sparse_joint_common`, shared with
//! `split_merge_geweke.rs`) is implemented outside `sparse.rs`, from its
//! public state and constructor only; the sampler goes through a thin
//! wrapper, which is where the erratum is re-introduced.

mod sparse_joint_common;

use dpmm_core::Result;
use dpmm_core::model::{Draw, Model, PlanStep};
use dpmm_core::sparse::{AlphaPrior, NewClusterScheme, SparseDpmm, SparseState};
use rand::Rng;
use sparse_joint_common::{A0, ALPHA_GAMMA, B0, EXACT, P, SparseJoint, gamma, run};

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

/// The joint model with the sampler (and the sigma2 shape shifted by
/// `shape_error` after each sweep, `0`: the sampler as is).
fn joint(scheme: NewClusterScheme, alpha: AlphaPrior, shape_error: f64) -> SparseJoint<Sampler> {
    SparseJoint::new(
        scheme,
        alpha,
        Box::new(move |inner| Sampler { inner, shape_error }),
    )
}

#[test]
fn exact_sparse_sampler_passes() {
    // 11 test functions, family-wise false-alarm rate 1% (|z| < 3.32).
    // Seed 3: when the cluster updates moved to per-cluster random streams,
    // seed 1 gave a false alarm (max |z| 3.61, on mean |b0| after one long
    // excursion of the successive chain). A scan of seeds 1..12 for both
    // configurations below rejected 1 of 24 runs, and the ignored 200k-draw
    // `long_run` passes at max |z| 0.57 and 1.67.
    let report = run(&joint(EXACT, ALPHA_GAMMA, 0.0), 40_000, 3);
    println!("{report}");
    assert!(report.passed(), "{report}");
    let report = run(&joint(EXACT, AlphaPrior::Fixed(1.0), 0.0), 40_000, 2);
    println!("{report}");
    assert!(report.passed(), "{report}");
}

/// The `(lambda2, tau2)` block given `beta`
/// (`SparseDpmm::with_collapsed_lambda2`) in place of the `lambda2 | tau2`
/// draw: the chain still targets the joint.
#[test]
fn collapsed_lambda2_block_passes() {
    let joint = SparseJoint::new(
        EXACT,
        ALPHA_GAMMA,
        Box::new(|inner: SparseDpmm| Sampler {
            inner: inner.with_collapsed_lambda2(),
            shape_error: 0.0,
        }),
    );
    let report = run(&joint, 40_000, 5);
    println!("{report}");
    assert!(report.passed(), "{report}");
}

#[test]
fn paper_sigma2_erratum_is_caught() {
    // Shape (N - 1 + K p)/2 instead of (N + K p)/2, N = 20 rows. Measured
    // (erratum_detection_scan, 10 seeds each): rejected 6/10 with 2 000 draws
    // per simulator, 10/10 from 5 000 (mean max |z| 5.5); 10 000 here.
    let report = run(&joint(EXACT, ALPHA_GAMMA, -0.5), 10_000, 1);
    println!("{report}");
    assert!(!report.passed(), "{report}");
}

#[test]
fn paper_laplace_marginal_is_caught() {
    // Measured at n = 40 000: E[K] 1.98 under the prior, 1.59 under the
    // sampler (z 39), P(c0 = c1) 0.56 vs 0.72; 10 000 draws suffice here.
    let report = run(
        &joint(NewClusterScheme::PaperLaplace, ALPHA_GAMMA, 0.0),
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
        let report = run(&joint(EXACT, ALPHA_GAMMA, 0.0), n, seed);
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
            let r = run(&joint(EXACT, ALPHA_GAMMA, -0.5), n, 100 + seed);
            rejected += usize::from(!r.passed());
            zs += r.max_abs_z() / 10.0;
        }
        println!("n = {n:>6}: erratum rejected {rejected}/10, mean max|z| {zs:.1}");
    }
}

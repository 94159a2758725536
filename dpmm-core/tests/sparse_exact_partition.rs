//! The whole-sampler exactness test of issue 3: m = 4 trajectories, p = 2
//! correlated features, sigma2 and lambda fixed. The posterior over the 15
//! partitions is computed exactly (each cluster's marginal under the Laplace
//! prior by 2-D quadrature, `sparse_partition_common`), and the sampler's partition
//! frequencies over 20k sweeps are compared cell by cell by
//! `dpmm_core::testing::partition::partition_check` (max |z| with batch-means
//! standard errors and a Bonferroni Student-t threshold; family-wise false
//! alarm 1e-3).
//!
//! Both schemes are run: the exact auxiliary scheme (MATH.md section 6) must
//! pass, and the paper's Laplace-marginal scheme (Algorithm 2) must be
//! detected (some cell is off by more than the threshold), on correlated
//! features.

mod sparse_partition_common;

use dpmm_core::data::SuffStats;
use dpmm_core::sparse::NewClusterScheme;
use dpmm_core::testing::partition::{PartitionCheck, partition_check};
use nalgebra::{DMatrix, DVector};
use sparse_partition_common::{data, draws, exact_posterior, ln_marginal_quadrature, model};

fn run(scheme: NewClusterScheme, sweeps: usize, seed: u64) -> (Vec<usize>, Vec<f64>) {
    let (parts, exact) = exact_posterior(&data());
    (draws(&model(scheme), &parts, sweeps, seed), exact)
}

/// The quadrature is accurate: on the same box, refining the grid changes
/// nothing beyond 1e-4 nats, and for an orthogonal design it equals the
/// product of 1-D closed forms.
#[test]
fn quadrature_is_accurate_on_an_orthogonal_design() {
    // X'X diagonal: the marginal factorises into two 1-D integrals with a
    // closed form (Gaussian times Laplace, by completing the square).
    let s = SuffStats {
        xtx: DMatrix::from_row_slice(2, 2, &[3.0, 0.0, 0.0, 5.0]),
        xty: DVector::from_vec(vec![1.2, -2.0]),
        yty: 4.0,
        n: 8,
    };
    let (s2, lam): (f64, f64) = (0.7, 1.3);
    let sigma = s2.sqrt();
    let one_d = |a: f64, c: f64| {
        // log integral exp(-(a b^2 - 2 c b)/(2 s2) - lam |b| / sigma) (lam/(2 sigma)) db
        let sd = (s2 / a).sqrt();
        let mut tot = 0.0;
        for sign in [1.0, -1.0] {
            // half line b * sign > 0: mean mu = (c - sign lam sigma) / a
            let mu = (c - sign * lam * sigma) / a;
            let z = sign * mu / sd;
            let log_phi = statrs::function::erf::erfc(-z / 2f64.sqrt()).ln() - 2f64.ln();
            tot += (a * mu * mu / (2.0 * s2) + log_phi).exp()
                * sd
                * (2.0 * std::f64::consts::PI).sqrt();
        }
        (lam / (2.0 * sigma)).ln() + tot.ln()
    };
    let want = -0.5 * s.n as f64 * (2.0 * std::f64::consts::PI * s2).ln() - s.yty / (2.0 * s2)
        + one_d(3.0, 1.2)
        + one_d(5.0, -2.0);
    let got = ln_marginal_quadrature(&s, s2, lam);
    assert!((got - want).abs() < 1e-4, "{got} vs {want}");
}

/// The per-cell check of the suite: 50 batches, family-wise false alarm 1e-3.
fn check(draws: &[usize], exact: &[f64]) -> PartitionCheck {
    partition_check(draws, exact, 50, 1e-3).unwrap()
}

#[test]
fn exact_auxiliary_scheme_matches_the_partition_posterior() {
    let (draws, exact) = run(NewClusterScheme::ExactAuxiliary { m_aux: 3 }, 20_000, 7);
    let chk = check(&draws, &exact);
    eprintln!("exact: {chk}\nposterior {exact:?}");
    assert!(chk.passed(), "exact scheme: {chk}");
}

#[test]
fn exact_auxiliary_scheme_with_one_auxiliary() {
    let (draws, exact) = run(NewClusterScheme::ExactAuxiliary { m_aux: 1 }, 20_000, 8);
    let chk = check(&draws, &exact);
    eprintln!("exact m_aux=1: {chk}");
    assert!(chk.passed(), "{chk}");
}

#[test]
fn paper_laplace_scheme_is_detected() {
    let (draws, exact) = run(NewClusterScheme::PaperLaplace, 20_000, 9);
    let chk = check(&draws, &exact);
    eprintln!("paper: {chk}");
    assert!(!chk.passed(), "paper scheme not detected: {chk}");
}

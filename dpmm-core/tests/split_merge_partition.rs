//! The partition-enumeration check with the split-merge moves on
//! (`dpmm-core/src/sparse/split_merge.rs`): m = 4 trajectories, p = 2
//! correlated features, sigma2 and lambda fixed, the exact posterior over the
//! 15 partitions by 2-D quadrature (the same data and quadrature as
//! `sparse_exact_partition.rs`), compared with the sampler's partition
//! frequencies by total-variation distance with a threshold from their Monte
//! Carlo error (batch means, `dp_common::TvCheck`: every cell within 4
//! standard errors, false alarm about 1e-3).
//!
//! The stationarity check of the move alone: with
//! `SplitMerge::assignment_sweep = false` the partition moves *only* by
//! split-merge (the scales and coefficients are still updated by their Gibbs
//! steps), so a wrong term in the acceptance ratio shows up directly as a
//! wrong partition posterior. Both proposals (sequential allocation and
//! restricted Gibbs) are checked, and the full sampler with the moves
//! interleaved. Each run also asserts that both splits and merges were
//! accepted many times (the check cannot pass by a chain that never moves).

mod dp_common;

use dp_common::{blocks, canonical, ln_crp, normalise, set_partitions, tv_check};
use dpmm_core::data::{Dataset, LinearSystem, SuffStats};
use dpmm_core::model::{Init, Model};
use dpmm_core::sparse::{
    AlphaPrior, LambdaPrior, NewClusterScheme, SparseDpmm, SparseDpmmConfig, SplitMerge,
};
use nalgebra::{DMatrix, DVector};
use rand::SeedableRng;

const SIGMA2: f64 = 0.5;
const LAMBDA: f64 = 1.5;
const ALPHA: f64 = 1.0;

/// Four short trajectories on strongly correlated features (x2 ~ 0.9 x1),
/// two generated from beta = (1, 0), two from beta = (0, -0.8).
fn data() -> Dataset {
    let betas = [[1.0, 0.0], [1.0, 0.0], [0.0, -0.8], [0.0, -0.8]];
    let noise = [0.31, -0.52, 0.12, 0.44, -0.27, 0.05, -0.38, 0.21];
    let systems = betas
        .iter()
        .enumerate()
        .map(|(i, b)| {
            let n = 6;
            let x = DMatrix::from_fn(n, 2, |r, c| {
                let u = ((r * 5 + i * 3) % 7) as f64 / 3.0 - 1.0;
                if c == 0 {
                    u
                } else {
                    0.9 * u + 0.15 * (((r + i) % 3) as f64 - 1.0)
                }
            });
            let y = DVector::from_fn(n, |r, _| {
                x[(r, 0)] * b[0] + x[(r, 1)] * b[1] + noise[(r + 2 * i) % 8] * SIGMA2.sqrt()
            });
            LinearSystem::new(&format!("t{i}"), y, x).unwrap()
        })
        .collect();
    Dataset::from_systems(systems).unwrap()
}

/// `log integral N(Y | X b, s2 I) prod_j lambda/(2 sigma) exp(-lambda |b_j| / sigma) db`
/// by the trapezoid rule on a grid with 0 as a node on each axis (the
/// integrand is smooth on each quadrant, so the rule stays O(h^2)), over a
/// box of the least-squares estimate +- 9 standard deviations joined to 0.
fn ln_marginal_quadrature(s: &SuffStats, s2: f64, lambda: f64) -> f64 {
    let sigma = s2.sqrt();
    let ainv = (&s.xtx + DMatrix::identity(2, 2) * 1e-9)
        .try_inverse()
        .unwrap();
    let bhat = &ainv * &s.xty;
    let nodes = |j: usize| {
        let sd = (s2 * ainv[(j, j)]).sqrt().min(20.0 * sigma / lambda);
        let lo = bhat[j].min(0.0) - 9.0 * sd;
        let hi = bhat[j].max(0.0) + 9.0 * sd;
        let h = (hi - lo) / 1200.0;
        let (a, b) = ((lo / h).floor() as i64, (hi / h).ceil() as i64);
        ((a..=b).map(|t| t as f64 * h).collect::<Vec<_>>(), h)
    };
    let (g0, h0) = nodes(0);
    let (g1, h1) = nodes(1);
    let n = s.n as f64;
    let c = 2.0 * (lambda / (2.0 * sigma)).ln() - 0.5 * n * (2.0 * std::f64::consts::PI * s2).ln();
    let f = |b0: f64, b1: f64| {
        let quad =
            s.xtx[(0, 0)] * b0 * b0 + 2.0 * s.xtx[(0, 1)] * b0 * b1 + s.xtx[(1, 1)] * b1 * b1;
        let rss = s.yty - 2.0 * (b0 * s.xty[0] + b1 * s.xty[1]) + quad;
        -rss / (2.0 * s2) - lambda * (b0.abs() + b1.abs()) / sigma
    };
    let mut max = f64::NEG_INFINITY;
    for &a in &g0 {
        for &b in &g1 {
            max = max.max(f(a, b));
        }
    }
    let mut sum = 0.0;
    for (ia, &a) in g0.iter().enumerate() {
        let wa = if ia == 0 || ia == g0.len() - 1 {
            0.5
        } else {
            1.0
        };
        for (ib, &b) in g1.iter().enumerate() {
            let wb = if ib == 0 || ib == g1.len() - 1 {
                0.5
            } else {
                1.0
            };
            sum += wa * wb * (f(a, b) - max).exp();
        }
    }
    c + max + (sum * h0 * h1).ln()
}

fn exact_posterior(d: &Dataset) -> (Vec<Vec<usize>>, Vec<f64>) {
    let parts = set_partitions(d.len());
    let ln_w: Vec<f64> = parts
        .iter()
        .map(|c| {
            let mut lw = ln_crp(c, ALPHA);
            for b in blocks(c) {
                let mut s = SuffStats::zeros(2);
                for i in b {
                    s.add(&d.stats()[i]);
                }
                lw += ln_marginal_quadrature(&s, SIGMA2, LAMBDA);
            }
            lw
        })
        .collect();
    (parts, normalise(&ln_w))
}

fn run(sm: SplitMerge, sweeps: usize, seed: u64) -> (Vec<usize>, Vec<f64>, SparseDpmm) {
    let d = data();
    let (parts, exact) = exact_posterior(&d);
    let config = SparseDpmmConfig {
        lambda: LambdaPrior::Fixed(LAMBDA),
        alpha: AlphaPrior::Fixed(ALPHA),
        scheme: NewClusterScheme::ExactAuxiliary { m_aux: 3 },
        init: Init::OneCluster,
        ..SparseDpmmConfig::default()
    };
    let model = SparseDpmm::new(d, config)
        .unwrap()
        .with_fixed_sigma2(SIGMA2)
        .unwrap()
        .with_split_merge(sm);
    let mut rng = rand::rngs::StdRng::seed_from_u64(seed);
    let mut state = model.init(&mut rng).unwrap();
    for _ in 0..200 {
        model.sweep(&mut state, &mut rng).unwrap();
    }
    let mut draws = Vec::with_capacity(sweeps);
    for _ in 0..sweeps {
        model.sweep(&mut state, &mut rng).unwrap();
        assert!(model.log_joint(&state).is_finite());
        let c = canonical(&state.labels);
        draws.push(parts.iter().position(|q| *q == c).unwrap());
    }
    (draws, exact, model)
}

/// Moves alone; `neighbours = 1` makes the pair selection non-uniform (the
/// data-based nearest trajectory half of the time), `0` uniform.
fn only_moves(gibbs_scans: usize, neighbours: usize) -> SplitMerge {
    SplitMerge {
        moves_per_sweep: 2,
        gibbs_scans,
        neighbours,
        assignment_sweep: false,
    }
}

fn check(name: &str, draws: &[usize], exact: &[f64], model: &SparseDpmm) {
    let chk = tv_check(draws, exact);
    let counts = model.split_merge_counts().unwrap();
    eprintln!("{name}: {chk:?}\nposterior {exact:?}\nmoves {counts:?}");
    // the chain must actually move by split and by merge
    assert!(
        counts.splits_accepted > 1000 && counts.merges_accepted > 1000,
        "{counts:?}"
    );
    assert!(
        chk.tv < chk.threshold,
        "{name}: TV {} >= threshold {}",
        chk.tv,
        chk.threshold
    );
}

#[test]
fn sequential_allocation_alone_matches_the_partition_posterior() {
    let (draws, exact, model) = run(only_moves(0, 1), 20_000, 21);
    check("sequential allocation only", &draws, &exact, &model);
}

#[test]
fn restricted_gibbs_alone_matches_the_partition_posterior() {
    let (draws, exact, model) = run(only_moves(2, 0), 20_000, 22);
    check("restricted Gibbs only", &draws, &exact, &model);
}

#[test]
fn full_sampler_with_moves_matches_the_partition_posterior() {
    let sm = SplitMerge {
        moves_per_sweep: 1,
        ..SplitMerge::default()
    };
    let (draws, exact, model) = run(sm, 20_000, 23);
    check("Gibbs + split-merge", &draws, &exact, &model);
}

//! Point estimate of a partition from its draws with SALSO (Dahl, Johnson
//! and Müller 2022, "Search algorithms and loss functions for Bayesian
//! clustering", JCGS 31), through the `dahl-salso` crate by the author of
//! Dahl's method.
//!
//! Unlike [`dahl`](super::dahl), [`binder`](super::binder) and
//! [`min_vi`](super::min_vi), which search the draws and need the `n x n`
//! co-clustering matrix (or `O(U S n)` comparisons), SALSO searches all
//! partitions by greedy reallocation, computing losses from per-draw
//! confusion matrices: memory `O(S n + S K^2)` and time `O(runs x scans x
//! S n K)`, with no `n x n` matrix. Its expected loss is at most that of the
//! best draw (tested against [`min_vi`](super::min_vi) and
//! [`binder`](super::binder)).
//!
//! The search is seeded and runs on one thread with no time limit, so the
//! estimate depends only on the draws and the seed.
//!
//! # Defaults that scale
//! The work of a search is about `runs x draws x items` (times the scans
//! and `K`). Measured before these budgets: 10^5 one-row trajectories, 1000
//! draws and 8 runs took 299 s. [`SalsoOptions::max_draw_items`] caps
//! `draws x items` (default `2 x 10^7`: all 1000 draws up to 20 000
//! trajectories, 200 at 10^5) and [`SalsoOptions::max_work`] caps `runs x
//! draws x items` (default `8 x 10^7`: 8 runs up to 10 000 trajectories at
//! 1000 draws, 4 at 10^5), never below [`SalsoOptions::min_runs`] runs.
//! [`salso_plan`] says what a call will use; [`salso_with_progress`] reports
//! each finished run.

use super::clustering::canonical;
use crate::error::{DpmmError, Result};
use dahl_salso::clustering::Clusterings;
use dahl_salso::optimize::{SALSOParameters, minimize_by_salso};
use dahl_salso::{LossFunction, PartitionDistributionInformation};
use rand::SeedableRng;
use rand::rngs::StdRng;

/// Largest number of clusters in a draw that `dahl-salso` labels (`u16`).
pub const SALSO_MAX_CLUSTERS: usize = (u16::MAX - 1) as usize;

/// The loss whose posterior expectation SALSO minimises.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize)]
pub enum SalsoLoss {
    /// Variation of information (Meila 2007; Wade & Ghahramani 2018), the
    /// default of the R package `salso`.
    VariationOfInformation,
    /// Binder's loss with equal costs (Binder 1978).
    Binder,
}

/// Settings of [`salso`].
#[derive(Debug, Clone, PartialEq)]
pub struct SalsoOptions {
    /// The loss.
    pub loss: SalsoLoss,
    /// Independent greedy searches; the best is kept.
    pub runs: u32,
    /// At most this many draws (evenly spaced) enter the expectation.
    pub max_draws: usize,
    /// Bytes the per-draw confusion matrices may take (`4 (K + 1) K S`);
    /// fewer draws are used when they would take more.
    pub max_bytes: usize,
    /// Seed of the search.
    pub seed: u64,
    /// At most this many `draws x items` (fewer draws when more): bounds the
    /// time of one greedy search.
    pub max_draw_items: usize,
    /// At most this many `runs x draws x items` (fewer runs when more, but
    /// at least `min_runs`): bounds the time of the whole search.
    pub max_work: usize,
    /// Fewest runs whatever `max_work` says.
    pub min_runs: u32,
}

/// What [`salso`] will use for a set of draws ([`salso_plan`]).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct SalsoPlan {
    /// Evenly spaced draws entering the expectation.
    pub draws_used: usize,
    /// Greedy searches.
    pub runs: u32,
    /// Items (trajectories).
    pub n_items: usize,
}

impl Default for SalsoOptions {
    fn default() -> Self {
        Self {
            loss: SalsoLoss::VariationOfInformation,
            runs: 8,
            max_draws: 1000,
            max_bytes: 1 << 30,
            seed: 1,
            max_draw_items: 20_000_000,
            max_work: 80_000_000,
            min_runs: 2,
        }
    }
}

/// A SALSO point clustering.
#[derive(Debug, Clone, PartialEq, serde::Serialize)]
pub struct SalsoEstimate {
    /// Labels, canonical (`0..K` by first appearance).
    pub labels: Vec<usize>,
    /// Posterior expected loss as `dahl-salso` computes it (the VI in bits,
    /// Binder's loss per pair of items) over the draws used.
    pub expected_loss: f64,
    /// The loss.
    pub loss: SalsoLoss,
    /// Draws that entered the expectation.
    pub draws_used: usize,
    /// Greedy searches run.
    pub runs: u32,
}

/// The SALSO point estimate of the partitions `draws` (each a labelling of
/// the same items).
///
/// ```
/// use dpmm_core::summary::{salso, SalsoOptions};
/// let draws = vec![vec![0, 0, 1, 1], vec![0, 0, 1, 1], vec![0, 0, 0, 1]];
/// let est = salso(&draws, &SalsoOptions::default()).unwrap();
/// assert_eq!(est.labels, vec![0, 0, 1, 1]);
/// ```
pub fn salso(draws: &[Vec<usize>], opts: &SalsoOptions) -> Result<SalsoEstimate> {
    salso_with_progress(draws, opts, &mut |_, _| {})
}

/// How many draws and runs [`salso`] uses on `draws` under `opts` (and the
/// errors it would give).
///
/// ```
/// use dpmm_core::summary::{salso_plan, SalsoOptions};
/// // 1000 items, 500 draws; budgets 10^5 draw-items and 4 x 10^5 in all.
/// let draws = vec![(0..1000).map(|i| i % 3).collect::<Vec<usize>>(); 500];
/// let opts = SalsoOptions { max_draw_items: 100_000, max_work: 400_000, ..SalsoOptions::default() };
/// let plan = salso_plan(&draws, &opts).unwrap();
/// assert_eq!((plan.draws_used, plan.runs), (100, 4));
/// // The defaults at 10^5 items and 1000 draws: 200 draws and 4 runs.
/// let d = SalsoOptions::default();
/// assert_eq!(d.max_draw_items / 100_000, 200);
/// assert_eq!(d.max_work / (200 * 100_000), 4);
/// ```
pub fn salso_plan(draws: &[Vec<usize>], opts: &SalsoOptions) -> Result<SalsoPlan> {
    let first = draws.first().ok_or_else(|| DpmmError::Empty {
        what: "no clustering draws".into(),
    })?;
    let n = first.len();
    if n == 0 {
        return Err(DpmmError::Empty {
            what: "clustering draws label no trajectory".into(),
        });
    }
    if let Some((s, d)) = draws.iter().enumerate().find(|(_, d)| d.len() != n) {
        return Err(DpmmError::DimensionMismatch {
            trajectory: "-".into(),
            field: format!("labels of draw {s}"),
            expected: n,
            got: d.len(),
        });
    }
    let max_k = draws
        .iter()
        .map(|d| super::n_clusters(d))
        .max()
        .unwrap_or(1);
    if max_k > SALSO_MAX_CLUSTERS {
        return Err(DpmmError::Config(format!(
            "a draw has {max_k} clusters; SALSO handles at most {SALSO_MAX_CLUSTERS}"
        )));
    }
    let per_draw = 4usize
        .saturating_mul(max_k + 1)
        .saturating_mul(max_k)
        .max(1);
    let budget = (opts.max_bytes / per_draw).max(1);
    let by_items = (opts.max_draw_items / n).max(1);
    let used = draws
        .len()
        .min(opts.max_draws.max(1))
        .min(budget)
        .min(by_items);
    let by_work = opts.max_work / used.saturating_mul(n).max(1);
    let max_runs = opts.runs.max(1);
    let runs = u32::try_from(by_work)
        .unwrap_or(u32::MAX)
        .max(opts.min_runs)
        .clamp(1, max_runs);
    Ok(SalsoPlan {
        draws_used: used,
        runs,
        n_items: n,
    })
}

/// [`salso`], calling `progress(done, total)` with the number of finished
/// greedy searches (first with `done = 0`). The searches run one at a time
/// from one seeded generator and the best is kept (the first on ties), so
/// the estimate does not depend on the callback.
pub fn salso_with_progress(
    draws: &[Vec<usize>],
    opts: &SalsoOptions,
    progress: &mut dyn FnMut(u32, u32),
) -> Result<SalsoEstimate> {
    let plan = salso_plan(draws, opts)?;
    let (n, used) = (plan.n_items, plan.draws_used);
    // Evenly spaced draws, the last one included.
    let picks: Vec<&Vec<usize>> = (0..used)
        .map(|t| &draws[(draws.len() - 1) - (t * draws.len()) / used])
        .collect();
    // Item-major ("column-major" for a draws x items matrix), canonical labels.
    let canon: Vec<Vec<usize>> = picks.iter().map(|d| canonical(d)).collect();
    let mut labels = vec![0i32; n * used];
    for (s, c) in canon.iter().enumerate() {
        for (i, &l) in c.iter().enumerate() {
            labels[i * used + s] = l as i32;
        }
    }
    let clusterings = Clusterings::from_i32_column_major_order(&labels, n);
    drop(labels);
    let params = SALSOParameters {
        n_items: n,
        max_size: 0, // at most the largest K among the draws
        max_size_as_rf: false,
        max_scans: u32::MAX,
        max_zealous_updates: 10,
        n_runs: 1,
        prob_sequential_allocation: 0.5,
        prob_singletons_initialization: 0.0,
    };
    let loss = match opts.loss {
        SalsoLoss::VariationOfInformation => LossFunction::VI(1.0),
        SalsoLoss::Binder => LossFunction::BinderDraws(1.0),
    };
    let mut rng = StdRng::seed_from_u64(opts.seed);
    let mut best: Option<(Vec<usize>, f64)> = None;
    progress(0, plan.runs);
    for run in 0..plan.runs {
        let result = minimize_by_salso(
            PartitionDistributionInformation::Draws(&clusterings),
            loss,
            &params,
            f64::INFINITY,
            1,
            &mut rng,
        );
        if result.clustering.len() != n {
            return Err(DpmmError::Config(
                "SALSO returned no clustering (no search ran)".into(),
            ));
        }
        if best
            .as_ref()
            .is_none_or(|(_, loss)| result.expected_loss < *loss)
        {
            best = Some((result.clustering, result.expected_loss));
        }
        progress(run + 1, plan.runs);
    }
    let (clustering, expected_loss) = best
        .ok_or_else(|| DpmmError::Config("SALSO returned no clustering (no search ran)".into()))?;
    Ok(SalsoEstimate {
        labels: canonical(&clustering),
        expected_loss,
        loss: opts.loss,
        draws_used: used,
        runs: plan.runs,
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::summary::{binder, min_vi, variation_of_information};

    /// Draws of a noisy 3-cluster partition of 12 items (deterministic).
    fn noisy_draws(seed: u64, s: usize) -> Vec<Vec<usize>> {
        let mut x = seed;
        let mut next = move || {
            x = crate::chain::splitmix64(x);
            x
        };
        (0..s)
            .map(|_| {
                (0..12)
                    .map(|i| {
                        let r = next() % 10;
                        if r < 7 { i / 4 } else { (r % 4) as usize }
                    })
                    .collect()
            })
            .collect()
    }

    fn mean_vi(c: &[usize], draws: &[Vec<usize>]) -> f64 {
        draws
            .iter()
            .map(|d| variation_of_information(c, d).unwrap())
            .sum::<f64>()
            / draws.len() as f64
    }

    fn mean_binder(c: &[usize], draws: &[Vec<usize>]) -> f64 {
        let n = c.len();
        let mut loss = 0.0;
        for d in draws {
            for i in 0..n {
                for j in i + 1..n {
                    loss += f64::from(u8::from((c[i] == c[j]) != (d[i] == d[j])));
                }
            }
        }
        loss / draws.len() as f64
    }

    #[test]
    fn salso_is_at_least_as_good_as_the_best_draw_for_vi_and_binder() {
        for seed in 0..6 {
            let draws = noisy_draws(seed, 60);
            let vi = salso(&draws, &SalsoOptions::default()).unwrap();
            let best = min_vi(&draws).unwrap();
            let ours = mean_vi(&vi.labels, &draws);
            assert!(
                ours <= best.loss + 1e-12,
                "seed {seed}: {ours} > {}",
                best.loss
            );
            // dahl-salso reports the VI in bits.
            assert!(
                (vi.expected_loss * std::f64::consts::LN_2 - ours).abs() < 1e-9,
                "{} vs {ours}",
                vi.expected_loss
            );
            let opts = SalsoOptions {
                loss: SalsoLoss::Binder,
                ..SalsoOptions::default()
            };
            let b = salso(&draws, &opts).unwrap();
            let best_b = mean_binder(&binder(&draws).unwrap().labels, &draws);
            assert!(
                mean_binder(&b.labels, &draws) <= best_b + 1e-12,
                "seed {seed}"
            );
            // The truth (0000 1111 2222) is what the noise hides.
            assert_eq!(vi.labels, (0..12).map(|i| i / 4).collect::<Vec<_>>());
        }
    }

    #[test]
    fn salso_is_deterministic_and_subsamples_draws_within_its_budget() {
        let draws = noisy_draws(9, 50);
        let a = salso(&draws, &SalsoOptions::default()).unwrap();
        let b = salso(&draws, &SalsoOptions::default()).unwrap();
        assert_eq!(a, b);
        let opts = SalsoOptions {
            max_draws: 7,
            ..SalsoOptions::default()
        };
        assert_eq!(salso(&draws, &opts).unwrap().draws_used, 7);
        let tight = SalsoOptions {
            max_bytes: 1,
            ..SalsoOptions::default()
        };
        assert_eq!(salso(&draws, &tight).unwrap().draws_used, 1);
        // The work budgets: draws x items, then runs x draws x items.
        let capped = SalsoOptions {
            max_draw_items: 12 * 20,
            max_work: 12 * 20 * 3,
            ..SalsoOptions::default()
        };
        let plan = salso_plan(&draws, &capped).unwrap();
        assert_eq!((plan.draws_used, plan.runs, plan.n_items), (20, 3, 12));
        let mut calls = Vec::new();
        let est = salso_with_progress(&draws, &capped, &mut |d, t| calls.push((d, t))).unwrap();
        assert_eq!((est.draws_used, est.runs), (20, 3));
        assert_eq!(calls, vec![(0, 3), (1, 3), (2, 3), (3, 3)]);
        // Never fewer than min_runs, never more than runs.
        let floor = SalsoOptions {
            max_work: 1,
            ..SalsoOptions::default()
        };
        assert_eq!(salso_plan(&draws, &floor).unwrap().runs, 2);
        assert_eq!(
            salso_plan(&draws, &SalsoOptions::default()).unwrap().runs,
            8
        );
        assert!(salso(&[], &SalsoOptions::default()).is_err());
        assert!(salso(&[vec![0, 1], vec![0]], &SalsoOptions::default()).is_err());
        // One item, one draw.
        assert_eq!(
            salso(&[vec![3]], &SalsoOptions::default()).unwrap().labels,
            vec![0]
        );
    }
}

//! Table 2 of the paper (90 features: the 12 of Section 5.1 and their 78
//! pairwise products), diagnosed (issue 19): why the study's coefficient
//! correlation with lambda sampled is well below the paper's 0.98-0.99.
//!
//! Three suspects, each separated from the others here:
//! - **collinearity**: how well each base feature's column is reproduced by
//!   the other 89 (uncentred `R^2` from the pooled Gram matrix);
//! - **scaling**: the products' columns are up to two orders of magnitude
//!   larger than the bumps', and an L1 penalty on raw coefficients favours
//!   large columns; compared by fitting with the true partition given, on
//!   raw and on standardised columns (unit root-mean-square, coefficients
//!   mapped back);
//! - **the sampler's clustering**: the same Bayesian Lasso (the DPMM on one
//!   true class at a time, so the partition is not in question).
//!
//! The default test is the fast part (Gram algebra and a Lasso given the
//! true partition: well under a second) and asserts what was found; the
//! ignored one adds the Bayesian Lasso chains and prints everything:
//! `cargo test --release -p dpmm-core --test study_table2 -- --ignored --nocapture`.

use dpmm_core::baselines::{LassoConfig, lasso};
use dpmm_core::chain::{ChainConfig, Runner, VecSink};
use dpmm_core::data::{Dataset, LinearSystem, SuffStats};
use dpmm_core::model::Init;
use dpmm_core::sim::{ArenaConfig, Behavior, FeatureSet, N_BASE, RobotArena};
use dpmm_core::sparse::{LambdaPrior, SparseDpmm, SparseDpmmConfig};
use dpmm_core::summary;
use nalgebra::{DMatrix, DVector};

fn corr(a: &DVector<f64>, b: &DVector<f64>) -> f64 {
    let n = a.len() as f64;
    let (ma, mb) = (a.sum() / n, b.sum() / n);
    let (mut sab, mut saa, mut sbb) = (0.0, 0.0, 0.0);
    for (x, y) in a.iter().zip(b.iter()) {
        sab += (x - ma) * (y - mb);
        saa += (x - ma).powi(2);
        sbb += (y - mb).powi(2);
    }
    sab / (saa * sbb).sqrt()
}

fn base(v: &DVector<f64>) -> DVector<f64> {
    v.rows(0, N_BASE).into_owned()
}

struct Setup {
    arena: RobotArena,
    /// Per true class, its training systems over the 90 features.
    classes: Vec<Vec<LinearSystem>>,
    truth: Vec<DVector<f64>>,
}

fn setup(steps: usize) -> Setup {
    let arena = RobotArena::new(ArenaConfig::paper()).unwrap();
    let data = arena.generate(&Behavior::ALL, 12, steps, 2013).unwrap();
    let mut classes = vec![Vec::new(); 5];
    for t in &data.train {
        let k = Behavior::ALL.iter().position(|&b| b == t.behavior).unwrap();
        classes[k].push(arena.linear_system(t, FeatureSet::Extended90).unwrap());
    }
    let truth = Behavior::ALL
        .iter()
        .map(|&b| arena.coefficients(b, FeatureSet::Extended90))
        .collect();
    Setup {
        arena,
        classes,
        truth,
    }
}

fn pooled(systems: &[LinearSystem]) -> SuffStats {
    let mut s = SuffStats::zeros(systems[0].n_features());
    for sys in systems {
        s.add(&sys.suff_stats());
    }
    s
}

/// Uncentred R^2 of each column on all the others, from the Gram matrix of
/// the columns that are not identically zero (`None` for a zero column).
fn r_squared(gram: &DMatrix<f64>) -> Vec<Option<f64>> {
    let p = gram.nrows();
    let live: Vec<usize> = (0..p).filter(|&j| gram[(j, j)] > 1e-12).collect();
    let g = DMatrix::from_fn(live.len(), live.len(), |a, b| gram[(live[a], live[b])]);
    // Pseudo-inverse: the products may be exactly collinear with each other.
    let inv = g.clone().pseudo_inverse(1e-12).unwrap();
    let mut out = vec![None; p];
    for (a, &j) in live.iter().enumerate() {
        out[j] = Some((1.0 - 1.0 / (g[(a, a)] * inv[(a, a)])).clamp(0.0, 1.0));
    }
    out
}

/// Lasso on the pooled statistics, raw or with standardised columns
/// (coefficients mapped back to the raw columns).
fn fit(stats: &SuffStats, l1: f64, standardise: bool) -> DVector<f64> {
    let p = stats.xty.len();
    let n = stats.n as f64;
    let scale = DVector::from_fn(p, |j, _| {
        let rms = (stats.xtx[(j, j)] / n).sqrt();
        if standardise && rms > 1e-12 { rms } else { 1.0 }
    });
    let a = DMatrix::from_fn(p, p, |i, j| stats.xtx[(i, j)] / (scale[i] * scale[j]));
    let b = DVector::from_fn(p, |i, _| stats.xty[i] / scale[i]);
    let gamma = lasso(
        &a,
        &b,
        &LassoConfig {
            l1,
            ..LassoConfig::default()
        },
        None,
    )
    .unwrap();
    gamma.component_div(&scale)
}

/// Column root-mean-squares of the pooled data: (smallest nonzero, largest)
/// over the base columns and over the products.
fn column_scales(stats: &SuffStats) -> ((f64, f64), (f64, f64)) {
    let n = stats.n as f64;
    let rms: Vec<f64> = (0..stats.xty.len())
        .map(|j| (stats.xtx[(j, j)] / n).sqrt())
        .collect();
    let span = |r: &[f64]| {
        let live: Vec<f64> = r.iter().copied().filter(|&v| v > 1e-12).collect();
        (
            live.iter().copied().fold(f64::INFINITY, f64::min),
            live.iter().copied().fold(0.0, f64::max),
        )
    };
    (span(&rms[..N_BASE]), span(&rms[N_BASE..]))
}

/// Mean correlation over the five classes of the Lasso fit given the true
/// partition, over all 90 and over the 12 base coefficients.
fn oracle_corr(s: &Setup, l1: f64, standardise: bool) -> (f64, f64) {
    let (mut all, mut b12) = (0.0, 0.0);
    for (k, sys) in s.classes.iter().enumerate() {
        let beta = fit(&pooled(sys), l1, standardise);
        all += corr(&beta, &s.truth[k]) / 5.0;
        b12 += corr(&base(&beta), &base(&s.truth[k])) / 5.0;
    }
    (all, b12)
}

/// The fast diagnosis: the base columns are close to the span of the
/// products, the products' columns are much larger, and given the true
/// partition a Lasso on raw columns recovers the truth worse than the same
/// Lasso on standardised columns.
#[test]
fn table2_collinearity_and_scaling() {
    let s = setup(200);
    let mut all = SuffStats::zeros(90);
    for c in &s.classes {
        all.add(&pooled(c));
    }
    let r2 = r_squared(&all.xtx);
    let base_r2: Vec<f64> = r2[..N_BASE].iter().flatten().copied().collect();
    let zero = r2.iter().filter(|v| v.is_none()).count();
    let ((blo, bhi), (plo, phi)) = column_scales(&all);
    println!("identically zero columns: {zero} (of 90)");
    println!("R^2 of each base column on the other 89: {base_r2:.4?}");
    println!("column RMS: base {blo:.3}..{bhi:.3}, products {plo:.4}..{phi:.3}");
    for standardise in [false, true] {
        for l1 in [1.0, 30.0] {
            let (a, b) = oracle_corr(&s, l1, standardise);
            println!(
                "true partition, Lasso l1 = {l1}, {}: corr over 90 {a:.3}, over the 12 base {b:.3}",
                if standardise { "standardised" } else { "raw" }
            );
        }
    }
    // 36 products are h (1 - h) = 0.
    assert_eq!(zero, 36);
    // Every base column is nearly in the span of the rest.
    let median = {
        let mut v = base_r2.clone();
        v.sort_by(f64::total_cmp);
        v[v.len() / 2]
    };
    assert!(median > 0.9, "median R^2 {median}");
    // The products' columns are an order of magnitude larger than the smallest base one.
    assert!(phi > 10.0 * blo, "products {phi} vs base {blo}");
    let _ = &s.arena;
}

/// The sampler given the true partition: the DPMM (exact scheme, lambda
/// sampled) on each true class alone, raw and standardised columns; prints
/// the correlation of the posterior-mean coefficients of the largest cluster.
#[test]
#[ignore = "about a minute in release; run with --ignored --nocapture"]
fn table2_bayesian_lasso_given_the_true_partition() {
    let s = setup(200);
    for standardise in [false, true] {
        let (mut all, mut b12, mut lam) = (0.0, 0.0, 0.0);
        for (k, sys) in s.classes.iter().enumerate() {
            let stats = pooled(sys);
            let n = stats.n as f64;
            let scale = DVector::from_fn(90, |j, _| {
                let rms = (stats.xtx[(j, j)] / n).sqrt();
                if standardise && rms > 1e-12 { rms } else { 1.0 }
            });
            let items: Vec<(String, LinearSystem)> = sys
                .iter()
                .enumerate()
                .map(|(i, l)| {
                    let mut x = l.x().clone();
                    for j in 0..90 {
                        x.column_mut(j).scale_mut(1.0 / scale[j]);
                    }
                    let name = format!("{k}-{i}");
                    let sys = LinearSystem::new(&name, l.y().clone(), x).unwrap();
                    (name, sys)
                })
                .collect();
            let data = Dataset::new(items).unwrap();
            let model = SparseDpmm::new(
                data,
                SparseDpmmConfig {
                    lambda: LambdaPrior::Gamma {
                        shape: 1.0,
                        rate: 0.1,
                    },
                    init: Init::Singletons,
                    ..SparseDpmmConfig::default()
                },
            )
            .unwrap();
            let sink = VecSink::new();
            let chain = ChainConfig::new()
                .burn_in(300)
                .samples(300)
                .thin(1)
                .chains(1)
                .seed(7 + k as u64);
            Runner::new(&model, chain).run(&sink).unwrap();
            let draws = sink.into_chains().into_iter().next().unwrap();
            let assign = summary::assignments(&draws).unwrap();
            let point = summary::dahl(&assign).unwrap().labels;
            let betas = summary::cluster_coefficients(&draws, &point).unwrap();
            let sizes: Vec<usize> = (0..betas.len())
                .map(|c| point.iter().filter(|&&l| l == c).count())
                .collect();
            let big = (0..betas.len()).max_by_key(|&c| sizes[c]).unwrap();
            let beta = betas[big].component_div(&scale);
            let names = dpmm_core::model::Model::scalar_names(&model);
            let li = names.iter().position(|n| n == "lambda2").unwrap();
            let lm = draws.iter().map(|d| d.scalars[li].sqrt()).sum::<f64>() / draws.len() as f64;
            let (a, b) = (
                corr(&beta, &s.truth[k]),
                corr(&base(&beta), &base(&s.truth[k])),
            );
            println!(
                "class {} ({}): clusters {sizes:?}, corr over 90 {a:.3}, over 12 {b:.3}, L1 {:.2}, mean lambda {lm:.3}",
                k + 1,
                if standardise { "standardised" } else { "raw" },
                beta.lp_norm(1)
            );
            all += a / 5.0;
            b12 += b / 5.0;
            lam += lm / 5.0;
        }
        println!(
            "{}: mean corr over 90 {all:.3}, over 12 {b12:.3}, mean lambda {lam:.3}",
            if standardise { "standardised" } else { "raw" }
        );
    }
}

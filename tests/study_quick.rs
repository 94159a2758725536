//! The quick robot study (`dpmm::sim::study::run_study` with
//! `StudyConfig::quick`, the code behind `examples/robot_behaviors.rs --quick`)
//! on a fixed seed, asserting the paper's qualitative outcome (issue 4):
//! the DPMM's ARI beats TRC's and raw k-means', the posterior mode of K is
//! within one of the truth, and every class's coefficients are recovered at
//! least as well as by sparse EM told K, within the runs' standard error
//! (`dpmm_recovers_every_class_as_well_as_em_told_k`).
//!
//! The qualitative assertions are made on the routed arena (issue 4's
//! placement rule, where every behaviour is identifiable); on the paper's
//! arena (uniform placement, the study's default) the test checks that the
//! behaviours are less identifiable, as the paper's ambiguity requires, and
//! that the DPMM still beats raw k-means.
//!
//! To stay well under a minute on one core this runs the exact auxiliary
//! scheme only and skips Table 2 (the 90-feature runs); the example runs both
//! schemes and Table 2.

use dpmm::sim::study::{Method, StudyConfig, run_studies};
use dpmm::sparse::NewClusterScheme;

#[test]
fn quick_study_reproduces_the_qualitative_outcome() {
    let mut paper = StudyConfig::quick(2013);
    paper.schemes = vec![NewClusterScheme::ExactAuxiliary { m_aux: 3 }];
    paper.schemes_extended.clear();
    assert_eq!(
        paper.arena.route_prob, 0.0,
        "the default arena is the paper's"
    );
    let routed = paper.routed_contrast();
    let calls = std::sync::Mutex::new(Vec::new());
    let mut results = run_studies(&[paper.clone(), routed.clone()], &|done, total| {
        calls.lock().unwrap().push((done, total));
    })
    .unwrap();
    // Progress: one call per run, the counts 1..=total each once.
    let mut calls = calls.into_inner().unwrap();
    calls.sort_unstable();
    let total = calls[0].1;
    assert_eq!(calls, (1..=total).map(|d| (d, total)).collect::<Vec<_>>());
    let r = results.pop().unwrap();
    let u = results.pop().unwrap();
    assert_eq!(u.config.arena.route_prob, 0.0);
    // Uniform placement: some avoiding trajectories never meet the obstacle,
    // so fewer trajectories are best fit by their own behaviour.
    for (&(t, su), &(_, sr)) in u.identifiability.iter().zip(&r.identifiability) {
        println!("{t} steps: identifiability uniform {su:.3}, routed {sr:.3}");
        assert!(su < sr, "{t} steps: uniform {su} vs routed {sr}");
    }
    for cell in &u.by_length {
        if matches!(cell.method, Method::Dpmm { .. }) {
            let k = u
                .by_length
                .iter()
                .find(|c| c.method == Method::KMeansRaw && c.steps == cell.steps)
                .unwrap();
            assert!(cell.mean_ari() > k.mean_ari(), "{} steps", cell.steps);
        }
    }
    let config = routed;
    for cell in r.by_length.iter().chain(&r.by_classes).chain(&r.table1) {
        assert!(cell.error.is_none(), "{:?}: {:?}", cell.method, cell.error);
    }
    assert!(
        r.identifiability.iter().all(|&(_, s)| s >= 0.95),
        "{:?}",
        r.identifiability
    );
    let ari = |m: &dyn Fn(&Method) -> bool, steps: usize| {
        r.by_length
            .iter()
            .find(|c| m(&c.method) && c.steps == steps)
            .map(|c| c.mean_ari())
            .unwrap()
    };
    let is_dpmm = |m: &Method| matches!(m, Method::Dpmm { .. });
    let mut dpmm_sum = 0.0;
    let mut trc_sum = 0.0;
    for &steps in &config.lengths {
        let (d, t, k) = (
            ari(&is_dpmm, steps),
            ari(&|m| *m == Method::Trc, steps),
            ari(&|m| *m == Method::KMeansRaw, steps),
        );
        println!("{steps} steps: ARI dpmm {d:.3} trc {t:.3} kmeans {k:.3}");
        assert!(d >= t, "{steps} steps: DPMM ARI {d} < TRC {t}");
        assert!(d > k + 0.3, "{steps} steps: DPMM ARI {d} vs k-means {k}");
        dpmm_sum += d;
        trc_sum += t;
    }
    assert!(dpmm_sum >= trc_sum);
    for cell in &r.by_classes {
        let mode = cell.mode_k().unwrap();
        println!("{} classes: mode of K {mode}", cell.classes);
        assert!(
            mode.abs_diff(cell.classes) <= 1,
            "{} classes: mode {mode}",
            cell.classes
        );
    }
}

/// Runs of the recovery test: enough for a t-based standard error.
const RECOVERY_RUNS: usize = 6;

/// One-sided false-alarm rate of each class's comparison.
const RECOVERY_ALPHA: f64 = 1e-3;

/// Coefficient recovery (paper Table 1) on the routed arena, where every
/// behaviour is identifiable: for every class the DPMM (lambda sampled)
/// recovers the true coefficients at least as well as sparse EM told the
/// true K, up to the runs' own sampling error.
///
/// The statistic of run `r` and class `k` is the paired difference of
/// Fisher-transformed correlations with the truth,
/// `d_r = atanh(corr_dpmm) - atanh(corr_em)` (both methods on the same data
/// set of that run; `atanh` makes the correlations near 1 comparable on an
/// unbounded scale). Runs are independent (fresh data and chains), so
/// `mean(d) / (sd(d) / sqrt(R))` is Student-t with `R - 1` degrees of
/// freedom under "the DPMM is as good as EM on average": the test fails
/// when the DPMM is worse by more than `t_{R-1, 1 - alpha}` standard
/// errors. This replaces an absolute threshold (class correlation >= 0.90)
/// that had no derivation. Every class must be matched in every run by
/// both methods.
#[test]
fn dpmm_recovers_every_class_as_well_as_em_told_k() {
    use statrs::distribution::{ContinuousCDF, StudentsT};
    let mut config = StudyConfig::quick(2013).routed_contrast();
    config.schemes = vec![NewClusterScheme::ExactAuxiliary { m_aux: 3 }];
    config.schemes_extended.clear();
    config.lengths = vec![config.longest()];
    config.class_counts.clear();
    config.runs = RECOVERY_RUNS;
    let r = dpmm::sim::study::run_study(&config).unwrap();
    let cell = |m: &dyn Fn(&Method) -> bool| r.table1.iter().find(|c| m(&c.method)).unwrap();
    let dpmm = cell(&|m| {
        matches!(
            m,
            Method::Dpmm {
                lambda: dpmm::sparse::LambdaPrior::Gamma { .. },
                ..
            }
        )
    });
    let em = cell(&|m| *m == Method::Em);
    for c in [dpmm, em] {
        assert!(c.error.is_none(), "{:?}: {:?}", c.method, c.error);
        assert_eq!(c.recovery.len(), RECOVERY_RUNS);
    }
    let n = RECOVERY_RUNS as f64;
    let t = StudentsT::new(0.0, 1.0, n - 1.0)
        .unwrap()
        .inverse_cdf(1.0 - RECOVERY_ALPHA);
    let corr = |runs: &[Vec<dpmm::summary::ClassRecovery>], run: usize, k: usize| {
        runs[run]
            .iter()
            .find(|c| c.true_class == k)
            .and_then(|c| c.correlation)
            .unwrap_or_else(|| panic!("class {} unmatched in run {run}", k + 1))
    };
    for k in 0..5 {
        let d: Vec<f64> = (0..RECOVERY_RUNS)
            .map(|run| corr(&dpmm.recovery, run, k).atanh() - corr(&em.recovery, run, k).atanh())
            .collect();
        let mean = d.iter().sum::<f64>() / n;
        let se = dpmm::sim::study::sd(&d) / n.sqrt();
        println!(
            "class {}: dpmm {:.4} em {:.4}, mean atanh difference {mean:.4} (se {se:.4}, t {t:.2})",
            k + 1,
            dpmm.class_recovery(k).1.unwrap(),
            em.class_recovery(k).1.unwrap()
        );
        assert!(
            mean >= -t * se,
            "class {}: DPMM recovers worse than EM: mean difference {mean} < -{t} x se {se}",
            k + 1
        );
    }
}

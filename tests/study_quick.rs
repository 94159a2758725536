//! The quick robot study (`dpmm::sim::study::run_study` with
//! `StudyConfig::quick`, the code behind `examples/robot_behaviors.rs --quick`)
//! on a fixed seed, asserting the paper's qualitative outcome (issue 4):
//! the DPMM's ARI beats TRC's and raw k-means', the posterior mode of K is
//! within one of the truth, and the coefficients of the unambiguous classes
//! correlate >= 0.95 with the true ones.
//!
//! To stay well under a minute on one core this runs the exact auxiliary
//! scheme only and skips Table 2 (the 90-feature runs); the example runs both
//! schemes and Table 2.

use dpmm::sim::study::{Method, StudyConfig, run_study};
use dpmm::sparse::NewClusterScheme;

#[test]
fn quick_study_reproduces_the_qualitative_outcome() {
    let mut config = StudyConfig::quick(2013);
    config.schemes = vec![NewClusterScheme::ExactAuxiliary { m_aux: 3 }];
    config.schemes_extended.clear();
    let r = run_study(&config).unwrap();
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
    let sampled = r
        .table1
        .iter()
        .find(|c| {
            matches!(
                c.method,
                Method::Dpmm {
                    lambda: dpmm::sparse::LambdaPrior::Gamma { .. },
                    ..
                }
            )
        })
        .unwrap();
    // Class 1 (collect both) is never confused with another; classes 2-5
    // come in pairs that differ only by avoidance (paper Section 5.1).
    let (_, corr1) = sampled.class_recovery(0);
    println!(
        "class correlations: {:?}",
        (0..5)
            .map(|k| sampled.class_recovery(k).1)
            .collect::<Vec<_>>()
    );
    assert!(corr1.unwrap() >= 0.95, "class 1 correlation {corr1:?}");
    // In this arena every training trajectory is best fit by its own
    // coefficients (identifiability share 1.0, asserted above), so no class
    // is ambiguous and all five must be recovered.
    for k in 0..5 {
        let c = sampled.class_recovery(k).1.unwrap();
        assert!(c >= 0.95, "class {} correlation {c}", k + 1);
    }
}

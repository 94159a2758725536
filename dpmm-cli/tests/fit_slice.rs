//! `dpmm fit --sampler slice` end to end on the robot arena (3
//! well-separated behaviours, routed arena, 12 features): the point
//! clustering has ARI >= 0.9 against the true labels, `run.json` records the
//! sampler, the same seed gives the same draws file byte for byte, and
//! `--split-merge` or `--marginal laplace` with it is a one-line usage
//! error.

mod common;
use common::{assert_one_line_error, run};
use serde_json::Value;

#[test]
fn slice_sampler_fits_the_robot_arena() {
    let d = tempfile::tempdir().unwrap();
    let data = common::simulate_small_robot(d.path());
    let labels = d.path().join("robot.labels.csv");
    let fit = |out: &std::path::Path| {
        run(&[
            "fit",
            data.to_str().unwrap(),
            "--out",
            out.to_str().unwrap(),
            "--sampler",
            "slice",
            "--samples",
            "150",
            "--burn-in",
            "100",
            "--chains",
            "2",
            "--seed",
            "5",
            "--labels",
            labels.to_str().unwrap(),
            "--no-plots",
            "-q",
        ])
    };
    let (a, b) = (d.path().join("a"), d.path().join("b"));
    for out in [&a, &b] {
        let o = fit(out);
        assert!(o.status.success(), "{}", common::stderr(&o));
    }
    let s: Value = serde_json::from_slice(&std::fs::read(a.join("summary.json")).unwrap()).unwrap();
    assert_eq!(s["completed"], true);
    assert_eq!(s["kept_draws"], 300);
    let ari = s["ari_vs_labels"].as_f64().unwrap();
    assert!(ari >= 0.9, "ARI {ari}");
    let r: Value = serde_json::from_slice(&std::fs::read(a.join("run.json")).unwrap()).unwrap();
    assert_eq!(r["sampler"], "slice");
    let draws = |dir: &std::path::Path| std::fs::read(dir.join("draws.csv")).unwrap();
    assert!(draws(&a) == draws(&b), "same seed, different draws");

    let o = run(&[
        "fit",
        data.to_str().unwrap(),
        "--out",
        d.path().join("c").to_str().unwrap(),
        "--sampler",
        "slice",
        "--split-merge",
        "-q",
    ]);
    assert_one_line_error(&o, 2, &["--split-merge", "--sampler slice"]);
    let o = run(&[
        "fit",
        data.to_str().unwrap(),
        "--out",
        d.path().join("e").to_str().unwrap(),
        "--sampler",
        "slice",
        "--marginal",
        "laplace",
        "-q",
    ]);
    assert_one_line_error(&o, 2, &["--marginal laplace", "--sampler slice"]);
}

//! End to end on the robot arena: `dpmm simulate robot`, then `dpmm fit` on
//! its file, then `dpmm predict` on its test set. Checks that every output
//! exists and parses, and that the answers are right: the point clustering
//! of three well-separated simulated behaviors (the routed arena, 12
//! features, 100 steps) has
//! ARI >= 0.9 against the true labels (computed here independently), and the
//! predicted behavior of the independent test trajectories agrees with their
//! true behavior (up to relabelling) for >= 90% of them.

mod common;
use common::{is_png, read_labels, run};
use serde_json::Value;
use std::collections::HashMap;

#[test]
fn simulate_fit_predict_recovers_the_behaviors() {
    let d = tempfile::tempdir().unwrap();
    let data = common::simulate_small_robot(d.path());
    let labels = d.path().join("robot.labels.csv");
    assert!(labels.exists() && d.path().join("robot.test.csv").exists());

    let out = d.path().join("run");
    let (samples, chains) = (150, 2);
    let o = run(&[
        "fit",
        data.to_str().unwrap(),
        "--out",
        out.to_str().unwrap(),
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
        "-q",
    ]);
    assert!(o.status.success(), "{}", common::stderr(&o));

    // summary.json: shape and content.
    let s: Value =
        serde_json::from_slice(&std::fs::read(out.join("summary.json")).unwrap()).unwrap();
    assert_eq!(s["completed"], true);
    assert_eq!(s["n_trajectories"], 24);
    assert_eq!(s["n_features"], 12);
    assert_eq!(s["kept_draws"], samples * chains);
    let pk: f64 = s["posterior_k"]
        .as_object()
        .unwrap()
        .values()
        .map(|v| v.as_f64().unwrap())
        .sum();
    assert!((pk - 1.0).abs() < 1e-9, "posterior of K sums to {pk}");
    for name in ["sigma2", "lambda2", "alpha"] {
        assert!(s["posterior_means"][name].as_f64().unwrap() > 0.0, "{name}");
        assert!(
            s["diagnostics"][name]["split_rhat"].as_f64().is_some(),
            "{name}"
        );
    }
    let point = s["point_clustering"]["labels"].as_object().unwrap();
    let (ids, truth) = read_labels(&labels);
    let found: Vec<String> = ids.iter().map(|i| point[i].to_string()).collect();
    let ari = common::ari(&found, &truth);
    assert!(ari >= 0.9, "ARI {ari}");
    assert!((s["ari_vs_labels"].as_f64().unwrap() - ari).abs() < 1e-12);
    for c in s["clusters"].as_array().unwrap() {
        assert_eq!(c["coefficients"]["mean"].as_array().unwrap().len(), 12);
        assert_eq!(c["coefficients"]["selected"].as_array().unwrap().len(), 12);
    }

    // draws.csv: one row per kept draw per chain, R posterior's columns.
    let draws = std::fs::read_to_string(out.join("draws.csv")).unwrap();
    let mut lines = draws.lines();
    let header: Vec<&str> = lines.next().unwrap().split(',').collect();
    assert_eq!(&header[..4], &[".chain", ".iteration", ".draw", "K"]);
    assert_eq!(header.len(), 3 + 5 + 24);
    let rows: Vec<Vec<&str>> = lines.map(|l| l.split(',').collect()).collect();
    assert_eq!(rows.len(), samples * chains);
    for (r, row) in rows.iter().enumerate() {
        assert_eq!(row.len(), header.len());
        assert_eq!(row[2].parse::<usize>().unwrap(), r + 1, ".draw is 1..S*C");
        let k: usize = row[3].parse().unwrap();
        let labels: std::collections::HashSet<&str> = row[8..].iter().copied().collect();
        assert_eq!(labels.len(), k, "K agrees with the assignment columns");
    }

    // coclustering.csv: symmetric, unit diagonal.
    let cc = std::fs::read_to_string(out.join("coclustering.csv")).unwrap();
    let m: Vec<Vec<f64>> = cc
        .lines()
        .skip(1)
        .map(|l| l.split(',').skip(1).map(|v| v.parse().unwrap()).collect())
        .collect();
    assert_eq!(m.len(), 24);
    for (i, row) in m.iter().enumerate() {
        assert_eq!(row[i], 1.0);
        for (j, v) in row.iter().enumerate() {
            assert_eq!(*v, m[j][i]);
        }
    }
    for png in [
        "coclustering.png",
        "k_histogram.png",
        "trace_K.png",
        "trace_sigma2.png",
        "trace_lambda2.png",
        "trace_log_joint.png",
    ] {
        assert!(is_png(&out.join(png)), "{png}");
    }

    // predict on the independent test set.
    let test = d.path().join("robot.test.csv");
    let pred = d.path().join("pred.csv");
    let o = run(&[
        "predict",
        "--model",
        out.to_str().unwrap(),
        test.to_str().unwrap(),
        "--out",
        pred.to_str().unwrap(),
    ]);
    assert!(o.status.success(), "{}", common::stderr(&o));
    let text = std::fs::read_to_string(&pred).unwrap();
    let (tids, ttruth) = read_labels(&d.path().join("robot.test.labels.csv"));
    let best: HashMap<String, (String, f64)> = text
        .lines()
        .skip(1)
        .map(|l| {
            let f: Vec<&str> = l.split(',').collect();
            let k = f.len() / 2 - 1;
            let p: f64 = f[2..2 + k].iter().map(|v| v.parse::<f64>().unwrap()).sum();
            (f[0].to_string(), (f[1].to_string(), p))
        })
        .collect();
    assert_eq!(best.len(), 24);
    for (_, p) in best.values() {
        assert!((p - 1.0).abs() < 1e-9, "probabilities sum to {p}");
    }
    // Map each learned behavior to the true one most of its training members have.
    let mut votes: HashMap<(String, String), usize> = HashMap::new();
    for (i, t) in ids.iter().zip(&truth) {
        *votes.entry((point[i].to_string(), t.clone())).or_default() += 1;
    }
    let to_truth = |k: &str| {
        votes
            .iter()
            .filter(|((a, _), _)| a == k)
            .max_by_key(|(_, n)| **n)
            .map(|((_, t), _)| t.clone())
    };
    let correct = tids
        .iter()
        .zip(&ttruth)
        .filter(|(i, t)| to_truth(&best[*i].0).as_ref() == Some(*t))
        .count();
    assert!(
        correct as f64 >= 0.9 * 24.0,
        "{correct} / 24 test trajectories"
    );
}

/// `--arena paper` is the default and `--arena routed` another arena; an
/// unknown arena is a usage error naming the choices.
#[test]
fn simulate_robot_arena_flag() {
    let d = tempfile::tempdir().unwrap();
    let sim = |name: &str, extra: &[&str]| {
        let path = d.path().join(name);
        let mut args = vec![
            "simulate",
            "robot",
            "--out",
            path.to_str().unwrap(),
            "--per-behavior",
            "2",
            "--steps",
            "30",
            "-q",
        ];
        args.extend_from_slice(extra);
        let o = run(&args);
        (o, std::fs::read(&path).unwrap_or_default())
    };
    let (o, default) = sim("default.csv", &[]);
    assert!(o.status.success(), "{}", common::stderr(&o));
    let (_, paper) = sim("paper.csv", &["--arena", "paper"]);
    let (_, routed) = sim("routed.csv", &["--arena", "routed"]);
    assert!(!default.is_empty());
    assert_eq!(default, paper);
    assert_ne!(paper, routed);
    let (o, _) = sim("bad.csv", &["--arena", "maze"]);
    assert!(!o.status.success());
    let err = common::stderr(&o);
    assert!(err.contains("paper") && err.contains("routed"), "{err}");
}

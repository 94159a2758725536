//! End to end on a 2-D `trajectories` file: three behaviors, each a linear
//! attractor `dx = k (g - x) dt` to its own goal `g` (so the potential is
//! quadratic and `--features poly:2` represents it exactly), with process
//! noise. Checks the point clustering (ARI >= 0.9, computed here), the
//! recorded normalisation, the trajectory and reconstruction plots, and that
//! `dpmm predict` applies the fitted normalisation to new trajectories.

mod common;
use common::{Gen, is_png, run};
use serde_json::Value;

const GOALS: [(f64, f64); 3] = [(2.0, 2.0), (8.0, 8.0), (2.0, 8.0)];

/// Trajectories in pixel-like units (0..10), so normalisation matters.
fn trajectories(per: usize, steps: usize, seed: u64, tag: &str) -> (String, Vec<(String, String)>) {
    noisy_trajectories(per, steps, seed, tag, [0.03; 3])
}

/// [`trajectories`] with process noise `sds[b]` for behavior `b`.
fn noisy_trajectories(
    per: usize,
    steps: usize,
    seed: u64,
    tag: &str,
    sds: [f64; 3],
) -> (String, Vec<(String, String)>) {
    let mut g = Gen(seed);
    let (dt, k) = (0.1, 1.0);
    let mut csv = String::from("trajectory,t,u,v\n");
    let mut labels = Vec::new();
    for (b, goal) in GOALS.iter().enumerate() {
        let sd = sds[b];
        for i in 0..per {
            let id = format!("{tag}{b}-{i}");
            labels.push((id.clone(), b.to_string()));
            let (mut u, mut v) = (10.0 * g.uniform(), 10.0 * g.uniform());
            for s in 0..=steps {
                csv.push_str(&format!("{id},{},{u},{v}\n", s as f64 * dt));
                u += k * (goal.0 - u) * dt + sd * g.normal();
                v += k * (goal.1 - v) * dt + sd * g.normal();
            }
        }
    }
    (csv, labels)
}

/// `dpmm fit` of `data` into `out` with `poly:2` features, 2 chains x
/// (100 + 100) sweeps, `seed`, quiet, then `extra`.
fn fit_args(
    data: &std::path::Path,
    out: &std::path::Path,
    seed: u64,
    extra: &[&str],
) -> Vec<String> {
    let seed = seed.to_string();
    let mut a: Vec<String> = [
        "fit",
        data.to_str().unwrap(),
        "--out",
        out.to_str().unwrap(),
        "--features",
        "poly:2",
        "--samples",
        "100",
        "--burn-in",
        "100",
        "--chains",
        "2",
        "--seed",
        &seed,
        "-q",
    ]
    .iter()
    .map(|s| s.to_string())
    .collect();
    a.extend(extra.iter().map(|s| s.to_string()));
    a
}

/// Run `dpmm` with owned arguments.
fn run_owned(args: &[String]) -> std::process::Output {
    run(&args.iter().map(String::as_str).collect::<Vec<_>>())
}

/// The ARI of the summary's point clustering against `labels`.
fn point_ari(summary: &Value, labels: &[(String, String)]) -> f64 {
    let point = summary["point_clustering"]["labels"].as_object().unwrap();
    let (ids, truth): (Vec<String>, Vec<String>) = labels.iter().cloned().unzip();
    let found: Vec<String> = ids.iter().map(|i| point[i].to_string()).collect();
    common::ari(&found, &truth)
}

#[test]
fn two_d_trajectories_are_clustered_reconstructed_and_predicted() {
    let d = tempfile::tempdir().unwrap();
    let (csv, labels) = trajectories(6, 30, 7, "w");
    let data = common::write(d.path(), "walks.csv", &csv);
    let out = d.path().join("run");
    let o = run_owned(&fit_args(&data, &out, 2, &[]));
    assert!(o.status.success(), "{}", common::stderr(&o));
    let s: Value =
        serde_json::from_slice(&std::fs::read(out.join("summary.json")).unwrap()).unwrap();
    assert_eq!(s["format"], "trajectories");
    assert_eq!(s["n_trajectories"], 18);
    assert_eq!(s["n_features"], 6);
    // Every step gives d = 2 rows (MATH.md section 1).
    assert_eq!(s["n_rows"], 18 * 30 * 2);
    let norm = &s["normalization"];
    assert_eq!(norm["columns"], serde_json::json!(["u", "v"]));
    let (lo, hi) = (
        norm["min"][0].as_f64().unwrap(),
        norm["max"][0].as_f64().unwrap(),
    );
    assert!(
        (0.0..2.0).contains(&lo) && (8.0..10.0).contains(&hi),
        "{lo} {hi}"
    );
    let ari = point_ari(&s, &labels);
    assert!(ari >= 0.9, "ARI {ari}");
    let point = s["point_clustering"]["labels"].as_object().unwrap();
    for png in ["trajectories.png", "reconstruction.png", "coclustering.png"] {
        assert!(is_png(&out.join(png)), "{png}");
    }

    // New trajectories of the same behaviors: predict applies the fitted
    // normalisation and features; each should go to its behavior's cluster.
    let (csv, new_labels) = trajectories(2, 30, 99, "new");
    let new = common::write(d.path(), "new.csv", &csv);
    let o = run(&[
        "predict",
        "--model",
        out.to_str().unwrap(),
        new.to_str().unwrap(),
    ]);
    assert!(o.status.success(), "{}", common::stderr(&o));
    let text = String::from_utf8(o.stdout).unwrap();
    let mut correct = 0;
    for (line, (id, b)) in text.lines().skip(1).zip(&new_labels) {
        let f: Vec<&str> = line.split(',').collect();
        assert_eq!(f[0], id);
        // The training trajectory `w<b>-0` has the true behavior b.
        let expected = point[&format!("w{b}-0")].as_u64().map(|k| k.to_string());
        if expected.as_deref() == Some(f[1]) {
            correct += 1;
        }
    }
    assert_eq!(correct, new_labels.len(), "{text}");
}

/// `--noise per-cluster` on behaviors whose noise levels differ tenfold:
/// the fit clusters them (ARI >= 0.9), each cluster's noise is recorded in
/// the run settings and `model.json` says which noise model it has;
/// `dpmm predict` refuses such a model with a one-line reason, and the
/// combinations the sampler cannot run are usage errors.
#[test]
fn per_cluster_noise_fits_and_reports_it() {
    let d = tempfile::tempdir().unwrap();
    let (csv, labels) = noisy_trajectories(6, 30, 8, "w", [0.01, 0.03, 0.1]);
    let data = common::write(d.path(), "walks.csv", &csv);
    let out = d.path().join("run");
    let args = |extra: &[&str]| {
        let mut a = vec!["--noise", "per-cluster"];
        a.extend_from_slice(extra);
        fit_args(&data, &out, 3, &a)
    };
    let o = run_owned(&args(&[]));
    assert!(o.status.success(), "{}", common::stderr(&o));
    let s: Value =
        serde_json::from_slice(&std::fs::read(out.join("summary.json")).unwrap()).unwrap();
    assert_eq!(
        s["settings"]["cluster_noise"],
        serde_json::json!([1.0, 1e-3])
    );
    let ari = point_ari(&s, &labels);
    assert!(ari >= 0.9, "ARI {ari}");
    let m: Value = serde_json::from_slice(&std::fs::read(out.join("model.json")).unwrap()).unwrap();
    assert_eq!(m["noise"], "per-cluster");
    let o = run(&[
        "predict",
        "--model",
        out.to_str().unwrap(),
        data.to_str().unwrap(),
    ]);
    assert!(!o.status.success());
    let err = common::stderr(&o);
    assert!(err.contains("--noise per-cluster"), "{err}");
    assert_eq!(err.trim().lines().count(), 1, "{err}");
    for (extra, says) in [
        (&["--marginal", "laplace"][..], "--marginal laplace"),
        (&["--lambda", "0"][..], "--lambda 0"),
        (&["--split-merge"][..], "--split-merge"),
        (&["--sampler", "slice"][..], "--sampler slice"),
        (&["--noise-prior", "1,0"][..], "--noise-prior"),
    ] {
        let mut a = args(extra);
        a.push("--force".into());
        let o = run_owned(&a);
        assert!(!o.status.success(), "{extra:?}");
        let err = common::stderr(&o);
        assert!(err.contains(says), "{extra:?}: {err}");
    }
}

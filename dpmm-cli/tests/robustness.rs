//! Regression tests of issue 18, each failing on f2a325f: zero-rank
//! trajectories fit; an infinite prior scale (`--lambda 0`) is checkpointed
//! losslessly; the summary times the whole run; Ctrl-C after sampling stops
//! the summaries; `--out` never overwrites a non-empty directory without
//! `--force`; huge values do not hang a plot; the number of features is
//! limited; `--resume` refuses missing chain files, flags it would ignore
//! and a directory in use; counts that overflow and `--chains 100000` are
//! one-line errors.

mod common;
use common::{assert_one_line_error, run, write};
use serde_json::Value;
use std::path::{Path, PathBuf};

/// Tiny settings: a fit of a few sweeps.
const TINY: &[&str] = &["--samples", "4", "--burn-in", "2", "--chains", "2", "-q"];

fn fit(input: &Path, out: &Path, extra: &[&str]) -> std::process::Output {
    let mut args = vec![
        "fit",
        input.to_str().unwrap(),
        "--out",
        out.to_str().unwrap(),
    ];
    args.extend_from_slice(TINY);
    args.extend_from_slice(extra);
    run(&args)
}

fn summary(out: &Path) -> Value {
    serde_json::from_slice(&std::fs::read(out.join("summary.json")).unwrap()).unwrap()
}

/// A small linear file whose trajectory `zero` has all-zero features.
fn with_zero_trajectory(dir: &Path) -> PathBuf {
    let (mut csv, _) = common::linear_mixture(&[vec![1.0, -1.0]], 4, 6, 0.2, 3);
    csv.push_str("zero,0.5,0,0\nzero,-0.2,0,0\nzero,0.1,0,0\n");
    write(dir, "zero.csv", &csv)
}

#[test]
fn a_zero_rank_trajectory_fits_with_either_scheme_and_check_agrees() {
    let d = tempfile::tempdir().unwrap();
    let input = with_zero_trajectory(d.path());
    for scheme in ["auxiliary", "laplace"] {
        let out = d.path().join(scheme);
        let o = fit(&input, &out, &["--marginal", scheme, "--no-plots"]);
        assert!(o.status.success(), "{scheme}: {}", common::stderr(&o));
        let s = summary(&out);
        assert_eq!(s["completed"], true);
        assert_eq!(s["n_trajectories"], 5);
    }
    let o = run(&["check", input.to_str().unwrap()]);
    assert!(o.status.success(), "{}", common::stderr(&o));
    // poly:0 makes only the constant, whose gradient is zero: rank 0 everywhere.
    let t = write(
        d.path(),
        "t.csv",
        "trajectory,t,u,v\na,0,0,0\na,1,0.5,0.2\na,2,1,1\nb,0,1,0\nb,1,0.3,0.3\n",
    );
    let o = fit(
        &t,
        &d.path().join("poly0"),
        &["--features", "poly:0", "--no-plots"],
    );
    assert!(o.status.success(), "{}", common::stderr(&o));
}

#[test]
fn lambda_zero_completes_writes_infinite_scales_losslessly_and_resumes() {
    let d = tempfile::tempdir().unwrap();
    let (csv, _) = common::linear_mixture(&[vec![1.0, 0.0, -1.0]], 4, 8, 0.3, 5);
    let input = write(d.path(), "mix.csv", &csv);
    let out = d.path().join("run");
    let o = fit(&input, &out, &["--lambda", "0", "--no-plots"]);
    assert!(o.status.success(), "{}", common::stderr(&o));
    assert_eq!(summary(&out)["completed"], true);
    assert!(out.join("draws.csv").exists() && out.join("model.json").exists());
    let ck = std::fs::read_to_string(out.join("chains/chain-0.state.json")).unwrap();
    assert!(ck.contains("\"inf\"") && !ck.contains("null"), "{ck}");
    // model.json writes every number losslessly too (no null outside the
    // transform's absent options) and predict reads it.
    let mut model: Value =
        serde_json::from_slice(&std::fs::read(out.join("model.json")).unwrap()).unwrap();
    model.as_object_mut().unwrap().remove("transform");
    let model = model.to_string();
    assert!(!model.contains("null"), "{model}");
    let o = run(&[
        "predict",
        "--model",
        out.to_str().unwrap(),
        input.to_str().unwrap(),
    ]);
    assert!(o.status.success(), "{}", common::stderr(&o));
    // A resume of the finished run reads the checkpoints back and summarises again.
    let o = run(&["fit", "--resume", out.to_str().unwrap(), "-q"]);
    assert!(o.status.success(), "{}", common::stderr(&o));
    assert_eq!(summary(&out)["resumed"], true);
}

#[test]
fn the_summary_times_every_phase_of_the_run() {
    let d = tempfile::tempdir().unwrap();
    let (csv, _) = common::linear_mixture(&[vec![1.0, 0.0], vec![0.0, 2.0]], 3, 8, 0.3, 6);
    let input = write(d.path(), "mix.csv", &csv);
    let out = d.path().join("run");
    let o = fit(&input, &out, &[]);
    assert!(o.status.success(), "{}", common::stderr(&o));
    let s = summary(&out);
    let t = &s["timing"];
    let mut sum = 0.0;
    for phase in ["reading", "sampling", "summaries", "plots"] {
        let v = t[format!("{phase}_seconds")].as_f64().unwrap_or(-1.0);
        assert!(v >= 0.0, "no {phase} time in {t}");
        sum += v;
    }
    let total = s["wall_time_seconds"].as_f64().unwrap();
    assert!(
        total >= sum && total >= t["sampling_seconds"].as_f64().unwrap(),
        "{s}"
    );
    assert_eq!(t["total_seconds"].as_f64(), Some(total));
}

#[test]
fn ctrl_c_after_sampling_stops_and_resume_writes_the_summaries() {
    let d = tempfile::tempdir().unwrap();
    let (csv, _) = common::linear_mixture(&[vec![1.0, 0.0]], 4, 8, 0.3, 7);
    let input = write(d.path(), "mix.csv", &csv);
    let out = d.path().join("run");
    let o = fit(&input, &out, &["--interrupt-after-sampling", "--no-plots"]);
    assert_one_line_error(&o, 130, &["interrupted", "--resume"]);
    let s = summary(&out);
    assert_eq!(s["completed"], false, "{s}");
    assert!(!out.join("model.json").exists());
    let o = run(&["fit", "--resume", out.to_str().unwrap(), "-q"]);
    assert!(o.status.success(), "{}", common::stderr(&o));
    assert_eq!(summary(&out)["completed"], true);
    assert!(out.join("model.json").exists());
}

#[test]
fn out_into_a_non_empty_directory_needs_force_and_deletes_nothing_without_it() {
    let d = tempfile::tempdir().unwrap();
    let (csv, _) = common::linear_mixture(&[vec![1.0, 0.0]], 3, 6, 0.3, 8);
    let input = write(d.path(), "mix.csv", &csv);
    let out = d.path().join("busy");
    std::fs::create_dir_all(out.join("chains")).unwrap();
    write(&out, "notes.txt", "mine");
    write(&out.join("chains"), "keep.csv", "precious");
    write(&out, "summary.json", "{\"mine\": true}");
    let o = fit(&input, &out, &["--no-plots"]);
    assert_one_line_error(&o, 2, &["busy", "not empty", "--force"]);
    assert_eq!(
        std::fs::read_to_string(out.join("chains/keep.csv")).unwrap(),
        "precious"
    );
    assert_eq!(
        std::fs::read_to_string(out.join("summary.json")).unwrap(),
        "{\"mine\": true}"
    );
    let o = fit(&input, &out, &["--no-plots", "--force"]);
    assert!(o.status.success(), "{}", common::stderr(&o));
    assert_eq!(
        std::fs::read_to_string(out.join("notes.txt")).unwrap(),
        "mine"
    );
}

#[test]
fn a_state_near_the_largest_double_does_not_hang_the_trajectory_plot() {
    let d = tempfile::tempdir().unwrap();
    let input = write(
        d.path(),
        "big.csv",
        "trajectory,t,u,v\na,0,1.79e308,0\na,1,1.79e308,1\na,2,1.79e308,2\nb,0,1,1\nb,1,2,2\nb,2,3,2\n",
    );
    let out = d.path().join("run");
    let o = fit(
        &input,
        &out,
        &["--features", "poly:1", "--normalize", "false"],
    );
    assert!(o.status.success(), "{}", common::stderr(&o));
    let err = common::stderr(&o);
    assert!(
        err.contains("trajectories.png") && err.contains("too large"),
        "{err}"
    );
}

#[test]
fn more_features_than_the_limit_is_a_one_line_error() {
    let d = tempfile::tempdir().unwrap();
    let p = 1500;
    let mut csv = String::from("trajectory,y");
    for j in 1..=p {
        csv.push_str(&format!(",x{j}"));
    }
    csv.push_str("\na,1");
    csv.push_str(&",0.5".repeat(p));
    csv.push('\n');
    let input = write(d.path(), "wide.csv", &csv);
    let o = fit(&input, &d.path().join("run"), &[]);
    assert_one_line_error(
        &o,
        2,
        &["wide.csv:1", "1500 feature columns", "at most 1000"],
    );
    let o = run(&["check", input.to_str().unwrap()]);
    assert_one_line_error(&o, 2, &["wide.csv:1", "at most 1000"]);
    let t = write(d.path(), "t.csv", "trajectory,t,u,v\na,0,0,0\na,1,1,1\n");
    let o = fit(&t, &d.path().join("run2"), &["--features", "poly:60"]);
    assert_one_line_error(
        &o,
        2,
        &["--features poly:60", "1891 features", "at most 1000"],
    );
}

/// A finished run of two chains in `dir/run`.
fn finished_run(dir: &Path) -> PathBuf {
    let (csv, _) = common::linear_mixture(&[vec![1.0, 0.0]], 3, 6, 0.3, 9);
    let input = write(dir, "mix.csv", &csv);
    let out = dir.join("run");
    let o = fit(&input, &out, &["--no-plots"]);
    assert!(o.status.success(), "{}", common::stderr(&o));
    out
}

#[test]
fn resume_with_a_deleted_or_truncated_chain_file_is_an_error() {
    let d = tempfile::tempdir().unwrap();
    let out = finished_run(d.path());
    std::fs::remove_file(out.join("chains/chain-1.csv")).unwrap();
    let o = run(&["fit", "--resume", out.to_str().unwrap(), "-q"]);
    assert_one_line_error(&o, 1, &["chain-1.csv", "chain 2", "cannot be resumed"]);
    assert_eq!(summary(&out)["completed"], true); // the earlier summary is left
    let coef = out.join("chains/chain-0.coef.bin");
    let len = std::fs::metadata(&coef).unwrap().len();
    std::fs::OpenOptions::new()
        .write(true)
        .open(&coef)
        .unwrap()
        .set_len(len / 2)
        .unwrap();
    let o = run(&["fit", "--resume", out.to_str().unwrap(), "-q"]);
    assert_one_line_error(&o, 1, &["chain-0.coef.bin", "truncated"]);
}

#[test]
fn flags_given_with_resume_are_an_error_and_a_directory_in_use_is_refused() {
    let d = tempfile::tempdir().unwrap();
    let out = finished_run(d.path());
    let dir = out.to_str().unwrap();
    let o = run(&[
        "fit",
        "--resume",
        dir,
        "--samples",
        "10",
        "--seed",
        "3",
        "-q",
    ]);
    assert_one_line_error(
        &o,
        2,
        &["--samples, --seed", "cannot be given with --resume"],
    );
    let o = run(&["fit", "--resume", dir, "-q", "--checkpoint-every", "0.5"]);
    assert!(o.status.success(), "{}", common::stderr(&o));
    // A lock held by a live process (this test's) refuses a second fit.
    write(&out, "lock", &format!("{}\n", std::process::id()));
    let o = run(&["fit", "--resume", dir, "-q"]);
    assert_one_line_error(&o, 2, &["in use by process", "lock"]);
    std::fs::remove_file(out.join("lock")).unwrap();
    let o = run(&["fit", "--resume", dir, "-q"]);
    assert!(o.status.success(), "{}", common::stderr(&o));
    assert!(!out.join("lock").exists(), "the lock is removed at the end");
}

#[test]
fn overflowing_counts_and_huge_chain_counts_are_one_line_errors() {
    let d = tempfile::tempdir().unwrap();
    let (csv, _) = common::linear_mixture(&[vec![1.0, 0.0]], 2, 4, 0.3, 10);
    let input = write(d.path(), "mix.csv", &csv);
    let i = input.to_str().unwrap();
    let out = d.path().join("run");
    let o = run(&[
        "fit",
        i,
        "--out",
        out.to_str().unwrap(),
        "-q",
        "--samples",
        "18446744073709551615",
        "--thin",
        "2",
    ]);
    assert_one_line_error(&o, 2, &["overflows"]);
    let o = run(&[
        "fit",
        i,
        "--out",
        out.to_str().unwrap(),
        "-q",
        "--chains",
        "100000",
    ]);
    assert_one_line_error(&o, 2, &["--chains 100000", "at most 1024"]);
    assert!(!out.exists(), "nothing is created for a rejected run");
}

/// With stderr not a terminal, every phase of a fit of trajectories
/// (parsing, features, setup, sampling, summaries, plots) prints its
/// progress as `name: N%` lines, strictly increasing, ending at 100%.
#[test]
fn every_phase_prints_its_progress_when_stderr_is_not_a_terminal() {
    let d = tempfile::tempdir().unwrap();
    let mut csv = String::from("trajectory,t,x,y\n");
    for i in 0..6 {
        for t in 0..8 {
            let s = f64::from(t) * 0.1;
            csv.push_str(&format!(
                "tr{i},{t},{},{}\n",
                0.1 * f64::from(i) + s,
                0.5 - s * s
            ));
        }
    }
    let input = write(d.path(), "traj.csv", &csv);
    let out = d.path().join("run");
    let o = run(&[
        "fit",
        input.to_str().unwrap(),
        "--format",
        "trajectories",
        "--features",
        "poly:1",
        "--out",
        out.to_str().unwrap(),
        "--samples",
        "4",
        "--burn-in",
        "2",
        "--chains",
        "2",
    ]);
    let err = common::stderr(&o);
    assert!(o.status.success(), "{err}");
    for phase in [
        "parsing",
        "features",
        "setup",
        "sampling",
        "summaries",
        "plots",
    ] {
        let pcts: Vec<u64> = err
            .lines()
            .filter_map(|l| l.strip_prefix(&format!("{phase}: ")))
            .map(|p| p.trim_end_matches('%').parse().unwrap())
            .collect();
        assert_eq!(pcts.last(), Some(&100), "{phase}: {pcts:?} in\n{err}");
        assert!(pcts.windows(2).all(|w| w[0] < w[1]), "{phase}: {pcts:?}");
    }
}

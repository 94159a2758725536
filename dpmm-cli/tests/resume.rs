//! Ctrl-C and `--resume`: a run interrupted by SIGINT exits with code 130 and
//! leaves valid files (a summary marked incomplete, a parseable draws.csv),
//! and resuming it yields a `draws.csv` identical, byte for byte, to an
//! uninterrupted run with the same seed (nothing lost, nothing repeated),
//! for the Gibbs and the slice sampler (`--sampler slice`). The Gibbs run is
//! stopped by a real SIGINT once its first checkpoint is written; the slice
//! sampler is fast enough on this input to finish before a signal can land,
//! so its run is stopped by the hidden `--interrupt-after-sweeps` (the same
//! path as Ctrl-C from the raised flag on: checkpoint, exit code 130).

mod common;
use common::{linear_mixture, run, write};
use serde_json::Value;
use std::time::{Duration, Instant};

fn sweeps_done(dir: &std::path::Path) -> usize {
    std::fs::read(dir.join("chains/chain-0.state.json"))
        .ok()
        .and_then(|b| serde_json::from_slice::<Value>(&b).ok())
        .and_then(|v| v["sweeps_done"].as_u64())
        .unwrap_or(0) as usize
}

#[test]
#[cfg(unix)]
fn interrupted_then_resumed_run_equals_an_uninterrupted_one() {
    interrupted_then_resumed("gibbs");
}

#[test]
#[cfg(unix)]
fn interrupted_then_resumed_slice_run_equals_an_uninterrupted_one() {
    interrupted_then_resumed("slice");
}

#[cfg(unix)]
fn interrupted_then_resumed(sampler: &str) {
    let d = tempfile::tempdir().unwrap();
    let betas = vec![vec![1.0, 0.0, -1.0], vec![0.0, 1.5, 0.0]];
    let (csv, _) = linear_mixture(&betas, 6, 10, 0.3, 4);
    let data = write(d.path(), "mix.csv", &csv);
    let args = |out: &std::path::Path| -> Vec<String> {
        [
            "fit",
            data.to_str().unwrap(),
            "--out",
            out.to_str().unwrap(),
            "--samples",
            "600",
            "--thin",
            "10",
            "--burn-in",
            "200",
            "--chains",
            "2",
            "--seed",
            "9",
            "--sampler",
            sampler,
            "--no-plots",
            "-q",
            "--checkpoint-every",
            "0.02",
        ]
        .iter()
        .map(|s| s.to_string())
        .collect()
    };

    let full = d.path().join("full");
    let o = run(&args(&full).iter().map(String::as_str).collect::<Vec<_>>());
    assert!(o.status.success(), "{}", common::stderr(&o));

    let part = d.path().join("part");
    let status = if sampler == "gibbs" {
        let mut child = common::dpmm()
            .args(args(&part))
            .stderr(std::process::Stdio::null())
            .spawn()
            .unwrap();
        let start = Instant::now();
        while sweeps_done(&part) == 0 && start.elapsed() < Duration::from_secs(30) {
            std::thread::sleep(Duration::from_millis(5));
        }
        let kill = std::process::Command::new("kill")
            .args(["-INT", &child.id().to_string()])
            .status()
            .unwrap();
        assert!(kill.success());
        child.wait().unwrap()
    } else {
        let mut a = args(&part);
        a.extend(["--interrupt-after-sweeps".to_string(), "2500".to_string()]);
        common::dpmm()
            .args(a)
            .stderr(std::process::Stdio::null())
            .status()
            .unwrap()
    };
    let total = 200 + 600 * 10;
    let done = sweeps_done(&part);
    assert!(
        done < total,
        "the run finished before the interrupt; make it longer"
    );
    assert_eq!(status.code(), Some(130));
    // Valid files after the interrupt.
    let s: Value =
        serde_json::from_slice(&std::fs::read(part.join("summary.json")).unwrap()).unwrap();
    assert_eq!(s["completed"], false);
    let partial = std::fs::read_to_string(part.join("draws.csv")).unwrap();
    let width = partial.lines().next().unwrap().split(',').count();
    assert!(partial.lines().all(|l| l.split(',').count() == width));

    let o = run(&["fit", "--resume", part.to_str().unwrap(), "-q"]);
    assert!(o.status.success(), "{}", common::stderr(&o));
    let a = std::fs::read_to_string(full.join("draws.csv")).unwrap();
    let b = std::fs::read_to_string(part.join("draws.csv")).unwrap();
    assert_eq!(a.lines().count(), 1 + 2 * 600);
    assert!(a == b, "resumed draws differ from the uninterrupted run");
    let s: Value =
        serde_json::from_slice(&std::fs::read(part.join("summary.json")).unwrap()).unwrap();
    assert_eq!(s["completed"], true);
    assert_eq!(s["resumed"], true);

    // A finished or foreign directory is refused with one line.
    let o = run(&args(&full).iter().map(String::as_str).collect::<Vec<_>>());
    common::assert_one_line_error(&o, 2, &["already holds a run", "--resume"]);
}

//! `dpmm mpi-fit` under `mpirun` (cargo feature `mpi`; needs OpenMPI:
//! `apt-get install -y libopenmpi-dev openmpi-bin libclang-dev`). Run with
//! `cargo test --release -p dpmm-cli --features mpi --test mpi_ranks`.
//!
//! - 1 and 3 ranks write the same `trace.csv` (every sweep's `K`, `sigma2`,
//!   `lambda2`, `alpha` and coefficients, exact to the bit) and the same
//!   `labels.csv`, and recover the 3 simulated behaviours (ARI >= 0.9);
//!   the bytes rank 0 sends per sweep are reported in `comm.json`.
//! - A bad input ends every rank with a one-line `error: rank R: ...`.
#![cfg(feature = "mpi")]

mod common;
use std::path::Path;
use std::process::{Command, Output};

fn mpirun(ranks: usize, args: &[&str]) -> Output {
    Command::new("mpirun")
        .args(["--allow-run-as-root", "--oversubscribe", "-np"])
        .arg(ranks.to_string())
        .arg(env!("CARGO_BIN_EXE_dpmm"))
        .args(args)
        .output()
        .expect("mpirun runs (is openmpi-bin installed?)")
}

fn read(p: &Path) -> String {
    std::fs::read_to_string(p).unwrap()
}

#[test]
fn one_and_three_ranks_write_the_same_chain() {
    let d = tempfile::tempdir().unwrap();
    let data = common::simulate_small_robot(d.path());
    let out = |n: usize| d.path().join(format!("r{n}"));
    for n in [1, 3] {
        let o = mpirun(
            n,
            &[
                "mpi-fit",
                data.to_str().unwrap(),
                "--out",
                out(n).to_str().unwrap(),
                "--sweeps",
                "150",
                "--seed",
                "5",
            ],
        );
        assert!(o.status.success(), "{n} ranks: {}", common::stderr(&o));
    }
    for f in ["trace.csv", "labels.csv"] {
        assert!(
            read(&out(1).join(f)) == read(&out(3).join(f)),
            "{f} differs between 1 and 3 ranks"
        );
    }
    let comm = read(&out(3).join("comm.json"));
    assert!(comm.contains("\"ranks\": 3"), "{comm}");
    eprintln!("{comm}");
    // the final partition against the simulated behaviours
    let (ids, truth) = common::read_labels(&d.path().join("robot.labels.csv"));
    let (ids_found, found) = common::read_labels(&out(3).join("labels.csv"));
    assert_eq!(ids, ids_found);
    let ari = common::ari(&found, &truth);
    assert!(ari >= 0.9, "ARI {ari}");
}

#[test]
fn an_error_on_the_ranks_is_one_line_each_and_ends_the_run() {
    let d = tempfile::tempdir().unwrap();
    let bad = common::write(d.path(), "bad.csv", "trajectory,y,x1\na,1.0,oops\n");
    let o = mpirun(
        3,
        &[
            "mpi-fit",
            bad.to_str().unwrap(),
            "--out",
            d.path().join("r").to_str().unwrap(),
        ],
    );
    assert!(!o.status.success());
    let err = common::stderr(&o);
    let lines: Vec<&str> = err
        .lines()
        .filter(|l| l.starts_with("error: rank "))
        .collect();
    assert!(!lines.is_empty(), "{err}");
    assert!(lines.iter().all(|l| l.contains("bad.csv")), "{err}");
    assert!(!err.contains("panicked"), "{err}");
}

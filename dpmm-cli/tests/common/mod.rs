//! Shared helpers of the CLI's end-to-end tests: run the built binary, write
//! generated input files in temporary directories.
#![allow(dead_code)]

use std::path::{Path, PathBuf};
use std::process::{Command, Output};

/// The `dpmm` binary built by cargo for these tests.
pub fn dpmm() -> Command {
    Command::new(env!("CARGO_BIN_EXE_dpmm"))
}

/// Run `dpmm` with `args`, returning its output.
pub fn run(args: &[&str]) -> Output {
    dpmm().args(args).output().expect("the dpmm binary runs")
}

/// Stderr as text.
pub fn stderr(o: &Output) -> String {
    String::from_utf8_lossy(&o.stderr).into_owned()
}

/// Write `text` to `dir/name` and return the path.
pub fn write(dir: &Path, name: &str, text: &str) -> PathBuf {
    let p = dir.join(name);
    std::fs::write(&p, text).expect("write test input");
    p
}

/// Assert a failed run with exit code `code` whose stderr is one line
/// `error: ...` containing every one of `parts`, with no panic or backtrace.
pub fn assert_one_line_error(o: &Output, code: i32, parts: &[&str]) {
    let err = stderr(o);
    assert_eq!(o.status.code(), Some(code), "stderr: {err}");
    assert!(err.starts_with("error: "), "stderr: {err}");
    assert_eq!(err.trim_end().lines().count(), 1, "not one line: {err}");
    assert!(
        !err.contains("panicked") && !err.contains("backtrace"),
        "{err}"
    );
    for p in parts {
        assert!(err.contains(p), "{err:?} lacks {p:?}");
    }
}

/// A small deterministic generator (SplitMix64) for test data, so the tests
/// need no RNG crate and every file is reproducible.
pub struct Gen(pub u64);

impl Gen {
    /// Next uniform in [0, 1).
    pub fn uniform(&mut self) -> f64 {
        self.0 = self.0.wrapping_add(0x9e37_79b9_7f4a_7c15);
        let mut z = self.0;
        z = (z ^ (z >> 30)).wrapping_mul(0xbf58_476d_1ce4_e5b9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94d0_49bb_1331_11eb);
        ((z ^ (z >> 31)) >> 11) as f64 / (1u64 << 53) as f64
    }
    /// Next standard normal (Box-Muller).
    pub fn normal(&mut self) -> f64 {
        let u = self.uniform().max(1e-300);
        let v = self.uniform();
        (-2.0 * u.ln()).sqrt() * (2.0 * std::f64::consts::PI * v).cos()
    }
}

/// A `linear` file of `per` trajectories for each coefficient vector in
/// `betas` (rows `n`, noise sd `noise`), with labels; returns the CSV text and
/// the labels CSV text. Ids are `b<k>-<i>`, listed behavior by behavior.
pub fn linear_mixture(
    betas: &[Vec<f64>],
    per: usize,
    n: usize,
    noise: f64,
    seed: u64,
) -> (String, String) {
    let p = betas[0].len();
    let mut g = Gen(seed);
    let mut csv = String::from("trajectory,y");
    for j in 1..=p {
        csv.push_str(&format!(",x{j}"));
    }
    csv.push('\n');
    let mut labels = String::from("trajectory,label\n");
    for (k, beta) in betas.iter().enumerate() {
        for i in 0..per {
            let id = format!("b{k}-{i}");
            labels.push_str(&format!("{id},{k}\n"));
            for _ in 0..n {
                let x: Vec<f64> = (0..p).map(|_| g.normal()).collect();
                let y: f64 =
                    x.iter().zip(beta).map(|(a, b)| a * b).sum::<f64>() + noise * g.normal();
                csv.push_str(&format!("{id},{y}"));
                for v in &x {
                    csv.push_str(&format!(",{v}"));
                }
                csv.push('\n');
            }
        }
    }
    (csv, labels)
}

/// Adjusted Rand index (Hubert & Arabie 1985), written independently of the
/// crate's so the end-to-end tests check the binary against their own
/// arithmetic.
pub fn ari(a: &[String], b: &[String]) -> f64 {
    use std::collections::HashMap;
    let mut table: HashMap<(&str, &str), f64> = HashMap::new();
    let mut ra: HashMap<&str, f64> = HashMap::new();
    let mut rb: HashMap<&str, f64> = HashMap::new();
    for (x, y) in a.iter().zip(b) {
        *table.entry((x, y)).or_default() += 1.0;
        *ra.entry(x).or_default() += 1.0;
        *rb.entry(y).or_default() += 1.0;
    }
    let c2 = |n: f64| n * (n - 1.0) / 2.0;
    let sij: f64 = table.values().map(|&n| c2(n)).sum();
    let sa: f64 = ra.values().map(|&n| c2(n)).sum();
    let sb: f64 = rb.values().map(|&n| c2(n)).sum();
    let expected = sa * sb / c2(a.len() as f64);
    (sij - expected) / (0.5 * (sa + sb) - expected)
}

/// Read a `trajectory,label` CSV into (ids, labels) in file order.
pub fn read_labels(path: &Path) -> (Vec<String>, Vec<String>) {
    let text = std::fs::read_to_string(path).unwrap();
    text.lines()
        .skip(1)
        .map(|l| {
            let (a, b) = l.split_once(',').unwrap();
            (a.to_string(), b.to_string())
        })
        .unzip()
}

/// Whether `path` is a PNG file with some content.
pub fn is_png(path: &Path) -> bool {
    std::fs::read(path).is_ok_and(|b| b.len() > 1000 && b.starts_with(b"\x89PNG\r\n\x1a\n"))
}

/// `dpmm simulate robot` into `dir/robot.csv` (with `robot.labels.csv` and
/// `robot.test.csv` beside it): 3 behaviours x 8 trajectories of 100 steps
/// on the routed arena, seed 3 (the small case the robot, slice and MPI
/// tests share). Returns the data path.
pub fn simulate_small_robot(dir: &Path) -> PathBuf {
    let data = dir.join("robot.csv");
    let o = run(&[
        "simulate",
        "robot",
        "--out",
        data.to_str().unwrap(),
        "--behaviors",
        "3",
        "--per-behavior",
        "8",
        "--steps",
        "100",
        "--seed",
        "3",
        "--arena",
        "routed",
        "-q",
    ]);
    assert!(o.status.success(), "{}", stderr(&o));
    data
}

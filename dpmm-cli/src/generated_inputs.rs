//! A seeded generator of malformed and edge-case inputs, each fitted
//! in-process (`fit` with tiny settings, and `check`), asserting that no
//! input panics, that every error is one line naming the file (or the flag)
//! at fault, and that `check` accepts exactly the files `fit` accepts.
//!
//! Cases: truncation, wrong column counts, NaN / inf / 1e308 / subnormal /
//! empty / non-numeric cells, a byte-order mark, CRLF line ends, unicode and
//! quoted ids, interleaved ids, one-row, all-zero and rank-deficient
//! trajectories, p > n, more features than allowed, binary garbage, very
//! long lines, and feature specs from `poly:0` to ones too large to build.
//!
//! The default suite runs 1000 cases (seconds). The long run, 10^5 cases:
//! `cargo test --release -p dpmm-cli -- --ignored generated_inputs_long`
//! (about an hour on two cores; `DPMM_CASES=N` changes the count).

use crate::error::CliError;
use std::fmt::Write as _;
use std::path::Path;

/// SplitMix64: a small seeded generator, so every case is reproducible
/// from its number.
struct Gen(u64);

impl Gen {
    fn next(&mut self) -> u64 {
        self.0 = self.0.wrapping_add(0x9e37_79b9_7f4a_7c15);
        let mut z = self.0;
        z = (z ^ (z >> 30)).wrapping_mul(0xbf58_476d_1ce4_e5b9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94d0_49bb_1331_11eb);
        z ^ (z >> 31)
    }
    fn below(&mut self, n: usize) -> usize {
        (self.next() % n.max(1) as u64) as usize
    }
    fn unit(&mut self) -> f64 {
        (self.next() >> 11) as f64 / (1u64 << 53) as f64
    }
    fn normal(&mut self) -> f64 {
        let u = self.unit().max(1e-300);
        (-2.0 * u.ln()).sqrt() * (2.0 * std::f64::consts::PI * self.unit()).cos()
    }
    fn chance(&mut self, p: f64) -> bool {
        self.unit() < p
    }
}

const IDS: &[&str] = &[
    "a",
    "walk-1",
    "\u{e9}t\u{e9}",
    "\u{65e5}\u{672c}",
    "\u{1f916}",
    "\"quoted, id\"",
    "x y",
    "\u{5d0}\u{5d1}",
];

const CELLS: &[&str] = &[
    "NaN",
    "nan",
    "inf",
    "-inf",
    "1e308",
    "-1.8e308",
    "1.7976931348623157e308",
    "1e-310",
    "",
    "abc",
    "0x10",
    "1e999",
    "-0",
    "+3",
    " 4 ",
    "1,5",
    "\u{2212}1",
];

const FEATURES: &[&str] = &[
    "poly:0",
    "poly:1",
    "poly:2",
    "rbf-grid:2x2",
    "rbf-grid:3",
    "distance:0.5;0.5",
    "bump:0.2:a=4",
    "poly:1,products",
    "poly:40",
    "rbf-grid:100x100",
    "spline:3",
    "",
];

/// One generated case: the file's bytes and the `--features` value.
struct Case {
    bytes: Vec<u8>,
    features: &'static str,
}

fn id(g: &mut Gen, k: usize) -> String {
    if g.chance(0.3) {
        format!("{}{k}", IDS[g.below(IDS.len())])
    } else {
        format!("t{k}")
    }
}

/// A well-formed file of either format, with edge cases in its values.
fn base(g: &mut Gen) -> String {
    let linear = g.chance(0.5);
    let m = 1 + g.below(5);
    let mut text = String::new();
    if linear {
        let p = if g.chance(0.03) {
            1001 + g.below(50)
        } else {
            1 + g.below(5)
        };
        text.push_str("trajectory,y");
        for j in 1..=p {
            let _ = write!(text, ",x{j}");
        }
        text.push('\n');
        let kind = g.below(6);
        for k in 0..m {
            let name = id(g, k);
            let n = if kind == 0 { 1 } else { 1 + g.below(7) };
            for _ in 0..n {
                let x: Vec<f64> = (0..p)
                    .map(|j| match kind {
                        1 => 0.0,             // all-zero features
                        2 if j > 0 => 1e-310, // subnormal
                        3 if j > 0 => 2.0,    // rank-deficient (constant columns)
                        _ => g.normal(),
                    })
                    .collect();
                let y = if kind == 1 { 0.0 } else { g.normal() };
                let _ = write!(text, "{name},{y}");
                for v in x {
                    let _ = write!(text, ",{v}");
                }
                text.push('\n');
            }
        }
    } else {
        let d = 1 + g.below(3);
        text.push_str("trajectory,t");
        for c in 0..d {
            let _ = write!(text, ",s{c}");
        }
        text.push('\n');
        let kind = g.below(6);
        for k in 0..m {
            let name = id(g, k);
            let n = if kind == 0 {
                1 + g.below(2)
            } else {
                2 + g.below(8)
            };
            let mut x: Vec<f64> = (0..d).map(|_| g.normal()).collect();
            for r in 0..n {
                let t = if kind == 1 && r == n - 1 {
                    r as f64 * 0.37 // uneven t
                } else {
                    r as f64 * 0.1
                };
                let _ = write!(text, "{name},{t}");
                for v in &mut x {
                    if kind == 2 {
                        *v = 0.5; // constant states
                    } else if kind == 3 {
                        *v = 1.7e308 * g.unit(); // values near the top of f64
                    } else {
                        *v += 0.1 * g.normal();
                    }
                    let _ = write!(text, ",{v}");
                }
                text.push('\n');
            }
        }
    }
    text
}

/// Apply zero to three mutations.
fn case(seed: u64) -> Case {
    let mut g = Gen(seed.wrapping_mul(0x2545_f491_4f6c_dd1d) ^ 0xdead_beef);
    if g.chance(0.03) {
        let n = g.below(400);
        let bytes = (0..n).map(|_| g.next() as u8).collect();
        return Case {
            bytes,
            features: "poly:1",
        };
    }
    let mut lines: Vec<String> = base(&mut g).lines().map(str::to_string).collect();
    for _ in 0..g.below(4) {
        let at = g.below(lines.len());
        match g.below(9) {
            0 => {
                // a cell replaced
                let mut cells: Vec<String> = lines[at].split(',').map(str::to_string).collect();
                let c = g.below(cells.len());
                cells[c] = CELLS[g.below(CELLS.len())].to_string();
                lines[at] = cells.join(",");
            }
            1 => lines[at].push_str(",1"),
            2 => {
                if let Some(i) = lines[at].rfind(',') {
                    lines[at].truncate(i);
                }
            }
            3 if lines.len() > 3 => {
                // interleave: swap two data lines
                let b = 1 + g.below(lines.len() - 1);
                let a = 1 + g.below(lines.len() - 1);
                lines.swap(a, b);
            }
            4 => lines[at].push_str(&",9".repeat(g.below(3000))),
            5 => {
                let digits = "7".repeat(10_000 + g.below(100_000));
                lines[at].push_str(&format!(",{digits}"));
            }
            6 => lines.insert(at, String::new()),
            7 => lines[at] = lines[at].to_uppercase(),
            _ => lines.truncate(at.max(1)),
        }
    }
    let crlf = g.chance(0.15);
    let mut text = lines.join(if crlf { "\r\n" } else { "\n" });
    if g.chance(0.8) {
        text.push_str(if crlf { "\r\n" } else { "\n" });
    }
    let mut bytes = Vec::new();
    if g.chance(0.1) {
        bytes.extend_from_slice("\u{feff}".as_bytes());
    }
    bytes.extend_from_slice(text.as_bytes());
    if g.chance(0.1) && !bytes.is_empty() {
        // truncated anywhere, even inside a UTF-8 sequence
        let cut = g.below(bytes.len());
        bytes.truncate(cut);
    }
    let features = if g.chance(0.5) {
        "poly:1"
    } else {
        FEATURES[g.below(FEATURES.len())]
    };
    Case { bytes, features }
}

/// What one case did.
#[derive(Debug)]
enum Verdict {
    Fitted,
    Rejected,
}

/// Run `dpmm` in-process with `args` (no program name).
fn dpmm(args: &[&str]) -> Result<(), CliError> {
    let mut all = vec!["dpmm"];
    all.extend_from_slice(args);
    let cli = crate::parse(all).map_err(|e| CliError::Usage(e.to_string()))?;
    crate::run(&cli)
}

/// Fit and check one case in `dir`; panics are caught and reported.
fn run_case(n: u64, dir: &Path) -> Result<Verdict, String> {
    let c = case(n);
    let input = dir.join(format!("case-{n}.csv"));
    std::fs::write(&input, &c.bytes).map_err(|e| e.to_string())?;
    let out = dir.join(format!("out-{n}"));
    let file = input.to_str().unwrap();
    let features = format!("--features={}", c.features);
    let fit = std::panic::catch_unwind(|| {
        dpmm(&[
            "fit",
            file,
            "--out",
            out.to_str().unwrap(),
            "-q",
            "--samples",
            "3",
            "--burn-in",
            "2",
            "--chains",
            "1",
            "--no-plots",
            &features,
        ])
    })
    .map_err(|p| format!("case {n}: fit panicked: {}", crate::panic_message(&*p)))?;
    let check = std::panic::catch_unwind(|| dpmm(&["check", file, &features]))
        .map_err(|p| format!("case {n}: check panicked: {}", crate::panic_message(&*p)))?;
    let _ = std::fs::remove_dir_all(&out);
    let _ = std::fs::remove_file(&input);
    match (fit, check) {
        (Ok(()), Ok(())) => Ok(Verdict::Fitted),
        (Err(f), Err(k)) => {
            let msg = f.to_string();
            if msg.contains('\n') {
                return Err(format!("case {n}: error of more than one line: {msg:?}"));
            }
            if !(msg.contains(file) || msg.contains("--")) {
                return Err(format!(
                    "case {n}: error names neither the file nor a flag: {msg:?}"
                ));
            }
            if k.to_string() != msg {
                return Err(format!(
                    "case {n}: check and fit disagree: fit {msg:?}, check {k:?}"
                ));
            }
            Ok(Verdict::Rejected)
        }
        (Err(f), Ok(())) => Err(format!("case {n}: check accepts what fit rejects: {f}")),
        (Ok(()), Err(k)) => Err(format!("case {n}: fit accepts what check rejects: {k}")),
    }
}

/// Run cases `0..count` on two threads; returns (fitted, rejected) counts.
fn run_cases(count: u64) -> (usize, usize) {
    let dir = tempfile::tempdir().unwrap();
    let results: Vec<Result<Verdict, String>> = std::thread::scope(|s| {
        let workers: Vec<_> = (0..2u64)
            .map(|w| {
                let dir = dir.path();
                s.spawn(move || {
                    (0..count)
                        .filter(|n| n % 2 == w)
                        .map(|n| run_case(n, dir))
                        .collect::<Vec<_>>()
                })
            })
            .collect();
        workers
            .into_iter()
            .flat_map(|h| h.join().unwrap())
            .collect()
    });
    let failures: Vec<&String> = results.iter().filter_map(|r| r.as_ref().err()).collect();
    assert!(
        failures.is_empty(),
        "{} of {count} cases failed; first ones:\n{}",
        failures.len(),
        failures
            .iter()
            .take(10)
            .map(|s| s.as_str())
            .collect::<Vec<_>>()
            .join("\n")
    );
    let fitted = results
        .iter()
        .filter(|r| matches!(r, Ok(Verdict::Fitted)))
        .count();
    (fitted, results.len() - fitted)
}

#[test]
fn generated_inputs_never_panic_and_fail_in_one_line_naming_the_place() {
    let (fitted, rejected) = run_cases(1000);
    // The generator must exercise both outcomes substantially.
    assert!(fitted > 100, "only {fitted} of 1000 cases fitted");
    assert!(rejected > 100, "only {rejected} of 1000 cases rejected");
}

/// Each mutation kind above, once, as a readable regression list.
#[test]
fn specific_edge_cases_fit_or_fail_cleanly() {
    let dir = tempfile::tempdir().unwrap();
    let fit = |name: &str, text: &str, features: &str| -> Result<(), String> {
        let input = dir.path().join(name);
        std::fs::write(&input, text).unwrap();
        let out = dir.path().join(format!("{name}.out"));
        let f = format!("--features={features}");
        let r = dpmm(&[
            "fit",
            input.to_str().unwrap(),
            "--out",
            out.to_str().unwrap(),
            "-q",
            "--samples",
            "3",
            "--burn-in",
            "2",
            "--chains",
            "1",
            "--no-plots",
            &f,
        ]);
        let k = dpmm(&["check", input.to_str().unwrap(), &f]);
        assert_eq!(
            r.as_ref().map_err(ToString::to_string),
            k.as_ref().map_err(ToString::to_string),
            "{name}: check and fit disagree"
        );
        r.map_err(|e| e.to_string())
    };
    // Zero-rank trajectories fit (they inform sigma2 only), with either scheme.
    fit(
        "zero.csv",
        "trajectory,y,x1,x2\na,0,0,0\na,1,0,0\nb,1,1,2\nb,2,3,1\nb,0,1,1\n",
        "",
    )
    .unwrap();
    fit(
        "poly0.csv",
        "trajectory,t,u,v\na,0,0,0\na,1,1,1\na,2,2,1\n",
        "poly:0",
    )
    .unwrap();
    fit(
        "sub.csv",
        "trajectory,y,x1\na,1,1e-310\na,2,2e-310\nb,1,1\n",
        "",
    )
    .unwrap();
    // A BOM before the header and CRLF line ends are read.
    fit(
        "bom.csv",
        "\u{feff}trajectory,y,x1\r\na,1,2\r\na,2,3\r\n",
        "",
    )
    .unwrap();
    // Errors name the place.
    fit("big.csv", "trajectory,t,u\na,0,0\na,1,1.7e308\n", "poly:1").unwrap();
    let e = fit(
        "span.csv",
        "trajectory,t,u\na,0,-1e308\na,1,1.7e308\n",
        "poly:1",
    )
    .unwrap_err();
    assert!(e.contains("span.csv") && e.contains("column 3"), "{e}");
    let e = fit(
        "wide.csv",
        "trajectory,t,u,v\na,0,0,0\na,1,1,1\n",
        "poly:60",
    )
    .unwrap_err();
    assert!(e.contains("at most 1000"), "{e}");
}

#[test]
#[ignore = "long: 10^5 generated inputs, about an hour on two cores"]
fn generated_inputs_long() {
    let count = std::env::var("DPMM_CASES")
        .ok()
        .and_then(|s| s.parse().ok())
        .unwrap_or(100_000);
    let (fitted, rejected) = run_cases(count);
    eprintln!("{fitted} fitted, {rejected} rejected");
}

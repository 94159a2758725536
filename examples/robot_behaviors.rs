//! The robot study of paper Section 5.1: simulate the arena, run the sparse
//! DPMM (paper Laplace and exact auxiliary schemes) and the baselines (sparse
//! EM, TRC, raw k-means), and write a markdown report with the paper's
//! numbers beside ours and PNG figures.
//!
//! ```sh
//! cargo run --release --example robot_behaviors -- --quick            # under a minute
//! cargo run --release --example robot_behaviors -- --out out/robot     # the full study
//! ```
//!
//! Options: `--quick`, `--out DIR` (default `out/robot`), `--seed N`
//! (default 2013), `--runs N` (override the number of runs).
//! The computation is `dpmm::sim::study::run_study`; this file only writes.

use dpmm::sim::study::{Cell, Method, StudyConfig, StudyResult, run_study};
use dpmm::sim::{Behavior, FeatureSet, RobotArena};
use dpmm::sparse::{LambdaPrior, NewClusterScheme};
use dpmm_plot::{HeatmapOptions, Path2d};
use std::fmt::Write as _;
use std::path::{Path, PathBuf};

struct Args {
    quick: bool,
    out: PathBuf,
    seed: u64,
    runs: Option<usize>,
}

fn parse_args() -> Result<Args, String> {
    let mut args = Args { quick: false, out: PathBuf::from("out/robot"), seed: 2013, runs: None };
    let mut it = std::env::args().skip(1);
    while let Some(a) = it.next() {
        let mut value = |name: &str| it.next().ok_or_else(|| format!("{name} needs a value"));
        match a.as_str() {
            "--quick" => args.quick = true,
            "--out" => args.out = PathBuf::from(value("--out")?),
            "--seed" => args.seed = value("--seed")?.parse().map_err(|e| format!("--seed: {e}"))?,
            "--runs" => {
                args.runs = Some(value("--runs")?.parse().map_err(|e| format!("--runs: {e}"))?)
            }
            "-h" | "--help" => {
                println!("robot_behaviors [--quick] [--out DIR] [--seed N] [--runs N]");
                std::process::exit(0);
            }
            other => return Err(format!("unknown argument {other:?} (try --help)")),
        }
    }
    Ok(args)
}

fn main() {
    if let Err(e) = real_main() {
        eprintln!("robot_behaviors: {e}");
        std::process::exit(1);
    }
}

fn real_main() -> Result<(), Box<dyn std::error::Error>> {
    let args = parse_args()?;
    let mut config = if args.quick { StudyConfig::quick(args.seed) } else { StudyConfig::full(args.seed) };
    if let Some(r) = args.runs {
        config.runs = r;
    }
    std::fs::create_dir_all(&args.out)?;
    eprintln!("running the {} study (seed {}) ...", if args.quick { "quick" } else { "full" }, args.seed);
    let result = run_study(&config)?;
    eprintln!("study done in {:.1} s; writing {}", result.seconds, args.out.display());
    let figures = write_figures(&result, &args.out)?;
    let report = report(&result, &figures, args.quick);
    std::fs::write(args.out.join("report.md"), report)?;
    println!("{}", args.out.join("report.md").display());
    Ok(())
}

fn scheme_name(s: &NewClusterScheme) -> &'static str {
    match s {
        NewClusterScheme::PaperLaplace => "paper Laplace",
        NewClusterScheme::ExactAuxiliary { .. } => "exact auxiliary",
    }
}

fn label(m: &Method) -> String {
    match m {
        Method::Dpmm { scheme, lambda } => {
            let l = match lambda {
                LambdaPrior::Gamma { .. } => "lambda sampled".to_string(),
                LambdaPrior::Fixed(v) => format!("lambda = {v}"),
            };
            format!("DPMM ({}, {l})", scheme_name(scheme))
        }
        Method::Em => "sparse EM".into(),
        Method::Trc => "TRC".into(),
        Method::KMeansRaw => "k-means (raw)".into(),
    }
}

fn path_str(dir: &Path, name: &str) -> String {
    dir.join(name).to_string_lossy().into_owned()
}

fn groups(cell: &Cell, per: usize) -> Vec<usize> {
    (0..cell.coclustering.nrows()).map(|i| i / per).collect()
}

/// Writes every PNG; returns (title, file name) pairs for the report.
fn write_figures(r: &StudyResult, dir: &Path) -> Result<Vec<(String, String)>, Box<dyn std::error::Error>> {
    let per = r.config.per_behavior;
    let mut out = Vec::new();
    // Fig. 2: the training trajectories of run 0 (robot position), by behaviour.
    let arena = RobotArena::new(r.config.arena.clone())?;
    let data = arena.generate(
        &Behavior::ALL,
        per,
        r.config.longest(),
        dpmm::sim::derive_seed(r.config.seed, &[1, 0, 5, r.config.longest() as u64]),
    )?;
    let paths: Vec<Path2d> = data
        .train
        .iter()
        .filter(|t| t.trajectory.name.ends_with("-00") || t.trajectory.name.ends_with("-01"))
        .map(|t| Path2d {
            points: (0..t.trajectory.states.nrows())
                .map(|i| (t.trajectory.states[(i, 0)], t.trajectory.states[(i, 1)]))
                .collect(),
            group: Behavior::ALL.iter().position(|&b| b == t.behavior).unwrap_or(0),
        })
        .collect();
    let names: Vec<String> = Behavior::ALL.iter().map(|b| format!("{}: {}", b.label(), b.description())).collect();
    let f = "fig2_trajectories.png";
    dpmm_plot::trajectories(&path_str(dir, f), &paths, &names, "Observed robot paths (2 per behaviour)")?;
    out.push(("Fig. 2: observed robot paths".into(), f.into()));
    // Fig. 3 / 4.
    for c in &r.by_classes {
        let Method::Dpmm { scheme, .. } = c.method else { continue };
        let tag = c.method.name();
        let f = format!("fig3_coclustering_{tag}_{}classes.png", c.classes);
        let opts = HeatmapOptions { groups: Some(groups(c, per)), ..HeatmapOptions::default() };
        let title = format!("{} classes, {} ({} runs)", c.classes, scheme_name(&scheme), c.ari.len());
        dpmm_plot::heatmap(&path_str(dir, &f), &c.coclustering, &title, &opts)?;
        out.push((format!("Fig. 3: co-clustering, {} classes, {}", c.classes, scheme_name(&scheme)), f));
        let f = format!("fig4_posterior_k_{tag}_{}classes.png", c.classes);
        let bars: Vec<(i64, f64)> = c.posterior_k.iter().map(|(&k, &p)| (k as i64, p)).collect();
        let title = format!("Posterior of K, {} classes, {}", c.classes, scheme_name(&scheme));
        dpmm_plot::histogram(&path_str(dir, &f), &bars, &title, "number of clusters K", "posterior frequency")?;
        out.push((format!("Fig. 4: posterior of K, {} classes, {}", c.classes, scheme_name(&scheme)), f));
        if c.classes == 5 && !c.k_trace.is_empty() {
            let f = format!("trace_k_{tag}.png");
            let mut series = vec![("K".to_string(), c.k_trace.clone())];
            if !c.lambda_trace.is_empty() {
                series.push(("lambda".to_string(), c.lambda_trace.clone()));
            }
            dpmm_plot::lines(&path_str(dir, &f), &series, &format!("Kept draws, run 0, {}", scheme_name(&scheme)), "kept sweep", "value")?;
            out.push((format!("Trace of K and lambda, {}", scheme_name(&scheme)), f));
        }
    }
    // Fig. 5: co-clustering by method and length.
    for c in &r.by_length {
        let f = format!("fig5_coclustering_{}_{}steps.png", c.method.name(), c.steps);
        let opts = HeatmapOptions { groups: Some(groups(c, per)), ..HeatmapOptions::default() };
        dpmm_plot::heatmap(&path_str(dir, &f), &c.coclustering, &format!("{}, {} steps", label(&c.method), c.steps), &opts)?;
        out.push((format!("Fig. 5: {}, {} steps", label(&c.method), c.steps), f));
    }
    // Fig. 6: RMSE; and ARI.
    let lengths: Vec<String> = r.config.lengths.iter().map(|l| l.to_string()).collect();
    let mut methods: Vec<Method> = Vec::new();
    for c in &r.by_length {
        if !methods.contains(&c.method) {
            methods.push(c.method);
        }
    }
    let series = |f: &dyn Fn(&Cell) -> f64| -> Vec<(String, Vec<f64>)> {
        methods
            .iter()
            .map(|m| {
                let v = r.config.lengths.iter().map(|&l| {
                    r.by_length.iter().find(|c| c.method == *m && c.steps == l).map_or(0.0, f)
                });
                (label(m), v.collect())
            })
            .collect()
    };
    let f = "fig6_rmse.png";
    dpmm_plot::grouped_bars(&path_str(dir, f), &lengths, &series(&|c| c.mean_rmse()), "Test RMSE (5 classes)", "trajectory length (steps)", "RMSE")?;
    out.push(("Fig. 6: test RMSE".into(), f.into()));
    let f = "ari.png";
    dpmm_plot::grouped_bars(&path_str(dir, f), &lengths, &series(&|c| c.mean_ari().max(0.0)), "Adjusted Rand index (5 classes)", "trajectory length (steps)", "ARI")?;
    out.push(("ARI of the point clustering".into(), f.into()));
    Ok(out)
}

fn fmt_opt(v: Option<f64>, digits: usize) -> String {
    v.map_or("-".into(), |x| format!("{x:.digits$}"))
}

fn table(r: &StudyResult, cells: &[Cell], features: FeatureSet) -> String {
    let mut s = String::new();
    let truth_l1: Vec<String> = r.truth.iter().map(|b| format!("{:.1}", b.lp_norm(1))).collect();
    let _ = writeln!(s, "| method | | c1 | c2 | c3 | c4 | c5 | RMSE | ARI |");
    let _ = writeln!(s, "|---|---|---|---|---|---|---|---|---|");
    let _ = writeln!(s, "| true | L1 | {} | - | - |", truth_l1.join(" | "));
    for c in cells.iter().filter(|c| c.features == features) {
        let l1: Vec<String> = (0..5).map(|k| fmt_opt(c.class_recovery(k).0, 1)).collect();
        let co: Vec<String> = (0..5).map(|k| fmt_opt(c.class_recovery(k).1, 2)).collect();
        let _ = writeln!(s, "| {} | L1 | {} | {:.3} | {:.2} |", label(&c.method), l1.join(" | "), c.mean_rmse(), c.mean_ari());
        let _ = writeln!(s, "| | corr | {} | | |", co.join(" | "));
    }
    s
}

fn report(r: &StudyResult, figures: &[(String, String)], quick: bool) -> String {
    let c = &r.config;
    let mut s = String::new();
    let _ = writeln!(s, "# Robot behaviours (paper Section 5.1), reproduced\n");
    let _ = writeln!(
        s,
        "Mode: **{}**. Seed {} (data of run r, c classes, T steps: `derive_seed(seed, [1, r, c, T])`; chains: `derive_seed(seed, [2, r, c, T, p, cell])`). \
         {} run(s) per cell; DPMM chains {} burn-in + {} kept sweeps ({} + {} with 90 features), one chain, initialised with singletons; \
         {} trajectories per behaviour for training and as many for testing. Wall time {:.1} s.\n",
        if quick { "quick" } else { "full" },
        c.seed, c.runs, c.burn_in, c.samples, c.sweeps_extended.0, c.sweeps_extended.1, c.per_behavior, r.seconds
    );
    let _ = writeln!(s, "## The arena\n\nConstants: {:?}. See `dpmm::sim` for the dynamics and the placement rule.\n", c.arena);
    let _ = writeln!(s, "Identifiability (share of training trajectories whose own true coefficients fit best among the five; an independent simulator with uniform placement reached 0.77 / 0.78 / 0.87 at 50 / 100 / 200 steps):\n");
    let _ = writeln!(s, "| steps | share |\n|---|---|");
    for (t, v) in &r.identifiability {
        let _ = writeln!(s, "| {t} | {v:.3} |");
    }
    let _ = writeln!(s, "\n## Fig. 3 / 4: DPMM for 2-5 classes ({} steps)\n", c.longest());
    let _ = writeln!(s, "Paper: the DP usually finds the right number of classes; confusion only between classes 2/3 and 4/5 (which differ by avoidance).\n");
    let _ = writeln!(s, "| scheme | classes | posterior mode of K | P(K = classes) | ARI (mean) |\n|---|---|---|---|---|");
    for cell in &r.by_classes {
        let p = cell.posterior_k.get(&cell.classes).copied().unwrap_or(0.0);
        let scheme = if let Method::Dpmm { scheme, .. } = cell.method { scheme_name(&scheme) } else { "-" };
        let _ = writeln!(s, "| {scheme} | {} | {} | {p:.2} | {:.2} |", cell.classes, cell.mode_k().map_or("-".into(), |k| k.to_string()), cell.mean_ari());
    }
    let _ = writeln!(s, "\n## Fig. 5 / 6: methods by trajectory length (5 classes; EM, TRC and k-means told K = 5)\n");
    let _ = writeln!(s, "Paper: the DPMM recovers 5 clusters at every length; EM confuses 2/3 and 4/5 (three dominant clusters); TRC is worse for short trajectories; RMSE lowest for the DPMM, EM close at 200 steps.\n");
    let _ = writeln!(s, "| method | steps | ARI (mean) | test RMSE (mean) | mode of K | seconds per run |\n|---|---|---|---|---|---|");
    for cell in &r.by_length {
        let _ = writeln!(s, "| {} | {} | {:.2} | {:.3} | {} | {:.2} |", label(&cell.method), cell.steps, cell.mean_ari(), cell.mean_rmse(), cell.mode_k().map_or("-".into(), |k| k.to_string()), cell.seconds);
    }
    let _ = writeln!(s, "\n## Table 1: 12 features, 5 classes, {} steps\n", c.longest());
    let _ = writeln!(s, "Paper (true L1 15 / 13 / 10 / 13 / 10): EM L1 15.1 / 10.8 / 10.7 / 10.8 / 10.8, corr 1 / .98 / .99 / .98 / .99, RMSE 0.35; DPMM (lambda = .15) L1 15.4 / 12.5 / 11.0 / 12.5 / 10.6, corr .99 / .98 / .99 / .98 / .99, RMSE 0.30; DPMM lambda = 0: L1 15.56 / 49.3 / 352.4 / 182.2 / 10.7, corr .99 / .38 / .22 / -.08 / .99, RMSE 0.33.\n");
    let _ = writeln!(s, "Ours (L1 and corr averaged over runs; classes matched to Dahl point clusters by overlap):\n");
    s.push_str(&table(r, &r.table1, FeatureSet::Base12));
    let _ = writeln!(s, "\n## Table 2: 90 features (12 + 78 products), 5 classes, {} steps\n", c.longest());
    let _ = writeln!(s, "Paper: lambda sampled (.28): L1 18.4 / 15.4 / 12.8 / 14.9 / 13.3, corr .99 / .98 / .99 / .98 / .99, RMSE 0.30; lambda = 0.01: L1 125 / 92.3 / 105 / 101 / 90.2, corr .42 / .47 / .38 / .42 / .51, RMSE 0.31; lambda = 0: L1 606 / 644 / 603 / 646 / 514, corr .07 / .07 / .06 / .06 / .06, RMSE 0.35.\n");
    let _ = writeln!(s, "Ours (correlation over all 90 coefficients, the true ones padded with zeros):\n");
    s.push_str(&table(r, &r.table2, FeatureSet::Extended90));
    let _ = writeln!(s, "\n## Figures\n");
    for (title, f) in figures {
        let _ = writeln!(s, "- {title}: ![]({f})");
    }
    s
}

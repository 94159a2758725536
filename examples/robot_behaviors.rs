//! The robot study of paper Section 5.1: simulate the arena, run the sparse
//! DPMM (paper Laplace and exact auxiliary schemes) and the baselines (sparse
//! EM, TRC, raw k-means), and write a markdown report with the paper's
//! numbers beside ours and PNG figures.
//!
//! ```sh
//! cargo run --release --example robot_behaviors -- --quick            # seconds
//! cargo run --release --example robot_behaviors -- --out out/robot     # the full study
//! ```
//!
//! Two arenas run side by side: the paper's (objects placed uniformly,
//! `ArenaConfig::paper`) and the routed arena of issue 4 (`ArenaConfig::routed`,
//! the other object put on the robot's path; no Table 2).
//!
//! Options: `--quick`, `--out DIR` (default `out/robot`), `--seed N`
//! (default 2013), `--runs N` (override the number of runs), `--scheme
//! both|exact|laplace` (which DPMM new-cluster schemes to run; default both),
//! `--paper-arena-only` (skip the routed contrast).
//! The computation is `dpmm::sim::study::run_studies`; this file only writes.

use dpmm::sim::study::{Cell, Method, StudyConfig, StudyResult, run_studies, sd};
use dpmm::sim::{Behavior, RobotArena, SimTrajectory};
use dpmm::sparse::{LambdaPrior, NewClusterScheme};
use dpmm_plot::{HeatmapOptions, Path2d};
use std::fmt::Write as _;
use std::io::Write as _;
use std::path::{Path, PathBuf};
use std::sync::Mutex;
use std::time::Instant;

struct Args {
    quick: bool,
    out: PathBuf,
    seed: u64,
    runs: Option<usize>,
    scheme: String,
    paper_only: bool,
}

fn parse_args() -> Result<Args, String> {
    let mut args = Args {
        quick: false,
        out: PathBuf::from("out/robot"),
        seed: 2013,
        runs: None,
        scheme: "both".into(),
        paper_only: false,
    };
    let mut it = std::env::args().skip(1);
    while let Some(a) = it.next() {
        let mut value = |name: &str| it.next().ok_or_else(|| format!("{name} needs a value"));
        match a.as_str() {
            "--quick" => args.quick = true,
            "--paper-arena-only" => args.paper_only = true,
            "--out" => args.out = PathBuf::from(value("--out")?),
            "--seed" => {
                args.seed = value("--seed")?
                    .parse()
                    .map_err(|e| format!("--seed: {e}"))?
            }
            "--runs" => {
                args.runs = Some(
                    value("--runs")?
                        .parse()
                        .map_err(|e| format!("--runs: {e}"))?,
                )
            }
            "--scheme" => args.scheme = value("--scheme")?,
            "-h" | "--help" => {
                println!(
                    "robot_behaviors [--quick] [--out DIR] [--seed N] [--runs N] [--scheme both|exact|laplace] [--paper-arena-only]"
                );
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

/// A text progress bar on stderr, redrawn in place.
fn progress_bar(started: Instant) -> impl Fn(usize, usize) + Sync {
    let lock = Mutex::new(());
    move |done, total| {
        let _guard = lock.lock();
        let width = 30;
        let filled = done * width / total.max(1);
        let secs = started.elapsed().as_secs_f64();
        let eta = if done > 0 {
            secs / done as f64 * (total - done) as f64
        } else {
            0.0
        };
        eprint!(
            "\r[{}{}] {done}/{total} runs, {secs:.0} s elapsed, ~{eta:.0} s left   ",
            "#".repeat(filled),
            "-".repeat(width - filled)
        );
        if done == total {
            eprintln!();
        }
        let _ = std::io::stderr().flush();
    }
}

fn real_main() -> Result<(), Box<dyn std::error::Error>> {
    let args = parse_args()?;
    let mut config = if args.quick {
        StudyConfig::quick(args.seed)
    } else {
        StudyConfig::full(args.seed)
    };
    if let Some(r) = args.runs {
        config.runs = r;
    }
    let pick = |v: &mut Vec<NewClusterScheme>| match args.scheme.as_str() {
        "both" => Ok(()),
        "exact" => {
            v.retain(|s| matches!(s, NewClusterScheme::ExactAuxiliary { .. }));
            Ok(())
        }
        "laplace" => {
            v.retain(|s| matches!(s, NewClusterScheme::PaperLaplace));
            Ok(())
        }
        other => Err(format!(
            "--scheme {other:?}: expected both, exact or laplace"
        )),
    };
    pick(&mut config.schemes)?;
    pick(&mut config.schemes_extended)?;
    let mut configs = vec![config.clone()];
    if !args.paper_only {
        configs.push(config.routed_contrast());
    }
    std::fs::create_dir_all(&args.out)?;
    eprintln!(
        "running the {} study (seed {}, {} arena(s), {} threads) ...",
        if args.quick { "quick" } else { "full" },
        args.seed,
        configs.len(),
        threads()
    );
    let started = Instant::now();
    let results = run_studies(&configs, &progress_bar(started))?;
    eprintln!(
        "study done in {:.1} s; writing {}",
        started.elapsed().as_secs_f64(),
        args.out.display()
    );
    let mut figures = Vec::new();
    for r in &results {
        figures.extend(write_figures(r, &args.out)?);
    }
    let report = report(&results, &figures, args.quick);
    std::fs::write(args.out.join("report.md"), report)?;
    println!("{}", args.out.join("report.md").display());
    Ok(())
}

/// Threads of the pool the study runs on (rayon's default: `RAYON_NUM_THREADS`
/// or the available parallelism).
fn threads() -> usize {
    std::env::var("RAYON_NUM_THREADS")
        .ok()
        .and_then(|v| v.parse().ok())
        .filter(|&n: &usize| n > 0)
        .unwrap_or_else(|| std::thread::available_parallelism().map_or(1, |n| n.get()))
}

// ---------------------------------------------------------------- naming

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

/// File-name tag of an arena: `uniform` or `routed`.
fn arena_tag(r: &StudyResult) -> &'static str {
    if r.config.arena.route_prob == 0.0 {
        "uniform"
    } else {
        "routed"
    }
}

fn arena_title(r: &StudyResult) -> String {
    if r.config.arena.route_prob == 0.0 {
        "paper's arena (uniform placement)".into()
    } else {
        format!("routed arena ({})", r.config.arena.placement_name())
    }
}

fn path_str(dir: &Path, name: &str) -> String {
    dir.join(name).to_string_lossy().into_owned()
}

fn groups(cell: &Cell, per: usize) -> Vec<usize> {
    (0..cell.coclustering.nrows()).map(|i| i / per).collect()
}

// ---------------------------------------------------------------- figures

/// A closed polygon around `(x, y)`: `sides` vertices at radius `r`.
fn polygon(x: f64, y: f64, r: f64, sides: usize, phase: f64) -> Vec<(f64, f64)> {
    (0..=sides)
        .map(|k| {
            let a = phase + std::f64::consts::TAU * k as f64 / sides as f64;
            (x + r * a.cos(), y + r * a.sin())
        })
        .collect()
}

/// A plus-shaped marker (drawn as one path through the centre).
fn cross(x: f64, y: f64, r: f64) -> Vec<(f64, f64)> {
    vec![(x - r, y), (x + r, y), (x, y), (x, y + r), (x, y - r)]
}

/// The places where object `o` (0 or 1) sat during the trajectory.
fn placements(t: &SimTrajectory, o: usize) -> Vec<(f64, f64)> {
    let mut out: Vec<(f64, f64)> = Vec::new();
    for i in 0..t.true_states.nrows() {
        let p = (t.true_states[(i, 2 + 2 * o)], t.true_states[(i, 3 + 2 * o)]);
        if out.last() != Some(&p) {
            out.push(p);
        }
    }
    out
}

/// Fig. 2(a): one panel per behaviour, one trajectory each.
fn fig2_arena(
    arena: &RobotArena,
    t: &SimTrajectory,
    path: &str,
    title: &str,
) -> Result<(), Box<dyn std::error::Error>> {
    let cfg = arena.config();
    let s = cfg.size;
    let mut paths = vec![Path2d {
        points: vec![(0.0, 0.0), (s, 0.0), (s, s), (0.0, s), (0.0, 0.0)],
        group: 7,
    }];
    for (o, (sides, phase)) in [(0usize, (4usize, 0.785)), (1, (3, 1.571))] {
        for (x, y) in placements(t, o) {
            paths.push(Path2d {
                points: polygon(x, y, 0.3, sides, phase),
                group: 1 + o,
            });
        }
    }
    let [bx, by] = cfg.base;
    paths.push(Path2d {
        points: polygon(bx, by, cfg.radius, 40, 0.0),
        group: 3,
    });
    paths.push(Path2d {
        points: polygon(bx, by, 0.25, 4, 0.0),
        group: 3,
    });
    // The continuous path (every controller update), and the sampled
    // states the model sees (every dt) as dots on it.
    let robot: Vec<(f64, f64)> = (0..t.path.nrows())
        .map(|i| (t.path[(i, 0)], t.path[(i, 1)]))
        .collect();
    let (start, end) = (robot[0], robot[robot.len() - 1]);
    paths.push(Path2d {
        points: robot,
        group: 0,
    });
    for i in 0..t.true_states.nrows() {
        paths.push(Path2d {
            points: polygon(t.true_states[(i, 0)], t.true_states[(i, 1)], 0.05, 6, 0.0),
            group: 6,
        });
    }
    paths.push(Path2d {
        points: polygon(start.0, start.1, 0.25, 20, 0.0),
        group: 4,
    });
    paths.push(Path2d {
        points: cross(end.0, end.1, 0.35),
        group: 5,
    });
    let names: Vec<String> = [
        "robot path (noise-free)",
        "object 1 (each placement)",
        "object 2 (each placement)",
        "base (drop radius)",
        "start",
        "end",
        "sampled state (every dt)",
        "arena wall",
    ]
    .iter()
    .map(|s| (*s).to_string())
    .collect();
    dpmm_plot::trajectories(path, &paths, &names, title)?;
    Ok(())
}

/// Writes every PNG of one arena; returns (title, file name) pairs for the report.
fn write_figures(
    r: &StudyResult,
    dir: &Path,
) -> Result<Vec<(String, String)>, Box<dyn std::error::Error>> {
    let per = r.config.per_behavior;
    let tag = arena_tag(r);
    let mut out = Vec::new();
    let arena = RobotArena::new(r.config.arena.clone())?;
    // Fig. 2: the first training trajectory of each behaviour, run 0, at the
    // shortest length (the longer ones loop over the base many times).
    let steps = r.config.lengths.iter().copied().min().unwrap_or(50);
    let data = arena.generate(
        &Behavior::ALL,
        per,
        steps,
        dpmm::sim::derive_seed(r.config.seed, &[1, 0, 5, steps as u64]),
    )?;
    for b in Behavior::ALL {
        let Some(t) = data.train.iter().find(|t| t.behavior == b) else {
            continue;
        };
        let f = format!("fig2a_{tag}_{}.png", b.label());
        let title = format!(
            "{}: {} ({steps} steps, {} delivered)",
            b.label(),
            b.description(),
            t.deliveries
        );
        fig2_arena(&arena, t, &path_str(dir, &f), &title)?;
        out.push((format!("Fig. 2(a), {}: {}", arena_title(r), b.label()), f));
    }
    // Fig. 2(b): the observed (noisy) series of each of the six dimensions,
    // the first training trajectory of each behaviour, coloured by class.
    let dims = ["p_u", "p_v", "o1_u", "o1_v", "o2_u", "o2_v"];
    for (d, name) in dims.iter().enumerate() {
        let series: Vec<(String, Vec<f64>)> = Behavior::ALL
            .iter()
            .filter_map(|&b| data.train.iter().find(|t| t.behavior == b))
            .map(|t| {
                (
                    format!("{}: {}", t.behavior.label(), t.behavior.description()),
                    t.trajectory.states.column(d).iter().copied().collect(),
                )
            })
            .collect();
        let f = format!("fig2b_{tag}_{name}.png");
        dpmm_plot::lines(
            &path_str(dir, &f),
            &series,
            &format!("Observed {name} by class ({})", arena_title(r)),
            "time step",
            name,
        )?;
        out.push((format!("Fig. 2(b), {}: {name}", arena_title(r)), f));
    }
    // Fig. 3 / 4.
    for c in r.by_classes.iter().filter(|c| !c.ari.is_empty()) {
        let Method::Dpmm { scheme, .. } = c.method else {
            continue;
        };
        let m = c.method.name();
        let f = format!("fig3_{tag}_coclustering_{m}_{}classes.png", c.classes);
        let opts = HeatmapOptions {
            groups: Some(groups(c, per)),
            ..HeatmapOptions::default()
        };
        let title = format!(
            "{} classes, {} ({} runs, {tag})",
            c.classes,
            scheme_name(&scheme),
            c.ari.len()
        );
        dpmm_plot::heatmap(&path_str(dir, &f), &c.coclustering, &title, &opts)?;
        out.push((
            format!(
                "Fig. 3, {}: {} classes, {}",
                arena_title(r),
                c.classes,
                scheme_name(&scheme)
            ),
            f,
        ));
        let f = format!("fig4_{tag}_posterior_k_{m}_{}classes.png", c.classes);
        let bars: Vec<(i64, f64)> = c.posterior_k.iter().map(|(&k, &p)| (k as i64, p)).collect();
        let title = format!(
            "Posterior of K, {} classes, {} ({tag})",
            c.classes,
            scheme_name(&scheme)
        );
        dpmm_plot::histogram(
            &path_str(dir, &f),
            &bars,
            &title,
            "number of clusters K",
            "posterior frequency",
        )?;
        out.push((
            format!(
                "Fig. 4, {}: {} classes, {}",
                arena_title(r),
                c.classes,
                scheme_name(&scheme)
            ),
            f,
        ));
        if c.classes == 5 && !c.k_trace.is_empty() {
            let f = format!("trace_{tag}_k_{m}.png");
            let mut series = vec![("K".to_string(), c.k_trace.clone())];
            if !c.lambda_trace.is_empty() {
                series.push(("lambda".to_string(), c.lambda_trace.clone()));
            }
            dpmm_plot::lines(
                &path_str(dir, &f),
                &series,
                &format!("Kept draws, run 0, {} ({tag})", scheme_name(&scheme)),
                "kept sweep",
                "value",
            )?;
            out.push((
                format!(
                    "Trace of K and lambda, {}, {}",
                    arena_title(r),
                    scheme_name(&scheme)
                ),
                f,
            ));
        }
    }
    // Fig. 5: co-clustering by method and length (EM: soft and hard).
    for c in r.by_length.iter().filter(|c| !c.ari.is_empty()) {
        let opts = HeatmapOptions {
            groups: Some(groups(c, per)),
            ..HeatmapOptions::default()
        };
        let mut mats = vec![("", &c.coclustering)];
        if let Some(h) = &c.coclustering_hard {
            mats[0].0 = " (E-step responsibilities)";
            mats.push((" (hard assignments)", h));
        }
        for (i, (what, m)) in mats.into_iter().enumerate() {
            let f = format!(
                "fig5_{tag}_coclustering_{}{}_{}steps.png",
                c.method.name(),
                if i == 1 { "-hard" } else { "" },
                c.steps
            );
            dpmm_plot::heatmap(
                &path_str(dir, &f),
                m,
                &format!("{}{what}, {} steps ({tag})", label(&c.method), c.steps),
                &opts,
            )?;
            out.push((
                format!(
                    "Fig. 5, {}: {}{what}, {} steps",
                    arena_title(r),
                    label(&c.method),
                    c.steps
                ),
                f,
            ));
        }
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
                    r.by_length
                        .iter()
                        .find(|c| c.method == *m && c.steps == l)
                        .map_or(0.0, f)
                });
                (label(m), v.collect())
            })
            .collect()
    };
    let f = format!("fig6_{tag}_rmse.png");
    dpmm_plot::grouped_bars(
        &path_str(dir, &f),
        &lengths,
        &series(&|c| c.mean_rmse()),
        &format!("Test RMSE (5 classes, {tag})"),
        "trajectory length (steps)",
        "RMSE",
    )?;
    out.push((format!("Fig. 6, {}: test RMSE", arena_title(r)), f));
    let f = format!("ari_{tag}.png");
    dpmm_plot::grouped_bars(
        &path_str(dir, &f),
        &lengths,
        &series(&|c| c.mean_ari().max(0.0)),
        &format!("Adjusted Rand index (5 classes, {tag})"),
        "trajectory length (steps)",
        "ARI",
    )?;
    out.push((
        format!("ARI of the point clustering, {}", arena_title(r)),
        f,
    ));
    Ok(out)
}

// ---------------------------------------------------------------- numbers

fn mean(v: &[f64]) -> f64 {
    v.iter().sum::<f64>() / v.len().max(1) as f64
}

/// `mean ± sd` over runs (just the mean for one run, `-` for none).
fn ms(v: &[f64], digits: usize) -> String {
    match v.len() {
        0 => "-".into(),
        1 => format!("{:.digits$}", v[0]),
        _ => format!("{:.digits$} ± {:.digits$}", mean(v), sd(v)),
    }
}

/// Pairs of classes that differ only by avoidance (0-based: 2/3 and 4/5).
fn ambiguous(a: usize, b: usize) -> bool {
    a != b && a.min(b) % 2 == 1 && a.max(b) == a.min(b) + 1
}

fn within(a: usize, b: usize) -> bool {
    a == b
}

fn other(a: usize, b: usize) -> bool {
    a != b && !ambiguous(a, b)
}

/// The cell of `results[s]` selected by `f`, in `by_length`.
fn find<'a>(r: &'a StudyResult, f: &dyn Fn(&Cell) -> bool) -> Option<&'a Cell> {
    r.by_length.iter().find(|c| f(c))
}

fn is_dpmm(c: &Cell, scheme: &NewClusterScheme) -> bool {
    matches!(c.method, Method::Dpmm { scheme: s, lambda: LambdaPrior::Gamma { .. } } if s == *scheme)
}

// ---------------------------------------------------------------- report

fn arenas_section(s: &mut String, results: &[StudyResult]) {
    let _ = writeln!(s, "## The arenas\n");
    let _ = writeln!(
        s,
        "Both arenas share every constant but the placement rule (see `dpmm::sim` for the dynamics): {:?} (the routed arena: route_prob = 0.9).\n",
        results[0].config.arena
    );
    let _ = writeln!(
        s,
        "Identifiability share: the share of 5-class training trajectories whose own behaviour's true coefficients fit them best (smallest residual sum of squares) among the five behaviours, mean ± sd over the runs' data sets. It bounds what any clustering can recover. The paper does not report it; an independent simulator of Section 5.1 with uniform placement gave 0.77 / 0.78 / 0.87 at 50 / 100 / 200 steps.\n"
    );
    let mut head = String::from("| steps | independent simulator (uniform) |");
    let mut rule = String::from("|---|---|");
    for r in results {
        let _ = write!(head, " {} |", arena_title(r));
        rule.push_str("---|");
    }
    let _ = writeln!(s, "{head}\n{rule}");
    for (i, &(t, _)) in results[0].identifiability.iter().enumerate() {
        let indep = match t {
            50 => "0.77",
            100 => "0.78",
            200 => "0.87",
            _ => "-",
        };
        let _ = write!(s, "| {t} | {indep} |");
        for r in results {
            let v = r
                .identifiability_runs
                .get(i)
                .map_or("-".into(), |(_, v)| ms(v, 3));
            let _ = write!(s, " {v} |");
        }
        let _ = writeln!(s);
    }
    let _ = writeln!(s);
}

/// Fig. 2: the paper's caption beside what our figures show, and how mixed
/// the raw trajectories are (raw k-means, told K, by length).
fn fig2_section(s: &mut String, results: &[StudyResult]) {
    let _ = writeln!(
        s,
        "## Fig. 2: the arena and the observed trajectories\n\nPaper: (a) \"The robot collects objects of interest while avoiding or ignoring other objects\"; (b) \"Noisy observed robot trajectories for each dimension [...] trajectories are mixed in observation space due to the dependency on the object and target location.\" Ours (files under Figures): (a) one panel per behaviour, the first training trajectory of run 0 at the shortest length: the robot's noise-free continuous path ({} controller updates per sampling interval), the sampled states on it, start, end, the base with its drop radius and every place each object occupied; (b) the observed series of each of the six dimensions, one trajectory per behaviour, coloured by behaviour. How mixed the raw trajectories are: the ARI of k-means on them (resampled to 50 points, told K = 5), mean ± sd over runs.\n",
        results[0].config.arena.substeps
    );
    let _ = writeln!(s, "| arena | steps | ARI of raw k-means |\n|---|---|---|");
    for r in results {
        for c in r.by_length.iter().filter(|c| c.method == Method::KMeansRaw) {
            let _ = writeln!(s, "| {} | {} | {} |", arena_tag(r), c.steps, ms(&c.ari, 2));
        }
    }
    let _ = writeln!(s);
}

fn fig34_section(s: &mut String, results: &[StudyResult]) {
    let c = &results[0].config;
    let _ = writeln!(
        s,
        "## Fig. 3 / 4: the DPMM for 2-5 classes ({} steps)\n",
        c.longest()
    );
    let _ = writeln!(
        s,
        "Paper: \"the DP usually finds the right number of clusters\" (Fig. 4: most of the posterior on the true K, some splits) and \"off diagonal blocks, specially for classes 2 and 3 and classes 4 and 5\" (Fig. 3). Ours, per arena (U = {}, R = {}): mean ± sd over runs of P(K = classes) and of the mean co-clustering inside a class, between the pairs 2/3 and 4/5 (\"ambiguous\"), and between other classes.\n",
        arena_title(&results[0]),
        results.get(1).map_or("-".into(), arena_title)
    );
    let _ = writeln!(
        s,
        "| scheme | classes | arena | mode of K | P(K = classes) | within class | ambiguous pairs 2/3, 4/5 | other pairs | ARI |\n|---|---|---|---|---|---|---|---|---|"
    );
    for (i, cell) in results[0].by_classes.iter().enumerate() {
        let scheme = if let Method::Dpmm { scheme, .. } = cell.method {
            scheme_name(&scheme)
        } else {
            "-"
        };
        for r in results {
            let Some(cell) = r.by_classes.get(i) else {
                continue;
            };
            let _ = writeln!(
                s,
                "| {scheme} | {} | {} | {} | {} | {} | {} | {} | {} |",
                cell.classes,
                arena_tag(r),
                cell.mode_k().map_or("-".into(), |k| k.to_string()),
                ms(&cell.p_k_true, 2),
                ms(&cell.block_summary(false, &within), 2),
                ms(&cell.block_summary(false, &ambiguous), 2),
                ms(&cell.block_summary(false, &other), 2),
                ms(&cell.ari, 2)
            );
        }
    }
    let _ = writeln!(s);
}

fn fig56_section(s: &mut String, results: &[StudyResult]) {
    let _ = writeln!(
        s,
        "## Fig. 5 / 6: methods by trajectory length (5 classes; EM, TRC and k-means told K = 5)\n"
    );
    let _ = writeln!(
        s,
        "Paper (Fig. 5): DPMM \"always able to recover the right number of clusters\", ambiguities between classes \"diminish for longer trajectories\"; EM \"not able to discriminate properly between similar behaviors\", \"fails to distinguish classes 2,3 and 4,5\", \"three dominating clusters instead of five\"; TRC: \"shorter trajectories make the estimated beta less stable\", at long lengths \"closer, but still not as good, as the EM\". (Fig. 6): RMSE lowest for the DPMM; \"for 200 time step trajectories, the EM algorithm is close to the DPMM, but it degrades\" at 50 and 100 steps. The paper's Fig. 6 values are not in the text; Table 1 gives RMSE 0.30 (DPMM) and 0.35 (EM) at 200 steps.\n"
    );
    let _ = writeln!(
        s,
        "Ours: mean ± sd over runs. EM's co-clustering is the paper's (footnote 1: `R R'` from the E-step responsibilities); the row \"sparse EM (hard)\" is the same fits' most-responsible assignments.\n"
    );
    let _ = writeln!(
        s,
        "| method | steps | arena | within class | ambiguous pairs 2/3, 4/5 | other pairs | ARI | test RMSE | mode of K |\n|---|---|---|---|---|---|---|---|---|"
    );
    for (i, cell) in results[0].by_length.iter().enumerate() {
        for hard in [false, true] {
            if hard && cell.blocks_hard.is_empty() {
                continue;
            }
            for r in results {
                let Some(cell) = r.by_length.get(i) else {
                    continue;
                };
                let name = if hard {
                    format!("{} (hard)", label(&cell.method))
                } else {
                    label(&cell.method)
                };
                let _ = writeln!(
                    s,
                    "| {name} | {} | {} | {} | {} | {} | {} | {} | {} |",
                    cell.steps,
                    arena_tag(r),
                    ms(&cell.block_summary(hard, &within), 2),
                    ms(&cell.block_summary(hard, &ambiguous), 2),
                    ms(&cell.block_summary(hard, &other), 2),
                    ms(&cell.ari, 2),
                    ms(&cell.rmse, 3),
                    cell.mode_k().map_or("-".into(), |k| k.to_string()),
                );
            }
        }
    }
    let _ = writeln!(s);
}

type PaperRow = (&'static str, [&'static str; 5], &'static str);

fn table_section(
    s: &mut String,
    results: &[StudyResult],
    table2: bool,
    paper: &[(&str, PaperRow, PaperRow)],
) {
    let _ = writeln!(
        s,
        "| method | row | c1 | c2 | c3 | c4 | c5 | RMSE | ARI | mean lambda |\n|---|---|---|---|---|---|---|---|---|---|"
    );
    let truth: Vec<String> = results[0]
        .truth
        .iter()
        .map(|b| format!("{:.2}", b.lp_norm(1)))
        .collect();
    let _ = writeln!(
        s,
        "| true (paper) | L1 | 15 | 13 | 10 | 13 | 10 | - | - | - |\n| true (ours) | L1 | {} | - | - | - |",
        truth.join(" | ")
    );
    let cells_of = |r: &StudyResult| -> Vec<Cell> {
        if table2 {
            r.table2.clone()
        } else {
            r.table1.clone()
        }
    };
    let first = cells_of(&results[0]);
    for (i, cell0) in first.iter().enumerate() {
        let name = label(&cell0.method);
        if let Some((_, l1, corr)) = paper.iter().find(|(m, _, _)| name.contains(m)) {
            let _ = writeln!(
                s,
                "| {name}: paper | {} | {} | {} | - | - |",
                l1.0,
                l1.1.join(" | "),
                l1.2
            );
            let _ = writeln!(s, "| | {} | {} | | | |", corr.0, corr.1.join(" | "));
        }
        for r in results {
            let cells = cells_of(r);
            let Some(cell) = cells.get(i) else { continue };
            let who = format!("{name}: ours, {}", arena_tag(r));
            if cell.ari.is_empty() {
                let e = cell.error.clone().unwrap_or_default();
                let _ = writeln!(s, "| {who} | failed: {e} | | | | | | | | |");
                continue;
            }
            let l1: Vec<String> = (0..5)
                .map(|k| ms(&cell.class_recovery_runs(k, false).0, 1))
                .collect();
            let co: Vec<String> = (0..5)
                .map(|k| ms(&cell.class_recovery_runs(k, false).1, 2))
                .collect();
            let _ = writeln!(
                s,
                "| {who} | L1 | {} | {} | {} | {} |",
                l1.join(" | "),
                ms(&cell.rmse, 3),
                ms(&cell.ari, 2),
                ms(&cell.lambda_mean, 3)
            );
            let _ = writeln!(s, "| | corr | {} | | | |", co.join(" | "));
            if table2 {
                let l1b: Vec<String> = (0..5)
                    .map(|k| ms(&cell.class_recovery_runs(k, true).0, 1))
                    .collect();
                let cob: Vec<String> = (0..5)
                    .map(|k| ms(&cell.class_recovery_runs(k, true).1, 2))
                    .collect();
                let _ = writeln!(s, "| | L1 (12 base only) | {} | | | |", l1b.join(" | "));
                let _ = writeln!(s, "| | corr (12 base only) | {} | | | |", cob.join(" | "));
            }
        }
    }
    let _ = writeln!(s);
}

const TABLE1_PAPER: [(&str, PaperRow, PaperRow); 3] = [
    (
        "sparse EM",
        ("L1", ["15.1", "10.8", "10.7", "10.8", "10.8"], "0.35"),
        ("corr", ["1", "0.98", "0.99", "0.98", "0.99"], ""),
    ),
    (
        "lambda sampled",
        ("L1", ["15.4", "12.5", "11.0", "12.5", "10.6"], "0.30"),
        ("corr", ["0.99", "0.98", "0.99", "0.98", "0.99"], ""),
    ),
    (
        "lambda = 0)",
        ("L1", ["15.56", "49.3", "352.4", "182.2", "10.7"], "0.33"),
        ("corr", ["0.99", "0.38", "0.22", "-0.08", "0.99"], ""),
    ),
];

const TABLE2_PAPER: [(&str, PaperRow, PaperRow); 3] = [
    (
        "lambda sampled",
        ("L1", ["18.4", "15.4", "12.8", "14.9", "13.3"], "0.30"),
        ("corr", ["0.99", "0.98", "0.99", "0.98", "0.99"], ""),
    ),
    (
        "lambda = 0.01",
        ("L1", ["125", "92.3", "105", "101", "90.2"], "0.31"),
        ("corr", ["0.42", "0.47", "0.38", "0.42", "0.51"], ""),
    ),
    (
        "lambda = 0)",
        ("L1", ["606", "644", "603", "646", "514"], "0.35"),
        ("corr", ["0.07", "0.07", "0.06", "0.06", "0.06"], ""),
    ),
];

/// One checkable claim of the paper against our numbers in one arena.
fn claim(s: &mut String, what: &str, ours: String, holds: Option<bool>) {
    let verdict = match holds {
        Some(true) => "agrees",
        Some(false) => "**differs**",
        None => "not measured",
    };
    let _ = writeln!(s, "| {what} | {ours} | {verdict} |");
}

fn claims_section(s: &mut String, results: &[StudyResult]) {
    let _ = writeln!(s, "## Where we differ from the paper\n");
    let _ = writeln!(
        s,
        "### The paper's claims, checked against our numbers\n\nEach line is computed from the tables above (means over runs; exact auxiliary scheme unless said otherwise); \"agrees\" or \"differs\" is the plain comparison stated in the claim, without a significance test (see the spreads above).\n"
    );
    let exact = NewClusterScheme::ExactAuxiliary { m_aux: 3 };
    for r in results {
        let _ = writeln!(
            s,
            "**{}**\n\n| paper's claim | ours | verdict |\n|---|---|---|",
            arena_title(r)
        );
        let lengths = &r.config.lengths;
        let (short, long) = (
            lengths.iter().copied().min().unwrap_or(50),
            lengths.iter().copied().max().unwrap_or(200),
        );
        let scheme = if r.config.schemes.contains(&exact) {
            exact
        } else {
            r.config.schemes[0]
        };
        // Fig. 4.
        let modes: Vec<String> = r
            .by_classes
            .iter()
            .filter(|c| matches!(c.method, Method::Dpmm { scheme: s, .. } if s == scheme))
            .map(|c| {
                format!(
                    "{}: mode {}",
                    c.classes,
                    c.mode_k().map_or("-".into(), |k| k.to_string())
                )
            })
            .collect();
        let right = r
            .by_classes
            .iter()
            .filter(|c| matches!(c.method, Method::Dpmm { scheme: s, .. } if s == scheme))
            .all(|c| c.mode_k() == Some(c.classes));
        claim(
            s,
            "Fig. 4: the posterior mode of K is the true number of classes (2-5)",
            modes.join(", "),
            Some(right),
        );
        let dp = |t: usize| find(r, &|c| is_dpmm(c, &scheme) && c.steps == t);
        let em = |t: usize| find(r, &|c| c.method == Method::Em && c.steps == t);
        let trc = |t: usize| find(r, &|c| c.method == Method::Trc && c.steps == t);
        let amb = |c: Option<&Cell>| c.map(|c| mean(&c.block_summary(false, &ambiguous)));
        let oth = |c: Option<&Cell>| c.map(|c| mean(&c.block_summary(false, &other)));
        let ari = |c: Option<&Cell>| c.map(|c| c.mean_ari());
        let rmse = |c: Option<&Cell>| c.map(|c| c.mean_rmse());
        let f = |v: Option<f64>| v.map_or("-".into(), |x| format!("{x:.2}"));
        let f3 = |v: Option<f64>| v.map_or("-".into(), |x| format!("{x:.3}"));
        let both = |a: Option<f64>, b: Option<f64>, p: &dyn Fn(f64, f64) -> bool| {
            a.zip(b).map(|(a, b)| p(a, b))
        };
        claim(
            s,
            &format!(
                "Fig. 3/5: DPMM off-diagonal blocks mainly between 2/3 and 4/5 ({long} steps)"
            ),
            format!(
                "ambiguous {} vs other {}",
                f(amb(dp(long))),
                f(oth(dp(long)))
            ),
            both(amb(dp(long)), oth(dp(long)), &|a, o| a > o + 0.01),
        );
        claim(
            s,
            &format!("Fig. 5: DPMM ambiguities diminish with length ({short} -> {long} steps)"),
            format!("ambiguous {} -> {}", f(amb(dp(short))), f(amb(dp(long)))),
            both(amb(dp(short)), amb(dp(long)), &|a, b| a > b),
        );
        claim(
            s,
            &format!("Fig. 5: EM, told K, confuses 2/3 and 4/5 more than the DPMM ({long} steps)"),
            format!(
                "EM ambiguous {} vs DPMM {}",
                f(amb(em(long))),
                f(amb(dp(long)))
            ),
            both(amb(em(long)), amb(dp(long)), &|e, d| e > d),
        );
        let em_dom: Option<usize> = em(long).map(|c| {
            // Clusters holding at least 10% of the trajectories in the hard EM fit
            // of the averaged co-clustering: count distinct dominant blocks.
            let b = &c.blocks_hard;
            let n = b.first().map_or(0, |m| m.nrows());
            let merged = (0..n)
                .filter(|&a| {
                    (a + 1..n).any(|x| mean(&b.iter().map(|m| m[(a, x)]).collect::<Vec<_>>()) > 0.5)
                })
                .count();
            n - merged
        });
        claim(
            s,
            &format!(
                "Fig. 5: EM ends with about three dominating clusters instead of five ({long} steps)"
            ),
            format!(
                "about {} distinct groups in EM's hard assignments (classes merged when they share a cluster in most runs)",
                em_dom.map_or("-".into(), |k| k.to_string())
            ),
            em_dom.map(|k| k <= 3),
        );
        claim(
            s,
            &format!("Fig. 5: TRC is worse on short trajectories (ARI {short} < {long} steps)"),
            format!("TRC ARI {} -> {}", f(ari(trc(short))), f(ari(trc(long)))),
            both(ari(trc(short)), ari(trc(long)), &|a, b| a < b),
        );
        claim(
            s,
            &format!("Fig. 5: at {long} steps TRC is still not as good as EM"),
            format!("ARI TRC {} vs EM {}", f(ari(trc(long))), f(ari(em(long)))),
            both(ari(trc(long)), ari(em(long)), &|t, e| t < e),
        );
        claim(
            s,
            &format!("Fig. 6: DPMM has a lower test RMSE than EM at {short} steps"),
            format!("DPMM {} vs EM {}", f3(rmse(dp(short))), f3(rmse(em(short)))),
            both(rmse(dp(short)), rmse(em(short)), &|d, e| d < e),
        );
        claim(
            s,
            &format!("Fig. 6: at {long} steps EM is close to the DPMM (within 0.01)"),
            format!("DPMM {} vs EM {}", f3(rmse(dp(long))), f3(rmse(em(long)))),
            both(rmse(dp(long)), rmse(em(long)), &|d, e| (d - e).abs() < 0.01),
        );
        let t1 = |pred: &dyn Fn(&Method) -> bool| r.table1.iter().find(|c| pred(&c.method));
        let sampled = t1(
            &|m| matches!(m, Method::Dpmm { scheme: s, lambda: LambdaPrior::Gamma { .. } } if *s == scheme),
        );
        let zero = t1(
            &|m| matches!(m, Method::Dpmm { scheme: s, lambda: LambdaPrior::Fixed(v) } if *s == scheme && *v == 0.0),
        );
        let l1_amb = |c: Option<&Cell>| {
            c.map(|c| {
                mean(
                    &(1..4)
                        .flat_map(|k| c.class_recovery_runs(k, false).0)
                        .collect::<Vec<_>>(),
                )
            })
        };
        claim(
            s,
            "Table 1: lambda = 0 inflates the L1 norms of classes 2-4 (paper: 49-352 vs 11-12.5)",
            format!(
                "mean L1 of classes 2-4: lambda = 0 {} vs sampled {}",
                f(l1_amb(zero)),
                f(l1_amb(sampled))
            ),
            both(l1_amb(zero), l1_amb(sampled), &|z, s| z > 1.5 * s),
        );
        let corr_all = |c: Option<&Cell>, base: bool| {
            c.map(|c| {
                mean(
                    &(0..5)
                        .flat_map(|k| c.class_recovery_runs(k, base).1)
                        .collect::<Vec<_>>(),
                )
            })
        };
        claim(
            s,
            "Table 1: with lambda sampled, corr(beta, beta_true) >= 0.98 for every class",
            format!("mean over classes {}", f(corr_all(sampled, false))),
            corr_all(sampled, false).map(|c| c >= 0.98),
        );
        let t2 = r.table2.iter().find(|c| {
            matches!(c.method, Method::Dpmm { scheme: s, lambda: LambdaPrior::Gamma { .. } } if s == scheme)
        });
        let t2 = t2.or_else(|| {
            r.table2.iter().find(|c| {
                matches!(
                    c.method,
                    Method::Dpmm {
                        lambda: LambdaPrior::Gamma { .. },
                        ..
                    }
                )
            })
        });
        claim(
            s,
            "Table 2: with 90 features and lambda sampled, corr >= 0.98 (over the 90 coefficients)",
            format!(
                "mean over classes {} (over the 12 base coefficients only: {})",
                f(corr_all(t2, false)),
                f(corr_all(t2, true))
            ),
            corr_all(t2, false).map(|c| c >= 0.98),
        );
        let _ = writeln!(s);
    }
    let _ = writeln!(
        s,
        "### Where our setup differs, and why\n\n\
- **Arena constants.** The paper gives no arena size, gains, bump rate, speed or pick-up radius; ours are in `dpmm::sim` (`ArenaConfig::paper`: 10 x 10 arena, base at the centre, speed {} per step, bump rate {}, avoidance bump {}, pick-up radius {}), with narrow bumps so that obstacle avoidance is local (\"a short and local maneuver\"). So our true coefficients have L1 norms {} where the paper's have 15 / 13 / 10 / 13 / 10: L1 norms are comparable only as ratios to the truth; correlations are scale-free.\n\
- **Placement.** The default arena places objects uniformly, as the paper says (\"reappeared in a random location\"). The routed arena is not in the paper; it is shown only as the contrast where every behaviour is identifiable.\n\
- **When an object reappears.** As the paper (\"every time an object was taken to the base it reappeared in a random location\"): at delivery (`Reappear::OnDelivery`). While carried it is observed where it was picked up, not at the robot (an object observed at the robot would make the noise of the robot's position leak into its distance features); the paper does not say. No behaviour's holding-mode coefficients use the carried object. Issue 4's arena moved it at the pick-up instead.\n\
- **Motion.** The paper's servoing controller is continuous (\"map each point of the 6D input space into the speed\"); ours integrates it with {} controller updates per sampling interval (`ArenaConfig::substeps`; pick-up and drop at the sampling instants, so the mode h is constant over an interval, as Eq. 2 has it), so the robot moves on a smooth path and Fig. 2 draws that path with the sampled states on it. The model (paper Eq. 2) is one explicit Euler step over the whole interval, so it is now only approximately right, as for any robot whose controller runs faster than it is observed: near a target or an obstacle the velocity changes within an interval (noise-free, the residual of the true coefficients is about 22% of the response's RMS). With one update per interval (`substeps = 1`, the arenas before this change, and `ArenaConfig::wide_routed`) Eq. 2 is exact. Checking the mode at every update instead would put two modes in one transition and leave the Euler model almost no fit (residual 68% of the RMS), so we do not. The paper gives neither its integration nor its speed; the robot still covers 0.5-1.4 units per interval (speed 0.5 plus the target's well), which keeps the test RMSE's noise floor at the paper's 0.30-0.35.\n\
- **Noise.** Observation noise N(0, 0.05 I_6) as the paper (variance 0.05), plus a small process noise (sd 0.05 per step) the paper does not mention, so no trajectory sits on an unstable equilibrium.\n\
- **Holding indicator.** Observed exactly, as a covariate (the paper's feature h).\n\
- **Priors.** lambda2 ~ Gamma(1, 0.1) (the paper does not give its prior; it reports lambda-hat = 0.15 and 0.28); sigma2 with the 1/sigma2 prior; the DP concentration as in `SparseDpmmConfig::default()`; one chain per run started from singletons (Algorithm 1).\n\
- **Sampler.** The paper's scheme (its approximate marginal, \"paper Laplace\") and our exact one are both run; the paper's sigma2 shape has an erratum (MATH.md section 4) which we correct in both.\n\
- **Per-class numbers.** The paper does not say how recovered clusters are matched to classes; we match Dahl's point clusters to classes by overlap, and a class left without a cluster is skipped in that run's mean.\n\
- **EM and TRC settings.** The paper gives none: EM uses lambda = 1, TRC a Lasso with l1 = 0.5, each with several restarts (`--quick`: 5, full: 10); \"multiple initializations\" in the paper.\n\
- **Table 2's correlation.** Over all 90 coefficients (the true ones padded with zeros), as we read \"the correlation with the original ones\"; the 12-base-only correlation is given beside it. 36 of the 78 products are identically zero (h (1 - h) = 0), which makes lambda = 0 improper there (those cells fail, reported as such).\n\
- **Why Table 2's correlation is below the paper's 0.98-0.99** (`dpmm-core/tests/study_table2.rs`, on one 200-step data set of this arena): not the sampler's clustering. Each base feature's column is reproduced by the other 89 with an uncentred R^2 of 0.96-0.995, so many coefficient vectors fit almost equally well. Given the true partition, the same Bayesian Lasso (the DPMM run on one true class at a time, one cluster found) reaches a mean correlation of only 0.36 over the 90 coefficients (0.60 over the 12 base ones); standardising the columns does not help (0.36 and 0.65), nor does a Lasso at any of the penalties tried (at most 0.42 over 90). With one controller update per interval (Eq. 2 exact, the arena before the continuous motion) these were 0.66 and 0.83: the products now also fit what the one-step Euler model misses within an interval, which the padded-zero truth counts against them. We found no reading of the paper's setup under which 0.98 follows, so the study is unchanged; the paper's features may be scaled or its products formed differently, which the text does not say.\n\
- **EM.** Our EM starts each restart from the fits of K distinct random trajectories and keeps the best penalised likelihood of 10 restarts; it does not get stuck with three dominating clusters as the paper's did, so it is a stronger baseline than the paper's.\n",
        results[0].config.arena.attract_dist,
        results[0].config.arena.bump_rate,
        results[0].config.arena.avoid_bump,
        results[0].config.arena.radius,
        results[0]
            .truth
            .iter()
            .map(|b| format!("{:.2}", b.lp_norm(1)))
            .collect::<Vec<_>>()
            .join(" / "),
        results[0].config.arena.substeps
    );
}

/// Seconds per run by group of cells (each run on one worker thread; on a
/// shared machine these include time waiting for a core).
fn timing_section(s: &mut String, results: &[StudyResult]) {
    let _ = writeln!(
        s,
        "\n## Timing\n\nWall seconds of one run on its worker thread, by group of cells (on a loaded machine this includes waiting for a core). The sum over runs bounds the CPU time of the study from above.\n\n| arena | group | runs | mean s per run | sum of s |\n|---|---|---|---|---|"
    );
    let mut grand = 0.0;
    for r in results {
        let t1_zero: Vec<Cell> = r
            .table1
            .iter()
            .filter(|c| {
                matches!(
                    c.method,
                    Method::Dpmm {
                        lambda: LambdaPrior::Fixed(_),
                        ..
                    }
                )
            })
            .cloned()
            .collect();
        let dp_len: Vec<Cell> = r
            .by_length
            .iter()
            .filter(|c| matches!(c.method, Method::Dpmm { .. }))
            .cloned()
            .collect();
        let base_len: Vec<Cell> = r
            .by_length
            .iter()
            .filter(|c| !matches!(c.method, Method::Dpmm { .. }))
            .cloned()
            .collect();
        let longest = r.config.longest();
        let fig34: Vec<Cell> = r
            .by_classes
            .iter()
            .filter(|c| !(c.classes == 5 && c.steps == longest))
            .cloned()
            .collect();
        let groups: [(&str, &[Cell]); 5] = [
            ("Fig. 3/4 DPMM, 2-4 classes", &fig34),
            ("Fig. 5/6 DPMM, 5 classes", &dp_len),
            ("Fig. 5/6 EM, TRC, k-means", &base_len),
            ("Table 1 DPMM lambda = 0", &t1_zero),
            ("Table 2 DPMM, 90 features", &r.table2),
        ];
        for (name, cells) in groups {
            let runs: usize = cells.iter().map(|c| c.ari.len()).sum();
            if runs == 0 {
                continue;
            }
            let total: f64 = cells.iter().map(|c| c.seconds * c.ari.len() as f64).sum();
            grand += total;
            let _ = writeln!(
                s,
                "| {} | {name} | {runs} | {:.2} | {total:.0} |",
                arena_tag(r),
                total / runs as f64
            );
        }
    }
    let _ = writeln!(s, "| all | | | | {grand:.0} |");
}

fn report(results: &[StudyResult], figures: &[(String, String)], quick: bool) -> String {
    let c = &results[0].config;
    let mut s = String::new();
    let _ = writeln!(s, "# Robot behaviours (paper Section 5.1), reproduced\n");
    let _ = writeln!(
        s,
        "Mode: **{}**. Seed {} (data of run r, c classes, T steps: `derive_seed(seed, [1, r, c, T])`; chains: `derive_seed(seed, [2, r, c, T, p, cell])`). \
         {} run(s) per cell; DPMM chains {} burn-in + {} kept sweeps ({} + {} with 90 features), one chain, initialised with singletons; \
         {} trajectories per behaviour for training and as many for testing. Wall time {:.1} s for everything ({} threads).\n",
        if quick { "quick" } else { "full" },
        c.seed,
        c.runs,
        c.burn_in,
        c.samples,
        c.sweeps_extended.0,
        c.sweeps_extended.1,
        c.per_behavior,
        results.iter().map(|r| r.seconds).fold(0.0, f64::max),
        threads()
    );
    if c.runs < 2 {
        let _ = writeln!(
            s,
            "With one run per cell there is no spread; the full study (`cargo run --release --example robot_behaviors`) runs 10.\n"
        );
    }
    arenas_section(&mut s, results);
    fig2_section(&mut s, results);
    fig34_section(&mut s, results);
    fig56_section(&mut s, results);
    let _ = writeln!(
        s,
        "## Table 1: 12 features, 5 classes, {} steps\n\nPaper rows, then ours (mean ± sd over runs; classes matched to Dahl point clusters by overlap).\n",
        c.longest()
    );
    table_section(&mut s, results, false, &TABLE1_PAPER);
    let _ = writeln!(
        s,
        "## Table 2: 90 features (12 + 78 products), 5 classes, {} steps\n\nPaper: lambda-hat = 0.28 for the sampled row. Ours: the correlation over all 90 coefficients (true ones padded with zeros) and, below it, over the 12 base coefficients only.\n",
        c.longest()
    );
    let t2: Vec<StudyResult> = results
        .iter()
        .filter(|r| !r.table2.is_empty())
        .cloned()
        .collect();
    if t2.is_empty() {
        let _ = writeln!(s, "(not run)\n");
    } else {
        table_section(&mut s, &t2, true, &TABLE2_PAPER);
    }
    claims_section(&mut s, results);
    let failed: Vec<(String, &Cell)> = results
        .iter()
        .flat_map(|r| {
            r.by_classes
                .iter()
                .chain(&r.by_length)
                .chain(&r.table1)
                .chain(&r.table2)
                .filter(|c| c.error.is_some())
                .map(move |c| (arena_tag(r).to_string(), c))
        })
        .collect();
    if !failed.is_empty() {
        let _ = writeln!(s, "\n## Runs that failed\n");
        for (tag, c) in failed {
            let _ = writeln!(
                s,
                "- {tag}: {} ({} classes, {} steps, {} features): {}",
                label(&c.method),
                c.classes,
                c.steps,
                c.features.len(),
                c.error.clone().unwrap_or_default()
            );
        }
    }
    timing_section(&mut s, results);
    let _ = writeln!(s, "\n## Figures\n");
    for (title, f) in figures {
        let _ = writeln!(s, "- {title}: ![]({f})");
    }
    s
}

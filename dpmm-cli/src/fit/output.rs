//! The files `dpmm fit` writes when its chains stop: `draws.csv`,
//! `coclustering.csv`, `summary.json`, `model.json` and the plots.
//!
//! Everything is computed from the per-chain files (up to each chain's last
//! checkpoint), so a fresh run, a resumed one and an interrupted one are
//! summarised the same way.
//!
//! Nothing here is quadratic in the number of trajectories `m`: the point
//! clustering is SALSO's ([`dpmm::summary::salso`], no `m x m` matrix), the
//! co-clustering matrix is written only for `m <=` [`COCLUSTERING_MAX`], and
//! its heatmap is drawn from a subsample sorted by the point clustering. The
//! summary says in a `notes` line what was skipped or subsampled.

use super::Timer;
use super::data::{Loaded, Transform};
use super::lossless;
use super::runner::{self, Columns};
use super::settings::RunSettings;
use crate::error::{CliError, CliResult};
use dpmm::sparse::SparseDpmm;
use dpmm::summary;
use nalgebra::DMatrix;
use serde_json::{Map, Value, json};
use std::io::{Read, Write};
use std::path::Path;

/// Largest number of trajectories whose `m x m` co-clustering matrix is
/// written to `coclustering.csv` (about 60 MB of text at this size).
pub const COCLUSTERING_MAX: usize = 3000;

/// Trajectories (a sorted, evenly spaced subsample) in `coclustering.png`.
pub const HEATMAP_MAX: usize = 600;

/// Largest number of draws saved in `model.json` for `dpmm predict`.
const PREDICTIVE_DRAWS: usize = 100;

/// What [`finish`] needs.
pub struct Finish<'a> {
    /// Run directory.
    pub dir: &'a Path,
    /// Settings.
    pub settings: &'a RunSettings,
    /// The sampler (for the data and scalar names).
    pub model: &'a SparseDpmm,
    /// The loaded input.
    pub loaded: &'a Loaded,
    /// How the input was turned into linear systems.
    pub transform: &'a Transform,
    /// Whether every chain ran all its sweeps.
    pub completed: bool,
    /// Whether this invocation resumed a run.
    pub resumed: bool,
    /// Wall time of the phases so far; the summary reports them all.
    pub timer: &'a mut Timer,
    /// Whether to stop (Ctrl-C after sampling), checked between steps.
    pub stop: &'a dyn Fn() -> bool,
    /// No progress output.
    pub quiet: bool,
}

/// The kept draws of all chains, read back from the chain files.
pub struct Draws {
    /// Scalar column names.
    pub names: Vec<String>,
    /// `scalars[chain][column][draw]`.
    pub scalars: Vec<Vec<Vec<f64>>>,
    /// Labels of every draw, chain-major.
    pub labels: Vec<Vec<usize>>,
    /// Chain of every draw.
    pub chain_of: Vec<usize>,
    /// Coefficients of every draw (`K x p`, row-major), chain-major.
    pub coefficients: Vec<(usize, usize, Vec<f64>)>,
}

/// Read the chains' files, each up to its last checkpoint.
pub fn read_draws(dir: &Path, chains: usize, columns: &Columns) -> CliResult<Draws> {
    let ns = columns.names.len();
    let mut d = Draws {
        names: columns.names.clone(),
        scalars: Vec::new(),
        labels: Vec::new(),
        chain_of: Vec::new(),
        coefficients: Vec::new(),
    };
    for c in 0..chains {
        let ck = runner::read_checkpoint(dir, c)?
            .ok_or_else(|| CliError::io(dir, format!("chain {} has no checkpoint", c + 1)))?;
        let (csv_path, coef_path, _) = runner::chain_paths(dir, c);
        runner::check_against_files(&ck, c, usize::MAX, &csv_path, &coef_path)?;
        let mut bytes = Vec::new();
        std::fs::File::open(&csv_path)
            .and_then(|f| f.take(ck.csv_len).read_to_end(&mut bytes))
            .map_err(|e| CliError::io(&csv_path, e))?;
        let mut rdr = csv::ReaderBuilder::new()
            .has_headers(true)
            .from_reader(&bytes[..]);
        let mut cols = vec![Vec::with_capacity(ck.kept); ns];
        let mut rec = csv::ByteRecord::new();
        let bad = |what: &str| CliError::io(&csv_path, format!("corrupt draws file: {what}"));
        while rdr
            .read_byte_record(&mut rec)
            .map_err(|e| bad(&e.to_string()))?
        {
            if rec.len() != 3 + ns + columns.m {
                return Err(bad("a row has the wrong number of fields"));
            }
            for (j, col) in cols.iter_mut().enumerate() {
                let v = std::str::from_utf8(&rec[3 + j])
                    .ok()
                    .and_then(|s| s.parse::<f64>().ok())
                    .ok_or_else(|| bad("scalar"))?;
                col.push(v);
            }
            let labels = (3 + ns..rec.len())
                .map(|j| {
                    std::str::from_utf8(&rec[j])
                        .ok()
                        .and_then(|s| s.parse::<usize>().ok())
                        .filter(|&l| l < columns.m.max(1))
                        .ok_or_else(|| bad("label"))
                })
                .collect::<CliResult<Vec<usize>>>()?;
            d.labels.push(labels);
            d.chain_of.push(c);
        }
        d.scalars.push(cols);
        let mut coef = Vec::new();
        std::fs::File::open(&coef_path)
            .and_then(|f| f.take(ck.coef_len).read_to_end(&mut coef))
            .map_err(|e| CliError::io(&coef_path, e))?;
        d.coefficients
            .extend(runner::decode_coefficient_bytes(&coef, &coef_path)?);
    }
    Ok(d)
}

/// Write `draws.csv`: the header, then every chain's rows up to its
/// checkpoint, copied file to file (never all in memory).
fn write_draws_csv(dir: &Path, chains: usize, columns: &Columns) -> CliResult<()> {
    let path = dir.join("draws.csv");
    let tmp = path.with_extension("tmp");
    let io = |e: std::io::Error| CliError::io(&tmp, e);
    let mut out = std::io::BufWriter::new(std::fs::File::create(&tmp).map_err(io)?);
    let header = columns.header();
    out.write_all(header.as_bytes()).map_err(io)?;
    for c in 0..chains {
        let ck = runner::read_checkpoint(dir, c)?
            .ok_or_else(|| CliError::io(dir, format!("chain {} has no checkpoint", c + 1)))?;
        let (csv_path, _, _) = runner::chain_paths(dir, c);
        let mut f = std::io::BufReader::new(
            std::fs::File::open(&csv_path).map_err(|e| CliError::io(&csv_path, e))?,
        );
        let mut first = Vec::new();
        std::io::BufRead::read_until(&mut f, b'\n', &mut first)
            .map_err(|e| CliError::io(&csv_path, e))?;
        let rest = ck.csv_len.saturating_sub(first.len() as u64);
        std::io::copy(&mut f.take(rest), &mut out).map_err(io)?;
    }
    out.flush().map_err(io)?;
    drop(out);
    std::fs::rename(&tmp, &path).map_err(|e| CliError::io(&path, e))
}

/// The point clustering and a description of how it was found.
struct Point {
    /// Labels, cluster 0 the largest.
    labels: Vec<usize>,
    /// The `point_clustering` fields besides the labels.
    about: Map<String, Value>,
}

/// SALSO's estimate under the VI loss; if SALSO cannot run (a draw with
/// more clusters than it labels), the last draw, with a note.
fn point_estimate(
    draws: &Draws,
    seed: u64,
    notes: &mut Vec<String>,
    progress: &mut dyn FnMut(u32, u32),
) -> Point {
    let opts = summary::SalsoOptions {
        seed,
        ..summary::SalsoOptions::default()
    };
    match summary::salso_with_progress(&draws.labels, &opts, progress) {
        Ok(est) => {
            let mut about = Map::new();
            about.insert(
                "method".into(),
                json!("SALSO (Dahl, Johnson & Mueller 2022; dahl-salso crate): minimises the posterior expected variation of information over all partitions"),
            );
            about.insert(
                "expected_vi_bits".into(),
                lossless::value(est.expected_loss),
            );
            about.insert("draws_used".into(), json!(est.draws_used));
            about.insert("runs".into(), json!(est.runs));
            if est.draws_used < draws.labels.len() {
                notes.push(format!(
                    "point clustering: SALSO used {} evenly spaced draws of {}",
                    est.draws_used,
                    draws.labels.len()
                ));
            }
            if est.runs < opts.runs {
                notes.push(format!(
                    "point clustering: SALSO ran {} greedy searches (of at most {}) to bound its time at {} trajectories",
                    est.runs,
                    opts.runs,
                    draws.labels.first().map_or(0, Vec::len)
                ));
            }
            Point {
                labels: sorted_by_size(&est.labels),
                about,
            }
        }
        Err(e) => {
            notes.push(format!(
                "point clustering: SALSO could not run ({e}); the last draw is reported"
            ));
            let mut about = Map::new();
            about.insert("method".into(), json!("last draw (SALSO could not run)"));
            Point {
                labels: sorted_by_size(draws.labels.last().map_or(&[][..], Vec::as_slice)),
                about,
            }
        }
    }
}

/// The co-clustering matrix of `items` (indices into the trajectories):
/// the share of draws in which two of them share a cluster. `O(S k^2)` for
/// `k` items.
fn coclustering_of(draws: &Draws, items: &[usize]) -> DMatrix<f64> {
    let k = items.len();
    let mut p = DMatrix::zeros(k, k);
    let mut lab = vec![0usize; k];
    for d in &draws.labels {
        for (a, &i) in items.iter().enumerate() {
            lab[a] = d[i];
        }
        for b in 0..k {
            for a in b..k {
                if lab[a] == lab[b] {
                    p[(a, b)] += 1.0;
                }
            }
        }
    }
    let s = draws.labels.len().max(1) as f64;
    for b in 0..k {
        for a in b..k {
            let v = p[(a, b)] / s;
            p[(a, b)] = v;
            p[(b, a)] = v;
        }
    }
    p
}

/// A minimal summary: the run is not summarised (yet).
fn placeholder_summary(f: &Finish<'_>, kept: usize, note: &str) -> CliResult<()> {
    let mut summary = json!({
        "completed": false,
        "kept_draws": kept,
        "note": note,
        "settings": f.settings,
    });
    stamp(&mut summary, f.timer);
    write_json(&f.dir.join("summary.json"), &summary)
}

/// The phases' wall times, and the total of this invocation.
fn timing(t: &Timer) -> Value {
    let mut m = Map::new();
    for (name, secs) in &t.phases {
        m.insert(format!("{name}_seconds"), json!(secs));
    }
    m.insert("total_seconds".into(), json!(t.total()));
    Value::Object(m)
}

/// Set the summary's `timing` and `wall_time_seconds` (one clock reading).
fn stamp(summary: &mut Value, t: &Timer) {
    let timing = timing(t);
    summary["wall_time_seconds"] = timing["total_seconds"].clone();
    summary["timing"] = timing;
}

/// Write every output file. Returns `false` if stopped by Ctrl-C after
/// sampling (then `summary.json` says so, and `--resume` writes the rest).
pub fn finish(f: &mut Finish<'_>) -> CliResult<bool> {
    const STEPS: u64 = 6;
    let bar = crate::progress::Phase::new("summaries", STEPS, "steps", f.quiet);
    let columns = Columns::new(f.model, f.loaded.names.len());
    let draws = read_draws(f.dir, f.settings.chains, &columns)?;
    bar.set(1);
    let m = f.loaded.names.len();
    write_draws_csv(f.dir, f.settings.chains, &columns)?;
    bar.set(2);
    let interrupted = "interrupted after sampling, before the summaries were written; `dpmm fit --resume` writes them";
    if (f.stop)() {
        placeholder_summary(f, draws.labels.len(), interrupted)?;
        return Ok(false);
    }

    if draws.labels.is_empty() {
        bar.finish();
        f.timer.mark("summaries");
        let mut summary = json!({
            "completed": f.completed,
            "kept_draws": 0,
            "note": "no draws kept yet (interrupted during burn-in); resume with `dpmm fit --resume`",
            "settings": f.settings,
        });
        stamp(&mut summary, f.timer);
        write_json(&f.dir.join("summary.json"), &summary)?;
        return Ok(true);
    }

    let mut notes: Vec<String> = Vec::new();
    // SALSO's greedy searches are steps of the summaries' bar: 2 done, then
    // one per search, then 3 more (co-clustering, summary, model).
    let salso_steps = std::cell::Cell::new(1u64);
    let point = point_estimate(&draws, f.settings.seed, &mut notes, &mut |done, runs| {
        if done == 0 {
            salso_steps.set(u64::from(runs).max(1));
            bar.set_total(STEPS - 1 + salso_steps.get());
        }
        bar.set(2 + u64::from(done));
    });
    let salso_steps = salso_steps.get();
    bar.set(2 + salso_steps);
    if (f.stop)() {
        placeholder_summary(f, draws.labels.len(), interrupted)?;
        return Ok(false);
    }
    let point_labels = &point.labels;
    let k_point = point_labels.iter().max().map_or(0, |&l| l + 1);
    let mut members: Vec<Vec<usize>> = vec![Vec::new(); k_point];
    for (i, &l) in point_labels.iter().enumerate() {
        members[l].push(i);
    }
    let cocl_path = f.dir.join("coclustering.csv");
    if m <= COCLUSTERING_MAX {
        let all: Vec<usize> = (0..m).collect();
        let cocl = coclustering_of(&draws, &all);
        write_coclustering(&cocl_path, &f.loaded.names, &cocl)?;
    } else {
        // A stale matrix of an earlier run in this directory would mislead.
        let _ = std::fs::remove_file(&cocl_path);
        notes.push(format!(
            "coclustering.csv not written: {m} trajectories is more than {COCLUSTERING_MAX} (the matrix has m x m entries)"
        ));
    }
    bar.set(3 + salso_steps);
    if (f.stop)() {
        placeholder_summary(f, draws.labels.len(), interrupted)?;
        return Ok(false);
    }

    let mut summary = summary_json(f, &draws, point_labels, &members, point.about)?;
    let model = model_json(f, &draws, point_labels, &members, &summary);
    write_json(&f.dir.join("model.json"), &model)?;
    bar.finish();
    f.timer.mark("summaries");
    if f.settings.plots && !(f.stop)() {
        let betas: Vec<nalgebra::DVector<f64>> = summary["clusters"]
            .as_array()
            .map(|cs| {
                cs.iter()
                    .map(|c| {
                        let v: Vec<f64> = c["coefficients"]["mean"]
                            .as_array()
                            .map(|a| {
                                a.iter()
                                    .map(|x| {
                                        serde_json::from_value::<lossless::Lossless>(x.clone())
                                            .map_or(f64::NAN, |l| l.0)
                                    })
                                    .collect()
                            })
                            .unwrap_or_default();
                        nalgebra::DVector::from_vec(v)
                    })
                    .collect()
            })
            .unwrap_or_default();
        let sample = heatmap_sample(point_labels, HEATMAP_MAX);
        if sample.len() < m {
            notes.push(format!(
                "coclustering.png shows {} of {m} trajectories (evenly spaced in the order of the point clustering)",
                sample.len()
            ));
        }
        let cocl = coclustering_of(&draws, &sample);
        let plots = crate::plots::Plots {
            fit: f,
            draws: &draws,
            cocl_items: &sample,
            cocl: &cocl,
            point: point_labels,
            betas: &betas,
        };
        let (warnings, plot_notes) = plots.draw_all(f.stop);
        for warning in warnings {
            eprintln!("warning: {warning}");
        }
        notes.extend(plot_notes);
        if (f.stop)() {
            placeholder_summary(f, draws.labels.len(), interrupted)?;
            return Ok(false);
        }
        f.timer.mark("plots");
    }
    summary["notes"] = json!(notes);
    stamp(&mut summary, f.timer);
    write_json(&f.dir.join("summary.json"), &summary)?;
    Ok(true)
}

/// Up to `max` trajectories, evenly spaced in the order of the point
/// clustering (each cluster keeps its share), sorted by it.
fn heatmap_sample(point: &[usize], max: usize) -> Vec<usize> {
    let mut order: Vec<usize> = (0..point.len()).collect();
    order.sort_by_key(|&i| (point[i], i));
    if order.len() <= max {
        return order;
    }
    let n = order.len();
    (0..max).map(|t| order[t * n / max]).collect()
}

/// Relabel so cluster 0 is the largest, ties by first appearance. `O(m)`.
fn sorted_by_size(labels: &[usize]) -> Vec<usize> {
    let can = summary::canonical(labels);
    let k = can.iter().max().map_or(0, |&l| l + 1);
    let mut count = vec![0usize; k];
    for &l in &can {
        count[l] += 1;
    }
    let mut sizes: Vec<(usize, usize)> = count.into_iter().zip(0..k).collect();
    sizes.sort_by(|a, b| b.0.cmp(&a.0).then(a.1.cmp(&b.1)));
    let mut rank = vec![0; k];
    for (r, &(_, l)) in sizes.iter().enumerate() {
        rank[l] = r;
    }
    can.into_iter().map(|l| rank[l]).collect()
}

/// For draw `labels`, the draw label holding most members of each point cluster.
fn matched(labels: &[usize], members: &[Vec<usize>]) -> Vec<usize> {
    members
        .iter()
        .map(|mem| {
            let mut counts = std::collections::HashMap::new();
            for &i in mem {
                *counts.entry(labels[i]).or_insert(0usize) += 1;
            }
            counts
                .into_iter()
                .max_by(|a, b| a.1.cmp(&b.1).then(b.0.cmp(&a.0)))
                .map_or(0, |x| x.0)
        })
        .collect()
}

fn write_json(path: &Path, v: &Value) -> CliResult<()> {
    let bytes = serde_json::to_vec_pretty(v).map_err(|e| CliError::io(path, e))?;
    runner::write_atomic(path, &bytes)
}

fn write_coclustering(path: &Path, names: &[String], p: &DMatrix<f64>) -> CliResult<()> {
    let m = names.len();
    let mut w = Vec::with_capacity(m * m * 6);
    let io = |e| CliError::io(path, e);
    write!(w, "trajectory").map_err(io)?;
    for n in names {
        write!(w, ",{}", crate::input::csv_field(n)).map_err(io)?;
    }
    writeln!(w).map_err(io)?;
    for (i, n) in names.iter().enumerate() {
        write!(w, "{}", crate::input::csv_field(n)).map_err(io)?;
        for j in 0..m {
            write!(w, ",{:?}", p[(i, j)]).map_err(io)?;
        }
        writeln!(w).map_err(io)?;
    }
    runner::write_atomic(path, &w)
}

fn summary_json(
    f: &Finish<'_>,
    d: &Draws,
    point: &[usize],
    members: &[Vec<usize>],
    about: Map<String, Value>,
) -> CliResult<Value> {
    let names = &f.loaded.names;
    let total = d.labels.len() as f64;
    let k_idx = d.names.iter().position(|n| n == "K");
    let mut k_counts = std::collections::BTreeMap::<usize, usize>::new();
    for lab in &d.labels {
        let k = lab.iter().max().map_or(0, |&l| l + 1);
        *k_counts.entry(k).or_insert(0) += 1;
    }
    let _ = k_idx;
    let posterior_k: Map<String, Value> = k_counts
        .iter()
        .map(|(k, c)| (k.to_string(), json!(*c as f64 / total)))
        .collect();

    // Per point cluster: mean and sd of the matched draw cluster's coefficients.
    let p = f.loaded.feature_names.len();
    let kp = members.len();
    let mut sum = vec![0.0; kp * p];
    let mut sum2 = vec![0.0; kp * p];
    for (lab, (kd, pd, vals)) in d.labels.iter().zip(&d.coefficients) {
        if *pd != p {
            continue;
        }
        for (k, &l) in matched(lab, members).iter().enumerate() {
            if l < *kd {
                for j in 0..p {
                    let v = vals[l * p + j];
                    sum[k * p + j] += v;
                    sum2[k * p + j] += v * v;
                }
            }
        }
    }
    let s = d.coefficients.len().max(1) as f64;
    let clusters: Vec<Value> = members
        .iter()
        .enumerate()
        .map(|(k, mem)| {
            let mean: Vec<f64> = (0..p).map(|j| sum[k * p + j] / s).collect();
            let sd: Vec<f64> = (0..p)
                .map(|j| (sum2[k * p + j] / s - mean[j] * mean[j]).max(0.0).sqrt())
                .collect();
            let selected: Vec<bool> = (0..p).map(|j| mean[j].abs() > 1.96 * sd[j]).collect();
            json!({
                "label": k,
                "size": mem.len(),
                "members": mem.iter().map(|&i| names[i].clone()).collect::<Vec<_>>(),
                "coefficients": {
                    "mean": lossless::values(&mean),
                    "sd": lossless::values(&sd),
                    "selected": selected,
                    "n_selected": selected.iter().filter(|&&b| b).count(),
                },
            })
        })
        .collect();

    let mut means = Map::new();
    let mut diagnostics = Map::new();
    for (j, name) in d.names.iter().enumerate() {
        let per_chain: Vec<&[f64]> = d.scalars.iter().map(|c| c[j].as_slice()).collect();
        let all: Vec<f64> = per_chain.iter().flat_map(|c| c.iter().copied()).collect();
        means.insert(
            name.clone(),
            lossless::value(all.iter().sum::<f64>() / all.len() as f64),
        );
        let finite = |r: dpmm::Result<f64>| r.ok().filter(|v| v.is_finite());
        diagnostics.insert(
            name.clone(),
            json!({
                "split_rhat": finite(summary::split_rhat(&per_chain)),
                "ess_bulk": finite(summary::ess_bulk(&per_chain)),
            }),
        );
    }
    let point_map: Map<String, Value> = names
        .iter()
        .zip(point)
        .map(|(n, &l)| (n.clone(), json!(l)))
        .collect();
    let ari = match &f.settings.labels {
        Some(path) => {
            let truth = super::data::labels_for(path, names)?;
            Some(
                summary::adjusted_rand_index(point, &truth)
                    .map_err(|e| CliError::library("adjusted Rand index", e))?,
            )
        }
        None => None,
    };
    let mut point_clustering = about;
    point_clustering.insert("n_clusters".into(), json!(members.len()));
    point_clustering.insert("labels".into(), Value::Object(point_map));
    Ok(json!({
        "completed": f.completed,
        "resumed": f.resumed,
        "input": f.settings.input,
        "format": f.settings.format,
        "n_trajectories": names.len(),
        "n_features": p,
        "n_rows": f.model.data().systems().iter().map(|s| s.n_rows()).sum::<usize>(),
        "feature_names": f.loaded.feature_names,
        "trajectories": names,
        "normalization": f.transform.normalization,
        "kept_draws": d.labels.len(),
        "kept_draws_per_chain": d.scalars.iter().map(|c| c.first().map_or(0, Vec::len)).collect::<Vec<_>>(),
        "posterior_k": posterior_k,
        "k_mode": k_counts.iter().max_by_key(|x| x.1).map(|x| *x.0),
        "point_clustering": point_clustering,
        "ari_vs_labels": ari,
        "clusters": clusters,
        "posterior_means": means,
        "diagnostics": diagnostics,
        "settings": f.settings,
        "seed": f.settings.seed,
        // Filled in when the last file is written: the whole invocation.
        "wall_time_seconds": Value::Null,
    }))
}

fn model_json(
    f: &Finish<'_>,
    d: &Draws,
    point: &[usize],
    members: &[Vec<usize>],
    summary: &Value,
) -> Value {
    let _ = point;
    let p = f.loaded.feature_names.len();
    let sigma2_col = d.names.iter().position(|n| n == "sigma2");
    let sigma2_of = |i: usize| -> Option<f64> {
        let c = d.chain_of[i];
        let within = d.chain_of[..i].iter().filter(|&&x| x == c).count();
        sigma2_col.map(|j| d.scalars[c][j][within])
    };
    let n = d.labels.len();
    let step = n.div_ceil(PREDICTIVE_DRAWS).max(1);
    let saved: Vec<Value> = (0..n)
        .step_by(step)
        .filter_map(|i| {
            let (kd, pd, vals) = d.coefficients.get(i)?;
            if *pd != p {
                return None;
            }
            let lab = &d.labels[i];
            // Map each draw cluster to the point cluster holding most of its members.
            let clusters: Vec<Value> = (0..*kd)
                .filter_map(|l| {
                    let mem: Vec<usize> = (0..lab.len()).filter(|&t| lab[t] == l).collect();
                    if mem.is_empty() {
                        return None;
                    }
                    let mut counts = vec![0usize; members.len()];
                    for &t in &mem {
                        counts[point[t]] += 1;
                    }
                    let to = (0..counts.len()).max_by_key(|&k| (counts[k], usize::MAX - k))?;
                    Some(json!({
                        "count": mem.len(),
                        "behavior": to,
                        "beta": lossless::values(&vals[l * p..(l + 1) * p]),
                    }))
                })
                .collect();
            Some(json!({ "sigma2": lossless::value(sigma2_of(i)?), "clusters": clusters }))
        })
        .collect();
    json!({
        "version": 1,
        // `dpmm predict` needs each cluster's own sigma2 with a noise per
        // cluster, which the draws do not record yet: it refuses such models
        "noise": if f.settings.cluster_noise.is_some() { "per-cluster" } else { "global" },
        "transform": f.transform,
        "feature_names": f.loaded.feature_names,
        "n_trajectories": f.loaded.names.len(),
        "behaviors": summary["clusters"].as_array().map(|cs| cs.iter().map(|c| json!({
            "label": c["label"],
            "size": c["size"],
            "beta": c["coefficients"]["mean"],
        })).collect::<Vec<_>>()),
        "draws": saved,
    })
}

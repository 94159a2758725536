//! The files `dpmm fit` writes when its chains stop: `draws.csv`,
//! `coclustering.csv`, `summary.json`, `model.json` and the plots.
//!
//! Everything is computed from the per-chain files (up to each chain's last
//! checkpoint), so a fresh run, a resumed one and an interrupted one are
//! summarised the same way.

use super::data::{Loaded, Transform};
use super::runner::{self, Columns};
use super::settings::RunSettings;
use crate::error::{CliError, CliResult};
use dpmm::sparse::SparseDpmm;
use dpmm::summary;
use nalgebra::DMatrix;
use serde_json::{Map, Value, json};
use std::io::{Read, Write};
use std::path::Path;
use std::time::Duration;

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
    /// Wall time of this invocation.
    pub wall_time: Duration,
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
pub fn read_draws(dir: &Path, chains: usize, columns: &Columns) -> CliResult<(Draws, Vec<u8>)> {
    let ns = columns.names.len();
    let mut d = Draws {
        names: columns.names.clone(),
        scalars: Vec::new(),
        labels: Vec::new(),
        chain_of: Vec::new(),
        coefficients: Vec::new(),
    };
    let mut body = Vec::new();
    for c in 0..chains {
        let ck = runner::read_checkpoint(dir, c)?
            .ok_or_else(|| CliError::io(dir, format!("chain {} has no checkpoint", c + 1)))?;
        let (csv_path, coef_path, _) = runner::chain_paths(dir, c);
        let mut bytes = Vec::new();
        std::fs::File::open(&csv_path)
            .and_then(|f| f.take(ck.csv_len).read_to_end(&mut bytes))
            .map_err(|e| CliError::io(&csv_path, e))?;
        let header_end = bytes
            .iter()
            .position(|&b| b == b'\n')
            .map_or(bytes.len(), |i| i + 1);
        body.extend_from_slice(&bytes[header_end..]);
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
                        .ok_or_else(|| bad("label"))
                })
                .collect::<CliResult<Vec<usize>>>()?;
            d.labels.push(labels);
            d.chain_of.push(c);
        }
        d.scalars.push(cols);
        let all = runner::decode_coefficients(&coef_path)?;
        let mut bytes_seen = 0u64;
        for rec in all {
            bytes_seen += 24 + (rec.0 * rec.1 * 8) as u64;
            if bytes_seen > ck.coef_len {
                break;
            }
            d.coefficients.push(rec);
        }
    }
    Ok((d, body))
}

/// Write every output file.
pub fn finish(f: &Finish<'_>) -> CliResult<()> {
    let columns = Columns::new(f.model, f.loaded.names.len());
    let (draws, body) = read_draws(f.dir, f.settings.chains, &columns)?;
    let m = f.loaded.names.len();

    // draws.csv
    let path = f.dir.join("draws.csv");
    let mut out = columns.header().into_bytes();
    out.extend_from_slice(&body);
    runner::write_atomic(&path, &out)?;

    if draws.labels.is_empty() {
        let summary = json!({
            "completed": f.completed,
            "kept_draws": 0,
            "note": "no draws kept yet (interrupted during burn-in); resume with `dpmm fit --resume`",
            "settings": f.settings,
        });
        return write_json(&f.dir.join("summary.json"), &summary);
    }

    let lib = |what: &str, e| CliError::library(format!("summarising the draws ({what})"), e);
    let cocl = summary::coclustering(&draws.labels).map_err(|e| lib("co-clustering", e))?;
    write_coclustering(&f.dir.join("coclustering.csv"), &f.loaded.names, &cocl)?;
    let best = summary::dahl(&draws.labels)
        .map_err(|e| lib("Dahl clustering", e))?
        .draw;
    let point = sorted_by_size(&draws.labels[best]);
    let k_point = point.iter().max().map_or(0, |&l| l + 1);
    let members: Vec<Vec<usize>> = (0..k_point)
        .map(|k| (0..m).filter(|&i| point[i] == k).collect())
        .collect();

    let summary = summary_json(f, &draws, &point, &members, best)?;
    write_json(&f.dir.join("summary.json"), &summary)?;
    let model = model_json(f, &draws, &point, &members, &summary);
    write_json(&f.dir.join("model.json"), &model)?;
    if f.settings.plots {
        let betas: Vec<nalgebra::DVector<f64>> = summary["clusters"]
            .as_array()
            .map(|cs| {
                cs.iter()
                    .map(|c| {
                        let v: Vec<f64> = serde_json::from_value(c["coefficients"]["mean"].clone())
                            .unwrap_or_default();
                        nalgebra::DVector::from_vec(v)
                    })
                    .collect()
            })
            .unwrap_or_default();
        for warning in crate::plots::draw_all(f, &draws, &cocl, &point, &betas) {
            eprintln!("warning: {warning}");
        }
    }
    Ok(())
}

/// Relabel so cluster 0 is the largest, ties by first appearance.
fn sorted_by_size(labels: &[usize]) -> Vec<usize> {
    let can = summary::canonical(labels);
    let k = can.iter().max().map_or(0, |&l| l + 1);
    let mut sizes: Vec<(usize, usize)> = (0..k)
        .map(|l| (can.iter().filter(|&&x| x == l).count(), l))
        .collect();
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
    best: usize,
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
                    "mean": mean,
                    "sd": sd,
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
            json!(all.iter().sum::<f64>() / all.len() as f64),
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
    let chain = d.chain_of[best];
    let iteration = d.chain_of[..best].iter().filter(|&&c| c == chain).count() + 1;
    let secs = f.wall_time.as_secs_f64();
    Ok(json!({
        "completed": f.completed,
        "resumed": f.resumed,
        "input": f.settings.input,
        "format": f.settings.format,
        "n_trajectories": names.len(),
        "n_features": p,
        "n_rows": f.loaded.systems.iter().map(|s| s.n_rows()).sum::<usize>(),
        "feature_names": f.loaded.feature_names,
        "trajectories": names,
        "normalization": f.transform.normalization,
        "kept_draws": d.labels.len(),
        "kept_draws_per_chain": d.scalars.iter().map(|c| c.first().map_or(0, Vec::len)).collect::<Vec<_>>(),
        "posterior_k": posterior_k,
        "k_mode": k_counts.iter().max_by_key(|x| x.1).map(|x| *x.0),
        "point_clustering": {
            "method": "Dahl (2006) least-squares draw",
            "chain": chain + 1,
            "iteration": iteration,
            "n_clusters": members.len(),
            "labels": point_map,
        },
        "ari_vs_labels": ari,
        "clusters": clusters,
        "posterior_means": means,
        "diagnostics": diagnostics,
        "settings": f.settings,
        "seed": f.settings.seed,
        "wall_time_seconds": secs,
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
                        "beta": vals[l * p..(l + 1) * p],
                    }))
                })
                .collect();
            Some(json!({ "sigma2": sigma2_of(i)?, "clusters": clusters }))
        })
        .collect();
    json!({
        "version": 1,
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

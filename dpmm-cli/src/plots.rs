//! PNG plots of a fit, drawn with `dpmm-plot`:
//! - `coclustering.png`: the co-clustering matrix with rows and columns
//!   ordered by the point clustering (white lines between its clusters);
//! - `k_histogram.png`: the posterior of the number of clusters K;
//! - `trace_<name>.png`: trace plots of K, sigma2, lambda2 and the log joint,
//!   one line per chain;
//! - for 2-D trajectory input, `trajectories.png` (the data coloured by
//!   cluster) and `reconstruction.png` (paper Fig. 7e: from each trajectory's
//!   start, the path of `dx/dt = -J_phi(x)' beta_k` under its cluster's
//!   posterior mean coefficients, integrated with the data's `dt`).
//!
//! A plot that fails is a warning, never a failed run.

use crate::fit::output::{Draws, Finish};
use dpmm_plot::{HeatmapOptions, Path2d};
use nalgebra::{DMatrix, DVector};

/// Draw every plot; returns warnings.
pub fn draw_all(
    f: &Finish<'_>,
    draws: &Draws,
    cocl: &DMatrix<f64>,
    point: &[usize],
    betas: &[DVector<f64>],
) -> Vec<String> {
    let mut warnings = Vec::new();
    let path = |name: &str| f.dir.join(name).display().to_string();
    let mut note = |r: dpmm_plot::Result<()>| {
        if let Err(e) = r {
            warnings.push(e.to_string());
        }
    };

    // Co-clustering ordered by the point clustering.
    let m = point.len();
    let mut order: Vec<usize> = (0..m).collect();
    order.sort_by_key(|&i| (point[i], i));
    let sorted = DMatrix::from_fn(m, m, |i, j| cocl[(order[i], order[j])]);
    let opts = HeatmapOptions {
        groups: Some(order.iter().map(|&i| point[i]).collect()),
        axis_label: "trajectory (ordered by point clustering)".into(),
        ..HeatmapOptions::default()
    };
    note(dpmm_plot::heatmap(
        &path("coclustering.png"),
        &sorted,
        "Co-clustering (share of draws together)",
        &opts,
    ));

    // Posterior of K.
    let mut counts = std::collections::BTreeMap::<i64, f64>::new();
    for lab in &draws.labels {
        *counts
            .entry(dpmm::summary::n_clusters(lab) as i64)
            .or_insert(0.0) += 1.0;
    }
    let total = draws.labels.len() as f64;
    let bars: Vec<(i64, f64)> = counts.into_iter().map(|(k, c)| (k, c / total)).collect();
    note(dpmm_plot::histogram(
        &path("k_histogram.png"),
        &bars,
        "Posterior of the number of clusters",
        "K",
        "frequency",
    ));

    // Trace plots.
    for name in ["K", "sigma2", "lambda2", "log_joint"] {
        let Some(j) = draws.names.iter().position(|n| n == name) else {
            continue;
        };
        let series: Vec<(String, Vec<f64>)> = draws
            .scalars
            .iter()
            .enumerate()
            .map(|(c, cols)| (format!("chain {}", c + 1), cols[j].clone()))
            .collect();
        note(dpmm_plot::lines(
            &path(&format!("trace_{name}.png")),
            &series,
            &format!("Trace of {name}"),
            "kept draw",
            name,
        ));
    }

    // 2-D trajectories and their reconstructions.
    if let (Some(trajs), Some(field)) = (&f.loaded.trajectories, &f.loaded.field) {
        if trajs.first().is_some_and(|t| t.states.ncols() == 2) {
            let k = betas.len();
            let names: Vec<String> = (0..k).map(|c| format!("cluster {c}")).collect();
            let data: Vec<Path2d> = trajs
                .iter()
                .zip(point)
                .map(|(t, &g)| Path2d {
                    points: (0..t.states.nrows())
                        .map(|r| (t.states[(r, 0)], t.states[(r, 1)]))
                        .collect(),
                    group: g,
                })
                .collect();
            note(dpmm_plot::trajectories(
                &path("trajectories.png"),
                &data,
                &names,
                "Trajectories by cluster",
            ));
            let mut rec = Vec::new();
            let mut failed = Vec::new();
            for (t, &g) in trajs.iter().zip(point) {
                let start = [t.states[(0, 0)], t.states[(0, 1)]];
                let steps = t.states.nrows() - 1;
                match field.rollout(&start, &[], &betas[g], t.dt, steps) {
                    Ok(p) => rec.push(Path2d {
                        points: (0..p.nrows()).map(|r| (p[(r, 0)], p[(r, 1)])).collect(),
                        group: g,
                    }),
                    Err(e) => failed.push(format!("reconstruction of {}: {e}", t.name)),
                }
            }
            // At most a few messages, not one per trajectory.
            if !failed.is_empty() {
                note(Err(dpmm_plot::PlotError::Data {
                    path: path("reconstruction.png"),
                    message: format!(
                        "{} of {} rollouts failed, first: {}",
                        failed.len(),
                        trajs.len(),
                        failed[0]
                    ),
                }));
            }
            if !rec.is_empty() {
                note(dpmm_plot::trajectories(
                    &path("reconstruction.png"),
                    &rec,
                    &names,
                    "Reconstruction under each cluster's mean coefficients",
                ));
            }
        }
    }
    warnings
}

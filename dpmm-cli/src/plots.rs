//! PNG plots of a fit, drawn with `dpmm-plot`:
//! - `coclustering.png`: the co-clustering matrix with rows and columns
//!   ordered by the point clustering (white lines between its clusters), of
//!   an evenly spaced subsample when there are many trajectories;
//! - `k_histogram.png`: the posterior of the number of clusters K;
//! - `trace_<name>.png`: trace plots of K (integer ticks), alpha, sigma2,
//!   lambda2 and the log joint, one line per chain;
//! - for 2-D trajectory input, `trajectories.png` (the data coloured by
//!   cluster) and `reconstruction.png` (paper Fig. 7e: from each trajectory's
//!   start, the path of `dx/dt = -J_phi(x)' beta_k` under its cluster's
//!   posterior mean coefficients, integrated with the data's `dt`). The model
//!   is fitted, and the rollouts integrated, in the normalised coordinates;
//!   both plots are drawn in the input's units, through the inverse of the
//!   recorded normalisation (`x = min + (max - min) x'`).
//!
//! A plot that fails is a warning, never a failed run.

use crate::fit::output::{Draws, Finish};
use crate::input::trajectories::Normalization;
use dpmm::repr::{PotentialField, Trajectory};
use dpmm_plot::{HeatmapOptions, LineOptions, Path2d};
use nalgebra::{DMatrix, DVector};

/// Most trajectories drawn in `trajectories.png` and `reconstruction.png`
/// (an evenly spaced subsample beyond).
pub const PATHS_MAX: usize = 2000;

/// Scalars with a trace plot, when the model records them.
const TRACES: [&str; 5] = ["K", "alpha", "sigma2", "lambda2", "log_joint"];

/// What the plots are drawn from.
pub struct Plots<'a, 'f> {
    /// The fit.
    pub fit: &'a Finish<'f>,
    /// The kept draws.
    pub draws: &'a Draws,
    /// Trajectories in the heatmap, sorted by the point clustering.
    pub cocl_items: &'a [usize],
    /// Their co-clustering matrix.
    pub cocl: &'a DMatrix<f64>,
    /// The point clustering.
    pub point: &'a [usize],
    /// Each point cluster's mean coefficients.
    pub betas: &'a [DVector<f64>],
}

impl Plots<'_, '_> {
    /// Draw every plot, stopping early when `stop()`; returns warnings and
    /// notes for the summary.
    pub fn draw_all(&self, stop: &dyn Fn() -> bool) -> (Vec<String>, Vec<String>) {
        let f = self.fit;
        let draws = self.draws;
        let point = self.point;
        let mut warnings = Vec::new();
        let mut notes = Vec::new();
        let traces: Vec<&str> = TRACES
            .into_iter()
            .filter(|n| draws.names.iter().any(|x| x == n))
            .collect();
        let bar = crate::progress::Phase::new("plots", 4 + traces.len() as u64, "plots", f.quiet);
        let mut done = 0u64;
        let mut tick = || {
            done += 1;
            bar.set(done);
        };
        let path = |name: &str| f.dir.join(name).display().to_string();
        let mut note = |r: dpmm_plot::Result<()>| {
            if let Err(e) = r {
                warnings.push(e.to_string());
            }
        };

        // Co-clustering of a subsample, ordered by the point clustering.
        let opts = HeatmapOptions {
            groups: Some(self.cocl_items.iter().map(|&i| point[i]).collect()),
            axis_label: "trajectory (ordered by point clustering)".into(),
            ..HeatmapOptions::default()
        };
        note(dpmm_plot::heatmap(
            &path("coclustering.png"),
            self.cocl,
            "Co-clustering (share of draws together)",
            &opts,
        ));
        tick();
        if stop() {
            return (warnings, notes);
        }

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
        tick();

        // Trace plots.
        for name in traces {
            if stop() {
                return (warnings, notes);
            }
            let Some(j) = draws.names.iter().position(|n| n == name) else {
                continue;
            };
            let series: Vec<(String, Vec<f64>)> = draws
                .scalars
                .iter()
                .enumerate()
                .map(|(c, cols)| (format!("chain {}", c + 1), cols[j].clone()))
                .collect();
            let opts = LineOptions {
                integer_y: name == "K",
            };
            note(dpmm_plot::lines_with(
                &path(&format!("trace_{name}.png")),
                &series,
                &format!("Trace of {name}"),
                "kept draw",
                name,
                &opts,
            ));
            tick();
        }

        // 2-D trajectories and their reconstructions (a subsample when many).
        if let (Some(trajs), Some(field)) = (&f.loaded.trajectories, &f.loaded.field)
            && trajs.first().is_some_and(|t| t.states.ncols() == 2)
            && !stop()
        {
            let m = trajs.len();
            let shown: Vec<usize> = if m <= PATHS_MAX {
                (0..m).collect()
            } else {
                notes.push(format!(
                    "trajectories.png and reconstruction.png show {PATHS_MAX} of {m} trajectories (evenly spaced)"
                ));
                (0..PATHS_MAX).map(|t| t * m / PATHS_MAX).collect()
            };
            let sub: Vec<Trajectory> = shown.iter().map(|&i| trajs[i].clone()).collect();
            let sub_point: Vec<usize> = shown.iter().map(|&i| point[i]).collect();
            let k = self.betas.len();
            let names: Vec<String> = (0..k).map(|c| format!("cluster {c}")).collect();
            let norm = f.transform.normalization.as_ref();
            let data = data_paths(&sub, &sub_point, norm);
            note(dpmm_plot::trajectories(
                &path("trajectories.png"),
                &data,
                &names,
                "Trajectories by cluster",
            ));
            tick();
            if stop() {
                return (warnings, notes);
            }
            let (rec, failed) = reconstruction_paths(&sub, &sub_point, field, self.betas, norm);
            // At most a few messages, not one per trajectory.
            if !failed.is_empty() {
                note(Err(dpmm_plot::PlotError::Data {
                    path: path("reconstruction.png"),
                    message: format!(
                        "{} of {} rollouts failed, first: {}",
                        failed.len(),
                        sub.len(),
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
            tick();
        }
        bar.finish();
        (warnings, notes)
    }
}

/// A 2-D point of the fitted (normalised) coordinates in the input's units.
fn original(norm: Option<&Normalization>, x: f64, y: f64) -> (f64, f64) {
    match norm {
        Some(n) => (n.invert_value(0, x), n.invert_value(1, y)),
        None => (x, y),
    }
}

/// The (normalised) 2-D trajectories in the input's units, grouped by cluster.
fn data_paths(trajs: &[Trajectory], point: &[usize], norm: Option<&Normalization>) -> Vec<Path2d> {
    trajs
        .iter()
        .zip(point)
        .map(|(t, &g)| Path2d {
            points: (0..t.states.nrows())
                .map(|r| original(norm, t.states[(r, 0)], t.states[(r, 1)]))
                .collect(),
            group: g,
        })
        .collect()
}

/// Reconstructions (paper Fig. 7e): from each trajectory's start, the rollout
/// of its cluster's mean coefficients, integrated in the fitted coordinates
/// (where the model lives) and mapped to the input's units. Returns the paths
/// and one message per failed rollout.
fn reconstruction_paths(
    trajs: &[Trajectory],
    point: &[usize],
    field: &PotentialField,
    betas: &[DVector<f64>],
    norm: Option<&Normalization>,
) -> (Vec<Path2d>, Vec<String>) {
    let mut rec = Vec::new();
    let mut failed = Vec::new();
    for (t, &g) in trajs.iter().zip(point) {
        let start = [t.states[(0, 0)], t.states[(0, 1)]];
        let steps = t.states.nrows() - 1;
        match field.rollout(&start, &[], &betas[g], t.dt, steps) {
            Ok(p) => rec.push(Path2d {
                points: (0..p.nrows())
                    .map(|r| original(norm, p[(r, 0)], p[(r, 1)]))
                    .collect(),
                group: g,
            }),
            Err(e) => failed.push(format!("reconstruction of {}: {e}", t.name)),
        }
    }
    (rec, failed)
}

#[cfg(test)]
mod tests {
    use super::*;
    use dpmm::repr::features::polynomial;

    /// Two trajectories in input units (a box of [2, 8] x [-1, 3]), and the
    /// normalised copies the fit sees.
    fn data() -> (Vec<Trajectory>, Vec<Trajectory>, Normalization) {
        let a = DMatrix::from_row_slice(3, 2, &[2.0, -1.0, 4.0, 0.0, 5.0, 1.0]);
        let b = DMatrix::from_row_slice(3, 2, &[8.0, 3.0, 7.0, 2.0, 6.0, 2.5]);
        let raw = vec![
            Trajectory::without_covariates("a", a, 0.1).unwrap(),
            Trajectory::without_covariates("b", b, 0.1).unwrap(),
        ];
        let norm = Normalization::fit(&["u".into(), "v".into()], &raw);
        let mut fitted = raw.clone();
        for t in &mut fitted {
            norm.apply(t);
        }
        (raw, fitted, norm)
    }

    #[test]
    fn data_are_drawn_in_input_units() {
        let (raw, fitted, norm) = data();
        assert!((fitted[1].states[(0, 0)] - 1.0).abs() < 1e-15); // u = 8 is the max
        let paths = data_paths(&fitted, &[0, 1], Some(&norm));
        for (t, p) in raw.iter().zip(&paths) {
            for (r, &(x, y)) in p.points.iter().enumerate() {
                assert!((x - t.states[(r, 0)]).abs() < 1e-12, "{x}");
                assert!((y - t.states[(r, 1)]).abs() < 1e-12, "{y}");
            }
        }
        // Without normalisation the coordinates are used as they are.
        let same = data_paths(&raw, &[0, 1], None);
        assert_eq!(same[1].points[2], (6.0, 2.5));
    }

    /// `V = x0'^2 / 2` in the fitted coordinates: `x0'` decays by `1 - dt` per
    /// step and `x1'` stays; in input units `u = min + scale * x0'`.
    #[test]
    fn reconstructions_are_integrated_fitted_and_drawn_in_input_units() {
        let (raw, fitted, norm) = data();
        let field = PotentialField::new(2, polynomial(&[0, 1], 2)).unwrap();
        // polynomial order: 1, x0, x1, x0^2, x0 x1, x1^2
        let beta = DVector::from_vec(vec![0.0, 0.0, 0.0, 0.5, 0.0, 0.0]);
        let (rec, failed) = reconstruction_paths(&fitted, &[0, 0], &field, &[beta], Some(&norm));
        assert!(failed.is_empty(), "{failed:?}");
        for ((t, f), p) in raw.iter().zip(&fitted).zip(&rec) {
            assert_eq!(p.points.len(), 3);
            // starts where the data start, in input units
            assert!((p.points[0].0 - t.states[(0, 0)]).abs() < 1e-12);
            assert!((p.points[0].1 - t.states[(0, 1)]).abs() < 1e-12);
            let z = f.states[(0, 0)] * 0.9f64.powi(2);
            let (u, v) = p.points[2];
            assert!((u - (2.0 + 6.0 * z)).abs() < 1e-12, "{u}");
            assert!((v - t.states[(0, 1)]).abs() < 1e-12, "{v}");
        }
    }
}

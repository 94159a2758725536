//! The `trajectories` format: `trajectory,t,<state columns...>`, rows grouped
//! by trajectory id (any string) and sorted by `t` within each trajectory.
//!
//! The sampling interval `dt` is taken from `t` (which must then be evenly
//! spaced) unless given. With normalisation on (the default, as the paper
//! does for its pixel coordinates, Section 5.2) each state column is mapped to
//! the unit interval by `(x - min) / (max - min)` over all trajectories; the
//! transform is recorded so `dpmm predict` applies the same one.

use super::{check_header, open, read_groups, read_header, shown};
use crate::error::{CliError, CliResult};
use dpmm::repr::Trajectory;
use nalgebra::DMatrix;
use serde::{Deserialize, Serialize};
use std::path::Path;

/// Per-column affine map to the unit box, `x' = (x - min) / (max - min)`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Normalization {
    /// State column names.
    pub columns: Vec<String>,
    /// Minimum of each column over the fitted data.
    pub min: Vec<f64>,
    /// Maximum of each column over the fitted data (a constant column keeps scale 1).
    pub max: Vec<f64>,
}

impl Normalization {
    /// The transform that maps the data's bounding box to `[0, 1]^d`.
    #[must_use]
    pub fn fit(columns: &[String], trajectories: &[Trajectory]) -> Self {
        let d = columns.len();
        let mut min = vec![f64::INFINITY; d];
        let mut max = vec![f64::NEG_INFINITY; d];
        for t in trajectories {
            for r in 0..t.states.nrows() {
                for c in 0..d {
                    min[c] = min[c].min(t.states[(r, c)]);
                    max[c] = max[c].max(t.states[(r, c)]);
                }
            }
        }
        Self {
            columns: columns.to_vec(),
            min,
            max,
        }
    }

    /// Scale of column `c` (1 for a constant column).
    #[must_use]
    pub fn scale(&self, c: usize) -> f64 {
        let s = self.max[c] - self.min[c];
        if s > 0.0 { s } else { 1.0 }
    }

    /// The inverse map for column `c`: a normalised value back in the input's
    /// units, `x = min + (max - min) x'`.
    #[must_use]
    pub fn invert_value(&self, c: usize, normalised: f64) -> f64 {
        self.min[c] + self.scale(c) * normalised
    }

    /// Apply the transform in place.
    pub fn apply(&self, t: &mut Trajectory) {
        for c in 0..self.columns.len() {
            let (lo, s) = (self.min[c], self.scale(c));
            for r in 0..t.states.nrows() {
                t.states[(r, c)] = (t.states[(r, c)] - lo) / s;
            }
        }
    }
}

/// The trajectories of a file, in file order.
#[derive(Debug, Clone)]
pub struct TrajectoryInput {
    /// The trajectories (states not yet normalised).
    pub trajectories: Vec<Trajectory>,
    /// Names of the state columns.
    pub state_names: Vec<String>,
}

/// Read a `trajectories` file. Each trajectory needs at least `min_rows`
/// rows; `dt` overrides the interval read from `t`.
/// Progress is shown unless `quiet`.
pub fn read(
    path: &Path,
    min_rows: usize,
    dt: Option<f64>,
    quiet: bool,
) -> CliResult<TrajectoryInput> {
    let file = shown(path);
    if let Some(dt) = dt
        && !(dt.is_finite() && dt > 0.0)
    {
        return Err(CliError::Usage(format!(
            "--dt {dt}: must be a finite number > 0"
        )));
    }
    let mut rdr = open(path)?;
    let header = read_header(&mut rdr, &file, "trajectory,t,<state columns...>")?;
    check_header(
        &header,
        &file,
        "t",
        "trajectory,t,<state columns...>",
        "state column",
    )?;
    let d = header.len() - 2;
    let width = d + 1;
    let bytes = std::fs::metadata(path).map_or(0, |m| m.len());
    let groups = read_groups(&mut rdr, &file, &header, bytes, quiet)?;
    let need = min_rows.max(2);
    let mut trajectories = Vec::with_capacity(groups.len());
    for g in groups {
        let n = g.lines.len();
        if n < need {
            return Err(CliError::trajectory(
                &file,
                &g.id,
                format!(
                    "{n} row(s) (line {}), but at least {need} are needed (one step is two rows)",
                    g.first_line
                ),
            ));
        }
        let t = |r: usize| g.values[r * width];
        for r in 1..n {
            if t(r) <= t(r - 1) {
                return Err(CliError::input(
                    &file,
                    Some(g.lines[r]),
                    Some((2, &header[1])),
                    format!(
                        "trajectory {:?}: t = {} does not increase (previous row has t = {}); sort each trajectory by t",
                        g.id,
                        t(r),
                        t(r - 1)
                    ),
                ));
            }
        }
        let step = match dt {
            Some(dt) => dt,
            None => {
                let step = (t(n - 1) - t(0)) / (n - 1) as f64;
                let tol = 1e-6 * step.abs().max(t(n - 1).abs());
                for r in 1..n {
                    let expect = t(0) + step * r as f64;
                    if (t(r) - expect).abs() > tol.max(1e-3 * step) {
                        return Err(CliError::input(
                            &file,
                            Some(g.lines[r]),
                            Some((2, &header[1])),
                            format!(
                                "trajectory {:?}: t is not evenly spaced (t = {}, expected {expect} for dt = {step}); resample or pass --dt",
                                g.id,
                                t(r)
                            ),
                        ));
                    }
                }
                step
            }
        };
        let states = DMatrix::from_fn(n, d, |r, c| g.values[r * width + 1 + c]);
        trajectories.push(Trajectory {
            name: g.id,
            states,
            covariates: DMatrix::zeros(n, 0),
            dt: step,
        });
    }
    Ok(TrajectoryInput {
        trajectories,
        state_names: header[2..].to_vec(),
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn invert_value_undoes_apply() {
        let states = DMatrix::from_row_slice(3, 2, &[2.0, 5.0, 4.0, 5.0, -1.0, 5.0]);
        let raw = Trajectory::without_covariates("t", states, 1.0).unwrap();
        let norm = Normalization::fit(&["u".into(), "v".into()], std::slice::from_ref(&raw));
        let mut t = raw.clone();
        norm.apply(&mut t);
        assert_eq!(t.states[(2, 0)], 0.0); // the minimum maps to 0
        assert_eq!(t.states[(1, 0)], 1.0); // the maximum to 1
        for r in 0..3 {
            for c in 0..2 {
                let back = norm.invert_value(c, t.states[(r, c)]);
                assert!((back - raw.states[(r, c)]).abs() < 1e-12, "{r} {c}");
            }
        }
    }
}

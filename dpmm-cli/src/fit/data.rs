//! Loading a run's data: the input file through its reader and, for
//! trajectories, normalisation and the potential-field representation.

use crate::error::{CliError, CliResult};
use crate::input::trajectories::Normalization;
use crate::input::{self, Format};
use dpmm::data::{Dataset, LinearSystem};
use dpmm::repr::{PotentialField, Representation, Trajectory};
use std::collections::HashMap;
use std::path::Path;

/// A loaded input, ready for the sampler.
#[derive(Debug)]
pub struct Loaded {
    /// Trajectory ids, in file order.
    pub names: Vec<String>,
    /// The linear systems, in file order (empty once moved into the sampler
    /// by [`Loaded::take_dataset`]).
    pub systems: Vec<LinearSystem>,
    /// Feature names.
    pub feature_names: Vec<String>,
    /// The normalised trajectories (trajectories input only).
    pub trajectories: Option<Vec<Trajectory>>,
    /// The potential field that built the systems (trajectories input only).
    pub field: Option<PotentialField>,
}

impl Loaded {
    /// The library's dataset, moving the systems into it (`systems` is left
    /// empty: the sampler's [`Dataset::systems`] has them), so a fit holds
    /// each `X` once.
    pub fn take_dataset(&mut self) -> CliResult<Dataset> {
        let systems = std::mem::take(&mut self.systems);
        Dataset::new(self.names.iter().cloned().zip(systems).collect()).map_err(|e| {
            CliError::library("building the dataset (every trajectory of the input)", e)
        })
    }
}

/// How trajectories become linear systems: what `fit` records and `predict` reuses.
#[derive(Debug, Clone, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct Transform {
    /// Input format.
    pub format: Format,
    /// Feature spec (trajectories input).
    pub features: String,
    /// Normalisation fitted on the training data (trajectories input, if on).
    pub normalization: Option<Normalization>,
    /// Sampling interval override.
    pub dt: Option<f64>,
}

/// Errors unless the sufficient statistics of every system are finite:
/// finite cells can still have squares beyond the largest double (1e200^2).
fn check_finite_statistics(
    file: &str,
    names: &[String],
    systems: &[LinearSystem],
) -> CliResult<()> {
    for (name, sys) in names.iter().zip(systems) {
        let yy = sys.y().norm_squared();
        let worst = (0..sys.n_features())
            .map(|j| sys.x().column(j).norm_squared())
            .fold(yy, f64::max);
        if !worst.is_finite() {
            return Err(CliError::trajectory(
                file,
                name,
                "values so large that their squares overflow a double (the model needs Y'Y and X'X); rescale the data",
            ));
        }
    }
    Ok(())
}

/// Read `path` in `format`. For trajectories, `normalization` is fitted on
/// this data when `fit_normalization` is set, else the given one is applied.
/// Parsing and the feature construction show their progress unless `quiet`
/// ([`crate::progress::Phase`]).
pub fn load(
    path: &Path,
    transform: &mut Transform,
    fit_normalization: bool,
    quiet: bool,
) -> CliResult<Loaded> {
    let loaded = load_systems(path, transform, fit_normalization, quiet)?;
    check_finite_statistics(&input::shown(path), &loaded.names, &loaded.systems)?;
    Ok(loaded)
}

fn load_systems(
    path: &Path,
    transform: &mut Transform,
    fit_normalization: bool,
    quiet: bool,
) -> CliResult<Loaded> {
    match transform.format {
        Format::Linear => {
            let lin = input::linear::read(path, 1, quiet)?;
            Ok(Loaded {
                names: lin.names,
                systems: lin.systems,
                feature_names: lin.feature_names,
                trajectories: None,
                field: None,
            })
        }
        Format::Trajectories => {
            let file = input::shown(path);
            let mut traj = input::trajectories::read(path, 2, transform.dt, quiet)?;
            let spec = crate::repr::parse_features(&transform.features)?;
            let d = traj.state_names.len();
            if fit_normalization {
                transform.normalization =
                    Some(Normalization::fit(&traj.state_names, &traj.trajectories));
            }
            if fit_normalization && let Some(norm) = &transform.normalization {
                for c in 0..d {
                    let span = norm.max[c] - norm.min[c];
                    if !span.is_finite() {
                        return Err(CliError::input(
                            &file,
                            Some(1),
                            Some((c + 3, &traj.state_names[c])),
                            format!(
                                "values from {} to {} span more than a double can hold; rescale this column or pass --normalize false",
                                norm.min[c], norm.max[c]
                            ),
                        ));
                    }
                }
            }
            if let Some(norm) = &transform.normalization {
                if norm.columns.len() != d {
                    return Err(CliError::input(
                        &file,
                        Some(1),
                        None,
                        format!(
                            "{d} state columns, but the model was fitted on {}",
                            norm.columns.len()
                        ),
                    ));
                }
                for t in &mut traj.trajectories {
                    norm.apply(t);
                }
            }
            let rep = crate::repr::build(&spec, d)?;
            let systems = build_systems(&file, &rep, &traj.trajectories, quiet)?;
            let names = traj.trajectories.iter().map(|t| t.name.clone()).collect();
            Ok(Loaded {
                names,
                systems,
                feature_names: rep.feature_names(),
                trajectories: Some(traj.trajectories),
                field: Some(rep),
            })
        }
        Format::Auto => unreachable!("the format is resolved before loading"),
    }
}

/// The linear systems of `trajectories` under `rep`, built in parallel on
/// the ambient rayon pool (each trajectory's system depends on it alone, so
/// the result does not depend on the number of threads). On failure the
/// error is the first failing trajectory's in file order, as a serial loop
/// would report.
fn build_systems(
    file: &str,
    rep: &PotentialField,
    trajectories: &[Trajectory],
    quiet: bool,
) -> CliResult<Vec<LinearSystem>> {
    use rayon::prelude::*;
    use std::sync::atomic::{AtomicU64, Ordering};
    let bar =
        crate::progress::Phase::new("features", trajectories.len() as u64, "trajectories", quiet);
    let done = AtomicU64::new(0);
    let built: Vec<CliResult<LinearSystem>> = trajectories
        .par_iter()
        .map(|t| {
            let out = if t.states.nrows() < rep.min_steps() {
                Err(CliError::trajectory(
                    file,
                    &t.name,
                    format!(
                        "{} rows, but the representation needs at least {}",
                        t.states.nrows(),
                        rep.min_steps()
                    ),
                ))
            } else {
                rep.linear_system(t)
                    .map_err(|e| CliError::trajectory(file, &t.name, e.to_string()))
            };
            bar.set(done.fetch_add(1, Ordering::Relaxed) + 1);
            out
        })
        .collect();
    bar.finish();
    built.into_iter().collect()
}

/// Read a `trajectory,label` CSV into a map from id to label string.
pub fn read_labels(path: &Path) -> CliResult<HashMap<String, String>> {
    let file = input::shown(path);
    let mut rdr = input::open(path)?;
    let header = input::read_header(&mut rdr, &file, "trajectory,label")?;
    if header.len() != 2 || !header[0].eq_ignore_ascii_case("trajectory") {
        return Err(CliError::input(
            &file,
            Some(1),
            None,
            format!(
                "expected the header `trajectory,label`, found `{}`",
                header.join(",")
            ),
        ));
    }
    let mut out = HashMap::new();
    let mut rec = csv::StringRecord::new();
    loop {
        let more = rdr
            .read_record(&mut rec)
            .map_err(|e| input::csv_error(&file, &e))?;
        if !more {
            break;
        }
        let line = rec.position().map_or(0, |p| p.line());
        if rec.len() != 2 {
            return Err(CliError::input(
                &file,
                Some(line),
                None,
                format!("{} fields, expected 2 (`trajectory,label`)", rec.len()),
            ));
        }
        if out.insert(rec[0].to_string(), rec[1].to_string()).is_some() {
            return Err(CliError::input(
                &file,
                Some(line),
                Some((1, "trajectory")),
                format!("trajectory {:?} is listed twice", &rec[0]),
            ));
        }
    }
    Ok(out)
}

/// Labels for `names` from a labels file, as integers `0..K` in order of first
/// appearance; every trajectory must have one.
pub fn labels_for(path: &Path, names: &[String]) -> CliResult<Vec<usize>> {
    let map = read_labels(path)?;
    let mut codes: HashMap<&str, usize> = HashMap::new();
    let mut out = Vec::with_capacity(names.len());
    for n in names {
        let l = map.get(n).ok_or_else(|| {
            CliError::trajectory(&input::shown(path), n, "has no label in this file")
        })?;
        let next = codes.len();
        out.push(*codes.entry(l.as_str()).or_insert(next));
    }
    Ok(out)
}

//! The `linear` format: `trajectory,y,x1,...,xp`, one row per row of
//! `Y_i` / `X_i` (MATH.md section 1). This is how any representation is
//! brought to the sampler, and how the robot simulator's data are exported.

use super::{check_header, open, read_groups, read_header, shown};
use crate::error::{CliError, CliResult};
use dpmm::data::LinearSystem;
use nalgebra::{DMatrix, DVector};
use std::path::Path;

/// The systems of a `linear` file, in file order.
#[derive(Debug, Clone)]
pub struct LinearInput {
    /// Trajectory ids, in file order.
    pub names: Vec<String>,
    /// One linear system per trajectory.
    pub systems: Vec<LinearSystem>,
    /// Names of the feature columns (`x1..xp` or whatever the header says).
    pub feature_names: Vec<String>,
}

/// Read a `linear` file. Each trajectory needs at least `min_rows` rows.
/// Progress is shown unless `quiet`.
pub fn read(path: &Path, min_rows: usize, quiet: bool) -> CliResult<LinearInput> {
    let file = shown(path);
    let mut rdr = open(path)?;
    let header = read_header(&mut rdr, &file, "trajectory,y,x1,...,xp")?;
    check_header(
        &header,
        &file,
        "y",
        "trajectory,y,x1,...,xp",
        "feature column",
    )?;
    let p = header.len() - 2;
    if p > crate::repr::MAX_FEATURES {
        return Err(CliError::input(
            &file,
            Some(1),
            None,
            format!(
                "{p} feature columns; at most {} are supported (each trajectory stores p x p statistics)",
                crate::repr::MAX_FEATURES
            ),
        ));
    }
    let bytes = std::fs::metadata(path).map_or(0, |m| m.len());
    let groups = read_groups(&mut rdr, &file, &header, bytes, quiet)?;
    let mut names = Vec::with_capacity(groups.len());
    let mut systems = Vec::with_capacity(groups.len());
    for g in groups {
        let n = g.lines.len();
        if n < min_rows.max(1) {
            return Err(CliError::trajectory(
                &file,
                &g.id,
                format!(
                    "{n} row(s) (line {}), at least {} needed",
                    g.first_line,
                    min_rows.max(1)
                ),
            ));
        }
        let width = p + 1;
        let y = DVector::from_iterator(n, g.values.iter().step_by(width).copied());
        let x = DMatrix::from_fn(n, p, |r, c| g.values[r * width + 1 + c]);
        let sys = LinearSystem::new(&g.id, y, x)
            .map_err(|e| CliError::trajectory(&file, &g.id, e.to_string()))?;
        names.push(g.id);
        systems.push(sys);
    }
    Ok(LinearInput {
        names,
        systems,
        feature_names: header[2..].to_vec(),
    })
}

/// Write systems in the `linear` format (used by `dpmm simulate`).
pub fn write(
    path: &Path,
    names: &[String],
    systems: &[LinearSystem],
    feature_names: &[String],
) -> CliResult<()> {
    use std::io::Write;
    let f = std::fs::File::create(path).map_err(|e| CliError::io(path, e))?;
    let mut w = std::io::BufWriter::new(f);
    let io = |e: std::io::Error| CliError::io(path, e);
    write!(w, "trajectory,y").map_err(io)?;
    for n in feature_names {
        write!(w, ",{n}").map_err(io)?;
    }
    writeln!(w).map_err(io)?;
    for (name, sys) in names.iter().zip(systems) {
        let name = super::csv_field(name);
        for r in 0..sys.n_rows() {
            write!(w, "{name},{:?}", sys.y()[r]).map_err(io)?;
            for c in 0..sys.n_features() {
                write!(w, ",{:?}", sys.x()[(r, c)]).map_err(io)?;
            }
            writeln!(w).map_err(io)?;
        }
    }
    w.flush().map_err(io)
}

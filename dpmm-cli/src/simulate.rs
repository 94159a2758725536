//! `dpmm simulate robot`: the paper's robot arena (Section 5.1) through
//! `dpmm::sim`, written in the `linear` format plus a labels file.
//!
//! NOTE: `dpmm::sim` was still empty on main when this was written; until it
//! lands this subcommand reports that it is not available.

use crate::cli::RobotArgs;
use crate::error::{CliError, CliResult};
use std::path::{Path, PathBuf};

/// The labels file next to `out`: `robot.csv` -> `robot.labels.csv`.
#[must_use]
pub fn labels_path(out: &Path) -> PathBuf {
    let stem = out
        .file_stem()
        .map_or_else(|| "data".into(), |s| s.to_string_lossy().into_owned());
    out.with_file_name(format!("{stem}.labels.csv"))
}

/// Run `dpmm simulate robot`.
pub fn robot(args: &RobotArgs) -> CliResult<()> {
    if !(1..=5).contains(&args.behaviors) {
        return Err(CliError::Usage(format!(
            "--behaviors {}: the arena has 5 behaviors; choose 1 to 5",
            args.behaviors
        )));
    }
    if args.per_behavior == 0 || args.steps < 2 {
        return Err(CliError::Usage(
            "--per-behavior must be >= 1 and --steps >= 2".into(),
        ));
    }
    let _ = labels_path(&args.out);
    Err(CliError::NotAvailable(
        "`dpmm simulate robot` (dpmm::sim)".into(),
    ))
}

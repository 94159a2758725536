//! `dpmm simulate robot`: the paper's robot arena (Section 5.1) through
//! [`dpmm::sim::RobotArena`] (constants documented there; `--arena paper`,
//! the default, is `ArenaConfig::paper()`, `--arena routed` is
//! `ArenaConfig::routed()`), written in the
//! `linear` format with the paper's 12 features (or the 90 of Table 2), plus
//! a labels file, and an independent test set for `dpmm predict`.

use crate::cli::{ArenaArg, RobotArgs};
use crate::error::{CliError, CliResult};
use crate::input::linear;
use dpmm::sim::{ArenaConfig, Behavior, FeatureSet, RobotArena, SimTrajectory};
use std::io::Write;
use std::path::{Path, PathBuf};

/// `robot.csv` + `suffix` -> `robot<suffix>` (for example `.labels.csv`).
#[must_use]
pub fn sibling(out: &Path, suffix: &str) -> PathBuf {
    let stem = out
        .file_stem()
        .map_or_else(|| "data".into(), |s| s.to_string_lossy().into_owned());
    out.with_file_name(format!("{stem}{suffix}"))
}

/// Run `dpmm simulate robot`.
pub fn robot(args: &RobotArgs) -> CliResult<()> {
    if !(1..=5).contains(&args.behaviors) {
        return Err(CliError::Usage(format!(
            "--behaviors {}: the arena has 5 behaviors; choose 1 to 5",
            args.behaviors
        )));
    }
    if args.per_behavior == 0 || args.steps == 0 {
        return Err(CliError::Usage(
            "--per-behavior and --steps must be at least 1".into(),
        ));
    }
    let lib = |what: &str, e| CliError::library(format!("simulating the robot arena ({what})"), e);
    let config = match args.arena {
        ArenaArg::Paper => ArenaConfig::paper(),
        ArenaArg::Routed => ArenaConfig::routed(),
    };
    let arena = RobotArena::new(config).map_err(|e| lib("arena", e))?;
    let data = arena
        .generate(
            &Behavior::ALL[..args.behaviors],
            args.per_behavior,
            args.steps,
            args.seed,
        )
        .map_err(|e| lib("trajectories", e))?;
    let set = if args.extended {
        FeatureSet::Extended90
    } else {
        FeatureSet::Base12
    };
    let test_out = sibling(&args.out, ".test.csv");
    for (path, trajs) in [(&args.out, &data.train), (&test_out, &data.test)] {
        write_set(&arena, trajs, set, path)?;
    }
    if !args.quiet {
        eprintln!(
            "wrote {} ({} trajectories, {} features) and its labels, and the test set {}",
            args.out.display(),
            data.train.len(),
            set.len(),
            test_out.display()
        );
    }
    Ok(())
}

fn write_set(
    arena: &RobotArena,
    trajs: &[SimTrajectory],
    set: FeatureSet,
    path: &Path,
) -> CliResult<()> {
    let mut names = Vec::with_capacity(trajs.len());
    let mut systems = Vec::with_capacity(trajs.len());
    for t in trajs {
        names.push(t.trajectory.name.clone());
        systems.push(
            arena
                .linear_system(t, set)
                .map_err(|e| CliError::library(format!("trajectory {}", t.trajectory.name), e))?,
        );
    }
    linear::write(path, &names, &systems, &set.names())?;
    let labels = sibling(path, ".labels.csv");
    let mut text = String::from("trajectory,label\n");
    for t in trajs {
        text.push_str(&format!("{},{}\n", t.trajectory.name, t.behavior.label()));
    }
    std::fs::File::create(&labels)
        .and_then(|mut f| f.write_all(text.as_bytes()))
        .map_err(|e| CliError::io(&labels, e))
}

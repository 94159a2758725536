//! `dpmm simulate shapes`: the mixing benchmark's demonstrations
//! ([`dpmm::sim::shapes`]: smooth, low-noise 2-D demonstrations of 24
//! shapes, some alike), written in the `trajectories` format
//! (`trajectory,t,x,y`) with a labels file (`trajectory,label`, the shape's
//! name), ready for `dpmm fit --format trajectories --labels ...`.

use crate::cli::ShapesArgs;
use crate::error::{CliError, CliResult};
use crate::simulate::sibling;
use dpmm::sim::shapes::{self, ShapesConfig};
use std::io::Write;

/// Run `dpmm simulate shapes`.
pub fn run(args: &ShapesArgs) -> CliResult<()> {
    if args.per_shape == 0 || args.steps < 2 {
        return Err(CliError::Usage(
            "--per-shape must be at least 1 and --steps at least 2".into(),
        ));
    }
    let config = ShapesConfig {
        per_shape: args.per_shape,
        steps: args.steps,
        noise_sd: args.noise,
        ..ShapesConfig::default()
    };
    let demos = shapes::generate(&config, args.seed)
        .map_err(|e| CliError::library("simulating the shapes", e))?;
    let mut text = String::from("trajectory,t,x,y\n");
    let mut labels = String::from("trajectory,label\n");
    for d in &demos {
        let t = &d.trajectory;
        for r in 0..t.states.nrows() {
            text.push_str(&format!(
                "{},{},{},{}\n",
                t.name,
                r as f64 * t.dt,
                t.states[(r, 0)],
                t.states[(r, 1)]
            ));
        }
        labels.push_str(&format!("{},{}\n", t.name, d.shape.name()));
    }
    let labels_path = sibling(&args.out, ".labels.csv");
    for (path, body) in [(&args.out, &text), (&labels_path, &labels)] {
        std::fs::File::create(path)
            .and_then(|mut f| f.write_all(body.as_bytes()))
            .map_err(|e| CliError::io(path, e))?;
    }
    if !args.quiet {
        eprintln!(
            "wrote {} ({} demonstrations of {} shapes) and {}",
            args.out.display(),
            demos.len(),
            shapes::Shape::ALL.len(),
            labels_path.display()
        );
    }
    Ok(())
}

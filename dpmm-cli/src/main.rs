//! The `dpmm` command line: `dpmm fit`, `dpmm simulate robot`, `dpmm predict`.
//!
//! Every failure is one line on stderr, `error: ...`, and a non-zero exit
//! code (2 for bad input or usage, 130 after Ctrl-C, 1 otherwise); a panic
//! anywhere is caught and reported the same way, without a backtrace.
#![forbid(unsafe_code)]
#![deny(missing_docs)]

mod cli;
mod error;
mod fit;
#[cfg(test)]
mod generated_inputs;
mod input;
#[cfg(feature = "mpi")]
mod mpi_fit;
mod plots;
mod predict;
mod progress;
mod repr;
mod simulate;
mod simulate_shapes;

use cli::{Cli, Command, SimulateCommand};
use error::CliResult;

/// The text of a panic payload.
pub(crate) fn panic_message(p: &(dyn std::any::Any + Send)) -> String {
    if let Some(s) = p.downcast_ref::<&str>() {
        (*s).to_string()
    } else if let Some(s) = p.downcast_ref::<String>() {
        s.clone()
    } else {
        "unknown panic".to_string()
    }
}

/// Parse the command line (`args` includes the program name). For `fit`,
/// records which options were given explicitly.
pub(crate) fn parse<I, T>(args: I) -> Result<Cli, clap::Error>
where
    I: IntoIterator<Item = T>,
    T: Into<std::ffi::OsString> + Clone,
{
    use clap::{CommandFactory, FromArgMatches, parser::ValueSource};
    let command = Cli::command();
    let matches = command.clone().try_get_matches_from(args)?;
    let mut cli = Cli::from_arg_matches(&matches)?;
    if let (Command::Fit(fit), Some(("fit", sub))) = (&mut cli.command, matches.subcommand()) {
        // Options only (the ids also hold clap's group named after FitArgs).
        let options: Vec<String> = command
            .find_subcommand("fit")
            .map(|c| c.get_arguments().map(|a| a.get_id().to_string()).collect())
            .unwrap_or_default();
        fit.given = sub
            .ids()
            .filter(|id| options.iter().any(|o| o == id.as_str()))
            .filter(|id| sub.value_source(id.as_str()) == Some(ValueSource::CommandLine))
            .map(|id| id.as_str().to_string())
            .collect();
    }
    Ok(cli)
}

fn run(cli: &Cli) -> CliResult<()> {
    match &cli.command {
        Command::Fit(args) => fit::run(args),
        Command::Simulate(SimulateCommand::Robot(args)) => simulate::robot(args),
        Command::Simulate(SimulateCommand::Shapes(args)) => simulate_shapes::run(args),
        Command::Predict(args) => predict::run(args),
        Command::Check(args) => fit::check(args),
        #[cfg(feature = "mpi")]
        Command::MpiFit(args) => mpi_fit::run(args),
    }
}

fn main() {
    let cli = parse(std::env::args_os()).unwrap_or_else(|e| e.exit());
    // Panics are reported as one line by us, not by the default hook.
    std::panic::set_hook(Box::new(|_| {}));
    let code = match std::panic::catch_unwind(|| run(&cli)) {
        Ok(Ok(())) => 0,
        Ok(Err(e)) => {
            eprintln!("error: {e}");
            e.exit_code()
        }
        Err(panic) => {
            let msg = panic_message(&*panic);
            if msg.starts_with("not yet implemented") || msg.starts_with("not implemented") {
                eprintln!(
                    "error: a library piece this command needs is not implemented yet in this build ({msg})"
                );
            } else {
                eprintln!("error: internal error: {msg}");
            }
            101
        }
    };
    std::process::exit(code);
}

//! Errors of the command line, each printed as one line: `error: <what>`.
//!
//! Input errors name the file, the line (1-based, as an editor shows it) and
//! the column (by index and header name) or the trajectory id, so a user can
//! find the bad cell without a debugger.

use std::fmt;

/// Result alias of the CLI.
pub type CliResult<T> = std::result::Result<T, CliError>;

/// Everything that can stop a `dpmm` command.
#[derive(Debug)]
pub enum CliError {
    /// A problem at a place in an input file.
    Input {
        /// The file.
        file: String,
        /// 1-based line number, if known.
        line: Option<u64>,
        /// Column (1-based index and header name), if known.
        column: Option<(usize, String)>,
        /// What is wrong.
        message: String,
    },
    /// A problem with one trajectory of an input file.
    Trajectory {
        /// The file.
        file: String,
        /// The trajectory id.
        trajectory: String,
        /// What is wrong.
        message: String,
    },
    /// Inconsistent or invalid options.
    Usage(String),
    /// A file-system failure.
    Io {
        /// The path at fault.
        path: String,
        /// The underlying message.
        message: String,
    },
    /// An error returned by the dpmm library, with what the CLI was doing.
    Library {
        /// What the CLI was doing.
        context: String,
        /// The library's error.
        source: dpmm::DpmmError,
    },
    /// The run was interrupted (Ctrl-C) after saving a resumable state.
    Interrupted {
        /// The run directory to resume.
        dir: String,
    },
}

impl CliError {
    /// An input error at `file:line`, optionally at a column.
    pub fn input(
        file: &str,
        line: Option<u64>,
        column: Option<(usize, &str)>,
        message: impl Into<String>,
    ) -> Self {
        CliError::Input {
            file: file.to_string(),
            line,
            column: column.map(|(i, n)| (i, n.to_string())),
            message: message.into(),
        }
    }

    /// An error about one trajectory of `file`.
    pub fn trajectory(file: &str, trajectory: &str, message: impl Into<String>) -> Self {
        CliError::Trajectory {
            file: file.to_string(),
            trajectory: trajectory.to_string(),
            message: message.into(),
        }
    }

    /// An i/o error on `path`.
    pub fn io(path: impl AsRef<std::path::Path>, err: impl fmt::Display) -> Self {
        CliError::Io {
            path: path.as_ref().display().to_string(),
            message: err.to_string(),
        }
    }

    /// A library error with context.
    pub fn library(context: impl Into<String>, source: dpmm::DpmmError) -> Self {
        CliError::Library {
            context: context.into(),
            source,
        }
    }

    /// The process exit code for this error: 2 for bad usage or input,
    /// 130 for an interruption (as shells report SIGINT), 1 otherwise.
    #[must_use]
    pub fn exit_code(&self) -> i32 {
        match self {
            CliError::Input { .. } | CliError::Trajectory { .. } | CliError::Usage(_) => 2,
            CliError::Interrupted { .. } => 130,
            _ => 1,
        }
    }
}

impl fmt::Display for CliError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            CliError::Input {
                file,
                line,
                column,
                message,
            } => {
                write!(f, "{file}")?;
                if let Some(line) = line {
                    write!(f, ":{line}")?;
                }
                if let Some((idx, name)) = column {
                    write!(f, ": column {idx} ({name:?})")?;
                }
                write!(f, ": {message}")
            }
            CliError::Trajectory {
                file,
                trajectory,
                message,
            } => write!(f, "{file}: trajectory {trajectory:?}: {message}"),
            CliError::Usage(m) => write!(f, "{m}"),
            CliError::Io { path, message } => write!(f, "{path}: {message}"),
            CliError::Library { context, source } => write!(f, "{context}: {source}"),
            CliError::Interrupted { dir } => write!(
                f,
                "interrupted; the files in {dir} are valid; continue with `dpmm fit --resume {dir}`"
            ),
        }
    }
}

impl std::error::Error for CliError {}

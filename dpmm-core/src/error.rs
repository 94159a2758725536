//! Typed errors of the runtime.
//!
//! Every error names what is at fault: the trajectory (by its name in the
//! [`Dataset`](crate::data::Dataset) or its index), the field, and the value,
//! so a user can find the bad row without a debugger. The library never panics
//! on user data and never returns a NaN silently: it returns one of these.

use thiserror::Error;

/// Result alias used throughout the crate.
pub type Result<T, E = DpmmError> = std::result::Result<T, E>;

/// Everything that can go wrong in `dpmm-core`.
#[derive(Debug, Clone, PartialEq, Error)]
#[non_exhaustive]
pub enum DpmmError {
    /// A value that must be finite is NaN or infinite.
    #[error("trajectory {trajectory}: {field} has a non-finite value {value} at row {row}")]
    NonFinite {
        /// Name (or index) of the trajectory.
        trajectory: String,
        /// Which field (`y`, `x`, `state`, ...).
        field: String,
        /// Row index within the field.
        row: usize,
        /// The offending value.
        value: f64,
    },
    /// A trajectory has fewer steps than its representation needs.
    #[error("trajectory {trajectory}: {got} steps, but the representation needs at least {needed}")]
    TooShort {
        /// Name (or index) of the trajectory.
        trajectory: String,
        /// Minimum number of steps.
        needed: usize,
        /// Number of steps present.
        got: usize,
    },
    /// Two sizes that must agree do not.
    #[error("trajectory {trajectory}: {field} has dimension {got}, expected {expected}")]
    DimensionMismatch {
        /// Name (or index) of the trajectory, or `"-"` when not tied to one.
        trajectory: String,
        /// Which field.
        field: String,
        /// Expected size.
        expected: usize,
        /// Actual size.
        got: usize,
    },
    /// Input that must not be empty is.
    #[error("empty input: {what}")]
    Empty {
        /// What is empty.
        what: String,
    },
    /// A parameter is outside its domain (for example a negative variance).
    #[error("invalid parameter {name} = {value}: {reason}")]
    InvalidParameter {
        /// Parameter name.
        name: String,
        /// Its value.
        value: f64,
        /// Why it is invalid.
        reason: String,
    },
    /// A matrix that must be positive definite is not, even after bounded jitter.
    #[error("{context}: matrix is not positive definite (after jitter up to {jitter:e})")]
    NotPositiveDefinite {
        /// Where it happened.
        context: String,
        /// Largest jitter tried.
        jitter: f64,
    },
    /// A numerical result came out non-finite.
    #[error("{context}: numerical result is not finite")]
    Numerical {
        /// Where it happened.
        context: String,
    },
    /// A configuration problem (inconsistent settings, unknown names).
    #[error("invalid configuration: {0}")]
    Config(String),
    /// Input/output failure, with the path or stream at fault.
    #[error("i/o error on {path}: {message}")]
    Io {
        /// File or stream.
        path: String,
        /// The underlying message.
        message: String,
    },
}

impl DpmmError {
    /// Shorthand for [`DpmmError::InvalidParameter`].
    pub fn invalid(name: &str, value: f64, reason: &str) -> Self {
        DpmmError::InvalidParameter {
            name: name.to_string(),
            value,
            reason: reason.to_string(),
        }
    }
}

/// Return `Ok(value)` if it is finite and strictly positive, else an
/// [`DpmmError::InvalidParameter`] naming it.
///
/// ```
/// assert!(dpmm_core::error::positive("sigma2", 1.0).is_ok());
/// assert!(dpmm_core::error::positive("sigma2", -1.0).is_err());
/// ```
pub fn positive(name: &str, value: f64) -> Result<f64> {
    if value.is_finite() && value > 0.0 {
        Ok(value)
    } else {
        Err(DpmmError::invalid(name, value, "must be finite and > 0"))
    }
}

/// Return `Ok(value)` if it is finite and `>= 0`.
pub fn non_negative(name: &str, value: f64) -> Result<f64> {
    if value.is_finite() && value >= 0.0 {
        Ok(value)
    } else {
        Err(DpmmError::invalid(name, value, "must be finite and >= 0"))
    }
}

//! The Dirichlet process's own pieces, shared by every mixture: the
//! partition, the categorical draw of an assignment step, and the
//! concentration update.
//!
//! - [`Partition`]: labels, counts, per-cluster [`SuffStats`](crate::data::SuffStats)
//!   and per-cluster parameters, with `unassign` / `reassign`, new clusters,
//!   and removal of empty clusters that leaves every other cluster's
//!   parameters untouched.
//! - [`sample_log_weights`] and its in-place and lazy variants: the
//!   log-sum-exp categorical draw ([`categorical`]).
//! - [`Concentration`]: `alpha` fixed, or Escobar & West (1995).
//! - [`ln_crp`]: the CRP prior of a partition ([`crp`]).
//!
//! The assignment sweep itself (Neal's Algorithms 2 and 8) is
//! [`crate::engine::assignment_sweep`]; its textbook form, kept as the test
//! oracle, is [`crate::testing::reference`].

pub mod categorical;
pub mod crp;
pub mod partition;

pub use categorical::{sample_log_weights, sample_log_weights_in_place, sample_log_weights_lazy};
pub use crp::{ln_crp, ln_crp_split_ratio};
pub use partition::{Partition, UNASSIGNED};
// the screens' margin, with its compile-time check against the exponential
pub use crate::tolerances::NEGLIGIBLE_LOG_WEIGHT;

use crate::error::{DpmmError, Result};
use rand::Rng;

/// The DP concentration `alpha`: fixed, or `Gamma(shape, rate)` updated by
/// Escobar & West (1995) ([`crate::conjugate::lasso::escobar_west`], MATH.md
/// section 4).
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Concentration {
    /// Fixed `alpha > 0`.
    Fixed(f64),
    /// `alpha ~ Gamma(shape, rate)`.
    EscobarWest {
        /// Shape `a_alpha > 0`.
        shape: f64,
        /// Rate `b_alpha > 0`.
        rate: f64,
    },
}

impl Concentration {
    /// Validate the settings (positive, finite).
    pub fn validate(&self) -> Result<()> {
        match *self {
            Self::Fixed(a) => crate::error::positive("alpha", a).map(|_| ()),
            Self::EscobarWest { shape, rate } => {
                crate::error::positive("alpha prior shape", shape)?;
                crate::error::positive("alpha prior rate", rate).map(|_| ())
            }
        }
    }

    /// The next value of `alpha` given `k` occupied clusters among `m` items.
    pub fn update<R: Rng + ?Sized>(
        &self,
        alpha: f64,
        k: usize,
        m: usize,
        rng: &mut R,
    ) -> Result<f64> {
        match *self {
            Self::Fixed(a) => Ok(a),
            Self::EscobarWest { shape, rate } => {
                if k == 0 || m == 0 {
                    return Err(DpmmError::Config(
                        "concentration update with no items".into(),
                    ));
                }
                crate::conjugate::lasso::escobar_west(alpha, k, m, shape, rate, rng)
            }
        }
    }
}

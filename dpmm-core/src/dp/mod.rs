//! The DP partition and the assignment kernels (Neal 2000, Algorithms 2 and 8),
//! and the concentration update.
//!
//! - [`Partition`]: labels, counts, per-cluster [`SuffStats`](crate::data::SuffStats)
//!   and per-cluster parameters, with `unassign` / `reassign`, new clusters,
//!   and removal of empty clusters that leaves every other cluster's
//!   parameters untouched.
//! - [`Component`], [`CollapsedNew`], [`AuxiliaryNew`]: the three small traits
//!   a model implements to use the kernels (see [`component`]).
//! - [`algorithm2_sweep`], [`algorithm8_sweep`]: one sweep over all items;
//!   [`AssignmentKernel`] names them for configuration and plans.
//! - [`Concentration`]: `alpha` fixed, or Escobar & West (1995).
//!
//! Reference: R. M. Neal (2000), "Markov chain sampling methods for Dirichlet
//! process mixture models", JCGS 9(2):249-265.

pub mod component;
pub mod kernels;
pub mod partition;

pub use component::{AuxiliaryNew, CollapsedNew, Component};
pub use kernels::{
    KernelScratch, algorithm2_sweep, algorithm8_sweep, sample_log_weights,
    sample_log_weights_in_place, sample_log_weights_lazy,
};
pub use partition::{Partition, UNASSIGNED};
// the screens' margin, with its compile-time check against the exponential
pub use crate::tolerances::NEGLIGIBLE_LOG_WEIGHT;

use crate::error::{DpmmError, Result};
use rand::Rng;

/// The assignment kernels, for configuration and sampler plans.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum AssignmentKernel {
    /// Neal (2000) Algorithm 2: existing clusters weighted by
    /// `n_{-i,k} F(y_i | phi_k)`, a new one by `alpha q0_i` with `q0_i` the
    /// marginal under the base measure.
    ///
    /// Pros: one new-cluster option with the full marginal, so it opens
    /// clusters readily when `q0` is exact; cheapest per item.
    /// Cons: needs `q0` in closed form and a posterior draw for the new
    /// cluster; with an approximate `q0` (the paper's Laplace marginal,
    /// MATH.md section 5) the chain targets the wrong posterior.
    Algorithm2,
    /// Neal (2000) Algorithm 8 with `m_aux` auxiliary components drawn from
    /// the prior (a singleton's own cluster being the first).
    ///
    /// Pros: needs only draws from the prior and the likelihood, so it is
    /// exact for non-conjugate priors; with the auxiliary scales of MATH.md
    /// section 6 (`beta` integrated out given `tau2`) it is exact for the
    /// Laplace prior. Cons: `m_aux` weight evaluations per item (`O(p^3)`
    /// each in the partially collapsed scheme); small `m_aux` mixes more
    /// slowly over new clusters.
    Algorithm8 {
        /// Number of auxiliary components (`>= 1`).
        m_aux: usize,
    },
}

impl AssignmentKernel {
    /// A short name for plans and reports.
    #[must_use]
    pub fn name(&self) -> &'static str {
        match self {
            Self::Algorithm2 => "Neal (2000) Algorithm 2",
            Self::Algorithm8 { .. } => "Neal (2000) Algorithm 8",
        }
    }
}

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

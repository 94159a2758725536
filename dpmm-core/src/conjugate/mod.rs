//! The open registry of closed-form conditional updates.
//!
//! A rule is one impl of [`Conjugate`]: a prior family (the `Self` type) for a
//! parameter, observed through a likelihood-and-link described by a
//! [`Likelihood`] marker type whose `Stats` carry what the posterior needs.
//! Users add rules in their own crates by implementing the trait; the
//! `model!` macro refers to rules only through the trait.
//!
//! SKELETON: the trait shape and the Bayesian-Lasso function signatures in
//! [`lasso`] are fixed by the integrator; the owner of this module writes the
//! bodies, the common families, and may add items.

pub mod escobar_west;
pub mod lasso;

pub use escobar_west::EscobarWest;

use crate::dist::Dist;
use crate::error::Result;

/// A likelihood-and-link through which a parameter is observed; `Stats` is
/// the summary of the data that the posterior depends on.
pub trait Likelihood {
    /// Sufficient statistics of the observations for this parameter.
    type Stats;
}

/// A closed-form rule: prior `Self` combined with likelihood `L` gives a
/// posterior of known family.
pub trait Conjugate<L: Likelihood> {
    /// The posterior family.
    type Posterior: Dist;
    /// The posterior given the statistics.
    fn posterior(&self, stats: &L::Stats) -> Result<Self::Posterior>;
}

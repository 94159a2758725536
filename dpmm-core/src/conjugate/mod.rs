//! The open registry of closed-form conditional updates.
//!
//! A rule is one impl of [`Conjugate`]: a prior family (the `Self` type) for a
//! parameter, observed through a likelihood-and-link described by a
//! [`Likelihood`] marker type whose `Stats` carry what the posterior needs.
//! The rule returns the posterior as a distribution value
//! ([`crate::dist`]), so a test can evaluate its density, CDF and moments,
//! not only draw from it. The `model!` macro refers to rules only through the
//! trait (and names them in its sampler plan through [`Conjugate::NAME`] and
//! [`Conjugate::CITATION`]).
//!
//! # Built-in rules
//!
//! | prior (`Self`) | likelihood `L` | `L::Stats` | posterior | source |
//! |---|---|---|---|---|
//! | [`ScaledDiagNormal`] | [`LinearGaussian`] | [`SuffStats`](crate::data::SuffStats) | [`MvNormalPrecision`](crate::dist::MvNormalPrecision) | Park & Casella 2008; paper Eq. 11 |
//! | [`Exponential`](crate::dist::Exponential) | [`NormalScale`] | [`ScaleObservation`] | [`ReciprocalInverseGaussian`](crate::dist::ReciprocalInverseGaussian) | Park & Casella 2008; paper Eq. 12 |
//! | [`Sigma2Prior`], [`Jeffreys`], [`InvGamma`](crate::dist::InvGamma) | [`NormalVariance`] | [`SquaresStats`] | [`InvGamma`](crate::dist::InvGamma) | MATH.md s. 4 (corrected Eq. 13); BDA3 s. 2.6 |
//! | [`Gamma`](crate::dist::Gamma) | [`NormalPrecision`] | [`SquaresStats`] | [`Gamma`](crate::dist::Gamma) | BDA3 s. 2.6 |
//! | [`Gamma`](crate::dist::Gamma) | [`ExponentialRate`] | [`ExponentialStats`] | [`Gamma`](crate::dist::Gamma) | paper Eq. 14 (factor 1/2); BDA3 s. 2.6 |
//! | [`Gamma`](crate::dist::Gamma) | [`PoissonRate`] | [`PoissonStats`] | [`Gamma`](crate::dist::Gamma) | BDA3 s. 2.6 |
//! | [`Gamma`](crate::dist::Gamma) | [`CrpPartition`] | [`CrpStats`] | [`EscobarWest`] | Escobar & West 1995 |
//! | [`Normal`](crate::dist::Normal) | [`NormalMean`] | [`NormalMeanStats`] | [`Normal`](crate::dist::Normal) | BDA3 s. 2.5 |
//! | [`Normal`](crate::dist::Normal) | [`NormalMeanHetero`] | [`PrecisionStats`] | [`Normal`](crate::dist::Normal) | BDA3 s. 2.5 (a precision per observation) |
//! | [`ScaledNormal`] | [`NormalMean`] | [`NormalMeanStats`] | [`Normal`](crate::dist::Normal) | BDA3 s. 3.3 |
//! | [`NormalInvGamma`](crate::dist::NormalInvGamma) | [`NormalMeanVariance`] | [`NormalSample`] | [`NormalInvGamma`](crate::dist::NormalInvGamma) | BDA3 s. 3.3 |
//! | [`Beta`](crate::dist::Beta) | [`Binomial`] | [`BinomialStats`] | [`Beta`](crate::dist::Beta) | BDA3 s. 2.4 |
//! | [`Dirichlet`](crate::dist::Dirichlet) | [`Categorical`] | `Vec<usize>` (counts) | [`Dirichlet`](crate::dist::Dirichlet) | BDA3 s. 3.4 |
//!
//! # Adding a rule in your own crate
//!
//! Define a marker type for the likelihood (with the statistics it needs) and
//! implement [`Conjugate`] for the prior. The orphan rules allow the prior to
//! be a type of this crate as long as the likelihood marker is yours. Here a
//! user adds the Beta-Geometric rule (`y_i` failures before the first
//! success, `y_i ~ Geometric(p)`, `p ~ Beta(a, b)` gives
//! `p | y ~ Beta(a + n, b + sum y)`):
//!
//! ```
//! use dpmm_core::conjugate::{Conjugate, Likelihood};
//! use dpmm_core::dist::{Beta, Univariate};
//! use dpmm_core::Result;
//!
//! /// Failures before the first success, `y ~ Geometric(p)`.
//! pub struct Geometric;
//! /// `(n, sum of y)`.
//! pub struct GeometricStats { pub n: usize, pub failures: u64 }
//! impl Likelihood for Geometric {
//!     type Stats = GeometricStats;
//! }
//! impl Conjugate<Geometric> for Beta {
//!     type Posterior = Beta;
//!     const NAME: &'static str = "Beta-Geometric";
//!     const CITATION: &'static str = "conjugacy of the beta family for Bernoulli trials";
//!     fn posterior(&self, s: &GeometricStats) -> Result<Beta> {
//!         Beta::new(self.alpha() + s.n as f64, self.beta() + s.failures as f64)
//!     }
//! }
//!
//! let prior = Beta::new(1.0, 1.0)?;
//! // Beta is the prior of several rules, so name the likelihood:
//! let post = Conjugate::<Geometric>::posterior(&prior, &GeometricStats { n: 3, failures: 5 })?;
//! assert_eq!(post.mean(), Some(4.0 / 10.0));
//! // The plan entry a sampler would print:
//! assert_eq!(<Beta as Conjugate<Geometric>>::NAME, "Beta-Geometric");
//! # Ok::<(), dpmm_core::DpmmError>(())
//! ```
//!
//! A prior type may serve several rules (here [`Beta`](crate::dist::Beta) is
//! also the prior of [`Binomial`]), so a call names the likelihood when the
//! prior alone does not determine it: `Conjugate::<L>::posterior(&prior,
//! &stats)`. Generated code always uses this fully qualified form.
//!
//! Test a new rule with [`crate::testing::ks`] (draws against its exact CDF)
//! and [`crate::testing::conditional`] (draws against importance-weighted
//! prior draws, which needs only the prior and the likelihood).

pub mod escobar_west;
mod families;
pub mod inv_gamma_scale;
pub mod lasso;
mod likelihoods;

pub use escobar_west::EscobarWest;
pub use families::ScaledNormal;
pub use lasso::{Jeffreys, ScaledDiagNormal, Sigma2Prior};
pub use likelihoods::{
    Binomial, BinomialStats, Categorical, CrpPartition, CrpStats, ExponentialRate,
    ExponentialStats, LinearGaussian, NormalMean, NormalMeanHetero, NormalMeanStats,
    NormalMeanVariance, NormalPrecision, NormalSample, NormalScale, NormalVariance, PoissonRate,
    PoissonStats, PrecisionStats, ScaleObservation, SquaresStats,
};

use crate::dist::Dist;
use crate::error::Result;

/// A likelihood-and-link through which a parameter is observed; `Stats` is
/// the summary of the data that the posterior depends on.
pub trait Likelihood {
    /// Sufficient statistics of the observations for this parameter.
    type Stats;
}

/// A closed-form rule: prior `Self` combined with likelihood `L` gives a
/// posterior of known family. One impl per (prior, likelihood, link) pair;
/// see the module documentation for the built-in set and how to add one.
pub trait Conjugate<L: Likelihood> {
    /// The posterior family.
    type Posterior: Dist;
    /// A short name of the rule for sampler plans (e.g. `"Gamma-Poisson"`).
    const NAME: &'static str = "user-defined conjugate rule";
    /// Where the formula comes from (paper equation, book section).
    const CITATION: &'static str = "";
    /// The posterior given the statistics.
    fn posterior(&self, stats: &L::Stats) -> Result<Self::Posterior>;
}

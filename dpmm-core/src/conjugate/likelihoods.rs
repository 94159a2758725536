//! Likelihood markers of the built-in rules and the statistics each carries.
//!
//! A marker is a zero-sized type naming an observation model and link; its
//! [`Likelihood::Stats`] is everything a conjugate posterior needs from the data.

use super::Likelihood;
use crate::data::SuffStats;

/// `Y ~ N(X beta, sigma2 I)`, observed through [`SuffStats`] (MATH.md section 2).
#[derive(Debug, Clone, Copy, Default)]
pub struct LinearGaussian;
impl Likelihood for LinearGaussian {
    type Stats = SuffStats;
}

/// A coefficient observed through its scale: `b ~ N(0, sigma2 tau2)`, with
/// `tau2` the parameter (the Bayesian-Lasso scale mixture, paper Eq. 4).
#[derive(Debug, Clone, Copy, Default)]
pub struct NormalScale;
/// The coefficient `b` and the known `sigma2` of [`NormalScale`].
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ScaleObservation {
    /// The coefficient value `b` (may be 0).
    pub value: f64,
    /// The known variance factor `sigma2`.
    pub sigma2: f64,
}
impl Likelihood for NormalScale {
    type Stats = ScaleObservation;
}

/// `z_i ~ N(0, c_i sigma2)` with known `c_i`, `sigma2` the parameter: a
/// normal variance with known means (residuals, or coefficients with a
/// `sigma2`-scaled prior).
#[derive(Debug, Clone, Copy, Default)]
pub struct NormalVariance;
/// `z_i ~ N(0, c_i / tau)` with known `c_i`, the precision `tau` the parameter.
#[derive(Debug, Clone, Copy, Default)]
pub struct NormalPrecision;
/// Count and weighted sum of squares `ss = sum_i z_i^2 / c_i`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SquaresStats {
    /// Number of normal terms `n` (for the Bayesian-Lasso `sigma2`: `N + K p`).
    pub n: usize,
    /// `sum_i z_i^2 / c_i` (for the Bayesian-Lasso `sigma2`:
    /// `sum_k RSS_k + sum_k beta_k' D_k^-1 beta_k`).
    pub ss: f64,
}
impl Likelihood for NormalVariance {
    type Stats = SquaresStats;
}
impl Likelihood for NormalPrecision {
    type Stats = SquaresStats;
}

/// `x_i ~ Exponential(rate = factor * theta)`, `theta` the parameter. The
/// Bayesian-Lasso scales are this with `factor = 1/2`: `tau2_j ~
/// Exponential(lambda2 / 2)` (paper Eq. 5).
#[derive(Debug, Clone, Copy, Default)]
pub struct ExponentialRate;
/// `n`, `sum x_i` and the known link factor of [`ExponentialRate`].
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ExponentialStats {
    /// Number of observations.
    pub n: usize,
    /// `sum_i x_i`.
    pub sum: f64,
    /// The known factor `c` in `rate = c theta`.
    pub factor: f64,
}
impl Likelihood for ExponentialRate {
    type Stats = ExponentialStats;
}

/// `y_i ~ Poisson(e_i theta)` with known exposures `e_i`.
#[derive(Debug, Clone, Copy, Default)]
pub struct PoissonRate;
/// Total count and total exposure of [`PoissonRate`].
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PoissonStats {
    /// `sum_i y_i`.
    pub count: u64,
    /// `sum_i e_i` (the number of observations when every exposure is 1).
    pub exposure: f64,
}
impl Likelihood for PoissonRate {
    type Stats = PoissonStats;
}

/// The Chinese-restaurant-process law of a partition, observed through its
/// number of blocks; the parameter is the concentration `alpha`.
#[derive(Debug, Clone, Copy, Default)]
pub struct CrpPartition;
/// `K` blocks among `m` items, and the current `alpha` the Escobar-West
/// data-augmentation step starts from.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct CrpStats {
    /// Occupied clusters `K`.
    pub k: usize,
    /// Items `m`.
    pub m: usize,
    /// The current concentration.
    pub alpha: f64,
}
impl Likelihood for CrpPartition {
    type Stats = CrpStats;
}

/// `x_i ~ N(theta, v)` with `v` known, `theta` the parameter.
#[derive(Debug, Clone, Copy, Default)]
pub struct NormalMean;
/// `n`, `sum x_i` and the known observation variance of [`NormalMean`].
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct NormalMeanStats {
    /// Number of observations.
    pub n: usize,
    /// `sum_i x_i`.
    pub sum: f64,
    /// The known variance `v` of each observation.
    pub variance: f64,
}
impl Likelihood for NormalMean {
    type Stats = NormalMeanStats;
}

/// `x_k ~ N(theta, v_k)` with every `v_k` known (possibly different), `theta`
/// the parameter: a mean shared by Normal children of different variances
/// (a coefficient mean shared across clusters, `beta_kj ~ N(mu_j, v_kj)`).
#[derive(Debug, Clone, Copy, Default)]
pub struct NormalMeanHetero;
/// `sum_k 1 / v_k` and `sum_k x_k / v_k` of [`NormalMeanHetero`].
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PrecisionStats {
    /// `sum_k 1 / v_k` (`>= 0`; `0` for no observations).
    pub precision: f64,
    /// `sum_k x_k / v_k`.
    pub weighted_sum: f64,
}
impl Likelihood for NormalMeanHetero {
    type Stats = PrecisionStats;
}

/// `x_i ~ N(mu, sigma2)`, both unknown: the parameter is the pair.
#[derive(Debug, Clone, Copy, Default)]
pub struct NormalMeanVariance;
/// `n`, `sum x_i`, `sum x_i^2` of [`NormalMeanVariance`].
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct NormalSample {
    /// Number of observations.
    pub n: usize,
    /// `sum_i x_i`.
    pub sum: f64,
    /// `sum_i x_i^2`.
    pub sum_sq: f64,
}
impl Likelihood for NormalMeanVariance {
    type Stats = NormalSample;
}

/// `y_i ~ Binomial(t_i, p)` (Bernoulli when every `t_i = 1`).
#[derive(Debug, Clone, Copy, Default)]
pub struct Binomial;
/// Successes and trials of [`Binomial`].
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct BinomialStats {
    /// Total successes.
    pub successes: u64,
    /// Total trials (`>= successes`).
    pub trials: u64,
}
impl Likelihood for Binomial {
    type Stats = BinomialStats;
}

/// `c_i ~ Categorical(pi)` over `K` categories, observed through the counts.
#[derive(Debug, Clone, Copy, Default)]
pub struct Categorical;
impl Likelihood for Categorical {
    type Stats = Vec<usize>;
}

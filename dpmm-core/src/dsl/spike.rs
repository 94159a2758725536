//! Spike-and-slab coefficients with a continuous spike (George & McCulloch
//! 1993): `g[j] ~ Bernoulli(pi)`, `beta[j] ~ Normal(0, k_j (g_j s_slab + (1 -
//! g_j) s_spike))` with `s_spike < s_slab`, `pi ~ Beta(a, b)`. Both components
//! are Gaussian, so every update is exact and the coefficient update is the
//! linear-Gaussian one with prior variances `k_j d_j`, `d_j` the chosen
//! component's factor.
//!
//! The indicator's conditional given `beta_j` ([`indicator_law`]) compares
//! the two Gaussian densities; `pi`'s is the registry rule `Beta x Binomial`
//! on the indicators ([`inclusion_law`]).

use crate::conjugate::{Binomial, BinomialStats, Conjugate};
use crate::dist::{Bernoulli, Beta, Dist, Normal};
use crate::error::Result;

/// The conditional of `g_j` given `beta_j`, the inclusion probability `pi`
/// and the prior variances of the two components, `v_slab = k_j s_slab` and
/// `v_spike = k_j s_spike`: `P(g_j = 1) ∝ pi N(beta_j; 0, v_slab)` against
/// `(1 - pi) N(beta_j; 0, v_spike)`.
///
/// ```
/// use dpmm_core::dist::{Dist, Normal};
/// use dpmm_core::dsl::spike::indicator_law;
/// let law = indicator_law(0.3, 0.2, 10.0, 0.01)?;
/// let (s, n) = (Normal::new(0.0, 10.0)?, Normal::new(0.0, 0.01)?);
/// let w1 = 0.2 * s.ln_pdf(&0.3).exp();
/// let w0 = 0.8 * n.ln_pdf(&0.3).exp();
/// assert!((law.p() - w1 / (w1 + w0)).abs() < 1e-12);
/// # Ok::<(), dpmm_core::DpmmError>(())
/// ```
pub fn indicator_law(beta_j: f64, pi: f64, v_slab: f64, v_spike: f64) -> Result<Bernoulli> {
    let slab = Normal::new(0.0, v_slab)?.ln_pdf(&beta_j);
    let spike = Normal::new(0.0, v_spike)?.ln_pdf(&beta_j);
    Bernoulli::from_ln_weights(pi.ln() + slab, (1.0 - pi).ln() + spike)
}

/// The conditional of the inclusion probability given the indicators:
/// `Beta(a + sum g, b + p - sum g)` (registry rule `Beta x Binomial`).
///
/// ```
/// use dpmm_core::dist::Beta;
/// use dpmm_core::dsl::spike::inclusion_law;
/// let law = inclusion_law(&Beta::new(1.0, 1.0)?, &[true, false, true])?;
/// assert_eq!((law.alpha(), law.beta()), (3.0, 2.0));
/// # Ok::<(), dpmm_core::DpmmError>(())
/// ```
pub fn inclusion_law(prior: &Beta, g: &[bool]) -> Result<Beta> {
    let stats = BinomialStats {
        successes: g.iter().filter(|x| **x).count() as u64,
        trials: g.len() as u64,
    };
    <Beta as Conjugate<Binomial>>::posterior(prior, &stats)
}

//! Escobar & West's (1995) data-augmentation update of the Dirichlet-process
//! concentration `alpha`, and the exact posterior `p(alpha | K, m)` it targets.
//!
//! With a `Gamma(a, b)` prior (shape, rate) and `K` occupied clusters among
//! `m` items, the CRP likelihood of the partition is
//! `alpha^K Gamma(alpha) / Gamma(alpha + m)` (Antoniak 1974), so
//!
//! ```text
//! p(alpha | K, m) ∝ alpha^(a + K - 1) exp(-b alpha) Gamma(alpha) / Gamma(alpha + m).
//! ```
//!
//! Escobar & West (1995, section 6) write `Gamma(alpha)/Gamma(alpha + m) =
//! (alpha + m) B(alpha + 1, m) / (alpha Gamma(m))` and augment with
//! `eta | alpha ~ Beta(alpha + 1, m)`; then `alpha | eta, K` is the mixture
//! `w Gamma(a + K, b - ln eta) + (1 - w) Gamma(a + K - 1, b - ln eta)`,
//! `w / (1 - w) = (a + K - 1) / (m (b - ln eta))` (their Eq. 14; MATH.md section 4).

use crate::dist::{Beta, Dist, Gamma, Univariate};
use crate::error::{DpmmError, Result, positive};
use rand::{Rng, RngExt};
use statrs::function::beta::inv_beta_reg;
use statrs::function::gamma::ln_gamma;

/// Number of midpoint nodes (in the `eta` quantile scale) used by the
/// transition density, CDF and moments of [`EscobarWest`].
const ETA_NODES: usize = 512;

/// The Escobar-West transition from the current `alpha`: the law of the new
/// `alpha` after drawing `eta ~ Beta(alpha + 1, m)` and then the gamma mixture
/// (see the module documentation). [`Dist::draw`] performs both steps; the
/// chain it defines leaves [`EscobarWest::ln_posterior_unnormalised`] invariant.
///
/// [`Dist::ln_pdf`] and [`Univariate::cdf`] are those of the transition
/// kernel (the mixture integrated over `eta`), computed by a 512-node
/// midpoint rule on the `eta` quantile scale (accurate to about `1e-5`
/// relative; not meant for hot loops). For the stationary target use
/// [`EscobarWest::ln_posterior_unnormalised`].
///
/// ```
/// use dpmm_core::conjugate::EscobarWest;
/// use dpmm_core::dist::Dist;
/// use rand::SeedableRng;
/// let ew = EscobarWest::new(1.0, 4, 50, 2.0, 0.5).unwrap();
/// let mut rng = rand::rngs::StdRng::seed_from_u64(9);
/// let next = ew.draw(&mut rng);
/// assert!(next > 0.0);
/// // The target, up to a constant, does not depend on the current alpha:
/// let d = ew.ln_posterior_unnormalised(2.0) - ew.ln_posterior_unnormalised(1.0);
/// assert!(d.is_finite());
/// ```
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct EscobarWest {
    alpha: f64,
    k: usize,
    m: usize,
    a: f64,
    b: f64,
}

impl EscobarWest {
    /// The transition from the current `alpha`, with `k` occupied clusters
    /// among `m` items and a `Gamma(a, b)` (shape, rate) prior.
    ///
    /// Errors: `alpha`, `a` or `b` not finite and > 0; `k = 0`; `k > m`.
    pub fn new(alpha: f64, k: usize, m: usize, a: f64, b: f64) -> Result<Self> {
        let alpha = positive("alpha", alpha)?;
        let a = positive("alpha prior shape a", a)?;
        let b = positive("alpha prior rate b", b)?;
        if k == 0 {
            return Err(DpmmError::invalid(
                "k (occupied clusters)",
                0.0,
                "must be >= 1",
            ));
        }
        if k > m {
            return Err(DpmmError::invalid(
                "k (occupied clusters)",
                k as f64,
                &format!("exceeds the number of items m = {m}"),
            ));
        }
        Ok(Self { alpha, k, m, a, b })
    }

    /// The current `alpha` the transition starts from.
    #[must_use]
    pub fn current(&self) -> f64 {
        self.alpha
    }

    /// `ln p(alpha | K, m)` up to an additive constant:
    /// `(a + K - 1) ln alpha - b alpha + ln Gamma(alpha) - ln Gamma(alpha + m)`;
    /// `-inf` for `alpha <= 0`.
    #[must_use]
    pub fn ln_posterior_unnormalised(&self, alpha: f64) -> f64 {
        ln_concentration_posterior(alpha, self.k, self.m, self.a, self.b)
    }

    /// The gamma mixture given `eta`: `(w, Gamma(a + K, r), Gamma(a + K - 1, r))`,
    /// `r = b - ln eta`.
    fn mixture(&self, eta: f64) -> (f64, Gamma, Gamma) {
        let eta = eta.max(f64::MIN_POSITIVE);
        let rate = self.b - eta.ln();
        let shape = self.a + self.k as f64;
        let odds = (shape - 1.0) / (self.m as f64 * rate);
        let w = odds / (1.0 + odds);
        // `shape - 1 = a + K - 1 >= a > 0` and `rate >= b > 0`, both finite.
        let g1 = Gamma::new(shape, rate).expect("validated shape and rate");
        let g0 = Gamma::new(shape - 1.0, rate).expect("validated shape and rate");
        (w, g1, g0)
    }

    /// `E[f(w, g1, g0)]` over `eta ~ Beta(alpha + 1, m)` by the midpoint rule
    /// on the quantile scale.
    fn expect_over_eta(&self, f: impl Fn(f64, &Gamma, &Gamma) -> f64) -> f64 {
        let (p, q) = (self.alpha + 1.0, self.m as f64);
        let mut s = 0.0;
        for i in 0..ETA_NODES {
            let u = (i as f64 + 0.5) / ETA_NODES as f64;
            let eta = inv_beta_reg(p, q, u);
            let (w, g1, g0) = self.mixture(eta);
            s += f(w, &g1, &g0);
        }
        s / ETA_NODES as f64
    }
}

/// `ln p(alpha | K, m)` up to an additive constant, for a `Gamma(a, b)`
/// (shape, rate) prior: `(a + K - 1) ln alpha - b alpha + ln Gamma(alpha) -
/// ln Gamma(alpha + m)` (Escobar & West 1995, Eq. 13; Antoniak 1974).
/// `-inf` for `alpha <= 0` or non-finite.
///
/// ```
/// use dpmm_core::conjugate::escobar_west::ln_concentration_posterior;
/// // m = 1 item, K = 1: Gamma(alpha) / Gamma(alpha + 1) = 1 / alpha.
/// let v = ln_concentration_posterior(2.0, 1, 1, 1.0, 1.0);
/// assert!((v - (-2.0)).abs() < 1e-12); // alpha^1 e^(-alpha) / alpha
/// ```
#[must_use]
pub fn ln_concentration_posterior(alpha: f64, k: usize, m: usize, a: f64, b: f64) -> f64 {
    if !(alpha.is_finite() && alpha > 0.0) {
        return f64::NEG_INFINITY;
    }
    (a + k as f64 - 1.0) * alpha.ln() - b * alpha + ln_gamma(alpha) - ln_gamma(alpha + m as f64)
}

impl Dist for EscobarWest {
    type Value = f64;
    fn draw<R: Rng + ?Sized>(&self, rng: &mut R) -> f64 {
        let eta = Beta::new(self.alpha + 1.0, self.m as f64)
            .expect("alpha + 1 > 0 and m >= 1")
            .draw(rng);
        let (w, g1, g0) = self.mixture(eta);
        let u: f64 = rng.random();
        if u < w { g1.draw(rng) } else { g0.draw(rng) }
    }
    fn ln_pdf(&self, x: &f64) -> f64 {
        if x.is_nan() || *x <= 0.0 {
            return f64::NEG_INFINITY;
        }
        self.expect_over_eta(|w, g1, g0| w * g1.ln_pdf(x).exp() + (1.0 - w) * g0.ln_pdf(x).exp())
            .ln()
    }
}

impl Univariate for EscobarWest {
    fn cdf(&self, x: f64) -> f64 {
        if x <= 0.0 {
            return 0.0;
        }
        self.expect_over_eta(|w, g1, g0| w * g1.cdf(x) + (1.0 - w) * g0.cdf(x))
    }
    fn mean(&self) -> Option<f64> {
        Some(self.expect_over_eta(|w, g1, g0| {
            w * g1.shape() / g1.rate() + (1.0 - w) * g0.shape() / g0.rate()
        }))
    }
    fn variance(&self) -> Option<f64> {
        let m1 = self.mean()?;
        let m2 = self.expect_over_eta(|w, g1, g0| {
            let s1 = g1.shape() * (g1.shape() + 1.0) / (g1.rate() * g1.rate());
            let s0 = g0.shape() * (g0.shape() + 1.0) / (g0.rate() * g0.rate());
            w * s1 + (1.0 - w) * s0
        });
        Some(m2 - m1 * m1)
    }
}

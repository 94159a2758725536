//! The Bayesian-Lasso conditionals (MATH.md section 4, paper Eqs. 11-14 with
//! the sigma2 shape corrected), and Escobar & West's concentration update.
//!
//! These free functions are the direct interface the hand-written sampler
//! ([`crate::sparse`]) calls; the same rules are registered as
//! [`Conjugate`] impls at the end of this file (and listed in [`super`]) for the macro.
//!
//! References: Park & Casella (2008), "The Bayesian Lasso", JASA 103(482),
//! section 2 (the hierarchy and its full conditionals); Escobar & West (1995),
//! "Bayesian density estimation and inference using mixtures", JASA 90(430),
//! section 6.

use crate::data::SuffStats;
use crate::dist::{Dist, Gamma, InvGamma, MvNormalPrecision, ReciprocalInverseGaussian};
use crate::error::{DpmmError, Result, non_negative, positive};
use nalgebra::{Cholesky, DMatrix, DVector, Dyn};
use rand::Rng;

pub use super::escobar_west::EscobarWest;

/// Prior on the noise variance `sigma2`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Sigma2Prior {
    /// The improper `1 / sigma2` prior of the paper (Eq. 8).
    Jeffreys,
    /// A proper `InvGamma(shape, scale)` prior.
    InvGamma {
        /// Shape `a0`.
        shape: f64,
        /// Scale `b0`.
        scale: f64,
    },
}

/// Relative jitter steps tried when a Cholesky factorisation fails: `eps *
/// mean(diag)` is added to the diagonal for each `eps` in turn.
const JITTER_STEPS: [f64; 5] = [1e-12, 1e-10, 1e-8, 1e-6, 1e-4];

/// Cholesky factor of a symmetric matrix, adding a bounded diagonal jitter
/// (up to `1e-4` times the mean diagonal) if the plain factorisation fails;
/// [`DpmmError::NotPositiveDefinite`] naming `context` if even that fails.
pub fn cholesky_jittered(a: DMatrix<f64>, context: &str) -> Result<Cholesky<f64, Dyn>> {
    if a.iter().any(|v| !v.is_finite()) {
        return Err(DpmmError::Numerical {
            context: context.to_string(),
        });
    }
    let p = a.nrows();
    let mean_diag = (0..p).map(|j| a[(j, j)].abs()).sum::<f64>() / p.max(1) as f64;
    if mean_diag == 0.0 && p > 0 {
        // A zero matrix (e.g. a flat prior and no data) is no jitter away from PD.
        return Err(DpmmError::NotPositiveDefinite {
            context: context.to_string(),
            jitter: 0.0,
        });
    }
    let base = mean_diag;
    if let Some(c) = Cholesky::new(a.clone()) {
        return Ok(c);
    }
    for eps in JITTER_STEPS {
        let mut aj = a.clone();
        for j in 0..p {
            aj[(j, j)] += eps * base;
        }
        if let Some(c) = Cholesky::new(aj) {
            return Ok(c);
        }
    }
    Err(DpmmError::NotPositiveDefinite {
        context: context.to_string(),
        jitter: JITTER_STEPS[JITTER_STEPS.len() - 1] * base,
    })
}

/// `beta_k | rest ~ N(A^-1 X'Y, sigma2 A^-1)`, `A = X'X + diag(tau2)^-1`
/// (paper Eq. 11; Park & Casella 2008, section 2). `stats` are the cluster's
/// statistics (all zero for an empty cluster, which gives the prior
/// `N(0, sigma2 diag(tau2))`).
///
/// A scale `tau2_j = +inf` is a flat prior on coordinate `j` (prior
/// precision 0; the paper's `lambda = 0`); with every scale infinite the
/// mean is the least-squares solution, and `X'X` must then be positive
/// definite.
///
/// Errors: `tau2` of the wrong length or with an entry NaN or not > 0
/// (named `tau2[j]`), `sigma2` not finite and > 0, or `A` not positive definite.
///
/// ```
/// use dpmm_core::conjugate::lasso::beta_conditional;
/// use dpmm_core::data::SuffStats;
/// use nalgebra::{DMatrix, DVector};
/// let mut s = SuffStats::zeros(2);
/// s.xtx = DMatrix::identity(2, 2);
/// s.xty = DVector::from_vec(vec![2.0, -2.0]);
/// s.n = 2;
/// let post = beta_conditional(&s, &DVector::from_vec(vec![1.0, 1.0]), 1.0).unwrap();
/// // A = 2 I, so the mean is X'Y / 2.
/// assert!((post.mean()[0] - 1.0).abs() < 1e-12);
/// ```
pub fn beta_conditional(
    stats: &SuffStats,
    tau2: &DVector<f64>,
    sigma2: f64,
) -> Result<MvNormalPrecision> {
    let p = stats.p();
    if tau2.len() != p {
        return Err(DpmmError::DimensionMismatch {
            trajectory: "-".into(),
            field: "tau2".into(),
            expected: p,
            got: tau2.len(),
        });
    }
    let sigma2 = positive("sigma2", sigma2)?;
    let mut a = stats.xtx.clone();
    for (j, &t) in tau2.iter().enumerate() {
        if t.is_nan() || t <= 0.0 {
            return Err(DpmmError::invalid(
                &format!("tau2[{j}]"),
                t,
                "must be > 0 (+inf for a flat prior)",
            ));
        }
        a[(j, j)] += 1.0 / t;
    }
    let chol = cholesky_jittered(a, "beta conditional: A = X'X + diag(tau2)^-1")?;
    let mean = chol.solve(&stats.xty);
    MvNormalPrecision::new(mean, chol, sigma2)
}

/// `tau2_jk | rest`: `1/tau2 ~ InverseGaussian(sqrt(lambda2 sigma2 / beta_jk^2), lambda2)`
/// (paper Eq. 12; Park & Casella 2008, section 2); returned as the law of `tau2` itself.
///
/// `beta_j = 0` is allowed: the inverse-Gaussian mean is then `+inf` and the
/// law of `tau2` is its limit `Gamma(1/2, rate lambda2 / 2)` (prior
/// `Exponential(lambda2 / 2)` times the `N(0 | 0, sigma2 tau2) ~ tau2^(-1/2)`
/// likelihood). Errors: `beta_j` not finite, `sigma2` or `lambda2` not finite and > 0.
///
/// ```
/// use dpmm_core::conjugate::lasso::tau2_conditional;
/// use dpmm_core::dist::Univariate;
/// let t = tau2_conditional(0.5, 1.0, 4.0).unwrap();
/// // 1/tau2 ~ IG(mean 4, shape 4): E[tau2] = 1/4 + 1/4.
/// assert!((t.mean().unwrap() - 0.5).abs() < 1e-12);
/// ```
pub fn tau2_conditional(
    beta_j: f64,
    sigma2: f64,
    lambda2: f64,
) -> Result<ReciprocalInverseGaussian> {
    if !beta_j.is_finite() {
        return Err(DpmmError::invalid("beta_j", beta_j, "must be finite"));
    }
    let sigma2 = positive("sigma2", sigma2)?;
    let lambda2 = positive("lambda2", lambda2)?;
    let mean = (lambda2 * sigma2).sqrt() / beta_j.abs();
    ReciprocalInverseGaussian::new(mean, lambda2)
}

/// Draw every scale of one cluster from its conditional (paper Eq. 12,
/// [`tau2_conditional`]): `tau2[j] = 1 / W_j`, `W_j ~
/// InverseGaussian(sqrt(lambda2 sigma2) / |beta[j]|, lambda2)`, for `j = 0,
/// 1, ...`. The same random numbers and bit-identical values as
/// `tau2_conditional(beta[j], sigma2, lambda2)?.draw(rng)` for each `j` in
/// turn, with the parameters validated once and the draws pipelined (no
/// allocation). Errors as [`tau2_conditional`] (naming `beta[j]`), or if
/// `beta` and `tau2` differ in length; `tau2` is then unspecified.
///
/// ```
/// use dpmm_core::conjugate::lasso::{draw_tau2, tau2_conditional};
/// use dpmm_core::dist::Dist;
/// use rand::SeedableRng;
/// let beta = [0.5, -2.0, 0.0];
/// let mut tau2 = [0.0; 3];
/// let mut rng = rand::rngs::StdRng::seed_from_u64(1);
/// draw_tau2(&beta, 1.5, 4.0, &mut tau2, &mut rng).unwrap();
/// let mut rng = rand::rngs::StdRng::seed_from_u64(1);
/// for (b, t) in beta.iter().zip(tau2) {
///     assert_eq!(tau2_conditional(*b, 1.5, 4.0).unwrap().draw(&mut rng), t);
/// }
/// assert!(draw_tau2(&[f64::NAN], 1.5, 4.0, &mut [0.0], &mut rng).is_err());
/// ```
pub fn draw_tau2<R: Rng + ?Sized>(
    beta: &[f64],
    sigma2: f64,
    lambda2: f64,
    tau2: &mut [f64],
    rng: &mut R,
) -> Result<()> {
    if beta.len() != tau2.len() {
        return Err(DpmmError::DimensionMismatch {
            trajectory: "-".into(),
            field: "tau2".into(),
            expected: beta.len(),
            got: tau2.len(),
        });
    }
    let sigma2 = positive("sigma2", sigma2)?;
    let lambda2 = positive("lambda2", lambda2)?;
    let scale = (lambda2 * sigma2).sqrt();
    // the means go in `tau2` first; each is > 0 (finite, or +inf at beta = 0)
    for (j, (&b, t)) in beta.iter().zip(tau2.iter_mut()).enumerate() {
        if !b.is_finite() {
            return Err(DpmmError::invalid(
                &format!("beta[{j}]"),
                b,
                "must be finite",
            ));
        }
        *t = scale / b.abs();
    }
    ReciprocalInverseGaussian::draw_in_place(tau2, lambda2, rng);
    Ok(())
}

/// `sigma2 | rest ~ InvGamma((N + n_coef)/2 [+ a0], ss/2 [+ b0])` where `N` is
/// the total number of rows, `n_coef = K p` the number of coefficients with a
/// `sigma2`-scaled prior, and `ss = sum_k RSS_k + sum_k beta_k' D_k^-1 beta_k`
/// (MATH.md section 4, correcting the paper's Eq. 13 shape: the paper's `-1`
/// comes from Park & Casella integrating out an intercept, which this model
/// does not have).
///
/// Errors: `ss` negative or non-finite; a posterior with shape or scale 0
/// (Jeffreys with no data, or `ss = 0`); a prior shape or scale not finite and > 0.
///
/// ```
/// use dpmm_core::conjugate::lasso::{sigma2_conditional, Sigma2Prior};
/// let post = sigma2_conditional(Sigma2Prior::Jeffreys, 10, 4, 7.0).unwrap();
/// assert_eq!(post.shape(), 7.0); // (10 + 4) / 2, not (10 - 1 + 4) / 2
/// assert_eq!(post.scale(), 3.5);
/// let proper = Sigma2Prior::InvGamma { shape: 2.0, scale: 1.0 };
/// assert_eq!(sigma2_conditional(proper, 10, 4, 7.0).unwrap().shape(), 9.0);
/// ```
pub fn sigma2_conditional(
    prior: Sigma2Prior,
    n_rows: usize,
    n_coef: usize,
    ss: f64,
) -> Result<InvGamma> {
    let ss = non_negative("ss", ss)?;
    let (a0, b0) = match prior {
        Sigma2Prior::Jeffreys => (0.0, 0.0),
        Sigma2Prior::InvGamma { shape, scale } => (
            positive("sigma2 prior shape", shape)?,
            positive("sigma2 prior scale", scale)?,
        ),
    };
    let shape = 0.5 * (n_rows + n_coef) as f64 + a0;
    let scale = 0.5 * ss + b0;
    InvGamma::new(shape, scale).map_err(|e| match e {
        DpmmError::InvalidParameter { name, value, .. } => DpmmError::InvalidParameter {
            name: format!("sigma2 posterior {name}"),
            value,
            reason:
                "is not > 0: improper posterior (no data or zero residual under the Jeffreys prior)"
                    .into(),
        },
        other => other,
    })
}

/// `lambda2 | rest ~ Gamma(a + n_scales, b + sum_tau2 / 2)` (paper Eq. 14;
/// Park & Casella 2008, section 3.2), `n_scales = K p`.
///
/// Errors: `a` not finite and > 0, `b` or `sum_tau2` negative or not finite,
/// or a posterior rate of 0.
///
/// ```
/// use dpmm_core::conjugate::lasso::lambda2_conditional;
/// let g = lambda2_conditional(1.0, 0.1, 6, 3.0).unwrap();
/// assert_eq!((g.shape(), g.rate()), (7.0, 1.6));
/// ```
pub fn lambda2_conditional(a: f64, b: f64, n_scales: usize, sum_tau2: f64) -> Result<Gamma> {
    let a = positive("lambda2 prior shape a", a)?;
    let b = non_negative("lambda2 prior rate b", b)?;
    let sum_tau2 = non_negative("sum_tau2", sum_tau2)?;
    Gamma::new(a + n_scales as f64, b + 0.5 * sum_tau2)
}

/// `ln p(lambda2 | beta, sigma2)` up to a constant, with every `tau2`
/// integrated out: each `beta_kj | lambda, sigma_k ~ Laplace(0, sigma_k /
/// lambda)` (Park & Casella 2008, Eq. 1, the scale mixture of Eq. 5
/// integrated), so with `lambda2 ~ Gamma(a, b)`, `n_coef = K p` and
/// `sum_abs = sum_kj |beta_kj| / sigma_k`,
///
/// ```text
/// ln p(lambda2 | beta) = (a - 1 + n_coef / 2) ln lambda2 - b lambda2 - sum_abs sqrt(lambda2)
/// ```
///
/// (log-concave in `ln lambda2`). Drawing `lambda2` from it and then every
/// `tau2` from [`draw_tau2`] given the new `lambda2` samples `(lambda2,
/// tau2)` jointly given `beta`: the blocked update of
/// `crate::sparse::SparseDpmm::with_collapsed_lambda2`. `-inf` outside
/// `lambda2 > 0`.
///
/// ```
/// use dpmm_core::conjugate::lasso::ln_lambda2_given_beta;
/// // with sum_abs = 0 it is the Gamma(a + n/2, b) kernel
/// let (a, b, n) = (2.0, 0.5, 4);
/// let d = ln_lambda2_given_beta(a, b, n, 0.0, 3.0) - ln_lambda2_given_beta(a, b, n, 0.0, 1.0);
/// assert!((d - ((a - 1.0 + 2.0) * 3f64.ln() - b * 2.0)).abs() < 1e-12);
/// ```
#[must_use]
pub fn ln_lambda2_given_beta(a: f64, b: f64, n_coef: usize, sum_abs: f64, lambda2: f64) -> f64 {
    if !(lambda2 > 0.0 && lambda2.is_finite()) {
        return f64::NEG_INFINITY;
    }
    (a - 1.0 + 0.5 * n_coef as f64) * lambda2.ln() - b * lambda2 - sum_abs * lambda2.sqrt()
}

/// One Escobar & West (1995) update of the DP concentration `alpha` with a
/// `Gamma(a, b)` prior, given `k` occupied clusters among `m` items:
/// draw `eta ~ Beta(alpha + 1, m)`, then `alpha` from the two-component
/// gamma mixture of [`EscobarWest`].
///
/// Errors: as [`EscobarWest::new`].
///
/// ```
/// use dpmm_core::conjugate::lasso::escobar_west;
/// use rand::SeedableRng;
/// let mut rng = rand::rngs::StdRng::seed_from_u64(1);
/// let alpha = escobar_west(1.0, 5, 100, 1.0, 1.0, &mut rng).unwrap();
/// assert!(alpha > 0.0);
/// ```
pub fn escobar_west<R: Rng + ?Sized>(
    alpha: f64,
    k: usize,
    m: usize,
    a: f64,
    b: f64,
    rng: &mut R,
) -> Result<f64> {
    Ok(EscobarWest::new(alpha, k, m, a, b)?.draw(rng))
}

// ---------------------------------------------------------------------------
// The same updates as registered rules.

use super::Conjugate;
use super::likelihoods::{
    CrpPartition, CrpStats, LinearGaussian, NormalScale, NormalVariance, ScaleObservation,
    SquaresStats,
};
use crate::dist::Exponential;

/// The Bayesian-Lasso prior of a cluster's coefficients given its scales:
/// `beta ~ N(0, sigma2 diag(tau2))` (paper Eq. 4), with the same `sigma2` as
/// the linear-Gaussian likelihood. Borrowing `tau2` keeps the rule
/// allocation-free to build.
#[derive(Debug, Clone, Copy)]
pub struct ScaledDiagNormal<'a> {
    /// Per-coefficient scales `tau2_j`.
    pub tau2: &'a DVector<f64>,
    /// The noise variance `sigma2` shared with the likelihood.
    pub sigma2: f64,
}

/// [`beta_conditional`] as a rule.
impl Conjugate<LinearGaussian> for ScaledDiagNormal<'_> {
    type Posterior = MvNormalPrecision;
    const NAME: &'static str = "Bayesian-Lasso beta (scaled diagonal normal x linear Gaussian)";
    const CITATION: &'static str = "Park & Casella 2008, section 2; paper Eq. 11";
    fn posterior(&self, stats: &SuffStats) -> Result<MvNormalPrecision> {
        beta_conditional(stats, self.tau2, self.sigma2)
    }
}

/// An `Exponential(r)` prior on the scale `tau2` of `b ~ N(0, sigma2 tau2)`:
/// `1 / tau2 | b ~ InverseGaussian(sqrt(2 r sigma2 / b^2), 2 r)`; with `r =
/// lambda2 / 2` this is [`tau2_conditional`].
impl Conjugate<NormalScale> for Exponential {
    type Posterior = ReciprocalInverseGaussian;
    const NAME: &'static str = "Bayesian-Lasso tau2 (exponential x normal scale)";
    const CITATION: &'static str = "Park & Casella 2008, section 2; paper Eq. 12";
    fn posterior(&self, s: &ScaleObservation) -> Result<ReciprocalInverseGaussian> {
        tau2_conditional(s.value, s.sigma2, 2.0 * self.rate())
    }
}

/// The improper scale-invariant prior `p(sigma2) ∝ 1 / sigma2` (paper Eq. 8).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub struct Jeffreys;

/// `sigma2 | z ~ InvGamma(n/2, ss/2)` under `1 / sigma2` (BDA3 section 2.6).
impl Conjugate<NormalVariance> for Jeffreys {
    type Posterior = InvGamma;
    const NAME: &'static str = "Jeffreys-Normal (variance)";
    const CITATION: &'static str = "Gelman et al., BDA3, section 2.6; MATH.md section 4";
    fn posterior(&self, s: &SquaresStats) -> Result<InvGamma> {
        sigma2_conditional(Sigma2Prior::Jeffreys, s.n, 0, s.ss)
    }
}

/// [`sigma2_conditional`] as a rule: pass `n = N + K p` and `ss = sum_k RSS_k
/// + sum_k beta_k' D_k^-1 beta_k`.
impl Conjugate<NormalVariance> for Sigma2Prior {
    type Posterior = InvGamma;
    const NAME: &'static str = "Bayesian-Lasso sigma2 (Jeffreys or InvGamma x normal variance)";
    const CITATION: &'static str = "MATH.md section 4 (paper Eq. 13 with the shape corrected)";
    fn posterior(&self, s: &SquaresStats) -> Result<InvGamma> {
        sigma2_conditional(*self, s.n, 0, s.ss)
    }
}

/// A `Gamma(a, b)` prior on the DP concentration: the Escobar-West transition.
impl Conjugate<CrpPartition> for Gamma {
    type Posterior = EscobarWest;
    const NAME: &'static str = "Escobar-West (DP concentration)";
    const CITATION: &'static str = "Escobar & West 1995, section 6";
    fn posterior(&self, s: &CrpStats) -> Result<EscobarWest> {
        EscobarWest::new(s.alpha, s.k, s.m, self.shape(), self.rate())
    }
}

//! The validated model: what the checks and the conjugacy analysis hand to
//! codegen. Every node keeps the user's identifiers (and so their spans), and
//! every deterministic expression is known to use only numbers and hypers.

use crate::ast::Expr;
use proc_macro2::TokenStream;
use syn::{Attribute, Ident, Visibility};

/// A deterministic expression: numbers and hypers only (hypers may be indexed
/// by the feature index `j`).
pub type Det = Expr;

/// A hyperparameter: a field of the settings struct.
pub struct Hyper {
    /// Name.
    pub name: Ident,
    /// Per feature (`w[j]`): a `Vec<f64>` that is empty by default (all entries = default).
    pub per_feature: bool,
    /// Default value.
    pub default: Det,
}

/// Prior of the noise variance.
pub enum NoisePrior {
    /// `1 / sigma2` (improper).
    Jeffreys,
    /// `InvGamma(shape, scale)`.
    InvGamma(Det, Det),
}

/// The noise variance of the likelihood.
pub struct Noise {
    /// Name.
    pub name: Ident,
    /// Prior.
    pub prior: NoisePrior,
    /// One per cluster (declared inside the DP block).
    pub per_cluster: bool,
    /// A per-cluster factor of a shared noise variance (`sigma2 * v[c[i]]`,
    /// `v ~ InvGamma(shape, scale)` in the DP block): cluster `k`'s
    /// likelihood variance is `sigma2 * v_k`, its coefficient prior keeps
    /// `sigma2` alone.
    pub factor: Option<NoiseFactor>,
}

/// A per-cluster inverse-gamma factor of the shared noise variance.
pub struct NoiseFactor {
    /// Name.
    pub name: Ident,
    /// Shape (numbers and hypers).
    pub shape: Det,
    /// Scale (numbers and hypers).
    pub scale: Det,
}

/// A random rate with a Gamma prior (`lambda2 ~ Gamma(a, b)`).
pub struct RateVar {
    /// Name.
    pub name: Ident,
    /// Shape.
    pub shape: Det,
    /// Rate.
    pub rate: Det,
}

/// Per-feature exponential scales (`tau2[j] ~ Exponential(lambda2 / 2)`):
/// rate `lambda2^[random] * det_j`.
pub struct Scales {
    /// Name.
    pub name: Ident,
    /// Whether the rate includes the random rate variable.
    pub random_rate: bool,
    /// The deterministic factor of the rate (may use `j`).
    pub det: Det,
}

/// A global scale of the coefficient variance (`v ~ InvGamma(a, b)`,
/// `beta[j] ~ Normal(0, sigma2 * v)`).
pub struct GlobalScale {
    /// Name.
    pub name: Ident,
    /// Prior (InvGamma or Jeffreys).
    pub prior: NoisePrior,
}

/// The coefficient vector: `beta[j] ~ Normal(0, [sigma2 *] [tau2[j] | v *] det_j)`.
pub struct Coef {
    /// Name.
    pub name: Ident,
    /// A global random scale of the prior variance.
    pub gscale: Option<GlobalScale>,
    /// Whether the prior variance is scaled by the noise variance.
    pub scaled: bool,
    /// The deterministic factor (may use `j`).
    pub det: Det,
    /// A prior mean shared across clusters (`beta[j] ~ Normal(mu[j], ..)`).
    pub mean: Option<SharedMean>,
    /// Spike-and-slab indicators choosing the variance factor.
    pub spike: Option<SpikeSlab>,
}

/// Spike-and-slab coefficients with a continuous spike: `pi ~ Beta(a, b)`,
/// `g[j] ~ Bernoulli(pi)`, `beta[j] ~ Normal(0, k_j * (g[j] * slab + (1 -
/// g[j]) * spike))` (`k_j`: the rest of the variance, in [`Coef::det`] and
/// [`Coef::scaled`]).
pub struct SpikeSlab {
    /// The indicators.
    pub g: Ident,
    /// The inclusion probability.
    pub pi: Ident,
    /// Its Beta prior's parameters.
    pub a: Det,
    /// Its Beta prior's parameters.
    pub b: Det,
    /// Slab factor (numbers and hypers).
    pub slab: Det,
    /// Spike factor (numbers and hypers).
    pub spike: Det,
}

/// A coefficient mean shared across the clusters of a mixture, `mu[j] ~
/// Normal(m0, s)` (per feature, outside the DP block).
pub struct SharedMean {
    /// Name.
    pub name: Ident,
    /// Prior mean (numbers and hypers).
    pub m0: Det,
    /// Prior variance (numbers and hypers).
    pub s: Det,
}

/// Per-trajectory precision weights dividing the likelihood variance
/// (`y[i] ~ Normal(.., sigma2 / w[i])`, `w[i] ~ Gamma(shape, rate)`); shape and
/// rate may use numbers, hypers and slice-sampled scalars.
pub struct Weights {
    /// Name.
    pub name: Ident,
    /// Gamma shape.
    pub shape: Expr,
    /// Gamma rate.
    pub rate: Expr,
}

/// A global scalar no conjugate rule covers, updated by univariate slice
/// sampling on its log full conditional (its prior and its children).
pub struct SliceNode {
    /// Name.
    pub name: Ident,
    /// Prior family (`Gamma`, `InvGamma`, `Exponential`, `Normal`).
    pub family: Ident,
    /// Prior parameters (numbers and hypers).
    pub args: Vec<Expr>,
}

/// A node of the coefficient prior's variance-factor graph
/// (`dsl::scales::FactorGraph`): `x ~ InvGamma(shape, scale [/ parent])` or
/// Jeffreys, global or per feature, a factor of every coefficient variance
/// and/or the divisor of other nodes' scales.
pub struct FactorIr {
    /// Name.
    pub name: Ident,
    /// One per feature (`lambda2[j]`).
    pub per_feature: bool,
    /// `None` for Jeffreys, else the shape and the deterministic part of the scale.
    pub prior: Option<(Det, Det)>,
    /// Index (in [`Spec::factors`]) of the node dividing the scale.
    pub parent: Option<usize>,
    /// A factor of every coefficient's prior variance.
    pub in_coef: bool,
}

/// How the DP offers a trajectory a new cluster.
pub enum Scheme {
    /// Neal's Algorithm 8, auxiliary scales, coefficients integrated out (exact).
    Auxiliary(usize),
    /// Neal's Algorithm 2 with the paper's Laplace marginal (approximate).
    Laplace,
    /// Neal's Algorithm 2 with the conjugate Gaussian marginal (exact, no scales).
    Gaussian,
}

/// The DP concentration.
pub enum Alpha {
    /// A fixed value.
    Fixed(Det),
    /// `alpha ~ Gamma(shape, rate)`, updated by Escobar & West.
    Gamma {
        /// Name.
        name: Ident,
        /// Shape.
        shape: Det,
        /// Rate.
        rate: Det,
    },
}

/// A DP mixture over trajectories.
pub struct Mixture {
    /// The label variable (`c`).
    pub labels: Ident,
    /// Concentration.
    pub alpha: Alpha,
    /// New-cluster scheme.
    pub scheme: Scheme,
}

/// Which update a plan step uses. The conjugate rules are impls of the core's
/// open registry (`dpmm::conjugate::Conjugate`): codegen names them by their
/// prior and likelihood types, so the generated plan takes its names and
/// citations from `Conjugate::NAME` / `CITATION`, and a missing rule is a type
/// error. The assignment kernels are not conjugate rules; their names are here.
#[derive(Clone, Copy, PartialEq, Eq, Debug)]
pub enum Rule {
    /// `ScaledDiagNormal x LinearGaussian` (paper Eq. 11).
    NormalLinear,
    /// `Exponential x NormalScale` (paper Eq. 12).
    ExponentialScale,
    /// `Jeffreys` or `InvGamma` `x NormalVariance` (MATH.md section 4).
    Variance,
    /// `Gamma x ExponentialRate` (paper Eq. 14).
    GammaRate,
    /// `Gamma x CrpPartition` (Escobar & West 1995).
    EscobarWest,
    /// `Jeffreys` or `InvGamma` `x NormalVariance` on a global scale of the
    /// coefficient variance.
    CoefScale,
    /// `InvGamma x NormalVariance` on a per-cluster factor of the shared
    /// noise variance, from its cluster's residuals over `sigma2`.
    NoiseFactor,
    /// `Normal x NormalMeanHetero`: a coefficient mean shared across
    /// clusters, from every cluster's coefficients.
    SharedMean,
    /// `Beta x Binomial`: the inclusion probability of spike-and-slab
    /// indicators.
    BetaBernoulli,
    /// A spike-and-slab indicator given its coefficient (two Gaussian
    /// components).
    Indicator,
    /// `Gamma x NormalPrecision`: a per-trajectory weight (BDA3 s. 2.6).
    Weights,
    /// No conjugate rule: univariate slice sampling (Neal 2003).
    Slice,
    /// A node of the coefficient prior's variance-factor graph (analysis
    /// only; the plan names [`Rule::FactorVariance`] or [`Rule::FactorScale`]).
    Factor,
    /// `InvGamma` (`true`: `Jeffreys`) `x NormalVariance` on a variance
    /// factor of the coefficients (`dsl::scales`).
    FactorVariance(bool),
    /// `InvGamma` (`true`: `Jeffreys`) `x InvGammaScale` on the divisor of
    /// an inverse-gamma child's scale (`dsl::scales`; Makalic & Schmidt 2016).
    FactorScale(bool),
    /// Neal's Algorithm 8, auxiliary scales, coefficients integrated.
    Algorithm8,
    /// Neal's Algorithm 2 with the paper's Laplace marginal.
    Algorithm2Laplace,
    /// Neal's Algorithm 2 with the conjugate Gaussian marginal.
    Algorithm2Gaussian,
}

impl Rule {
    /// Name and source of an assignment kernel (`None` for a conjugate rule,
    /// whose name is the registry's).
    pub fn kernel_text(self) -> Option<(&'static str, &'static str)> {
        match self {
            Rule::Algorithm8 => Some((
                "DP assignments: Neal Algorithm 8, auxiliary scales, coefficients integrated (exact; shared kernel dpmm::sparse::assignment_sweep)",
                "Neal (2000) Alg. 8; MATH.md section 6",
            )),
            Rule::Algorithm2Laplace => Some((
                "DP assignments: Neal Algorithm 2 with the paper's Laplace marginal (approximate; shared kernel dpmm::sparse::assignment_sweep)",
                "Neal (2000) Alg. 2; paper Appendix A; MATH.md section 5",
            )),
            Rule::Algorithm2Gaussian => Some((
                "DP assignments: Neal Algorithm 2 with the conjugate Gaussian marginal (exact; shared kernel dpmm::sparse::assignment_sweep)",
                "Neal (2000) Alg. 2; MATH.md section 6",
            )),
            Rule::Indicator => Some((
                "spike-and-slab indicator: Bernoulli from the two Gaussian components' densities at the coefficient (exact; dpmm::dsl::spike)",
                "George & McCulloch (1993) JASA 88(423)",
            )),
            Rule::Slice => Some((
                "slice (no conjugate rule): univariate slice sampling on the log full conditional from the Markov blanket (stepping out and shrinkage, on the log scale for a positive node)",
                "Neal (2003) Ann. Statist. 31(3), sections 4.1-4.2",
            )),
            _ => None,
        }
    }
}

/// One entry of the sampler plan.
pub struct PlanEntry {
    /// Variable.
    pub variable: String,
    /// Rule.
    pub rule: Rule,
}

/// The validated model.
pub struct Spec {
    /// Attributes (docs) of the model.
    pub attrs: Vec<Attribute>,
    /// Visibility.
    pub vis: Visibility,
    /// Name.
    pub name: Ident,
    /// Path of the runtime (`::dpmm` unless `crate = path;`).
    pub krate: TokenStream,
    /// Hyperparameters.
    pub hypers: Vec<Hyper>,
    /// The response (data).
    pub y: Ident,
    /// The design (data).
    pub x: Ident,
    /// Noise variance.
    pub noise: Noise,
    /// Random rate of the scales.
    pub rate: Option<RateVar>,
    /// Scales.
    pub scales: Option<Scales>,
    /// Coefficients.
    pub coef: Coef,
    /// The DP, if a mixture.
    pub mixture: Option<Mixture>,
    /// Per-trajectory weights of the likelihood variance.
    pub weights: Option<Weights>,
    /// Slice-sampled scalars.
    pub slices: Vec<SliceNode>,
    /// The coefficient prior's variance-factor graph (empty unless some
    /// factor is per feature with an InvGamma prior or has a random scale).
    pub factors: Vec<FactorIr>,
    /// The plan, in sweep order.
    pub plan: Vec<PlanEntry>,
    /// Expanded shorthands (`StudentT`, `Laplace`): the variable each
    /// introduced and the expansion as text, for `PLAN` and the docs.
    pub expansions: Vec<(String, String)>,
}

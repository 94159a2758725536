//! The `model!` procedural macro of dpmm: a declarative model block becomes a
//! typed Gibbs sampler.
//!
//! Pipeline (one module each): `ast` parses (syntax only) -> `check`
//! resolves names and checks structure -> `analysis` picks the closed-form
//! rule or plug-in for every variable and builds the validated `ir::Spec` ->
//! `codegen` writes tokens. Errors from every stage are collected by
//! `ctxt::Ctxt` and reported together; a stub of the model's types is
//! emitted next to them so one mistake does not cascade.
#![forbid(unsafe_code)]
#![deny(missing_docs)]

mod analysis;
mod ast;
mod check;
mod codegen;
mod ctxt;
mod ir;
mod shorthand;
#[cfg(test)]
mod suggestions;

use proc_macro::TokenStream;

/// Declare a hierarchical model and generate its Gibbs sampler.
///
/// # Grammar
///
/// A model reads like its definition in a paper: one `~` statement per
/// variable, in any order.
///
/// ```text
/// model      := doc-comment* vis? "model" Name "{" statement* "}"
/// statement  := "hyper" hyper ("," hyper)* ";"          settings with defaults
///             | "data" y "," x ";"                       response and design
///             | lhs "~" Dist ("(" expr ("," expr)* ")")? ";"
///             | c "[" i "]" "~" "DirichletProcess" "(" expr ")" "{" statement* "}"
///             | "new_cluster" "=" Plugin ("(" int ")")? ";"
///             | "crate" "=" path ";"                     runtime path (default ::dpmm)
/// hyper      := name ("[" j "]")? (":" "f64")? ("=" expr)?
/// lhs        := name | name "[" j "]" | name "[" i "]"    global, per feature j, per trajectory i
/// expr       := numbers, names, name[j], name[c[i]], + - * / and parentheses
/// Dist       := Normal(mean, variance) | Gamma(shape, rate) | InvGamma(shape, scale)
///             | Exponential(rate) | Jeffreys | DirichletProcess(concentration)
///             | Beta(alpha, beta) | Bernoulli(p)
///             | StudentT(nu, mean, scale2) | Laplace(mean, scale2) | HalfCauchy(scale)   shorthands, below
/// Plugin     := ExactAuxiliary(m_aux) | LaplaceMarginal | GaussianMarginal
/// ```
///
/// # Plates
///
/// Every variable lives on a plate: **global** (`sigma2`), **feature**
/// (`tau2[j]`), **cluster** (declared inside the `DirichletProcess` block; the
/// likelihood selects a trajectory's cluster with `beta[c[i]]`), or
/// **trajectory** (`w[i]`). The trajectory index is the one bound by the
/// labels `c[i]` (or by the likelihood `y[i]`); any other index of a `~`
/// statement is a feature index. An error that involves an index names the
/// plate it found and the plate it expected.
///
/// A per-trajectory weight divides the likelihood variance, `sigma2 / w[i]`:
/// with `w[i] ~ Gamma(nu / 2, nu / 2)` the noise is Student-t with `nu`
/// degrees of freedom. Given the weights, trajectory `i`'s statistics are
/// scaled by `w_i` (`dpmm::dsl::weights`), so the shared assignment engine and
/// every other update run unchanged on them; they are rebuilt once per sweep
/// after the weights are drawn, and the engine's factors are the unweighted
/// ones rescaled by `sqrt(w_i)` (`LinearShared::rescaled`, no new
/// factorisation).
///
/// A global scalar in the prior of the weights (`nu ~ Gamma(2.0, 0.1)`) has no
/// conjugate rule; it is updated by univariate slice sampling (Neal 2003,
/// `dpmm::dsl::slice`) on its log full conditional, its prior plus the
/// weights' log densities (its Markov blanket), and `PLAN` says
/// "slice (no conjugate rule)".
///
/// # Shorthands: scale mixtures
///
/// Two distributions are shorthands, expanded before the checks to the scale
/// mixtures the rules below update; `PLAN` names each expansion next to the
/// variable it introduced (and the rustdoc of the sampler lists them):
///
/// | written | expands to | source |
/// |---|---|---|
/// | `y[i] ~ StudentT(nu, mean, s2)` (the likelihood) | `w_y[i] ~ Gamma(nu / 2, nu / 2); y[i] ~ Normal(mean, s2 / w_y[i])` | Andrews & Mallows (1974); Geweke (1993) |
/// | `beta[j] ~ Laplace(0, n / d)` (a prior; `n / d` the squared scale, a product over a product) | `tau2_beta[j] ~ Exponential(d / 2); beta[j] ~ Normal(0, n * tau2_beta[j])` | Andrews & Mallows (1974); Park & Casella (2008), Eq. 2 |
/// | `lambda2[j] ~ HalfCauchy(A)` (a prior on a variance: `lambda2_j = lambda_j^2`, `lambda_j ~ C+(0, A)`) | `nu_lambda2[j] ~ InvGamma(0.5, 1 / (A * A)); lambda2[j] ~ InvGamma(0.5, 1 / nu_lambda2[j])` | Makalic & Schmidt (2016), Eq. 2 |
///
/// So `beta[j] ~ Laplace(0, sigma2 / lambda2)` is the Bayesian Lasso's
/// conditional Laplace prior, `beta_j | sigma2 ~ Laplace(0, sqrt(sigma2 /
/// lambda2))`, and its expansion is the paper's `tau2[j] ~ Exponential(lambda2
/// / 2); beta[j] ~ Normal(0, sigma2 * tau2[j])` (moving the divisor into the
/// rate is exact: `t ~ Exp(1/2)` gives `t / d ~ Exp(d / 2)`). The generated
/// names take the first free of `w_y`, `w_y_`, ... (`tau2_beta`, `nu_lambda2`, ...).
/// A horseshoe regression (Carvalho, Polson & Scott 2010) is `tau2 ~
/// HalfCauchy(1.0); lambda2[j] ~ HalfCauchy(1.0); beta[j] ~ Normal(0, sigma2 *
/// tau2 * lambda2[j]);`, or its all-inverse-gamma form written out.
/// Student-t noise is per trajectory (every row of a trajectory shares its
/// weight), as with a hand-written `w[i]`; `tests/macro_shorthand.rs` checks
/// that each shorthand gives the same chain, draw for draw, as its
/// expansion written by hand.
///
/// # Which rule updates which node
///
/// | node (plate, prior) | role in its children | update | source |
/// |---|---|---|---|
/// | `beta[j]` (feature or cluster x feature), `Normal(0, v_j)` | coefficients of the linear mean | `ScaledDiagNormal x LinearGaussian` | paper Eq. 11 |
/// | `tau2[j]`, `Exponential(rate)` | factor of a coefficient variance (mean 0, or a shared `mu[j]`: on `beta - mu`) | `Exponential x NormalScale` (inverse Gaussian) | paper Eq. 12 |
/// | `sigma2` (global or cluster), `InvGamma` / `Jeffreys` | factor of the noise (and coefficient) variance | `InvGamma x NormalVariance` | MATH.md s. 4 |
/// | `v` (global), `InvGamma` / `Jeffreys` | factor of every coefficient variance, `sigma2 * v` | `InvGamma x NormalVariance` | BDA3 s. 2.6 |
/// | `mu[j]` (feature), `Normal(m0, s)` | mean of per-cluster coefficients, `beta[j] ~ Normal(mu[j], ..)` (mixture) | `Normal x NormalMeanHetero`; clusters' coefficients, scales, noise and assignments on the residuals `y - x mu` (`dsl::means`) | BDA3 s. 2.5 |
/// | `g[j]` (feature, or cluster x feature in the DP block), `Bernoulli(pi)` | spike-and-slab indicator, `beta[j] ~ Normal(0, sigma2 * (g[j] * 10.0 + (1 - g[j]) * 0.01))` (a continuous spike: exact, no point mass) | Bernoulli from the two Gaussian components' densities (`dsl::spike`) | George & McCulloch (1993) |
/// | `pi` (global), `Beta(a, b)` | probability of Bernoulli indicators | `Beta x Binomial` | BDA3 s. 2.4 |
/// | `v` (cluster), `InvGamma` | per-cluster factor of a shared noise variance, `sigma2 * v[c[i]]` (the coefficient prior keeps `sigma2`) | `InvGamma x NormalVariance` on the cluster's residuals over `sigma2` | BDA3 s. 2.6 |
/// | `lambda2[j]`, `tau2` (feature, global; regression), `InvGamma(a, b)` or `InvGamma(a, b / nu)` | factors of every coefficient variance, `sigma2 * tau2 * lambda2[j]` | `InvGamma x NormalVariance` (`dsl::scales`) | BDA3 s. 2.6 |
/// | `nu[j]`, `xi` (feature, global; regression), `InvGamma` / `Jeffreys` | divisor of an InvGamma child's scale, `InvGamma(a, b / nu[j])` | `InvGamma x InvGammaScale` | Makalic & Schmidt (2016) |
/// | `w[i]` (trajectory), `Gamma(shape, rate)` | divisor of the likelihood variance | `Gamma x NormalPrecision` | BDA3 s. 2.6; Geweke (1993) |
/// | `lambda2` (global), `Gamma` | factor of the scales' rate | `Gamma x ExponentialRate` | paper Eq. 14 |
/// | `alpha` (global), `Gamma` | DP concentration | `Gamma x CrpPartition` | Escobar & West (1995) |
/// | a global `Gamma` / `InvGamma` / `Exponential` / `Normal` scalar in the weights' prior | parameter of a Gamma | slice (no conjugate rule) | Neal (2003) |
/// | `c[i]` | DP labels | Neal's Algorithm 8 / 2 (shared engine) | Neal (2000) |
///
/// A node matching no row is a compile error naming its role and what would
/// make it samplable. Data are the trajectories' sufficient statistics (`dpmm::Dataset`): `y` the response and
/// `x` the design, so the likelihood is `y ~ Normal(x * beta, sigma2)`.
///
/// # What it generates
///
/// For `model Name`: `NameSettings` (one field per hyper, `Default` from the
/// block; `init` for mixtures), `NameState` (typed fields named as in the block;
/// mixtures hold a `dsl::Partition<NameCluster>`), `Name::new(&Dataset,
/// NameSettings)` (validates every prior's parameters, naming the variable),
/// one `update_<var>` method per plan step and a `conditional_<var>` method
/// returning the typed conditional law (a `dpmm::dist` type:
/// `MvNormalPrecision` for the coefficients, `ReciprocalInverseGaussian` for a
/// scale, `InvGamma`, `Gamma`, `EscobarWest`), `Name::PLAN` (also in the
/// type's rustdoc), and `impl dpmm::model::Model` (`init`, `sweep`,
/// `log_joint`, `record`, `plan`).
///
/// Every generated model also simulates itself: `sample_prior(rng)` (an error
/// naming the variable when its prior is improper), `sample_data(&state, rng)`
/// (new responses at the model's designs), `with_data(&Dataset)` (same
/// settings, new data), `data()`, and `impl
/// dpmm::testing::geweke::GenerativeModel` with label-invariant test
/// functions (K, co-clustered pairs, log noise variance, log rate, log
/// concentration, mean log scale, mean log squared coefficient norm, scaled
/// residual). So Geweke's joint-distribution test is one line:
/// `geweke_test(&Generated::new(model), &config)`.
///
/// # Rules
///
/// At compile time each variable's prior family and its role in its children
/// select an update: Normal coefficients of a linear-Gaussian mean (paper
/// Eq. 11), Exponential scales of a Normal variance (Eq. 12), InvGamma or
/// Jeffreys variance factors (MATH.md section 4, corrected shape), a Gamma rate
/// of Exponential children (Eq. 14), a Gamma DP concentration (Escobar-West).
/// Each is a rule of the core's open registry `dpmm::conjugate`: generated
/// code calls it fully qualified, `<Prior as Conjugate<L>>::posterior(..)`,
/// and `PLAN` takes its names and citations from `Conjugate::NAME` and
/// `CITATION`, so a missing rule is a type error and the plan cannot drift
/// from the registry. (The hot loop draws the coefficients in a workspace,
/// without allocating; a test checks it draws from `conditional_<beta>`.)
/// The assignment step of a mixture is the shared kernel
/// `dpmm::sparse::assignment_sweep` (Neal's Algorithm 8 with auxiliary scales
/// and the coefficients integrated out, or Algorithm 2 with a `q0` plug-in):
/// the generated cluster struct implements `dpmm::sparse::LinearGaussianPrior`,
/// so a generated sampler runs the same exact, batched code as the
/// hand-written `dpmm::sparse::SparseDpmm`.
/// A mixture whose prior is not conjugate needs a `new_cluster` plug-in. A
/// statement no rule matches is a compile error naming what would make it
/// samplable.
///
/// # A zero rate: lambda = 0
///
/// A fixed rate of zero (`hyper lambda2: f64 = 0.0;` with `tau2[j] ~
/// Exponential(lambda2 / 2)`, as in the paper's Table 2, or a zero per-feature
/// weight) is the limit of the Laplace prior as `lambda -> 0`: a flat prior on
/// that coefficient. Its scale is fixed at `+inf` (no update, no
/// conditional), it adds no term to `log_joint` or to the noise variance's
/// shape, and the coefficient conditional is the least-squares one. A new
/// cluster's prior predictive is then 0 (the prior is improper), so **no
/// trajectory can open a new cluster**: started from one cluster per
/// trajectory, clusters only merge. Such a model cannot be simulated from its
/// prior (`sample_prior` is an error).
///
/// # Examples
///
/// A Bayesian Lasso regression (no mixture):
///
/// ```
/// use dpmm::model::Model;
/// use rand::SeedableRng;
///
/// dpmm::model! {
///     /// Bayesian Lasso regression (Park & Casella 2008).
///     pub model Lasso {
///         hyper a: f64 = 1.0, b: f64 = 0.1;
///         data y, x;
///         sigma2 ~ Jeffreys;
///         lambda2 ~ Gamma(a, b);
///         tau2[j] ~ Exponential(lambda2 / 2);
///         beta[j] ~ Normal(0, sigma2 * tau2[j]);
///         y ~ Normal(x * beta, sigma2);
///     }
/// }
///
/// let x = nalgebra::DMatrix::from_row_slice(4, 2, &[1.0, 0.0, 0.0, 1.0, 1.0, 1.0, 0.5, -1.0]);
/// let y = nalgebra::DVector::from_vec(vec![1.0, -0.5, 0.4, 1.1]);
/// let data = dpmm::Dataset::from_systems(vec![dpmm::LinearSystem::new("t", y, x).unwrap()]).unwrap();
/// let model = Lasso::new(&data, LassoSettings::default()).unwrap();
/// let mut rng = rand::rngs::StdRng::seed_from_u64(1);
/// let mut state = model.init(&mut rng).unwrap();
/// model.sweep(&mut state, &mut rng).unwrap();
/// assert!(state.sigma2 > 0.0);
/// assert_eq!(Lasso::PLAN[0].variable, "beta");
/// // One conditional alone: the law of tau2[0] given the rest.
/// let law = model.conditional_tau2(&state, 0).unwrap();
/// assert!(dpmm::dist::Univariate::mean(&law).unwrap() > 0.0);
/// ```
///
/// The paper's sparse DP mixture of linear controllers (MATH.md section 3), with
/// the exact new-cluster scheme:
///
/// ```
/// dpmm::model! {
///     pub model SparseControllers {
///         hyper a: f64 = 1.0, b: f64 = 0.1, a_alpha: f64 = 1.0, b_alpha: f64 = 1.0;
///         data y, x;
///         sigma2 ~ Jeffreys;
///         lambda2 ~ Gamma(a, b);
///         alpha ~ Gamma(a_alpha, b_alpha);
///         c[i] ~ DirichletProcess(alpha) {
///             tau2[j] ~ Exponential(lambda2 / 2);
///             beta[j] ~ Normal(0, sigma2 * tau2[j]);
///         }
///         y[i] ~ Normal(x[i] * beta[c[i]], sigma2);
///         new_cluster = ExactAuxiliary(3);
///     }
/// }
/// assert_eq!(SparseControllers::PLAN[0].variable, "c");
/// assert_eq!(SparseControllers::PLAN.len(), 6);
/// ```
///
/// Geweke's joint-distribution test of a generated sampler needs no extra
/// code (proper priors; here 2 000 draws per simulator, family-wise false-alarm
/// rate 0.01):
///
/// ```
/// use dpmm::testing::geweke::{GewekeConfig, Generated, geweke_test};
///
/// dpmm::model! {
///     pub model Ridge {
///         hyper v: f64 = 1.0;
///         data y, x;
///         sigma2 ~ InvGamma(3.0, 2.0);
///         c[i] ~ DirichletProcess(1.0) {
///             beta[j] ~ Normal(0, sigma2 * v);
///         }
///         y[i] ~ Normal(x[i] * beta[c[i]], sigma2);
///     }
/// }
///
/// let designs: Vec<_> = (0..3)
///     .map(|i| {
///         let x = nalgebra::DMatrix::from_fn(3, 2, |r, c| ((r + 2 * c + i) as f64).sin());
///         dpmm::LinearSystem::new(&format!("t{i}"), nalgebra::DVector::zeros(3), x).unwrap()
///     })
///     .collect();
/// let data = dpmm::Dataset::from_systems(designs).unwrap();
/// let model = Ridge::new(&data, RidgeSettings::default()).unwrap();
/// let cfg = GewekeConfig::new().marginal(2000).successive(2000).seed(1);
/// let report = geweke_test(&Generated::new(model), &cfg).unwrap();
/// assert!(report.passed(), "{report}");
/// ```
///
/// A statement no rule matches does not compile:
///
/// ```compile_fail
/// dpmm::model! {
///     model Bad {
///         data y, x;
///         sigma2 ~ Jeffreys;
///         lambda2 ~ InvGamma(1.0, 1.0); // no rule: an InvGamma rate of Exponential scales
///         tau2[j] ~ Exponential(lambda2 / 2);
///         beta[j] ~ Normal(0, sigma2 * tau2[j]);
///         y ~ Normal(x * beta, sigma2);
///     }
/// }
/// ```
#[proc_macro]
pub fn model(input: TokenStream) -> TokenStream {
    expand(input.into()).into()
}

/// Parse, check, analyse, generate; on error, the errors plus a stub.
fn expand(input: proc_macro2::TokenStream) -> proc_macro2::TokenStream {
    let mut parsed: ast::ModelInput = match syn::parse2(input) {
        Ok(p) => p,
        Err(e) => return e.to_compile_error(),
    };
    let mut cx = ctxt::Ctxt::default();
    // a shorthand that cannot be expanded is left as a plain Normal after its
    // error, so the other statements are still checked (no second error there)
    let expansions = shorthand::expand(&mut parsed, &mut cx);
    let resolved = check::resolve(&parsed, &mut cx);
    let spec = if cx.has_errors() {
        None
    } else {
        analysis::analyse(&resolved, &mut cx)
    };
    let spec = spec.map(|mut s| {
        s.expansions = expansions
            .into_iter()
            .map(|e| (e.variable, e.text))
            .collect();
        s
    });
    match (cx.finish(), spec) {
        (Ok(()), Some(spec)) => codegen::expand(&spec),
        (Err(e), _) => {
            let mut ts = e.to_compile_error();
            ts.extend(stub(&parsed));
            ts
        }
        (Ok(()), None) => {
            let mut ts = syn::Error::new(parsed.name.span(), "model could not be analysed")
                .to_compile_error();
            ts.extend(stub(&parsed));
            ts
        }
    }
}

/// Empty versions of the generated types, so code that uses the model does not
/// add unrelated errors to the real ones (after thiserror's `fallback`).
fn stub(m: &ast::ModelInput) -> proc_macro2::TokenStream {
    let vis = &m.vis;
    let name = &m.name;
    let settings = quote::format_ident!("{}Settings", name);
    let state = quote::format_ident!("{}State", name);
    let krate = m
        .stmts
        .iter()
        .find_map(|s| match s {
            ast::Stmt::Crate(p) => Some(quote::quote!(#p)),
            _ => None,
        })
        .unwrap_or_else(|| quote::quote!(::dpmm));
    quote::quote! {
        #[allow(dead_code)]
        #vis struct #name;
        #[allow(dead_code)]
        #[derive(Default)]
        #vis struct #settings;
        #[allow(dead_code)]
        #vis struct #state;
        #[allow(dead_code)]
        impl #name {
            /// Stub emitted next to compile errors.
            #vis const PLAN: &'static [#krate::__private::PlanStep] = &[];
            /// Stub emitted next to compile errors.
            #vis fn new(_: &#krate::__private::Dataset, _: #settings) -> #krate::__private::Result<Self> {
                ::std::unreachable!()
            }
        }
        impl ::std::clone::Clone for #state {
            fn clone(&self) -> Self {
                ::std::unreachable!()
            }
        }
        // the model's traits, so that code using the model adds no errors
        impl #krate::__private::Model for #name {
            type State = #state;
            fn init<R: #krate::__private::rand::Rng + ?Sized>(&self, _: &mut R) -> #krate::__private::Result<#state> { ::std::unreachable!() }
            fn sweep<R: #krate::__private::rand::Rng + ?Sized>(&self, _: &mut #state, _: &mut R) -> #krate::__private::Result<()> { ::std::unreachable!() }
            fn log_joint(&self, _: &#state) -> f64 { ::std::unreachable!() }
            fn scalar_names(&self) -> ::std::vec::Vec<::std::string::String> { ::std::unreachable!() }
            fn record(&self, _: &#state) -> #krate::__private::Draw { ::std::unreachable!() }
            fn plan(&self) -> &[#krate::__private::PlanStep] { ::std::unreachable!() }
        }
        impl #krate::__private::GenerativeModel for #name {
            fn sample_prior<R: #krate::__private::rand::Rng + ?Sized>(&self, _: &mut R) -> #krate::__private::Result<#state> { ::std::unreachable!() }
            fn sample_data<R: #krate::__private::rand::Rng + ?Sized>(&self, _: &#state, _: &mut R) -> #krate::__private::Result<#krate::__private::Dataset> { ::std::unreachable!() }
            fn with_data(&self, _: &#krate::__private::Dataset) -> #krate::__private::Result<Self> { ::std::unreachable!() }
            fn refresh(&self, _: &mut #state) -> #krate::__private::Result<()> { ::std::unreachable!() }
            fn test_names(&self) -> ::std::vec::Vec<::std::string::String> { ::std::unreachable!() }
            fn test_functions(&self, _: &#state, _: &#krate::__private::Dataset) -> ::std::vec::Vec<f64> { ::std::unreachable!() }
        }
    }
}

#[cfg(test)]
mod tests {
    //! Codegen and checks as ordinary functions over tokens (no compiler).
    use super::*;

    pub(crate) fn errors(src: &str) -> Vec<String> {
        let mut parsed: ast::ModelInput = syn::parse_str(src).expect("parses");
        let mut cx = ctxt::Ctxt::default();
        let _ = shorthand::expand(&mut parsed, &mut cx);
        let r = check::resolve(&parsed, &mut cx);
        if !cx.has_errors() {
            let _ = analysis::analyse(&r, &mut cx);
        }
        match cx.finish() {
            Ok(()) => Vec::new(),
            Err(e) => e.into_iter().map(|e| e.to_string()).collect(),
        }
    }

    const PAPER: &str = "pub model Paper {
        hyper a: f64 = 1.0, b: f64 = 0.1;
        data y, x;
        sigma2 ~ Jeffreys;
        lambda2 ~ Gamma(a, b);
        alpha ~ Gamma(1.0, 1.0);
        c[i] ~ DirichletProcess(alpha) {
            tau2[j] ~ Exponential(lambda2 / 2);
            beta[j] ~ Normal(0, sigma2 * tau2[j]);
        }
        y[i] ~ Normal(x[i] * beta[c[i]], sigma2);
        new_cluster = ExactAuxiliary(3);
    }";

    #[test]
    fn paper_model_generates_hygienic_code() {
        assert!(errors(PAPER).is_empty());
        let out = expand(PAPER.parse().unwrap()).to_string();
        for needle in [
            "pub struct Paper",
            "pub struct PaperSettings",
            "pub struct PaperState",
            "pub struct PaperCluster",
            "fn update_c",
            "fn update_beta",
            "fn conditional_tau2",
            "fn conditional_sigma2",
            "fn conditional_lambda2",
            "fn update_alpha",
            "assignment_sweep",
            "LinearGaussianPrior for __PaperKernel",
            "const PLAN",
            "fn conditional_beta",
            "fn conditional_alpha",
            "fn sample_prior",
            "fn sample_data",
            "GenerativeModel for Paper",
        ] {
            assert!(out.contains(needle), "missing {needle}");
        }
        // every runtime path is absolute through the hidden module
        assert!(out.contains(":: dpmm :: __private :: dsl"));
        // plan names and conditionals come from the registry's rules
        assert!(out.contains("as :: dpmm :: __private :: dpmm_core :: conjugate :: Conjugate < :: dpmm :: __private :: dpmm_core :: conjugate :: NormalScale >> :: NAME"), "{out}");
        assert!(out.contains("ScaledDiagNormal < '_ > as :: dpmm :: __private :: dpmm_core :: conjugate :: Conjugate < :: dpmm :: __private :: dpmm_core :: conjugate :: LinearGaussian >> :: posterior"));
        assert!(!out.contains("compile_error"));
    }

    #[test]
    fn crate_override_changes_every_path() {
        let src = PAPER.replace("data y, x;", "data y, x; crate = my_dpmm;");
        let out = expand(src.parse().unwrap()).to_string();
        assert!(out.contains("my_dpmm :: __private"));
        assert!(!out.contains(":: dpmm :: __private"));
    }

    #[test]
    fn several_errors_at_once() {
        let src = "model M {
            data y, x;
            sigma2 ~ Jeffreys;
            sigma2 ~ Jeffreys;
            lambda2 ~ Gamma(1.0);
            tau2[j] ~ Exponentail(lambda2 / 2);
            y ~ Normal(x * beta, sigma2);
        }";
        let e = errors(src);
        assert!(e.iter().any(|m| m.contains("defined twice")), "{e:?}");
        assert!(e.iter().any(|m| m.contains("takes 2 argument")), "{e:?}");
        assert!(
            e.iter()
                .any(|m| m.contains("unknown distribution `Exponentail`")),
            "{e:?}"
        );
        assert!(
            e.iter().any(|m| m.contains("undefined name `beta`")),
            "{e:?}"
        );
    }

    #[test]
    fn gaussian_marginal_needs_a_shared_noise() {
        let src = "model M {
            data y, x;
            c[i] ~ DirichletProcess(1.0) {
                sigma2 ~ InvGamma(2.0, 1.0);
                beta[j] ~ Normal(0, sigma2 * 2.0);
            }
            y[i] ~ Normal(x[i] * beta[c[i]], sigma2[c[i]]);
            new_cluster = GaussianMarginal;
        }";
        let e = errors(src);
        assert!(
            e.iter().any(|m| m.contains("needs a shared noise")),
            "{e:?}"
        );
    }

    const ROBUST: &str = "pub model Robust {
        data y, x;
        sigma2 ~ InvGamma(3.0, 2.0);
        nu ~ Gamma(2.0, 0.1);
        w[i] ~ Gamma(nu / 2, nu / 2);
        c[i] ~ DirichletProcess(1.0) {
            beta[j] ~ Normal(0, sigma2);
        }
        y[i] ~ Normal(x[i] * beta[c[i]], sigma2 / w[i]);
        new_cluster = ExactAuxiliary(2);
    }";

    #[test]
    fn trajectory_plate_and_slice_fallback() {
        assert!(errors(ROBUST).is_empty(), "{:?}", errors(ROBUST));
        let out = expand(ROBUST.parse().unwrap()).to_string();
        for needle in [
            "fn update_w",
            "fn conditional_w",
            "fn update_nu",
            "fn ln_conditional_nu",
            "slice_step_positive",
            "weights :: reweight",
            "NormalPrecision",
        ] {
            assert!(out.contains(needle), "missing {needle}");
        }
    }

    const HORSESHOE: &str = "pub model H {
        data y, x;
        sigma2 ~ InvGamma(3.0, 2.0);
        tau2 ~ HalfCauchy(1.0);
        lambda2[j] ~ HalfCauchy(1.0);
        beta[j] ~ Normal(0, sigma2 * tau2 * lambda2[j]);
        y ~ Normal(x * beta, sigma2);
    }";

    #[test]
    fn horseshoe_is_a_factor_graph() {
        assert!(errors(HORSESHOE).is_empty(), "{:?}", errors(HORSESHOE));
        let out = expand(HORSESHOE.parse().unwrap()).to_string();
        for needle in [
            "fn update_lambda2",
            "fn conditional_nu_lambda2",
            "fn update_tau2",
            "fn conditional_nu_tau2",
            "FactorGraph",
            "InvGammaScale",
        ] {
            assert!(out.contains(needle), "missing {needle}");
        }
        // in a mixture: one error, at the first factor
        let mixed = "model M { data y, x; sigma2 ~ InvGamma(3.0, 2.0);
            c[i] ~ DirichletProcess(1.0) { lambda2[j] ~ HalfCauchy(1.0); beta[j] ~ Normal(0, sigma2 * lambda2[j]); }
            y[i] ~ Normal(x[i] * beta[c[i]], sigma2); new_cluster = ExactAuxiliary(2); }";
        let e = errors(mixed);
        assert_eq!(e.len(), 1, "{e:?}");
        assert!(e[0].contains("regression without"), "{e:?}");
    }

    #[test]
    fn the_paper_model_expands_without_the_new_machinery() {
        // the paper's model is token-for-token the template's: no weights,
        // no slice nodes, the engine's factors built once
        let out = expand(PAPER.parse().unwrap()).to_string();
        for absent in [
            "__wstats",
            "__wshared",
            "slice_step",
            "__vvec",
            "__reweight",
        ] {
            assert!(!out.contains(absent), "{absent}");
        }
    }

    #[test]
    fn plate_errors_name_both_plates() {
        let src = ROBUST
            .replace("sigma2 / w[i]", "sigma2 / w[j]")
            .replace("Normal(0, sigma2)", "Normal(0, sigma2 * tau2[i])")
            .replace(
                "c[i] ~ DirichletProcess(1.0) {",
                "c[i] ~ DirichletProcess(1.0) { tau2[j] ~ Exponential(1.0);",
            );
        let e = errors(&src);
        assert!(
            e.iter()
                .any(|m| m.contains("`w` is on the trajectory plate (index `i`)")),
            "{e:?}"
        );
        assert!(
            e.iter().any(|m| m.contains(
                "`tau2` is on the cluster x feature plate, but `i` is the trajectory index"
            )),
            "{e:?}"
        );
    }

    #[test]
    fn every_hint_is_phrased_as_an_instruction() {
        // the no-rule message once read "to make it samplable use using it ..."
        let src = "model M {
            data y, x;
            sigma2 ~ Jeffreys;
            lambda2 ~ InvGamma(1.0, 1.0);
            tau2[j] ~ Exponential(lambda2 / 2);
            beta[j] ~ Normal(0, sigma2 * tau2[j]);
            y ~ Normal(x * beta, sigma2);
        }";
        let e = errors(src);
        assert!(
            e.iter()
                .any(|m| m.contains("to make it samplable, write `lambda2 ~ Gamma(1.0, 1.0)`")),
            "{e:?}"
        );
        // and the suggestion is accepted
        assert!(errors(&src.replace("InvGamma(1.0, 1.0)", "Gamma(1.0, 1.0)")).is_empty());
        // a divisor of the variance without a Gamma prior: the suggested form compiles
        let bad = ROBUST
            .replace(
                "w[i] ~ Gamma(nu / 2, nu / 2);",
                "w[i] ~ InvGamma(2.0, 2.0);",
            )
            .replace("nu ~ Gamma(2.0, 0.1);", "");
        let e = errors(&bad);
        assert!(
            e.iter().any(|m| m.contains("`w[i] ~ Gamma(2.0, 2.0)`")),
            "{e:?}"
        );
        assert!(errors(&bad.replace("InvGamma(2.0, 2.0)", "Gamma(2.0, 2.0)")).is_empty());
    }

    #[test]
    fn learned_ridge_scale_is_a_node() {
        let src = "model R {
            data y, x;
            sigma2 ~ InvGamma(3.0, 2.0);
            v ~ InvGamma(3.0, 2.0);
            beta[j] ~ Normal(0, sigma2 * v);
            y ~ Normal(x * beta, sigma2);
        }";
        assert!(errors(src).is_empty(), "{:?}", errors(src));
        let out = expand(src.parse().unwrap()).to_string();
        assert!(out.contains("fn conditional_v"));
    }

    #[test]
    fn shared_mean_and_noise_factor_are_nodes() {
        let src = "model S {
            data y, x;
            sigma2 ~ InvGamma(3.0, 2.0);
            lambda2 ~ Gamma(2.0, 1.0);
            mu[j] ~ Normal(0, 1.0);
            c[i] ~ DirichletProcess(1.0) {
                v ~ InvGamma(3.0, 2.0);
                tau2[j] ~ Exponential(lambda2 / 2);
                beta[j] ~ Normal(mu[j], sigma2 * tau2[j]);
            }
            y[i] ~ Normal(x[i] * beta[c[i]], sigma2 * v[c[i]]);
            new_cluster = ExactAuxiliary(2);
        }";
        assert!(errors(src).is_empty(), "{:?}", errors(src));
        let out = expand(src.parse().unwrap()).to_string();
        for needle in [
            "fn conditional_mu",
            "fn conditional_v",
            "means :: reshift",
            "NormalMeanHetero",
            "__draw_beta_factor",
        ] {
            assert!(out.contains(needle), "missing {needle}");
        }
        // the paper's mixture carries none of it
        let paper = expand(PAPER.parse().unwrap()).to_string();
        for absent in [
            "__mstats",
            "__sync_coefs",
            "__draw_beta_factor",
            "__factor_prior",
        ] {
            assert!(!paper.contains(absent), "{absent}");
        }
        // the mean and the factor in a mixture only; with weights, a clear error
        let e = errors(
            &src.replace("sigma2 * v[c[i]]", "sigma2 * v[c[i]] / w[i]")
                .replace(
                    "sigma2 ~ InvGamma(3.0, 2.0);",
                    "sigma2 ~ InvGamma(3.0, 2.0); w[i] ~ Gamma(2.0, 2.0);",
                ),
        );
        assert!(
            e.iter()
                .any(|m| m.contains("not supported in this version")),
            "{e:?}"
        );
        let e = errors(&src.replace(
            "new_cluster = ExactAuxiliary(2);",
            "new_cluster = LaplaceMarginal;",
        ));
        assert!(
            e.iter()
                .any(|m| m.contains("`LaplaceMarginal` covers only")),
            "{e:?}"
        );
    }

    #[test]
    fn spike_and_slab_is_two_nodes() {
        let src = "model S {
            data y, x;
            sigma2 ~ InvGamma(3.0, 2.0);
            pi ~ Beta(1.0, 1.0);
            g[j] ~ Bernoulli(pi);
            beta[j] ~ Normal(0, sigma2 * ((1 - g[j]) * 0.01 + 10.0 * g[j]));
            y ~ Normal(x * beta, sigma2);
        }";
        assert!(errors(src).is_empty(), "{:?}", errors(src));
        let out = expand(src.parse().unwrap()).to_string();
        for needle in [
            "fn conditional_g",
            "fn conditional_pi",
            "spike :: indicator_law",
        ] {
            assert!(out.contains(needle), "missing {needle}");
        }
        // per cluster in a mixture: the exact new-cluster scheme is required
        let mixed = "model M { data y, x; sigma2 ~ InvGamma(3.0, 2.0); pi ~ Beta(1.0, 1.0);
            c[i] ~ DirichletProcess(1.0) { g[j] ~ Bernoulli(pi); beta[j] ~ Normal(0, sigma2 * (g[j] * 10.0 + (1 - g[j]) * 0.01)); }
            y[i] ~ Normal(x[i] * beta[c[i]], sigma2); }";
        let e = errors(mixed);
        assert!(
            e.iter()
                .any(|m| m.contains("`new_cluster = ExactAuxiliary(3);`")),
            "{e:?}"
        );
        let fixed = mixed.replace("sigma2); }", "sigma2); new_cluster = ExactAuxiliary(3); }");
        assert!(errors(&fixed).is_empty(), "{:?}", errors(&fixed));
        // another sum is not a spike-and-slab factor: one error with the form
        let e = errors(&src.replace("(1 - g[j]) * 0.01", "(2 - g[j]) * 0.01"));
        assert!(
            e.iter()
                .any(|m| m.contains("`g[j] * 10.0 + (1 - g[j]) * 0.01`")),
            "{e:?}"
        );
    }

    #[test]
    fn error_expansion_carries_a_stub() {
        let out = expand("model M { data y, x; }".parse().unwrap()).to_string();
        assert!(out.contains("compile_error"));
        assert!(out.contains("pub struct MSettings") || out.contains("struct MSettings"));
    }
}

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
/// lhs        := name | name "[" j "]"                    scalar, or one per feature j
/// expr       := numbers, names, name[j], name[c[i]], + - * / and parentheses
/// Dist       := Normal(mean, variance) | Gamma(shape, rate) | InvGamma(shape, scale)
///             | Exponential(rate) | Jeffreys | DirichletProcess(concentration)
/// Plugin     := ExactAuxiliary(m_aux) | LaplaceMarginal | GaussianMarginal
/// ```
///
/// Variables declared inside the `DirichletProcess` block are one per cluster;
/// the likelihood selects a trajectory's cluster with `beta[c[i]]`. Data are the
/// trajectories' sufficient statistics (`dpmm::Dataset`): `y` the response and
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
    let parsed: ast::ModelInput = match syn::parse2(input) {
        Ok(p) => p,
        Err(e) => return e.to_compile_error(),
    };
    let mut cx = ctxt::Ctxt::default();
    let resolved = check::resolve(&parsed, &mut cx);
    let spec = if cx.has_errors() {
        None
    } else {
        analysis::analyse(&resolved, &mut cx)
    };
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
            #vis fn new(_: &#krate::__private::Dataset, _: #settings) -> #krate::__private::Result<Self> {
                ::std::unreachable!()
            }
        }
    }
}

#[cfg(test)]
mod tests {
    //! Codegen and checks as ordinary functions over tokens (no compiler).
    use super::*;

    fn errors(src: &str) -> Vec<String> {
        let parsed: ast::ModelInput = syn::parse_str(src).expect("parses");
        let mut cx = ctxt::Ctxt::default();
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

    #[test]
    fn error_expansion_carries_a_stub() {
        let out = expand("model M { data y, x; }".parse().unwrap()).to_string();
        assert!(out.contains("compile_error"));
        assert!(out.contains("pub struct MSettings") || out.contains("struct MSettings"));
    }
}

//! Codegen: an ordinary function from the validated [`Spec`] to tokens, so it
//! can be unit-tested without the compiler. Generated code names the runtime
//! only through `<crate>::__private` and prefixes its internals with `__`.

mod simulate;

use crate::ast::{Expr, Op};
use crate::ir::*;
use proc_macro2::TokenStream;
use quote::{format_ident, quote};

/// Tokens of a deterministic expression: hypers read from `m.settings`,
/// per-feature hypers from the expanded vectors, at feature `__j`.
fn det(spec: &Spec, e: &Expr, m: &TokenStream) -> TokenStream {
    match e {
        Expr::Num(v, _) => {
            let v = *v;
            quote!(#v)
        }
        Expr::Name(n, idx) => {
            let per = spec.hypers.iter().any(|h| h.name == *n && h.per_feature);
            if per {
                let f = format_ident!("__pf_{}", n);
                let _ = idx;
                quote!(#m.#f[__j])
            } else {
                quote!(#m.settings.#n)
            }
        }
        Expr::Bin(a, op, b) => {
            let (a, b) = (det(spec, a, m), det(spec, b, m));
            match op {
                Op::Add => quote!((#a + #b)),
                Op::Sub => quote!((#a - #b)),
                Op::Mul => quote!((#a * #b)),
                Op::Div => quote!((#a / #b)),
            }
        }
        Expr::Neg(a, _) => {
            let a = det(spec, a, m);
            quote!((-#a))
        }
        Expr::Paren(a, _) => det(spec, a, m),
    }
}

/// Generate the sampler for `spec`.
pub fn expand(spec: &Spec) -> TokenStream {
    let k = &spec.krate;
    let p = quote!(#k::__private);
    let vis = &spec.vis;
    let name = &spec.name;
    let attrs = &spec.attrs;
    let settings = format_ident!("{}Settings", name);
    let state = format_ident!("{}State", name);
    let cluster = format_ident!("{}Cluster", name);
    let kernel = format_ident!("__{}Kernel", name);
    let mixture = spec.mixture.as_ref();
    let me = quote!(self);

    // ---------- settings ----------
    let mut set_fields = Vec::new();
    let mut set_defaults = Vec::new();
    let mut pf_fields = Vec::new();
    let mut pf_init = Vec::new();
    for h in &spec.hypers {
        let n = &h.name;
        let d = det(spec, &h.default, &quote!(__never));
        let doc = format!("Hyperparameter `{n}` (default {}).", expr_text(&h.default));
        if h.per_feature {
            let doc = format!(
                "Per-feature hyperparameter `{n}[j]`: empty (the default) means every entry is {}; otherwise one value per feature.",
                expr_text(&h.default)
            );
            set_fields.push(quote!(#[doc = #doc] pub #n: ::std::vec::Vec<f64>,));
            set_defaults.push(quote!(#n: ::std::vec::Vec::new(),));
            let f = format_ident!("__pf_{}", n);
            let ns = n.to_string();
            pf_fields.push(quote!(#f: #p::nalgebra::DVector<f64>,));
            pf_init.push(quote! {
                let #f = if settings.#n.is_empty() {
                    #p::nalgebra::DVector::from_element(__p, #d)
                } else if settings.#n.len() == __p {
                    #p::nalgebra::DVector::from_column_slice(&settings.#n)
                } else {
                    return ::std::result::Result::Err(#p::DpmmError::DimensionMismatch {
                        trajectory: ::std::string::String::from("(settings)"),
                        field: ::std::string::String::from(#ns),
                        expected: __p,
                        got: settings.#n.len(),
                    });
                };
            });
        } else {
            set_fields.push(quote!(#[doc = #doc] pub #n: f64,));
            set_defaults.push(quote!(#n: #d,));
        }
    }
    let _pf_names: Vec<_> = spec
        .hypers
        .iter()
        .filter(|h| h.per_feature)
        .map(|h| format_ident!("__pf_{}", h.name))
        .collect();
    if mixture.is_some() {
        set_fields.push(quote!(#[doc = "Initial partition (default: one cluster per trajectory, the paper's Algorithm 1)."] pub init: #p::Init,));
        set_defaults.push(quote!(init: #p::Init::Singletons,));
    }

    // ---------- names ----------
    let beta = &spec.coef.name;
    let sig = &spec.noise.name;
    let sig_s = sig.to_string();
    let beta_s = beta.to_string();
    let tau = spec.scales.as_ref().map(|s| s.name.clone());
    let lam = spec.rate.as_ref().map(|r| r.name.clone());
    let per_cluster_noise = spec.noise.per_cluster;
    let has_scales = tau.is_some();

    // ---------- prior pieces at feature __j ----------
    let cdet = det(spec, &spec.coef.det, &me);
    let kappa_body = if spec.coef.scaled {
        quote!(sigma2 * #cdet)
    } else {
        quote!({ let _ = sigma2; #cdet })
    };
    let var_body = if has_scales {
        quote!(self.__kappa(sigma2, __j) * tau2[__j])
    } else {
        quote!({
            let _ = tau2;
            self.__kappa(sigma2, __j)
        })
    };
    let rate_body = match &spec.scales {
        Some(s) => {
            let d = det(spec, &s.det, &me);
            if s.random_rate {
                quote!(lambda2 * #d)
            } else {
                quote!({ let _ = lambda2; #d })
            }
        }
        None => quote!({
            let _ = (lambda2, __j);
            1.0
        }),
    };
    let c = quote!(#p::dpmm_core);
    let sim = quote!(#p::dsl::simulate);
    let (noise_ty, noise_prior_body, noise_ln_prior) = match &spec.noise.prior {
        NoisePrior::Jeffreys => (
            quote!(#c::conjugate::Jeffreys),
            quote!(::std::result::Result::Ok(#c::conjugate::Jeffreys)),
            quote!(-sigma2.ln()),
        ),
        NoisePrior::InvGamma(a, b) => {
            let (a, b) = (det(spec, a, &me), det(spec, b, &me));
            (
                quote!(#c::dist::InvGamma),
                quote!(#sim::prior_of(#sig_s, #c::dist::InvGamma::new(#a, #b))),
                quote!(self.__noise_prior().map_or(f64::NEG_INFINITY, |d| #c::dist::Dist::ln_pdf(&d, &sigma2))),
            )
        }
    };
    // ---------- per-cluster struct / regression state fields ----------
    let tau_field = tau.as_ref().map(|t| {
        let doc = format!("Per-feature scales `{t}[j]`.");
        quote!(#[doc = #doc] pub #t: #p::nalgebra::DVector<f64>,)
    });
    let sig_doc = format!("Noise variance `{sig}`.");
    let cluster_sig_field = per_cluster_noise.then(|| quote!(#[doc = #sig_doc] pub #sig: f64,));
    let global_sig_field = (!per_cluster_noise).then(|| quote!(#[doc = #sig_doc] pub #sig: f64,));
    let lam_field = lam.as_ref().map(|l| {
        let doc = format!("Rate `{l}` of the scales.");
        quote!(#[doc = #doc] pub #l: f64,)
    });
    // tau2 reference from a params holder `c`
    let tau_of = |c: &TokenStream| match &tau {
        Some(t) => quote!(&#c.#t),
        None => quote!(&self.__empty),
    };
    let lam_of = |st: &TokenStream| match &lam {
        Some(l) => quote!(#st.#l),
        None => quote!(0.0),
    };
    let sig_of = |st: &TokenStream, c: &TokenStream| {
        if per_cluster_noise {
            quote!(#c.#sig)
        } else {
            let _ = c;
            quote!(#st.#sig)
        }
    };

    // ---------- plan ----------
    let rule_types =
        |rule: Rule| -> Option<(TokenStream, TokenStream, &'static str, &'static str)> {
            let cj = quote!(#c::conjugate);
            Some(match rule {
                Rule::NormalLinear => (
                    quote!(#cj::ScaledDiagNormal<'static>),
                    quote!(#cj::LinearGaussian),
                    "ScaledDiagNormal",
                    "LinearGaussian",
                ),
                Rule::ExponentialScale => (
                    quote!(#c::dist::Exponential),
                    quote!(#cj::NormalScale),
                    "dist::Exponential",
                    "NormalScale",
                ),
                Rule::Variance => {
                    let n = if matches!(spec.noise.prior, NoisePrior::Jeffreys) {
                        "Jeffreys"
                    } else {
                        "dist::InvGamma"
                    };
                    (
                        noise_ty.clone(),
                        quote!(#cj::NormalVariance),
                        n,
                        "NormalVariance",
                    )
                }
                Rule::GammaRate => (
                    quote!(#c::dist::Gamma),
                    quote!(#cj::ExponentialRate),
                    "dist::Gamma",
                    "ExponentialRate",
                ),
                Rule::EscobarWest => (
                    quote!(#c::dist::Gamma),
                    quote!(#cj::CrpPartition),
                    "dist::Gamma",
                    "CrpPartition",
                ),
                _ => return None,
            })
        };
    let plan_steps: Vec<TokenStream> = spec
        .plan
        .iter()
        .map(|e| {
            let v = &e.variable;
            match (rule_types(e.rule), e.rule.kernel_text()) {
                (Some((ty, lik, _, _)), _) => quote!(#p::PlanStep {
                    variable: #v,
                    update: <#ty as #c::conjugate::Conjugate<#lik>>::NAME,
                    source: <#ty as #c::conjugate::Conjugate<#lik>>::CITATION,
                }),
                (None, Some((update, source))) => {
                    quote!(#p::PlanStep { variable: #v, update: #update, source: #source })
                }
                (None, None) => quote!(::std::compile_error!("rule without a name")),
            }
        })
        .collect();
    let mut plan_doc = String::from(
        "\n\n# Sampler plan\n\nIn sweep order. Conjugate updates are rules of the open registry `dpmm::conjugate` (prior type x likelihood marker); their names and citations in `PLAN` are the rules' `Conjugate::NAME` and `CITATION`.\n\n| variable | update |\n|---|---|\n",
    );
    for e in &spec.plan {
        let text = match (rule_types(e.rule), e.rule.kernel_text()) {
            (Some((_, _, prior, lik)), _) => {
                format!("`{prior}` x `{lik}` (`Conjugate<{lik}>` rule)")
            }
            (None, Some((u, src))) => format!("{u} ({src})"),
            (None, None) => String::new(),
        };
        plan_doc.push_str(&format!("| `{}` | {} |\n", e.variable, text));
    }
    plan_doc.push_str(&format!(
        "\nLikelihood: `{} ~ Normal({} * {}, {})` on each trajectory's sufficient statistics.\n",
        spec.y, spec.x, spec.coef.name, spec.noise.name
    ));
    plan_doc.push_str(&format!(
        "\nGenerated by `dpmm::model!`; settings in [`{settings}`], state in [`{state}`]."
    ));

    // ---------- common helpers (regression and mixture) ----------
    let tau_s = tau.as_ref().map(|t| t.to_string()).unwrap_or_default();
    let cj = quote!(#c::conjugate);
    let helpers = quote! {
        #[inline]
        fn __kappa(&self, sigma2: f64, __j: usize) -> f64 { #kappa_body }
        #[inline]
        fn __var(&self, sigma2: f64, tau2: &#p::nalgebra::DVector<f64>, __j: usize) -> f64 { #var_body }
        #[inline]
        fn __rate(&self, lambda2: f64, __j: usize) -> f64 { #rate_body }
        /// Sum over features of `beta_j^2 / (v_j / sigma2)` (only used when the prior is sigma2-scaled).
        fn __scaled_quad(&self, beta: &#p::nalgebra::DVector<f64>, tau2: &#p::nalgebra::DVector<f64>, sigma2: f64) -> f64 {
            let mut q = 0.0;
            for __j in 0..self.__p {
                if !self.__is_flat(__j) {
                    q += beta[__j] * beta[__j] * sigma2 / self.__var(sigma2, tau2, __j);
                }
            }
            q
        }
        /// `ln p(beta | ...)`; a flat coordinate contributes 0.
        fn __ln_coef_prior(&self, beta: &#p::nalgebra::DVector<f64>, tau2: &#p::nalgebra::DVector<f64>, sigma2: f64) -> f64 {
            let mut l = 0.0;
            for __j in 0..self.__p {
                if !self.__is_flat(__j) {
                    l += #c::dist::Normal::new(0.0, self.__var(sigma2, tau2, __j))
                        .map_or(f64::NEG_INFINITY, |d| #c::dist::Dist::ln_pdf(&d, &beta[__j]));
                }
            }
            l
        }
        /// The prior of the noise variance, a registry type.
        fn __noise_prior(&self) -> #p::Result<#noise_ty> { #noise_prior_body }
        fn __ln_noise_prior(&self, sigma2: f64) -> f64 { #noise_ln_prior }
        /// Draw coefficients from their Gaussian conditional given `stats`
        /// (paper Eq. 11) in the chain's workspace, without allocating; the same
        /// law as [`Self::__beta_law`] returns.
        fn __draw_beta<R: #p::rand::Rng + ?Sized>(
            &self,
            ws: &mut #p::dsl::LinearWorkspace,
            stats: &#p::SuffStats,
            sigma2: f64,
            tau2: &#p::nalgebra::DVector<f64>,
            rng: &mut R,
            out: &mut #p::nalgebra::DVector<f64>,
        ) -> #p::Result<()> {
            #p::dsl::linalg::draw_gaussian_coefficients(ws, stats, sigma2, |__j| self.__var(sigma2, tau2, __j), rng, out)
        }
        /// The coefficient conditional through the registry rule
        /// `ScaledDiagNormal x LinearGaussian`: the prior `beta_j ~ N(0, v_j)` is
        /// `N(0, sigma2 t_j)` with `t_j = v_j / sigma2` (a flat coordinate is
        /// passed as `t_j = f64::MAX`, prior precision ~ 1e-308).
        fn __beta_law(&self, stats: &#p::SuffStats, sigma2: f64, tau2: &#p::nalgebra::DVector<f64>) -> #p::Result<#c::dist::MvNormalPrecision> {
            let t = #p::nalgebra::DVector::from_fn(self.__p, |__j, _| {
                let v = self.__var(sigma2, tau2, __j) / sigma2;
                if v.is_finite() { v } else { f64::MAX }
            });
            let prior = #cj::ScaledDiagNormal { tau2: &t, sigma2 };
            <#cj::ScaledDiagNormal<'_> as #cj::Conjugate<#cj::LinearGaussian>>::posterior(&prior, stats)
        }
        /// The conditional of the noise variance through the registry rule
        /// `prior x NormalVariance`, from `n` normal terms (rows plus
        /// sigma2-scaled coefficients) and their weighted sum of squares `ss`.
        fn __sigma2_law(&self, n_rows: usize, n_coef: usize, ss: f64) -> #p::Result<#c::dist::InvGamma> {
            let prior = self.__noise_prior()?;
            let stats = #cj::SquaresStats { n: n_rows + n_coef, ss };
            <#noise_ty as #cj::Conjugate<#cj::NormalVariance>>::posterior(&prior, &stats)
        }
    };
    let scaled = spec.coef.scaled;
    let n_coef_per_cluster = if scaled {
        quote!((self.__p - self.__n_flat))
    } else {
        quote!(0usize)
    };
    let quad_term = |b: &TokenStream, t: &TokenStream, s: &TokenStream| {
        if scaled {
            quote!(self.__scaled_quad(#b, #t, #s))
        } else {
            quote!({ let _ = (#b, #t, #s); 0.0 })
        }
    };

    // ---------- scales and rate pieces (shared) ----------
    let (rate_prior_body, lam_ln_prior) = match &spec.rate {
        Some(r) => {
            let (a, b) = (det(spec, &r.shape, &me), det(spec, &r.rate, &me));
            let ls = r.name.to_string();
            (
                quote!(#sim::prior_of(#ls, #c::dist::Gamma::new(#a, #b))),
                quote!(self.__rate_prior().map_or(f64::NEG_INFINITY, |d| #c::dist::Dist::ln_pdf(&d, &lambda2))),
            )
        }
        None => (
            quote!(#c::dist::Gamma::new(1.0, 1.0)),
            quote!({
                let _ = lambda2;
                0.0
            }),
        ),
    };
    // rate factor d_j with lambda2 = 1 (for the Gamma conditional)
    let rate_factor = match &spec.scales {
        Some(s) => det(spec, &s.det, &me),
        None => quote!(0.0),
    };
    let has_random_rate = spec.rate.is_some();
    let alpha_validate = match spec.mixture.as_ref().map(|m| &m.alpha) {
        Some(Alpha::Fixed(e)) => {
            let v = det(spec, e, &me);
            quote!(#p::dpmm_core::error::positive("alpha (DP concentration)", #v)?;)
        }
        Some(Alpha::Gamma { .. }) => quote!(self.__alpha_prior()?;),
        None => quote!(),
    };
    let scale_helpers = quote! {
        /// `ln p(tau2 | lambda2)`; a flat coordinate (tau2 = +inf) contributes 0.
        fn __ln_scales_prior(&self, tau2: &#p::nalgebra::DVector<f64>, lambda2: f64) -> f64 {
            let mut l = 0.0;
            if #has_scales {
                for __j in 0..self.__p {
                    if !self.__is_flat(__j) {
                        l += #c::dist::Exponential::new(self.__rate(lambda2, __j))
                            .map_or(f64::NEG_INFINITY, |d| #c::dist::Dist::ln_pdf(&d, &tau2[__j]));
                    }
                }
            }
            l
        }
        /// Sum over features of `d_j tau2_j` (the rate is `lambda2 d_j`), flat coordinates excluded.
        fn __rate_sum(&self, tau2: &#p::nalgebra::DVector<f64>) -> f64 {
            let mut s = 0.0;
            if #has_scales {
                for __j in 0..self.__p {
                    if !self.__is_flat(__j) {
                        s += #rate_factor * tau2[__j];
                    }
                }
            }
            s
        }
        /// The prior of the rate, a registry type.
        fn __rate_prior(&self) -> #p::Result<#c::dist::Gamma> { #rate_prior_body }
        fn __ln_rate_prior(&self, lambda2: f64) -> f64 { #lam_ln_prior }
        /// Whether scale `j` has a zero rate factor (lambda = 0, or a zero
        /// weight): its coefficient has a flat prior and the scale is fixed at +inf.
        #[inline]
        fn __is_flat(&self, __j: usize) -> bool {
            #has_scales && self.__rate(1.0, __j) == 0.0
        }
        /// Whether some coefficient has a flat prior: then a new cluster has
        /// prior predictive 0 and no trajectory can open one.
        fn __flat_any(&self) -> bool {
            self.__n_flat > 0
        }
        /// The rate conditional through the registry rule `Gamma x
        /// ExponentialRate` (paper Eq. 14): `n_scales` scales with `rate_sum = sum d_j tau2_j`.
        fn __lambda2_law(&self, n_scales: usize, rate_sum: f64) -> #p::Result<#c::dist::Gamma> {
            let stats = #cj::ExponentialStats { n: n_scales, sum: rate_sum, factor: 1.0 };
            <#c::dist::Gamma as #cj::Conjugate<#cj::ExponentialRate>>::posterior(&self.__rate_prior()?, &stats)
        }
        /// The tau2 conditional (paper Eq. 12) at coefficient `beta_j`, through
        /// the registry rule `Exponential x NormalScale`.
        fn __tau2_law(&self, beta_j: f64, sigma2: f64, lambda2: f64, __j: usize) -> #p::Result<#c::dist::ReciprocalInverseGaussian> {
            if self.__is_flat(__j) {
                return ::std::result::Result::Err(#p::DpmmError::invalid(
                    &::std::format!("{}[{}]", #tau_s, __j), f64::INFINITY,
                    "is fixed at +inf: a zero rate (lambda = 0) gives a flat prior on its coefficient, so it has no conditional"));
            }
            let prior = #sim::prior_of(#tau_s, #c::dist::Exponential::new(self.__rate(lambda2, __j)))?;
            let obs = #cj::ScaleObservation { value: beta_j, sigma2: self.__kappa(sigma2, __j) };
            <#c::dist::Exponential as #cj::Conjugate<#cj::NormalScale>>::posterior(&prior, &obs)
        }
        /// Check the settings once: every prior constructible, rates `>= 0`,
        /// coefficient variances `> 0`.
        fn __validate(&self) -> #p::Result<()> {
            self.__noise_prior()?;
            if #has_random_rate { self.__rate_prior()?; }
            for __j in 0..self.__p {
                let r = self.__rate(1.0, __j);
                if #has_scales && !(r.is_finite() && r >= 0.0) {
                    return ::std::result::Result::Err(#p::DpmmError::invalid(&::std::format!("rate of {}[{}]", #tau_s, __j), r, "must be finite and >= 0"));
                }
                let k = self.__kappa(1.0, __j);
                if !(k.is_finite() && k > 0.0) {
                    return ::std::result::Result::Err(#p::DpmmError::invalid(&::std::format!("prior variance factor of {}[{}]", #beta_s, __j), k, "must be finite and > 0"));
                }
            }
            #alpha_validate
            ::std::result::Result::Ok(())
        }
    };
    let body = match mixture {
        None => regression(
            spec,
            &p,
            &RegNames {
                name,
                settings: &settings,
                state: &state,
                beta,
                sig,
                tau: tau.as_ref(),
                lam: lam.as_ref(),
            },
            &quad_term,
            &n_coef_per_cluster,
        ),
        Some(m) => mixture_body(
            spec,
            m,
            &p,
            &MixNames {
                name,
                state: &state,
                cluster: &cluster,
                kernel: &kernel,
                beta,
                sig,
                tau: tau.as_ref(),
                lam: lam.as_ref(),
            },
            &quad_term,
            &n_coef_per_cluster,
            &tau_of,
            &lam_of,
            &sig_of,
        ),
    };
    let (state_fields, extra_items, model_fields, new_body, methods, trait_items) = body;
    let _ = (
        &beta_s,
        &tau_field,
        &cluster_sig_field,
        &global_sig_field,
        &lam_field,
    );

    let settings_doc = format!(
        "Settings of [`{name}`]: its hyperparameters, with the defaults of the model block."
    );
    let state_doc = format!("State of a [`{name}`] chain.");
    let doc_plan = plan_doc;
    let simulation = simulate::expand(spec, &p);
    quote! {
        #(#attrs)*
        #[doc = #doc_plan]
        #vis struct #name {
            settings: #settings,
            __p: usize,
            __empty: #p::nalgebra::DVector<f64>,
            __data: #p::Dataset,
            __n_flat: usize,
            #(#pf_fields)*
            #model_fields
        }

        #[doc = #settings_doc]
        #[derive(Debug, Clone, PartialEq)]
        #vis struct #settings {
            #(#set_fields)*
        }

        impl ::std::default::Default for #settings {
            fn default() -> Self {
                Self { #(#set_defaults)* }
            }
        }

        #[doc = #state_doc]
        #[derive(Debug, Clone)]
        #vis struct #state {
            #state_fields
        }

        #extra_items

        impl #name {
            /// Which rule or plug-in updates each variable, in sweep order.
            pub const PLAN: &'static [#p::PlanStep] = &[#(#plan_steps),*];

            /// A sampler for `data` with `settings`.
            pub fn new(data: &#p::Dataset, settings: #settings) -> #p::Result<Self> {
                let __p = data.n_features();
                #(#pf_init)*
                #new_body
                __m.__n_flat = (0..__p).filter(|&__j| __m.__is_flat(__j)).count();
                __m.__validate()?;
                ::std::result::Result::Ok(__m)
            }

            /// The settings.
            #[must_use]
            pub fn settings(&self) -> &#settings {
                &self.settings
            }

            /// The data this sampler conditions on.
            #[must_use]
            pub fn data(&self) -> &#p::Dataset {
                &self.__data
            }

            /// The same model and settings on new data (for example new
            /// responses at the same designs).
            pub fn with_data(&self, data: &#p::Dataset) -> #p::Result<Self> {
                Self::new(data, ::std::clone::Clone::clone(&self.settings))
            }

            #helpers
            #scale_helpers
            #methods
        }

        impl #p::Model for #name {
            type State = #state;
            #trait_items
            fn plan(&self) -> &[#p::PlanStep] {
                Self::PLAN
            }
        }

        #simulation
    }
}

/// Source text of a default value, for docs.
fn expr_text(e: &Expr) -> String {
    match e {
        Expr::Num(v, _) => format!("{v}"),
        Expr::Name(n, _) => n.to_string(),
        Expr::Bin(a, op, b) => {
            let o = match op {
                Op::Add => "+",
                Op::Sub => "-",
                Op::Mul => "*",
                Op::Div => "/",
            };
            format!("{} {o} {}", expr_text(a), expr_text(b))
        }
        Expr::Neg(a, _) => format!("-{}", expr_text(a)),
        Expr::Paren(a, _) => format!("({})", expr_text(a)),
    }
}

type Parts = (
    TokenStream,
    TokenStream,
    TokenStream,
    TokenStream,
    TokenStream,
    TokenStream,
);

struct RegNames<'a> {
    name: &'a syn::Ident,
    settings: &'a syn::Ident,
    state: &'a syn::Ident,
    beta: &'a syn::Ident,
    sig: &'a syn::Ident,
    tau: Option<&'a syn::Ident>,
    lam: Option<&'a syn::Ident>,
}

fn regression(
    spec: &Spec,
    p: &TokenStream,
    n: &RegNames,
    quad_term: &dyn Fn(&TokenStream, &TokenStream, &TokenStream) -> TokenStream,
    n_coef: &TokenStream,
) -> Parts {
    let RegNames {
        beta,
        sig,
        tau,
        lam,
        ..
    } = *n;
    let n_state = n.state;
    let pf_move = pf_move_tokens(spec);
    let _ = (n.name, n.settings, n.state);
    let sig_s = sig.to_string();
    let beta_doc = format!("Coefficients `{beta}`.");
    let sig_doc = format!("Noise variance `{sig}`.");
    let tau_field = tau.map(|t| {
        let d = format!("Scales `{t}[j]`.");
        quote!(#[doc = #d] pub #t: #p::nalgebra::DVector<f64>,)
    });
    let lam_field = lam.map(|l| {
        let d = format!("Rate `{l}`.");
        quote!(#[doc = #d] pub #l: f64,)
    });
    let state_fields = quote! {
        #[doc = #beta_doc] pub #beta: #p::nalgebra::DVector<f64>,
        #tau_field
        #[doc = #sig_doc] pub #sig: f64,
        #lam_field
        __ws: #p::dsl::LinearWorkspace,
    };
    let model_fields = quote! { __total: #p::SuffStats, };
    let new_body = quote! {
        let mut __total = #p::SuffStats::zeros(__p);
        for s in data.stats() { __total.add(s); }
        let mut __m = Self { settings, __p, __empty: #p::nalgebra::DVector::zeros(0), #(#pf_move)* __total, __data: data.clone(), __n_flat: 0 };
    };
    let _ = spec;
    let tau_ref = match tau {
        Some(t) => quote!(&state.#t),
        None => quote!(&self.__empty),
    };
    let lam_val = match lam {
        Some(l) => quote!(state.#l),
        None => quote!(0.0),
    };
    let st = quote!(state);
    let quad = quad_term(&quote!(&state.#beta), &tau_ref, &quote!(state.#sig));
    let tau_methods = tau.map(|t| {
        let cond = format_ident!("conditional_{}", t);
        let upd = format_ident!("update_{}", t);
        let ts = t.to_string();
        quote! {
            /// The conditional of scale `j` given the rest (paper Eq. 12; registry
            /// rule `Exponential x NormalScale`): the law of `tau2_j` itself. An
            /// error for a flat coordinate (zero rate), whose scale is fixed at +inf.
            pub fn #cond(&self, state: &#n_state, j: usize) -> #p::Result<#p::dpmm_core::dist::ReciprocalInverseGaussian> {
                self.__tau2_law(state.#beta[j], state.#sig, #lam_val, j)
            }
            /// Draw every scale from its conditional (flat coordinates stay at +inf).
            pub fn #upd<R: #p::rand::Rng + ?Sized>(&self, state: &mut #n_state, rng: &mut R) -> #p::Result<()> {
                for j in 0..self.__p {
                    if self.__is_flat(j) {
                        state.#t[j] = f64::INFINITY;
                        continue;
                    }
                    let law = self.#cond(state, j)?;
                    state.#t[j] = #p::dsl::draw::positive(#ts, #p::dpmm_core::dist::Dist::draw(&law, rng))?;
                }
                ::std::result::Result::Ok(())
            }
        }
    });
    let tau_methods = tau_methods.map(|ts| quote!(#ts)).unwrap_or_default();
    let lam_methods = lam.map(|l| {
        let cond = format_ident!("conditional_{}", l);
        let upd = format_ident!("update_{}", l);
        let ls = l.to_string();
        quote! {
            /// The conditional of the rate given the scales (paper Eq. 14; registry
            /// rule `Gamma x ExponentialRate`).
            pub fn #cond(&self, state: &#n_state) -> #p::Result<#p::dpmm_core::dist::Gamma> {
                self.__lambda2_law(self.__p - self.__n_flat, self.__rate_sum(#tau_ref))
            }
            /// Draw the rate from its conditional.
            pub fn #upd<R: #p::rand::Rng + ?Sized>(&self, state: &mut #n_state, rng: &mut R) -> #p::Result<()> {
                let law = self.#cond(state)?;
                state.#l = #p::dsl::draw::positive(#ls, #p::dpmm_core::dist::Dist::draw(&law, rng))?;
                ::std::result::Result::Ok(())
            }
        }
    });
    let upd_beta = format_ident!("update_{}", beta);
    let cond_beta = format_ident!("conditional_{}", beta);
    let cond_sig = format_ident!("conditional_{}", sig);
    let upd_sig = format_ident!("update_{}", sig);
    let upd_tau_call = tau.map(|t| {
        let u = format_ident!("update_{}", t);
        quote!(self.#u(state, rng)?;)
    });
    let upd_lam_call = lam.map(|l| {
        let u = format_ident!("update_{}", l);
        quote!(self.#u(state, rng)?;)
    });
    let tau_init = tau.map(|t| quote!(#t: #p::nalgebra::DVector::from_fn(self.__p, |__j, _| if self.__is_flat(__j) { f64::INFINITY } else { 1.0 }),));
    let lam_init = lam.map(|l| quote!(#l: __lam,));
    let lam_start = match &spec.rate {
        Some(r) => {
            let (a, b) = (
                det(spec, &r.shape, &quote!(self)),
                det(spec, &r.rate, &quote!(self)),
            );
            quote!((#a / #b))
        }
        None => quote!(0.0),
    };
    let lam_scalar = lam.map(|l| quote!(state.#l,));
    let lam_name = lam.map(|l| {
        let s = l.to_string();
        quote!(::std::string::String::from(#s),)
    });
    let methods = quote! {
        /// A state with noise variance `__s2` and rate `__lam`; coefficients 0,
        /// scales 1 (before any update).
        fn __state(&self, __s2: f64, __lam: f64) -> #n_state {
            let _ = __lam;
            #n_state {
                #beta: #p::nalgebra::DVector::zeros(self.__p),
                #tau_init
                #sig: __s2,
                #lam_init
                __ws: #p::dsl::LinearWorkspace::new(self.__p),
            }
        }
        /// The conditional of the coefficients given the rest (paper Eq. 11;
        /// registry rule `ScaledDiagNormal x LinearGaussian`).
        pub fn #cond_beta(&self, state: &#n_state) -> #p::Result<#p::dpmm_core::dist::MvNormalPrecision> {
            self.__beta_law(&self.__total, state.#sig, #tau_ref)
        }
        /// Draw the coefficients from their Gaussian conditional (paper Eq. 11),
        /// allocation-free in the state's workspace.
        pub fn #upd_beta<R: #p::rand::Rng + ?Sized>(&self, state: &mut #n_state, rng: &mut R) -> #p::Result<()> {
            let mut out = ::std::mem::take(&mut state.#beta);
            let r = self.__draw_beta(&mut state.__ws, &self.__total, state.#sig, #tau_ref, rng, &mut out);
            state.#beta = out;
            r
        }
        #tau_methods
        /// The conditional of the noise variance (MATH.md section 4: shape `(N + p)/2`
        /// when the coefficient prior is scaled by it; registry rule `prior x NormalVariance`).
        pub fn #cond_sig(&self, state: &#n_state) -> #p::Result<#p::dpmm_core::dist::InvGamma> {
            let ss = self.__total.rss(&state.#beta) + #quad;
            self.__sigma2_law(self.__total.n, #n_coef, ss)
        }
        /// Draw the noise variance from its conditional.
        pub fn #upd_sig<R: #p::rand::Rng + ?Sized>(&self, state: &mut #n_state, rng: &mut R) -> #p::Result<()> {
            let law = self.#cond_sig(state)?;
            state.#sig = #p::dsl::draw::positive(#sig_s, #p::dpmm_core::dist::Dist::draw(&law, rng))?;
            ::std::result::Result::Ok(())
        }
        #lam_methods
    };
    let _ = &st;
    let trait_items = quote! {
        fn init<R: #p::rand::Rng + ?Sized>(&self, rng: &mut R) -> #p::Result<#n_state> {
            let s2 = if self.__total.n > 0 && self.__total.yty > 0.0 { self.__total.yty / self.__total.n as f64 } else { 1.0 };
            let mut state = self.__state(s2, #lam_start);
            self.#upd_beta(&mut state, rng)?;
            ::std::result::Result::Ok(state)
        }
        fn sweep<R: #p::rand::Rng + ?Sized>(&self, state: &mut #n_state, rng: &mut R) -> #p::Result<()> {
            self.#upd_beta(state, rng)?;
            #upd_tau_call
            self.#upd_sig(state, rng)?;
            #upd_lam_call
            ::std::result::Result::Ok(())
        }
        fn log_joint(&self, state: &#n_state) -> f64 {
            let lambda2 = #lam_val;
            self.__total.ln_likelihood(&state.#beta, state.#sig)
                + self.__ln_coef_prior(&state.#beta, #tau_ref, state.#sig)
                + self.__ln_scales_prior(#tau_ref, lambda2)
                + self.__ln_noise_prior(state.#sig)
                + self.__ln_rate_prior(lambda2)
        }
        fn scalar_names(&self) -> ::std::vec::Vec<::std::string::String> {
            ::std::vec![::std::string::String::from(#sig_s), #lam_name ::std::string::String::from("log_joint")]
        }
        fn record(&self, state: &#n_state) -> #p::Draw {
            #p::Draw {
                scalars: ::std::vec![state.#sig, #lam_scalar self.log_joint(state)],
                assignments: ::std::option::Option::None,
                coefficients: ::std::vec![state.#beta.clone()],
            }
        }
    };
    (
        state_fields,
        quote!(),
        model_fields,
        new_body,
        methods,
        trait_items,
    )
}

fn pf_move_tokens(spec: &Spec) -> Vec<TokenStream> {
    spec.hypers
        .iter()
        .filter(|h| h.per_feature)
        .map(|h| {
            let f = format_ident!("__pf_{}", h.name);
            quote!(#f,)
        })
        .collect()
}

struct MixNames<'a> {
    name: &'a syn::Ident,
    state: &'a syn::Ident,
    cluster: &'a syn::Ident,
    kernel: &'a syn::Ident,
    beta: &'a syn::Ident,
    sig: &'a syn::Ident,
    tau: Option<&'a syn::Ident>,
    lam: Option<&'a syn::Ident>,
}

#[allow(clippy::too_many_arguments)]
fn mixture_body(
    spec: &Spec,
    m: &Mixture,
    p: &TokenStream,
    n: &MixNames,
    quad_term: &dyn Fn(&TokenStream, &TokenStream, &TokenStream) -> TokenStream,
    n_coef: &TokenStream,
    tau_of: &dyn Fn(&TokenStream) -> TokenStream,
    lam_of: &dyn Fn(&TokenStream) -> TokenStream,
    sig_of: &dyn Fn(&TokenStream, &TokenStream) -> TokenStream,
) -> Parts {
    let MixNames {
        name,
        state,
        cluster,
        kernel,
        beta,
        sig,
        tau,
        lam,
        ..
    } = *n;
    let pf_move = pf_move_tokens(spec);
    let labels = &m.labels;
    let sig_s = sig.to_string();
    let pc = spec.noise.per_cluster;
    let me = quote!(self);
    let km = quote!(self.m);
    // --- cluster struct ---
    let cluster_doc = format!("Parameters of one cluster of a [`{name}`].");
    let beta_doc = format!("Coefficients `{beta}`.");
    let tau_field = tau.map(|t| {
        let d = format!("Scales `{t}[j]`.");
        quote!(#[doc = #d] pub #t: #p::nalgebra::DVector<f64>,)
    });
    let csig_field = pc.then(|| {
        let d = format!("Noise variance `{sig}` of this cluster.");
        quote!(#[doc = #d] pub #sig: f64,)
    });
    let gsig_field = (!pc).then(|| {
        let d = format!("Noise variance `{sig}` (shared).");
        quote!(#[doc = #d] pub #sig: f64,)
    });
    let lam_field = lam.map(|l| {
        let d = format!("Rate `{l}`.");
        quote!(#[doc = #d] pub #l: f64,)
    });
    let (
        alpha_field,
        alpha_val,
        alpha_init,
        alpha_update,
        alpha_ln_prior,
        alpha_scalar,
        alpha_name,
        alpha_call,
    ) = match &m.alpha {
        Alpha::Fixed(e) => {
            let v = det(spec, e, &me);
            (
                quote!(),
                v.clone(),
                quote!(),
                quote!(),
                quote!(0.0),
                quote!(),
                quote!(),
                quote!(),
            )
        }
        Alpha::Gamma {
            name: an,
            shape,
            rate,
        } => {
            let (a, b) = (det(spec, shape, &me), det(spec, rate, &me));
            let d = format!("DP concentration `{an}`.");
            let upd = format_ident!("update_{}", an);
            let cond_alpha = format_ident!("conditional_{}", an);
            let ans = an.to_string();
            (
                quote!(#[doc = #d] pub #an: f64,),
                quote!(state.#an),
                quote!(#an: __alpha,),
                quote! {
                    /// The prior of the concentration, a registry type.
                    fn __alpha_prior(&self) -> #p::Result<#p::dpmm_core::dist::Gamma> {
                        #p::dsl::simulate::prior_of(#ans, #p::dpmm_core::dist::Gamma::new(#a, #b))
                    }
                    /// The Escobar & West (1995) transition of the concentration
                    /// from its current value (MATH.md section 4; registry rule
                    /// `Gamma x CrpPartition`).
                    pub fn #cond_alpha(&self, state: &#state) -> #p::Result<#p::dpmm_core::conjugate::EscobarWest> {
                        let stats = #p::dpmm_core::conjugate::CrpStats { k: state.#labels.k(), m: state.#labels.m(), alpha: state.#an };
                        <#p::dpmm_core::dist::Gamma as #p::dpmm_core::conjugate::Conjugate<#p::dpmm_core::conjugate::CrpPartition>>::posterior(&self.__alpha_prior()?, &stats)
                    }
                    /// Escobar & West (1995) update of the concentration (MATH.md section 4).
                    pub fn #upd<R: #p::rand::Rng + ?Sized>(&self, state: &mut #state, rng: &mut R) -> #p::Result<()> {
                        let law = self.#cond_alpha(state)?;
                        state.#an = #p::dsl::draw::positive(#ans, #p::dpmm_core::dist::Dist::draw(&law, rng))?;
                        ::std::result::Result::Ok(())
                    }
                },
                quote!(self.__alpha_prior().map_or(f64::NEG_INFINITY, |d| #p::dpmm_core::dist::Dist::ln_pdf(&d, &state.#an))),
                quote!(state.#an,),
                quote!(::std::string::String::from(#ans),),
                quote!(self.#upd(state, rng)?;),
            )
        }
    };
    let alpha_start = match &m.alpha {
        Alpha::Fixed(_) => quote!(0.0),
        Alpha::Gamma { shape, rate, .. } => {
            let (a, b) = (det(spec, shape, &me), det(spec, rate, &me));
            quote!((#a / #b))
        }
    };
    let labels_doc = format!("The DP partition `{labels}` with each cluster's parameters.");
    let state_fields = quote! {
        #[doc = #labels_doc] pub #labels: #p::dsl::Partition<#cluster>,
        #gsig_field
        #lam_field
        #alpha_field
        __scratch: #p::dpmm_core::sparse::SweepScratch<#cluster>,
        __wq: #p::dsl::LinearWorkspace,
        __lnq0: ::std::vec::Vec<f64>,
    };
    // --- kernel ---
    let c = quote!(c);
    let ksig = if pc {
        quote!(c.#sig)
    } else {
        quote!(self.sigma2)
    };
    let ktau = match tau {
        Some(t) => quote!(&c.#t),
        None => quote!(&self.m.__empty),
    };
    let tau_draw = tau.map(|t| {
        let ts = t.to_string();
        quote! {
            for __j in 0..self.m.__p {
                c.#t[__j] = if self.m.__is_flat(__j) {
                    f64::INFINITY
                } else {
                    let law = #p::dsl::simulate::prior_of(#ts, #p::dpmm_core::dist::Exponential::new(self.m.__rate(self.lambda2, __j)))?;
                    #p::dsl::simulate::positive_draw(&law, rng)
                };
            }
        }
    });
    let sig_draw = if pc {
        quote!(c.#sig = #p::dsl::simulate::positive_draw(&self.m.__noise_prior()?, rng);)
    } else {
        quote!()
    };
    let _ = &km;
    let extra_items = quote! {
        #[doc = #cluster_doc]
        #[derive(Debug, Clone)]
        pub struct #cluster {
            #[doc = #beta_doc] pub #beta: #p::nalgebra::DVector<f64>,
            #tau_field
            #csig_field
        }

        #[doc(hidden)]
        struct #kernel<'a> {
            m: &'a #name,
            sigma2: f64,
            lambda2: f64,
        }

        /// The cluster family as the shared assignment kernel
        /// (`dpmm::sparse::assignment_sweep`) sees it, with this sweep's
        /// hyperparameters.
        impl<'a> #p::dpmm_core::sparse::LinearGaussianPrior for #kernel<'a> {
            type Cluster = #cluster;
            fn n_features(&self) -> usize {
                self.m.__p
            }
            fn beta<'c>(&self, c: &'c #cluster) -> &'c #p::nalgebra::DVector<f64> {
                &c.#beta
            }
            fn beta_mut<'c>(&self, c: &'c mut #cluster) -> &'c mut #p::nalgebra::DVector<f64> {
                &mut c.#beta
            }
            fn noise(&self, c: &#cluster) -> f64 {
                let _ = c;
                #ksig
            }
            fn scales(&self, c: &#cluster, out: &mut [f64]) {
                let sigma2 = #ksig;
                for (__j, o) in out.iter_mut().enumerate() {
                    *o = if self.m.__is_flat(__j) {
                        f64::INFINITY
                    } else {
                        self.m.__var(sigma2, #ktau, __j) / sigma2
                    };
                }
            }
            fn draw_base<R: #p::rand::Rng + ?Sized>(&self, c: &mut #cluster, rng: &mut R) -> #p::Result<()> {
                let _ = (&c, &rng);
                #tau_draw
                #sig_draw
                ::std::result::Result::Ok(())
            }
            fn new_cluster(&self) -> #cluster {
                self.m.__template()
            }
        }
    };
    // --- model fields / new ---
    let is_laplace = matches!(m.scheme, Scheme::Laplace);
    let laplace_field = is_laplace.then(|| quote!(__laplace: ::std::vec::Vec<<#p::dpmm_core::marginal::LaplaceMarginal as #p::dpmm_core::marginal::Marginal>::Cache>,));
    let laplace_init = is_laplace.then(|| quote! {
        let __laplace = data.stats().iter()
            .map(|s| #p::dpmm_core::marginal::Marginal::prepare(&#p::dpmm_core::marginal::LaplaceMarginal, s))
            .collect::<#p::Result<::std::vec::Vec<_>>>()?;
    });
    let laplace_move = is_laplace.then(|| quote!(__laplace,));
    let model_fields = quote! {
        __n_rows: usize,
        __shared: #p::dpmm_core::sparse::LinearShared,
        #laplace_field
    };
    let new_body = quote! {
        let __n_rows = data.total_rows();
        let __shared = #p::dpmm_core::sparse::LinearShared::new(data.stats())?;
        #laplace_init
        let mut __m = Self { settings, __p, __empty: #p::nalgebra::DVector::zeros(0), #(#pf_move)* __n_rows, __shared, #laplace_move __data: data.clone(), __n_flat: 0 };
    };
    // --- methods ---
    let st = quote!(state);
    let gsig = if pc { quote!(0.0) } else { quote!(state.#sig) };
    let lam_val = lam_of(&st);
    let upd_labels = format_ident!("update_{}", labels);
    let sk = quote!(#p::dpmm_core::sparse);
    let sweep_call = match m.scheme {
        Scheme::Auxiliary(m_aux) => quote! {
            #sk::assignment_sweep(&kernel, &self.__shared, self.__data.stats(), state.#labels.dp_mut(),
                #sk::NewClusterRule::ExactAuxiliary { m_aux: #m_aux }, alpha, &mut state.__scratch, rng)
        },
        Scheme::Laplace => quote! {
            let params = #p::dpmm_core::marginal::BaseParams {
                sigma2: kernel.sigma2,
                lambda2: 2.0 * self.__rate(kernel.lambda2, 0) / self.__kappa(1.0, 0),
            };
            state.__lnq0.clear();
            for (s, cache) in self.__data.stats().iter().zip(&self.__laplace) {
                state.__lnq0.push(if self.__flat_any() {
                    f64::NEG_INFINITY
                } else {
                    #p::dpmm_core::marginal::Marginal::ln_marginal(&#p::dpmm_core::marginal::LaplaceMarginal, s, cache, &params)?
                });
            }
            #sk::assignment_sweep(&kernel, &self.__shared, self.__data.stats(), state.#labels.dp_mut(),
                #sk::NewClusterRule::Collapsed { ln_q0: &state.__lnq0 }, alpha, &mut state.__scratch, rng)
        },
        Scheme::Gaussian => quote! {
            let sigma2 = kernel.sigma2;
            state.__lnq0.clear();
            for s in self.__data.stats() {
                state.__lnq0.push(#p::dsl::linalg::ln_integrated_likelihood(&mut state.__wq, s, sigma2, |__j| self.__var(sigma2, &self.__empty, __j))?);
            }
            #sk::assignment_sweep(&kernel, &self.__shared, self.__data.stats(), state.#labels.dp_mut(),
                #sk::NewClusterRule::Collapsed { ln_q0: &state.__lnq0 }, alpha, &mut state.__scratch, rng)
        },
    };
    let cl = quote!(cl);
    let cl_tau = tau_of(&cl);
    let cl_sig = sig_of(&st, &cl);
    let upd_beta = format_ident!("update_{}", beta);
    let cond_beta = format_ident!("conditional_{}", beta);
    let tau_methods = tau.map(|t| {
        let cond = format_ident!("conditional_{}", t);
        let upd = format_ident!("update_{}", t);
        let ts = t.to_string();
        quote! {
            /// The conditional of scale `j` of cluster `k` given the rest (paper
            /// Eq. 12; registry rule `Exponential x NormalScale`): the law of
            /// `tau2_jk` itself. An error for a flat coordinate (zero rate).
            pub fn #cond(&self, state: &#state, k: usize, j: usize) -> #p::Result<#p::dpmm_core::dist::ReciprocalInverseGaussian> {
                let cl = &state.#labels.clusters()[k];
                self.__tau2_law(cl.#beta[j], #cl_sig, #lam_val, j)
            }
            /// Draw every scale of cluster `k` from its conditional (flat
            /// coordinates stay at +inf).
            pub fn #upd<R: #p::rand::Rng + ?Sized>(&self, state: &mut #state, k: usize, rng: &mut R) -> #p::Result<()> {
                for j in 0..self.__p {
                    if self.__is_flat(j) {
                        state.#labels.clusters_mut()[k].#t[j] = f64::INFINITY;
                        continue;
                    }
                    let law = self.#cond(state, k, j)?;
                    let v = #p::dsl::draw::positive(#ts, #p::dpmm_core::dist::Dist::draw(&law, rng))?;
                    state.#labels.clusters_mut()[k].#t[j] = v;
                }
                ::std::result::Result::Ok(())
            }
        }
    });
    let cond_sig = format_ident!("conditional_{}", sig);
    let upd_sig = format_ident!("update_{}", sig);
    let quad_cl = quad_term(&quote!(&cl.#beta), &cl_tau, &cl_sig);
    let sig_methods = if pc {
        quote! {
            /// The conditional of cluster `k`'s noise variance (InvGamma; MATH.md
            /// section 4 per cluster; registry rule `InvGamma x NormalVariance`).
            pub fn #cond_sig(&self, state: &#state, k: usize) -> #p::Result<#p::dpmm_core::dist::InvGamma> {
                let cl = &state.#labels.clusters()[k];
                let s = state.#labels.stat(k);
                let ss = s.rss(&cl.#beta) + #quad_cl;
                self.__sigma2_law(s.n, #n_coef, ss)
            }
            /// Draw every cluster's noise variance.
            pub fn #upd_sig<R: #p::rand::Rng + ?Sized>(&self, state: &mut #state, rng: &mut R) -> #p::Result<()> {
                for k in 0..state.#labels.k() {
                    let law = self.#cond_sig(state, k)?;
                    let v = #p::dsl::draw::positive(#sig_s, #p::dpmm_core::dist::Dist::draw(&law, rng))?;
                    state.#labels.clusters_mut()[k].#sig = v;
                }
                ::std::result::Result::Ok(())
            }
        }
    } else {
        quote! {
            /// The conditional of the shared noise variance: `InvGamma(a0 + (N + K p)/2,
            /// b0 + (sum_k RSS_k + sum_k beta_k' D_k^-1 beta_k)/2)` (MATH.md section 4;
            /// registry rule `prior x NormalVariance`).
            pub fn #cond_sig(&self, state: &#state) -> #p::Result<#p::dpmm_core::dist::InvGamma> {
                let mut ss = 0.0;
                let part = &state.#labels;
                for (cl, s) in part.clusters().iter().zip(part.stats()) {
                    ss += s.rss(&cl.#beta) + #quad_cl;
                }
                self.__sigma2_law(self.__n_rows, part.k() * #n_coef, ss)
            }
            /// Draw the shared noise variance from its conditional.
            pub fn #upd_sig<R: #p::rand::Rng + ?Sized>(&self, state: &mut #state, rng: &mut R) -> #p::Result<()> {
                let law = self.#cond_sig(state)?;
                state.#sig = #p::dsl::draw::positive(#sig_s, #p::dpmm_core::dist::Dist::draw(&law, rng))?;
                ::std::result::Result::Ok(())
            }
        }
    };
    let lam_methods = lam.map(|l| {
        let cond = format_ident!("conditional_{}", l);
        let upd = format_ident!("update_{}", l);
        let ls = l.to_string();
        quote! {
            /// The conditional of the rate given every cluster's scales (paper
            /// Eq. 14; registry rule `Gamma x ExponentialRate`).
            pub fn #cond(&self, state: &#state) -> #p::Result<#p::dpmm_core::dist::Gamma> {
                let part = &state.#labels;
                let mut sum = 0.0;
                for cl in part.clusters() { sum += self.__rate_sum(#cl_tau); }
                self.__lambda2_law(part.k() * (self.__p - self.__n_flat), sum)
            }
            /// Draw the rate from its conditional.
            pub fn #upd<R: #p::rand::Rng + ?Sized>(&self, state: &mut #state, rng: &mut R) -> #p::Result<()> {
                let law = self.#cond(state)?;
                state.#l = #p::dsl::draw::positive(#ls, #p::dpmm_core::dist::Dist::draw(&law, rng))?;
                ::std::result::Result::Ok(())
            }
        }
    });
    let tau_init = tau.map(|t| quote!(#t: #p::nalgebra::DVector::from_fn(self.__p, |__j, _| if self.__is_flat(__j) { f64::INFINITY } else { 1.0 }),));
    let csig_init = pc.then(|| quote!(#sig: __s2,));
    let gsig_init = (!pc).then(|| quote!(#sig: __s2,));
    let lam_init = lam.map(|l| quote!(#l: __lam,));
    let lam_start = match &spec.rate {
        Some(r) => {
            let (a, b) = (det(spec, &r.shape, &me), det(spec, &r.rate, &me));
            quote!((#a / #b))
        }
        None => quote!(0.0),
    };
    let methods = quote! {
        /// A state with partition `init`, noise variance(s) `__s2`, rate `__lam`,
        /// concentration `__alpha`; coefficients 0, scales 1 (before any update).
        fn __state(&self, init: &#p::Init, __s2: f64, __lam: f64, __alpha: f64) -> #p::Result<#state> {
            let _ = (__s2, __lam, __alpha);
            let template = #cluster { #beta: #p::nalgebra::DVector::zeros(self.__p), #tau_init #csig_init };
            let part = #p::dsl::Partition::new(init, self.__data.stats(), || template.clone())?;
            ::std::result::Result::Ok(#state {
                #labels: part,
                #gsig_init
                #lam_init
                #alpha_init
                __scratch: #p::dpmm_core::sparse::SweepScratch::new(),
                __wq: #p::dsl::LinearWorkspace::new(self.__p),
                __lnq0: ::std::vec::Vec::with_capacity(self.__data.len()),
            })
        }
        /// A placeholder cluster of the right shape (coefficients 0, scales 1,
        /// noise 1), for the shared kernel's pool.
        fn __template(&self) -> #cluster {
            let __s2 = 1.0;
            let _ = __s2;
            #cluster { #beta: #p::nalgebra::DVector::zeros(self.__p), #tau_init #csig_init }
        }
        /// One sweep over the cluster labels (the sampler plan names the algorithm).
        pub fn #upd_labels<R: #p::rand::Rng + ?Sized>(&self, state: &mut #state, rng: &mut R) -> #p::Result<()> {
            let alpha = #alpha_val;
            let kernel = #kernel { m: self, sigma2: #gsig, lambda2: #lam_val };
            #sweep_call
        }
        /// The conditional of cluster `k`'s coefficients given the rest (paper
        /// Eq. 11; registry rule `ScaledDiagNormal x LinearGaussian`).
        pub fn #cond_beta(&self, state: &#state, k: usize) -> #p::Result<#p::dpmm_core::dist::MvNormalPrecision> {
            let cl = &state.#labels.clusters()[k];
            self.__beta_law(state.#labels.stat(k), #cl_sig, #cl_tau)
        }
        /// Draw cluster `k`'s coefficients from their Gaussian conditional (paper
        /// Eq. 11), allocation-free in the state's workspace.
        pub fn #upd_beta<R: #p::rand::Rng + ?Sized>(&self, state: &mut #state, k: usize, rng: &mut R) -> #p::Result<()> {
            let gs = #gsig;
            let (cls, stats) = state.#labels.clusters_and_stats_mut();
            let cl = &mut cls[k];
            let sigma2 = if #pc { #cl_sig } else { gs };
            let _ = gs;
            self.__draw_beta(&mut state.__wq, &stats[k], sigma2, #cl_tau, rng, &mut cl.#beta)
        }
        #tau_methods
        #sig_methods
        #lam_methods
        #alpha_update
    };
    let upd_tau_call = tau.map(|t| {
        let u = format_ident!("update_{}", t);
        quote!(self.#u(state, k, rng)?;)
    });
    let upd_lam_call = lam.map(|l| {
        let u = format_ident!("update_{}", l);
        quote!(self.#u(state, rng)?;)
    });
    let lam_scalar = lam.map(|l| quote!(state.#l,));
    let lam_name = lam.map(|l| {
        let s = l.to_string();
        quote!(::std::string::String::from(#s),)
    });
    let gsig_scalar = (!pc).then(|| quote!(state.#sig,));
    let gsig_name = (!pc).then(|| quote!(::std::string::String::from(#sig_s),));
    let gsig_prior = if pc {
        quote!(0.0)
    } else {
        quote!(self.__ln_noise_prior(state.#sig))
    };
    let csig_prior = if pc {
        quote!(self.__ln_noise_prior(cl.#sig))
    } else {
        quote!(0.0)
    };
    let trait_items = quote! {
        fn init<R: #p::rand::Rng + ?Sized>(&self, rng: &mut R) -> #p::Result<#state> {
            let (mut yty, mut nr) = (0.0, 0usize);
            for s in self.__data.stats() { yty += s.yty; nr += s.n; }
            let s2 = if nr > 0 && yty > 0.0 { yty / nr as f64 } else { 1.0 };
            let mut state = self.__state(&self.settings.init, s2, #lam_start, #alpha_start)?;
            for k in 0..state.#labels.k() {
                self.#upd_beta(&mut state, k, rng)?;
            }
            ::std::result::Result::Ok(state)
        }
        fn sweep<R: #p::rand::Rng + ?Sized>(&self, state: &mut #state, rng: &mut R) -> #p::Result<()> {
            self.#upd_labels(state, rng)?;
            for k in 0..state.#labels.k() {
                self.#upd_beta(state, k, rng)?;
                #upd_tau_call
            }
            self.#upd_sig(state, rng)?;
            #upd_lam_call
            #alpha_call
            ::std::result::Result::Ok(())
        }
        fn log_joint(&self, state: &#state) -> f64 {
            let lambda2 = #lam_val;
            let part = &state.#labels;
            let mut l = 0.0;
            for (cl, s) in part.clusters().iter().zip(part.stats()) {
                let sigma2 = #cl_sig;
                l += s.ln_likelihood(&cl.#beta, sigma2)
                    + self.__ln_coef_prior(&cl.#beta, #cl_tau, sigma2)
                    + self.__ln_scales_prior(#cl_tau, lambda2)
                    + #csig_prior;
            }
            l + #gsig_prior + self.__ln_rate_prior(lambda2)
                + part.ln_crp(#alpha_val) + #alpha_ln_prior
        }
        fn scalar_names(&self) -> ::std::vec::Vec<::std::string::String> {
            ::std::vec![::std::string::String::from("K"), #gsig_name #lam_name #alpha_name ::std::string::String::from("log_joint")]
        }
        fn record(&self, state: &#state) -> #p::Draw {
            #p::Draw {
                scalars: ::std::vec![state.#labels.k() as f64, #gsig_scalar #lam_scalar #alpha_scalar self.log_joint(state)],
                assignments: ::std::option::Option::Some(state.#labels.labels().to_vec()),
                coefficients: state.#labels.clusters().iter().map(|c| c.#beta.clone()).collect(),
            }
        }
    };
    let _ = (&c, &st);
    (
        state_fields,
        extra_items,
        model_fields,
        new_body,
        methods,
        trait_items,
    )
}

//! Codegen: an ordinary function from the validated [`Spec`] to tokens, so it
//! can be unit-tested without the compiler. Generated code names the runtime
//! only through `<crate>::__private` and prefixes its internals with `__`.
//! One submodule per case: [`regression`] (no mixture), [`mixture`] (a DP
//! mixture on the shared assignment kernel), [`simulate`] (prior and data
//! simulation, Geweke test functions); this file has what they share
//! (settings, the prior helpers, the rule calls, the plan).

mod factors;
mod mixture;
mod regression;
mod simulate;
mod spike;
mod weights;

use mixture::{MixNames, mixture_body};
use regression::{RegNames, regression};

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
            if spec.slices.iter().any(|s| s.name == *n) {
                // a slice-sampled scalar: a local of the same name
                quote!(#n)
            } else if per {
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
    let var_body = if has_scales
        || spec.coef.gscale.is_some()
        || !spec.factors.is_empty()
        || spec.coef.spike.is_some()
    {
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
        // a cluster's spike-and-slab indicators cache their chosen factors
        None if spec.coef.spike.is_some() => quote!(&#c.__vvec),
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
                Rule::CoefScale => {
                    let (ty, n) = match spec.coef.gscale.as_ref().map(|g| &g.prior) {
                        Some(NoisePrior::Jeffreys) => (quote!(#cj::Jeffreys), "Jeffreys"),
                        _ => (quote!(#c::dist::InvGamma), "dist::InvGamma"),
                    };
                    (ty, quote!(#cj::NormalVariance), n, "NormalVariance")
                }
                Rule::FactorVariance(jeffreys) | Rule::FactorScale(jeffreys) => {
                    let (ty, n) = if jeffreys {
                        (quote!(#cj::Jeffreys), "Jeffreys")
                    } else {
                        (quote!(#c::dist::InvGamma), "dist::InvGamma")
                    };
                    if matches!(rule, Rule::FactorVariance(_)) {
                        (ty, quote!(#cj::NormalVariance), n, "NormalVariance")
                    } else {
                        (
                            quote!(#cj::inv_gamma_scale::ScaleDivisor<#ty>),
                            quote!(#cj::inv_gamma_scale::InvGammaScale),
                            n,
                            "InvGammaScale",
                        )
                    }
                }
                Rule::SharedMean => (
                    quote!(#c::dist::Normal),
                    quote!(#cj::NormalMeanHetero),
                    "dist::Normal",
                    "NormalMeanHetero",
                ),
                Rule::NoiseFactor => (
                    quote!(#c::dist::InvGamma),
                    quote!(#cj::NormalVariance),
                    "dist::InvGamma",
                    "NormalVariance",
                ),
                Rule::BetaBernoulli => (
                    quote!(#c::dist::Beta),
                    quote!(#cj::Binomial),
                    "dist::Beta",
                    "Binomial",
                ),
                Rule::Weights => (
                    quote!(#c::dist::Gamma),
                    quote!(#cj::NormalPrecision),
                    "dist::Gamma",
                    "NormalPrecision",
                ),
                _ => return None,
            })
        };
    let plan_steps: Vec<TokenStream> = spec
        .plan
        .iter()
        .map(|e| {
            let v = &plan_variable(spec, &e.variable);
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
    if !spec.expansions.is_empty() {
        plan_doc.push_str("\nExpanded shorthands (scale mixtures; `PLAN` names each next to the variable it introduced):\n\n");
        for (_, text) in &spec.expansions {
            plan_doc.push_str(&format!("- {text}\n"));
        }
    }
    let weight_div = spec
        .weights
        .as_ref()
        .map_or(String::new(), |w| format!(" / {}[i]", w.name));
    let factor_mul = spec
        .noise
        .factor
        .as_ref()
        .map_or(String::new(), |f| format!(" * {}[c[i]]", f.name));
    plan_doc.push_str(&format!(
        "\nLikelihood: `{} ~ Normal({} * {}, {}{factor_mul}{weight_div})` on each trajectory's sufficient statistics.\n",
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
        /// `t_j = +inf`, prior precision 0).
        fn __beta_law(&self, stats: &#p::SuffStats, sigma2: f64, tau2: &#p::nalgebra::DVector<f64>) -> #p::Result<#c::dist::MvNormalPrecision> {
            let t = #p::nalgebra::DVector::from_fn(self.__p, |__j, _| self.__var(sigma2, tau2, __j) / sigma2);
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

/// The `PLAN` name of a variable: its name, and for a variable a shorthand
/// introduced, the expansion (`w_y (from `y[i] ~ StudentT(..)` => ..)`).
fn plan_variable(spec: &Spec, v: &str) -> String {
    match spec.expansions.iter().find(|(n, _)| n == v) {
        Some((_, text)) => format!("{v} (from {text})"),
        None => v.to_string(),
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

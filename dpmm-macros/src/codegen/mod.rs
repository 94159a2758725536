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
    let (noise_a, noise_b, noise_ln_prior) = match &spec.noise.prior {
        NoisePrior::Jeffreys => (quote!(0.0), quote!(0.0), quote!(-sigma2.ln())),
        NoisePrior::InvGamma(a, b) => {
            let (a, b) = (det(spec, a, &me), det(spec, b, &me));
            (
                a.clone(),
                b.clone(),
                quote!(#p::dsl::draw::ln_inv_gamma_pdf(sigma2, #a, #b)),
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
    let plan_steps: Vec<TokenStream> = spec
        .plan
        .iter()
        .map(|e| {
            let v = &e.variable;
            let (update, source) = e.rule;
            quote!(#p::PlanStep { variable: #v, update: #update, source: #source })
        })
        .collect();
    let mut plan_doc =
        String::from("\n\n# Sampler plan\n\n| variable | update | source |\n|---|---|---|\n");
    for e in &spec.plan {
        plan_doc.push_str(&format!(
            "| `{}` | {} | {} |\n",
            e.variable, e.rule.0, e.rule.1
        ));
    }
    plan_doc.push_str(&format!(
        "\nLikelihood: `{} ~ Normal({} * {}, {})` on each trajectory's sufficient statistics.\n",
        spec.y, spec.x, spec.coef.name, spec.noise.name
    ));
    plan_doc.push_str(&format!(
        "\nGenerated by `dpmm::model!`; settings in [`{settings}`], state in [`{state}`]."
    ));

    // ---------- common helpers (regression and mixture) ----------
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
                q += beta[__j] * beta[__j] * sigma2 / self.__var(sigma2, tau2, __j);
            }
            q
        }
        fn __ln_coef_prior(&self, beta: &#p::nalgebra::DVector<f64>, tau2: &#p::nalgebra::DVector<f64>, sigma2: f64) -> f64 {
            let mut l = 0.0;
            for __j in 0..self.__p {
                l += #p::dsl::draw::ln_normal0_pdf(beta[__j], self.__var(sigma2, tau2, __j));
            }
            l
        }
        fn __ln_noise_prior(&self, sigma2: f64) -> f64 { #noise_ln_prior }
        /// Draw coefficients from their Gaussian conditional given `stats` (paper Eq. 11).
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
        /// The conditional of the noise variance from its accumulated pieces.
        fn __sigma2_law(&self, n_rows: usize, n_coef: usize, ss: f64) -> #p::Result<#p::dsl::draw::InvGammaLaw> {
            let shape = #noise_a + 0.5 * (n_rows as f64 + n_coef as f64);
            let scale = #noise_b + 0.5 * ss;
            if !(shape > 0.0 && scale > 0.0 && scale.is_finite()) {
                return ::std::result::Result::Err(#p::DpmmError::invalid(#sig_s, scale, "conditional InvGamma scale must be finite and > 0"));
            }
            ::std::result::Result::Ok(#p::dsl::draw::InvGammaLaw { shape, scale })
        }
    };
    let scaled = spec.coef.scaled;
    let n_coef_per_cluster = if scaled {
        quote!(self.__p)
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
    let (lam_a, lam_b, lam_ln_prior) = match &spec.rate {
        Some(r) => {
            let (a, b) = (det(spec, &r.shape, &me), det(spec, &r.rate, &me));
            (
                a.clone(),
                b.clone(),
                quote!(#p::dsl::draw::ln_gamma_pdf(lambda2, #a, #b)),
            )
        }
        None => (
            quote!(1.0),
            quote!(1.0),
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
    let random_rate = spec.scales.as_ref().is_some_and(|s| s.random_rate);
    let scale_helpers = quote! {
        fn __ln_scales_prior(&self, tau2: &#p::nalgebra::DVector<f64>, lambda2: f64) -> f64 {
            let mut l = 0.0;
            if #has_scales {
                for __j in 0..self.__p {
                    l += #p::dsl::draw::ln_exponential_pdf(tau2[__j], self.__rate(lambda2, __j));
                }
            }
            l
        }
        /// Sum over features of `d_j tau2_j` (the rate is `lambda2 d_j`).
        fn __rate_sum(&self, tau2: &#p::nalgebra::DVector<f64>) -> f64 {
            let mut s = 0.0;
            if #has_scales {
                for __j in 0..self.__p {
                    s += #rate_factor * tau2[__j];
                }
            }
            s
        }
        fn __ln_rate_prior(&self, lambda2: f64) -> f64 { #lam_ln_prior }
        /// Whether some scale has a fixed zero rate (lambda = 0: a flat prior
        /// on that coefficient, its scale fixed at +inf).
        fn __flat_any(&self) -> bool {
            #has_scales && !#random_rate && (0..self.__p).any(|__j| self.__rate(0.0, __j) == 0.0)
        }
        fn __lambda2_law(&self, n_scales: usize, rate_sum: f64) -> #p::dsl::draw::GammaLaw {
            #p::dsl::draw::GammaLaw { shape: #lam_a + n_scales as f64, rate: #lam_b + rate_sum }
        }
        /// The tau2 conditional (paper Eq. 12) at coefficient `beta_j`.
        fn __tau2_law(&self, beta_j: f64, sigma2: f64, lambda2: f64, __j: usize) -> #p::dsl::draw::RecipInvGaussianLaw {
            let r = self.__rate(lambda2, __j);
            let kappa = self.__kappa(sigma2, __j);
            #p::dsl::draw::RecipInvGaussianLaw {
                mean: (2.0 * r * kappa).sqrt() / beta_j.abs(),
                shape: 2.0 * r,
            }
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
        ::std::result::Result::Ok(Self { settings, __p, __empty: #p::nalgebra::DVector::zeros(0), #(#pf_move)* __total, __data: data.clone() })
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
            /// The conditional of one scale given the rest (paper Eq. 12).
            pub fn #cond(&self, state: &#n_state, j: usize) -> #p::dsl::draw::RecipInvGaussianLaw {
                self.__tau2_law(state.#beta[j], state.#sig, #lam_val, j)
            }
            /// Draw every scale from its conditional.
            pub fn #upd<R: #p::rand::Rng + ?Sized>(&self, state: &mut #n_state, rng: &mut R) -> #p::Result<()> {
                for j in 0..self.__p {
                    let v = self.#cond(state, j).draw(#ts, rng)?;
                    state.#t[j] = v;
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
            /// The conditional of the rate given the scales (paper Eq. 14).
            pub fn #cond(&self, state: &#n_state) -> #p::dsl::draw::GammaLaw {
                self.__lambda2_law(self.__p, self.__rate_sum(#tau_ref))
            }
            /// Draw the rate from its conditional.
            pub fn #upd<R: #p::rand::Rng + ?Sized>(&self, state: &mut #n_state, rng: &mut R) -> #p::Result<()> {
                state.#l = self.#cond(state).draw(#ls, rng)?;
                ::std::result::Result::Ok(())
            }
        }
    });
    let upd_beta = format_ident!("update_{}", beta);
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
    let tau_init = tau.map(|t| quote!(#t: #p::nalgebra::DVector::from_element(self.__p, 1.0),));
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
        /// Draw the coefficients from their Gaussian conditional (paper Eq. 11).
        pub fn #upd_beta<R: #p::rand::Rng + ?Sized>(&self, state: &mut #n_state, rng: &mut R) -> #p::Result<()> {
            let mut out = ::std::mem::take(&mut state.#beta);
            let r = self.__draw_beta(&mut state.__ws, &self.__total, state.#sig, #tau_ref, rng, &mut out);
            state.#beta = out;
            r
        }
        #tau_methods
        /// The conditional of the noise variance (MATH.md section 4: shape `(N + p)/2`
        /// when the coefficient prior is scaled by it).
        pub fn #cond_sig(&self, state: &#n_state) -> #p::Result<#p::dsl::draw::InvGammaLaw> {
            let ss = self.__total.rss(&state.#beta) + #quad;
            self.__sigma2_law(self.__total.n, #n_coef, ss)
        }
        /// Draw the noise variance from its conditional.
        pub fn #upd_sig<R: #p::rand::Rng + ?Sized>(&self, state: &mut #n_state, rng: &mut R) -> #p::Result<()> {
            state.#sig = self.#cond_sig(state)?.draw(#sig_s, rng)?;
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
            let ans = an.to_string();
            (
                quote!(#[doc = #d] pub #an: f64,),
                quote!(state.#an),
                quote!(#an: __alpha,),
                quote! {
                    /// Escobar & West (1995) update of the concentration (MATH.md section 4).
                    pub fn #upd<R: #p::rand::Rng + ?Sized>(&self, state: &mut #state, rng: &mut R) -> #p::Result<()> {
                        state.#an = #p::dsl::draw::escobar_west(state.#an, state.#labels.k(), state.#labels.m(), #a, #b, rng)?;
                        ::std::result::Result::Ok(())
                    }
                },
                quote!(#p::dsl::draw::ln_gamma_pdf(state.#an, #a, #b)),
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
        __ws: #p::dsl::SweepWorkspace<#cluster>,
        __wq: #p::dsl::LinearWorkspace,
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
    let tau_draw = tau.map(|t| quote! {
        for __j in 0..self.m.__p {
            c.#t[__j] = #p::dsl::draw::exponential(stringify!(#t), self.m.__rate(self.lambda2, __j), rng)?;
        }
    });
    let sig_draw = if pc {
        match &spec.noise.prior {
            NoisePrior::InvGamma(a, b) => {
                let (a, b) = (det(spec, a, &km), det(spec, b, &km));
                quote!(c.#sig = #p::dsl::draw::inv_gamma(#sig_s, #a, #b, rng)?;)
            }
            NoisePrior::Jeffreys => quote!(),
        }
    } else {
        quote!()
    };
    let tau_copy = tau.map(|t| quote!(dst.#t.copy_from(&src.#t);));
    let sig_copy = pc.then(|| quote!(dst.#sig = src.#sig;));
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

        impl<'a> #p::dsl::ClusterModel for #kernel<'a> {
            type Cluster = #cluster;
            fn ln_point(&self, c: &#cluster, s: &#p::SuffStats) -> f64 {
                s.ln_likelihood(&c.#beta, #ksig)
            }
            fn draw_prior<R: #p::rand::Rng + ?Sized>(&self, c: &mut #cluster, rng: &mut R) -> #p::Result<()> {
                let _ = &rng;
                #tau_draw
                #sig_draw
                ::std::result::Result::Ok(())
            }
            fn ln_integrated(&self, c: &#cluster, s: &#p::SuffStats, ws: &mut #p::dsl::LinearWorkspace) -> #p::Result<f64> {
                let sigma2 = #ksig;
                #p::dsl::linalg::ln_integrated_likelihood(ws, s, sigma2, |__j| self.m.__var(sigma2, #ktau, __j))
            }
            fn complete<R: #p::rand::Rng + ?Sized>(&self, c: &mut #cluster, s: &#p::SuffStats, ws: &mut #p::dsl::LinearWorkspace, rng: &mut R) -> #p::Result<()> {
                let sigma2 = #ksig;
                self.m.__draw_beta(ws, s, sigma2, #ktau, rng, &mut c.#beta)
            }
            fn copy(&self, src: &#cluster, dst: &mut #cluster) {
                dst.#beta.copy_from(&src.#beta);
                #tau_copy
                #sig_copy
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
        #laplace_field
    };
    let new_body = quote! {
        let __n_rows = data.total_rows();
        #laplace_init
        ::std::result::Result::Ok(Self { settings, __p, __empty: #p::nalgebra::DVector::zeros(0), #(#pf_move)* __n_rows, #laplace_move __data: data.clone() })
    };
    // --- methods ---
    let st = quote!(state);
    let gsig = if pc { quote!(0.0) } else { quote!(state.#sig) };
    let lam_val = lam_of(&st);
    let upd_labels = format_ident!("update_{}", labels);
    let sweep_call = match m.scheme {
        Scheme::Auxiliary(_) => quote! {
            #p::dsl::mixture::sweep_algorithm8(&kernel, &mut state.#labels, self.__data.stats(), alpha, &mut state.__ws, rng)
        },
        Scheme::Laplace => quote! {
            let params = #p::dpmm_core::marginal::BaseParams {
                sigma2: kernel.sigma2,
                lambda2: 2.0 * self.__rate(kernel.lambda2, 0) / self.__kappa(1.0, 0),
            };
            let items = self.__data.stats();
            let caches = &self.__laplace;
            #p::dsl::mixture::sweep_algorithm2(&kernel, &mut state.#labels, items, alpha,
                |i| #p::dpmm_core::marginal::Marginal::ln_marginal(&#p::dpmm_core::marginal::LaplaceMarginal, &items[i], &caches[i], &params),
                &mut state.__ws, rng)
        },
        Scheme::Gaussian => quote! {
            let items = self.__data.stats();
            let wq = &mut state.__wq;
            let sigma2 = kernel.sigma2;
            #p::dsl::mixture::sweep_algorithm2(&kernel, &mut state.#labels, items, alpha,
                |i| #p::dsl::linalg::ln_integrated_likelihood(wq, &items[i], sigma2, |__j| self.__var(sigma2, &self.__empty, __j)),
                &mut state.__ws, rng)
        },
    };
    let m_aux = match m.scheme {
        Scheme::Auxiliary(k) => k,
        _ => 1,
    };
    let cl = quote!(cl);
    let cl_tau = tau_of(&cl);
    let cl_sig = sig_of(&st, &cl);
    let upd_beta = format_ident!("update_{}", beta);
    let tau_methods = tau.map(|t| {
        let cond = format_ident!("conditional_{}", t);
        let upd = format_ident!("update_{}", t);
        let ts = t.to_string();
        quote! {
            /// The conditional of scale `j` of cluster `k` given the rest (paper Eq. 12).
            pub fn #cond(&self, state: &#state, k: usize, j: usize) -> #p::dsl::draw::RecipInvGaussianLaw {
                let cl = &state.#labels.clusters()[k];
                self.__tau2_law(cl.#beta[j], #cl_sig, #lam_val, j)
            }
            /// Draw every scale of cluster `k` from its conditional.
            pub fn #upd<R: #p::rand::Rng + ?Sized>(&self, state: &mut #state, k: usize, rng: &mut R) -> #p::Result<()> {
                for j in 0..self.__p {
                    let v = self.#cond(state, k, j).draw(#ts, rng)?;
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
            /// The conditional of cluster `k`'s noise variance (InvGamma; MATH.md section 4 per cluster).
            pub fn #cond_sig(&self, state: &#state, k: usize) -> #p::Result<#p::dsl::draw::InvGammaLaw> {
                let cl = &state.#labels.clusters()[k];
                let s = &state.#labels.stats()[k];
                let ss = s.rss(&cl.#beta) + #quad_cl;
                self.__sigma2_law(s.n, #n_coef, ss)
            }
            /// Draw every cluster's noise variance.
            pub fn #upd_sig<R: #p::rand::Rng + ?Sized>(&self, state: &mut #state, rng: &mut R) -> #p::Result<()> {
                for k in 0..state.#labels.k() {
                    let v = self.#cond_sig(state, k)?.draw(#sig_s, rng)?;
                    state.#labels.clusters_mut()[k].#sig = v;
                }
                ::std::result::Result::Ok(())
            }
        }
    } else {
        quote! {
            /// The conditional of the shared noise variance: `InvGamma(a0 + (N + K p)/2,
            /// b0 + (sum_k RSS_k + sum_k beta_k' D_k^-1 beta_k)/2)` (MATH.md section 4).
            pub fn #cond_sig(&self, state: &#state) -> #p::Result<#p::dsl::draw::InvGammaLaw> {
                let mut ss = 0.0;
                let part = &state.#labels;
                for (cl, s) in part.clusters().iter().zip(part.stats()) {
                    ss += s.rss(&cl.#beta) + #quad_cl;
                }
                self.__sigma2_law(self.__n_rows, part.k() * #n_coef, ss)
            }
            /// Draw the shared noise variance from its conditional.
            pub fn #upd_sig<R: #p::rand::Rng + ?Sized>(&self, state: &mut #state, rng: &mut R) -> #p::Result<()> {
                state.#sig = self.#cond_sig(state)?.draw(#sig_s, rng)?;
                ::std::result::Result::Ok(())
            }
        }
    };
    let lam_methods = lam.map(|l| {
        let cond = format_ident!("conditional_{}", l);
        let upd = format_ident!("update_{}", l);
        let ls = l.to_string();
        quote! {
            /// The conditional of the rate given every cluster's scales (paper Eq. 14).
            pub fn #cond(&self, state: &#state) -> #p::dsl::draw::GammaLaw {
                let part = &state.#labels;
                let mut sum = 0.0;
                for cl in part.clusters() { sum += self.__rate_sum(#cl_tau); }
                self.__lambda2_law(part.k() * self.__p, sum)
            }
            /// Draw the rate from its conditional.
            pub fn #upd<R: #p::rand::Rng + ?Sized>(&self, state: &mut #state, rng: &mut R) -> #p::Result<()> {
                state.#l = self.#cond(state).draw(#ls, rng)?;
                ::std::result::Result::Ok(())
            }
        }
    });
    let tau_init = tau.map(|t| quote!(#t: #p::nalgebra::DVector::from_element(self.__p, 1.0),));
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
                __ws: #p::dsl::SweepWorkspace::new(#m_aux, self.__p, &template),
                __wq: #p::dsl::LinearWorkspace::new(self.__p),
            })
        }
        /// One sweep over the cluster labels (the sampler plan names the algorithm).
        pub fn #upd_labels<R: #p::rand::Rng + ?Sized>(&self, state: &mut #state, rng: &mut R) -> #p::Result<()> {
            let alpha = #alpha_val;
            let kernel = #kernel { m: self, sigma2: #gsig, lambda2: #lam_val };
            #sweep_call
        }
        /// Draw cluster `k`'s coefficients from their Gaussian conditional (paper Eq. 11).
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
                + #p::dsl::mixture::ln_crp(part, #alpha_val) + #alpha_ln_prior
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

//! Codegen of a model without a mixture (a Bayesian regression): its state,
//! updates, conditionals and `Model` impl.

use super::{Parts, det, pf_move_tokens};
use crate::ir::*;
use proc_macro2::TokenStream;
use quote::{format_ident, quote};

pub(super) struct RegNames<'a> {
    pub name: &'a syn::Ident,
    pub settings: &'a syn::Ident,
    pub state: &'a syn::Ident,
    pub beta: &'a syn::Ident,
    pub sig: &'a syn::Ident,
    pub tau: Option<&'a syn::Ident>,
    pub lam: Option<&'a syn::Ident>,
}

pub(super) fn regression(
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
    let gscale = spec.coef.gscale.as_ref();
    let tau_ref = match (tau, gscale) {
        (Some(t), _) => quote!(&state.#t),
        // a factor graph caches the product of its coefficient factors
        (None, None) if !spec.factors.is_empty() => quote!(&state.__vvec),
        // spike-and-slab indicators cache their chosen factors
        (None, None) if spec.coef.spike.is_some() => quote!(&state.__vvec),
        // a global scale is the vector of scales with every entry `v`
        (None, Some(_)) => quote!(&state.__vvec),
        (None, None) => quote!(&self.__empty),
    };
    let c = quote!(#p::dpmm_core);
    let cj = quote!(#c::conjugate);
    let g = gscale.map(|g| {
        let v = &g.name;
        let vs = v.to_string();
        let me = quote!(self);
        let (ty, law, ln_prior) = match &g.prior {
            NoisePrior::Jeffreys => (
                quote!(#cj::Jeffreys),
                quote!(::std::result::Result::Ok(#cj::Jeffreys)),
                quote!(-x.ln()),
            ),
            NoisePrior::InvGamma(a, b) => {
                let (a, b) = (det(spec, a, &me), det(spec, b, &me));
                (
                    quote!(#c::dist::InvGamma),
                    quote!(#p::dsl::simulate::prior_of(#vs, #c::dist::InvGamma::new(#a, #b))),
                    quote!(self.__gscale_prior().map_or(f64::NEG_INFINITY, |d| #c::dist::Dist::ln_pdf(&d, &x))),
                )
            }
        };
        let doc = format!("Global scale `{v}` of the coefficient variance (after setting it by hand, call `GenerativeModel::refresh`, which updates the cached prior variances).");
        let cond = format_ident!("conditional_{}", v);
        let upd = format_ident!("update_{}", v);
        (
            quote!(#[doc = #doc] pub #v: f64, __vvec: #p::nalgebra::DVector<f64>,),
            quote!(#v: 1.0, __vvec: #p::nalgebra::DVector::from_element(self.__p, 1.0),),
            quote! {
                /// The prior of the global coefficient scale, a registry type.
                fn __gscale_prior(&self) -> #p::Result<#ty> { #law }
                fn __ln_gscale_prior(&self, x: f64) -> f64 { #ln_prior }
                /// The conditional of the global scale of the coefficient
                /// variance (registry rule `prior x NormalVariance`: the `p`
                /// coefficients are normal terms of variance `v` times the rest
                /// of their prior variance).
                pub fn #cond(&self, state: &#n_state) -> #p::Result<#c::dist::InvGamma> {
                    let mut ss = 0.0;
                    for __j in 0..self.__p {
                        ss += state.#beta[__j] * state.#beta[__j] / self.__kappa(state.#sig, __j);
                    }
                    let stats = #cj::SquaresStats { n: self.__p, ss };
                    <#ty as #cj::Conjugate<#cj::NormalVariance>>::posterior(&self.__gscale_prior()?, &stats)
                }
                /// Draw the global coefficient scale from its conditional.
                pub fn #upd<R: #p::rand::Rng + ?Sized>(&self, state: &mut #n_state, rng: &mut R) -> #p::Result<()> {
                    let law = self.#cond(state)?;
                    let x = #p::dsl::draw::positive(#vs, #c::dist::Dist::draw(&law, rng))?;
                    state.#v = x;
                    state.__vvec.fill(x);
                    ::std::result::Result::Ok(())
                }
            },
            quote!(self.#upd(state, rng)?;),
            quote!(+ { let x = state.#v; self.__ln_gscale_prior(x) }),
            quote!(::std::string::String::from(#vs),),
            quote!(state.#v,),
        )
    });
    let g = g
        .or_else(|| super::factors::parts(spec, p, n_state, beta, sig))
        .or_else(|| super::spike::parts(spec, p, n_state, beta, sig));
    let (g_fields, g_init, g_methods, g_sweep, g_ln, g_name, g_value) = g.unwrap_or_default();
    let state_fields = quote! {
        #[doc = #beta_doc] pub #beta: #p::nalgebra::DVector<f64>,
        #tau_field
        #[doc = #sig_doc] pub #sig: f64,
        #lam_field
        #g_fields
        __ws: #p::dsl::LinearWorkspace,
    };
    let model_fields = quote! { __total: #p::SuffStats, };
    let new_body = quote! {
        let mut __total = #p::SuffStats::zeros(__p);
        for s in data.stats() { __total.add(s); }
        let mut __m = Self { settings, __p, __empty: #p::nalgebra::DVector::zeros(0), #(#pf_move)* __total, __data: data.clone(), __n_flat: 0 };
    };
    let _ = spec;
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
                #g_init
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
        #g_methods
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
            #g_sweep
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
                #g_ln
        }
        fn scalar_names(&self) -> ::std::vec::Vec<::std::string::String> {
            ::std::vec![::std::string::String::from(#sig_s), #lam_name #g_name ::std::string::String::from("log_joint")]
        }
        fn record(&self, state: &#n_state) -> #p::Draw {
            #p::Draw {
                scalars: ::std::vec![state.#sig, #lam_scalar #g_value self.log_joint(state)],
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

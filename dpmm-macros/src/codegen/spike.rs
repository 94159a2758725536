//! Codegen of a regression's spike-and-slab indicators (`ir::SpikeSlab`):
//! the indicators `g[j]`, their inclusion probability `pi` and the cached
//! variance factors `g_j slab + (1 - g_j) spike` the coefficient update
//! reads. Glue only: the two conditionals are `dsl::spike`.

use super::det;
use super::factors::FactorParts;
use crate::ir::*;
use proc_macro2::TokenStream;
use quote::{format_ident, quote};

/// `None` when the model has no indicators.
pub(super) fn parts(
    spec: &Spec,
    p: &TokenStream,
    state: &syn::Ident,
    beta: &syn::Ident,
    sig: &syn::Ident,
) -> Option<FactorParts> {
    let sp = spec.coef.spike.as_ref()?;
    let me = quote!(self);
    let c = quote!(#p::dpmm_core);
    let ds = quote!(#p::dsl::spike);
    let (g, pi) = (&sp.g, &sp.pi);
    let (gs, pis) = (g.to_string(), pi.to_string());
    let (a, b) = (det(spec, &sp.a, &me), det(spec, &sp.b, &me));
    let (slab, spike) = (det(spec, &sp.slab, &me), det(spec, &sp.spike, &me));
    let cond_g = format_ident!("conditional_{}", g);
    let upd_g = format_ident!("update_{}", g);
    let cond_pi = format_ident!("conditional_{}", pi);
    let upd_pi = format_ident!("update_{}", pi);
    let g_doc = format!(
        "Spike-and-slab indicators `{g}[j]` (`true`: slab). After setting them by hand, call `GenerativeModel::refresh`, which updates the cached prior variances."
    );
    let pi_doc = format!("Inclusion probability `{pi}` of the indicators.");
    let fields = quote! {
        #[doc = #g_doc] pub #g: ::std::vec::Vec<bool>,
        #[doc = #pi_doc] pub #pi: f64,
        __vvec: #p::nalgebra::DVector<f64>,
    };
    let init = quote! {
        #g: ::std::vec![true; self.__p],
        #pi: 0.5,
        __vvec: #p::nalgebra::DVector::from_fn(self.__p, |__j, _| self.__slab_spike(__j).0),
    };
    let methods = quote! {
        /// The slab and spike factors of coefficient `__j`'s variance.
        fn __slab_spike(&self, __j: usize) -> (f64, f64) {
            let _ = __j;
            (#slab, #spike)
        }
        /// The prior of the inclusion probability, a registry type.
        fn __pi_prior(&self) -> #p::Result<#c::dist::Beta> {
            #p::dsl::simulate::prior_of(#pis, #c::dist::Beta::new(#a, #b))
        }
        /// The cached variance factors from the indicators.
        fn __spike_refresh(&self, state: &mut #state) {
            for __j in 0..self.__p {
                let (s1, s0) = self.__slab_spike(__j);
                state.__vvec[__j] = if state.#g[__j] { s1 } else { s0 };
            }
        }
        /// The conditional of indicator `j` given its coefficient and the
        /// inclusion probability: the two Gaussian components' densities at
        /// `beta_j` (George & McCulloch 1993; `dsl::spike::indicator_law`).
        pub fn #cond_g(&self, state: &#state, j: usize) -> #p::Result<#c::dist::Bernoulli> {
            let k = self.__kappa(state.#sig, j);
            let (s1, s0) = self.__slab_spike(j);
            #ds::indicator_law(state.#beta[j], state.#pi, k * s1, k * s0)
        }
        /// Draw every indicator from its conditional.
        pub fn #upd_g<R: #p::rand::Rng + ?Sized>(&self, state: &mut #state, rng: &mut R) -> #p::Result<()> {
            for j in 0..self.__p {
                let law = self.#cond_g(state, j)?;
                state.#g[j] = #c::dist::Dist::draw(&law, rng);
            }
            self.__spike_refresh(state);
            ::std::result::Result::Ok(())
        }
        /// The conditional of the inclusion probability given the indicators
        /// (registry rule `Beta x Binomial`).
        pub fn #cond_pi(&self, state: &#state) -> #p::Result<#c::dist::Beta> {
            #ds::inclusion_law(&self.__pi_prior()?, &state.#g)
        }
        /// Draw the inclusion probability from its conditional.
        pub fn #upd_pi<R: #p::rand::Rng + ?Sized>(&self, state: &mut #state, rng: &mut R) -> #p::Result<()> {
            let law = self.#cond_pi(state)?;
            state.#pi = #c::dist::Dist::draw(&law, rng);
            ::std::result::Result::Ok(())
        }
    };
    let sweep = quote!(self.#upd_g(state, rng)?; self.#upd_pi(state, rng)?;);
    let ln = quote! {
        + self.__pi_prior().map_or(f64::NEG_INFINITY, |d| #c::dist::Dist::ln_pdf(&d, &state.#pi))
        + #c::dist::Bernoulli::new(state.#pi).map_or(f64::NEG_INFINITY, |d| state.#g.iter().map(|x| #c::dist::Dist::ln_pdf(&d, x)).sum::<f64>())
    };
    let _ = gs;
    Some((
        fields,
        init,
        methods,
        sweep,
        ln,
        quote!(::std::string::String::from(#pis),),
        quote!(state.#pi,),
    ))
}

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

/// The tokens of per-cluster spike-and-slab indicators in a mixture
/// (`g[j] ~ Bernoulli(pi)` in the DP block, `pi` global); every part is
/// empty without them.
#[derive(Default)]
pub(super) struct MixtureSpike {
    /// Cluster fields: the indicators and their cached variance factors.
    pub field: Option<TokenStream>,
    /// Their initial values in a cluster literal (all slab).
    pub init: Option<TokenStream>,
    /// The assignment kernel's copy of `pi` (a field and its value).
    pub kernel_field: Option<TokenStream>,
    /// The kernel's initialiser of that field (with its leading comma).
    pub kernel_init: Option<TokenStream>,
    /// A new cluster's indicators from `Bernoulli(pi)`.
    pub base_draw: Option<TokenStream>,
    /// `+ ln p(g_k | pi)` per cluster in `log_joint`.
    pub ln_cluster: Option<TokenStream>,
}

/// Per-cluster indicator pieces, and the state-level ones appended to `wp`
/// (the trajectory plate's splice points: state fields and init, methods,
/// sweep calls, `log_joint` terms, record scalars).
pub(super) fn mixture_parts(
    spec: &Spec,
    p: &TokenStream,
    state: &syn::Ident,
    labels: &syn::Ident,
    cluster: &syn::Ident,
    cl_sig: &TokenStream,
    wp: &mut super::weights::WeightParts,
) -> MixtureSpike {
    let Some(sp) = &spec.coef.spike else {
        return MixtureSpike::default();
    };
    if spec.mixture.is_none() {
        return MixtureSpike::default();
    }
    let beta = &spec.coef.name;
    let me = quote!(self);
    let c = quote!(#p::dpmm_core);
    let cj = quote!(#c::conjugate);
    let ds = quote!(#p::dsl::spike);
    let (g, pi) = (&sp.g, &sp.pi);
    let pis = pi.to_string();
    let (a, b) = (det(spec, &sp.a, &me), det(spec, &sp.b, &me));
    let (slab, spike) = (det(spec, &sp.slab, &me), det(spec, &sp.spike, &me));
    let cond_g = format_ident!("conditional_{}", g);
    let upd_g = format_ident!("update_{}", g);
    let cond_pi = format_ident!("conditional_{}", pi);
    let upd_pi = format_ident!("update_{}", pi);
    let g_doc = format!(
        "Spike-and-slab indicators `{g}[j]` of this cluster (`true`: slab); after setting them by hand, call `GenerativeModel::refresh`."
    );
    let pi_doc = format!("Inclusion probability `{pi}` of every cluster's indicators.");
    wp.state_fields
        .extend(quote!(#[doc = #pi_doc] pub #pi: f64,));
    wp.state_init.extend(quote!(#pi: 0.5,));
    wp.methods.extend(quote! {
        /// The slab and spike factors of coefficient `__j`'s variance.
        fn __slab_spike(&self, __j: usize) -> (f64, f64) {
            let _ = __j;
            (#slab, #spike)
        }
        /// The prior of the inclusion probability, a registry type.
        fn __pi_prior(&self) -> #p::Result<#c::dist::Beta> {
            #p::dsl::simulate::prior_of(#pis, #c::dist::Beta::new(#a, #b))
        }
        /// Cluster `cl`'s cached variance factors from its indicators.
        fn __spike_factors(&self, cl: &mut #cluster) {
            for __j in 0..self.__p {
                let (s1, s0) = self.__slab_spike(__j);
                cl.__vvec[__j] = if cl.#g[__j] { s1 } else { s0 };
            }
        }
        /// Every cluster's cached variance factors from its indicators.
        fn __spike_refresh(&self, state: &mut #state) {
            for cl in state.#labels.clusters_mut() {
                self.__spike_factors(cl);
            }
        }
        /// The conditional of indicator `j` of cluster `k` given its
        /// coefficient and the inclusion probability (George & McCulloch
        /// 1993; `dsl::spike::indicator_law`).
        pub fn #cond_g(&self, state: &#state, k: usize, j: usize) -> #p::Result<#c::dist::Bernoulli> {
            let cl = &state.#labels.clusters()[k];
            let kj = self.__kappa(#cl_sig, j);
            let (s1, s0) = self.__slab_spike(j);
            #ds::indicator_law(cl.#beta[j], state.#pi, kj * s1, kj * s0)
        }
        /// Draw every cluster's indicators from their conditionals.
        pub fn #upd_g<R: #p::rand::Rng + ?Sized>(&self, state: &mut #state, rng: &mut R) -> #p::Result<()> {
            for k in 0..state.#labels.k() {
                for j in 0..self.__p {
                    let law = self.#cond_g(state, k, j)?;
                    state.#labels.clusters_mut()[k].#g[j] = #c::dist::Dist::draw(&law, rng);
                }
            }
            self.__spike_refresh(state);
            ::std::result::Result::Ok(())
        }
        /// The conditional of the inclusion probability given every
        /// cluster's indicators (registry rule `Beta x Binomial`).
        pub fn #cond_pi(&self, state: &#state) -> #p::Result<#c::dist::Beta> {
            let (mut successes, mut trials) = (0u64, 0u64);
            for cl in state.#labels.clusters() {
                successes += cl.#g.iter().filter(|x| **x).count() as u64;
                trials += cl.#g.len() as u64;
            }
            <#c::dist::Beta as #cj::Conjugate<#cj::Binomial>>::posterior(&self.__pi_prior()?, &#cj::BinomialStats { successes, trials })
        }
        /// Draw the inclusion probability from its conditional.
        pub fn #upd_pi<R: #p::rand::Rng + ?Sized>(&self, state: &mut #state, rng: &mut R) -> #p::Result<()> {
            let law = self.#cond_pi(state)?;
            state.#pi = #c::dist::Dist::draw(&law, rng);
            ::std::result::Result::Ok(())
        }
    });
    wp.sweep_calls
        .extend(quote!(self.#upd_g(state, rng)?; self.#upd_pi(state, rng)?;));
    wp.ln_joint.extend(quote! {
        + self.__pi_prior().map_or(f64::NEG_INFINITY, |d| #c::dist::Dist::ln_pdf(&d, &state.#pi))
    });
    wp.scalar_names
        .extend(quote!(::std::string::String::from(#pis),));
    wp.scalar_values.extend(quote!(state.#pi,));
    MixtureSpike {
        field: Some(quote! {
            #[doc = #g_doc] pub #g: ::std::vec::Vec<bool>,
            #[doc(hidden)] pub __vvec: #p::nalgebra::DVector<f64>,
        }),
        init: Some(quote! {
            #g: ::std::vec![true; self.__p],
            __vvec: #p::nalgebra::DVector::from_fn(self.__p, |__j, _| self.__slab_spike(__j).0),
        }),
        kernel_field: Some(quote!(pi: f64,)),
        kernel_init: Some(quote!(, pi: state.#pi)),
        base_draw: Some(quote! {
            let __incl = #c::dist::Bernoulli::new(self.pi)?;
            for __j in 0..self.m.__p {
                c.#g[__j] = #c::dist::Dist::draw(&__incl, rng);
            }
            self.m.__spike_factors(c);
        }),
        ln_cluster: Some(quote! {
            + #c::dist::Bernoulli::new(state.#pi).map_or(f64::NEG_INFINITY, |d| cl.#g.iter().map(|x| #c::dist::Dist::ln_pdf(&d, x)).sum::<f64>())
        }),
    }
}

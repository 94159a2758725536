//! Codegen of the trajectory plate's weights (`w[i]` dividing the likelihood
//! variance) and of the slice-sampled scalars of their prior. Glue only: the
//! scaled statistics, the weights' conjugate draw and the slice step are
//! runtime functions (`dsl::weights`, `dsl::slice`).

use super::det;
use crate::ir::*;
use proc_macro2::TokenStream;
use quote::{format_ident, quote};

/// Tokens a mixture splices in for weights and slice nodes (all empty when
/// the model has neither).
#[derive(Default)]
pub(super) struct WeightParts {
    /// State fields.
    pub state_fields: TokenStream,
    /// Field initialisers of `__state` (weights 1, slice nodes at a start value).
    pub state_init: TokenStream,
    /// Inherent methods.
    pub methods: TokenStream,
    /// Calls in `sweep` after the noise update.
    pub sweep_calls: TokenStream,
    /// `+ ...` terms of `log_joint`.
    pub ln_joint: TokenStream,
    /// Record: names and values of the scalars.
    pub scalar_names: TokenStream,
    /// Record values.
    pub scalar_values: TokenStream,
}

/// The law of a slice node's prior, a registry type.
fn slice_law(spec: &Spec, s: &SliceNode, p: &TokenStream) -> TokenStream {
    let me = quote!(self);
    let d = quote!(#p::dpmm_core::dist);
    let a: Vec<TokenStream> = s.args.iter().map(|e| det(spec, e, &me)).collect();
    let ns = s.name.to_string();
    let ctor = match s.family.to_string().as_str() {
        "Gamma" => quote!(#d::Gamma::new(#(#a),*)),
        "InvGamma" => quote!(#d::InvGamma::new(#(#a),*)),
        "Exponential" => quote!(#d::Exponential::new(#(#a),*)),
        _ => quote!(#d::Normal::new(#(#a),*)),
    };
    quote!(#p::dsl::simulate::prior_of(#ns, #ctor))
}

/// Whether a slice node's support is `(0, inf)`.
fn positive(s: &SliceNode) -> bool {
    s.family != "Normal"
}

/// Weight and slice pieces for a mixture with labels `labels`; `sig_at` is
/// the noise variance of cluster `cl` given the shared one `__gs`, and `gsig`
/// the shared one in `state` (`0.0` when per cluster).
pub(super) fn parts(
    spec: &Spec,
    p: &TokenStream,
    state: &syn::Ident,
    labels: &syn::Ident,
    sig_at: &TokenStream,
    gsig: &TokenStream,
) -> WeightParts {
    let mut out = WeightParts::default();
    let me = quote!(self);
    let c = quote!(#p::dpmm_core);
    let snames: Vec<&syn::Ident> = spec.slices.iter().map(|s| &s.name).collect();
    for s in &spec.slices {
        let n = &s.name;
        let ns = n.to_string();
        let doc = format!("`{n}`, slice-sampled (no conjugate rule).");
        let law_fn = format_ident!("__prior_{}", n);
        let upd = format_ident!("update_{}", n);
        let ln_cond = format_ident!("ln_conditional_{}", n);
        let law = slice_law(spec, s, p);
        let pos = positive(s);
        let ty = match s.family.to_string().as_str() {
            "Gamma" => quote!(#c::dist::Gamma),
            "InvGamma" => quote!(#c::dist::InvGamma),
            "Exponential" => quote!(#c::dist::Exponential),
            _ => quote!(#c::dist::Normal),
        };
        let step = if positive(s) {
            quote!(#p::dsl::slice::slice_step_positive)
        } else {
            quote!(#p::dsl::slice::slice_step)
        };
        // the other slice nodes at their current values, this one at `x`
        let args_at: Vec<TokenStream> = snames
            .iter()
            .map(|m| if *m == n { quote!(x) } else { quote!(state.#m) })
            .collect();
        let children = spec.weights.as_ref().map(|w| {
            let wn = &w.name;
            quote! {
                l += match self.__w_prior(#(#args_at),*) {
                    ::std::result::Result::Ok(law) => #p::dsl::weights::ln_prior_sum(&law, &state.#wn),
                    ::std::result::Result::Err(_) => f64::NEG_INFINITY,
                };
            }
        });
        out.state_fields.extend(quote!(#[doc = #doc] pub #n: f64,));
        out.state_init.extend(quote! {
            #n: {
                let law = self.#law_fn()?;
                #c::dist::Univariate::mean(&law).filter(|m| m.is_finite() && (!#pos || *m > 0.0)).unwrap_or(1.0)
            },
        });
        let _ = &ty;
        out.methods.extend(quote! {
            /// The prior of the slice-sampled scalar, a registry type.
            fn #law_fn(&self) -> #p::Result<#ty> { #law }
            /// The log full conditional of this scalar at `x` (up to a
            /// constant): its prior plus its children's terms, the other
            /// variables at their values in `state` (its Markov blanket).
            pub fn #ln_cond(&self, state: &#state, x: f64) -> f64 {
                let mut l = match self.#law_fn() {
                    ::std::result::Result::Ok(law) => #c::dist::Dist::ln_pdf(&law, &x),
                    ::std::result::Result::Err(_) => f64::NEG_INFINITY,
                };
                if l.is_finite() {
                    #children
                }
                if l.is_nan() { f64::NEG_INFINITY } else { l }
            }
            /// One slice-sampling transition (Neal 2003) of this scalar on its
            /// log full conditional.
            pub fn #upd<R: #p::rand::Rng + ?Sized>(&self, state: &mut #state, rng: &mut R) -> #p::Result<()> {
                let x0 = state.#n;
                let x = {
                    let st: &#state = state;
                    #step(#ns, x0, |x| self.#ln_cond(st, x), &#p::dsl::slice::SliceConfig::default(), rng)?
                };
                state.#n = x;
                ::std::result::Result::Ok(())
            }
        });
        out.ln_joint.extend(quote! {
            + self.#law_fn().map_or(f64::NEG_INFINITY, |d| #c::dist::Dist::ln_pdf(&d, &state.#n))
        });
        out.scalar_names
            .extend(quote!(::std::string::String::from(#ns),));
        out.scalar_values.extend(quote!(state.#n,));
    }
    let slice_vals: Vec<TokenStream> = snames.iter().map(|m| quote!(state.#m)).collect();
    let slice_params: Vec<TokenStream> = snames.iter().map(|m| quote!(#m: f64)).collect();
    if let Some(w) = &spec.weights {
        let wn = &w.name;
        let ws = wn.to_string();
        let (a, b) = (det(spec, &w.shape, &me), det(spec, &w.rate, &me));
        let doc = format!(
            "Per-trajectory weights `{wn}[i]` (the likelihood variance is divided by them)."
        );
        let cond = format_ident!("conditional_{}", wn);
        let upd = format_ident!("update_{}", wn);
        let sig = sig_at;
        let beta = &spec.coef.name;
        out.state_fields.extend(quote! {
            #[doc = #doc] pub #wn: ::std::vec::Vec<f64>,
            __wstats: ::std::vec::Vec<#p::SuffStats>,
            __wshared: #c::sparse::LinearShared,
        });
        out.state_init.extend(quote! {
            #wn: ::std::vec![1.0; self.__data.len()],
            __wstats: self.__data.stats().to_vec(),
            __wshared: ::std::clone::Clone::clone(&self.__shared),
        });
        out.methods.extend(quote! {
            /// The prior of every weight given the scalars of its parameters.
            fn __w_prior(&self, #(#slice_params),*) -> #p::Result<#c::dist::Gamma> {
                #p::dsl::simulate::prior_of(#ws, #c::dist::Gamma::new(#a, #b))
            }
            /// The conditional of trajectory `i`'s weight given the rest
            /// (registry rule `Gamma x NormalPrecision`: `n_i` residuals of
            /// variance `sigma2 / w_i`).
            pub fn #cond(&self, state: &#state, i: usize) -> #p::Result<#c::dist::Gamma> {
                let part = &state.#labels;
                let cl = &part.clusters()[part.labels()[i]];
                let s = &self.__data.stats()[i];
                let __gs = #gsig;
                let _ = __gs;
                let prior = self.__w_prior(#(#slice_vals),*)?;
                #p::dsl::weights::weight_law(&prior, s.n, s.rss(&cl.#beta) / #sig)
            }
            /// Draw every weight from its conditional, then rebuild the
            /// weighted statistics the other updates use.
            pub fn #upd<R: #p::rand::Rng + ?Sized>(&self, state: &mut #state, rng: &mut R) -> #p::Result<()> {
                let prior = self.__w_prior(#(#slice_vals),*)?;
                let stats = self.__data.stats();
                let __gs = #gsig;
                let __part = &state.#labels;
                let mut __w = ::std::mem::take(&mut state.#wn);
                let r = #p::dsl::weights::draw_weights(#ws, &prior, stats, |i| {
                    let cl = &__part.clusters()[__part.labels()[i]];
                    let _ = __gs;
                    stats[i].rss(&cl.#beta) / #sig
                }, &mut __w, rng);
                state.#wn = __w;
                r?;
                self.__reweight(state)
            }
            /// Rebuild the weighted statistics (`w_i X'X`, `w_i X'Y`,
            /// `w_i Y'Y`), the assignment engine's factors of them (the
            /// unweighted factors rescaled by `sqrt(w_i)`, not factored
            /// again) and every cluster's statistics, from this model's data.
            fn __reweight(&self, state: &mut #state) -> #p::Result<()> {
                state.__wshared = #p::dsl::weights::reweight(&self.__shared, self.__data.stats(), &state.#wn, &mut state.__wstats)?;
                state.#labels.refresh_stats(&state.__wstats)
            }
        });
        out.sweep_calls.extend(quote!(self.#upd(state, rng)?;));
        out.ln_joint.extend(quote! {
            + #p::dsl::weights::ln_weight_jacobian(self.__data.stats(), &state.#wn)
            + self.__w_prior(#(#slice_vals),*).map_or(f64::NEG_INFINITY, |d| #p::dsl::weights::ln_prior_sum(&d, &state.#wn))
        });
    }
    for s in &spec.slices {
        let upd = format_ident!("update_{}", s.name);
        out.sweep_calls.extend(quote!(self.#upd(state, rng)?;));
    }
    out
}

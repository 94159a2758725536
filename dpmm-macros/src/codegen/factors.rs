//! Codegen of a regression's variance-factor graph (`ir::FactorIr`, the
//! horseshoe's local and global variances and their auxiliaries). Glue
//! only: the graph, its conditionals, block draws, log prior and prior
//! draws are `dsl::scales::FactorGraph`; the tokens here build it from the
//! settings and hand it the state's fields.

use super::det;
use crate::ir::*;
use proc_macro2::TokenStream;
use quote::{format_ident, quote};

/// The pieces a regression splices in, as for a global coefficient scale:
/// state fields, their initialisers, methods, sweep calls, `log_joint`
/// terms, scalar names and values.
pub(super) type FactorParts = (
    TokenStream,
    TokenStream,
    TokenStream,
    TokenStream,
    TokenStream,
    TokenStream,
    TokenStream,
);

/// `None` when the model has no factor graph.
pub(super) fn parts(
    spec: &Spec,
    p: &TokenStream,
    state: &syn::Ident,
    beta: &syn::Ident,
    sig: &syn::Ident,
) -> Option<FactorParts> {
    if spec.factors.is_empty() {
        return None;
    }
    let me = quote!(self);
    let c = quote!(#p::dpmm_core);
    let sc = quote!(#p::dsl::scales);
    let n = spec.factors.len();
    let nodes: Vec<TokenStream> = spec
        .factors
        .iter()
        .map(|f| {
            let name = f.name.to_string();
            let pf = f.per_feature;
            let in_coef = f.in_coef;
            let prior = match &f.prior {
                None => quote!(#sc::FactorPrior::Jeffreys),
                Some((a, b)) => {
                    let (a, b) = (det(spec, a, &me), det(spec, b, &me));
                    quote!(#sc::FactorPrior::InvGamma { shape: #a, scale: #b })
                }
            };
            let parent = match f.parent {
                Some(q) => quote!(::std::option::Option::Some(#q)),
                None => quote!(::std::option::Option::None),
            };
            quote!(#sc::FactorNode {
                name: ::std::string::String::from(#name),
                per_feature: #pf,
                prior: #prior,
                parent: #parent,
                in_coef: #in_coef,
            })
        })
        .collect();
    let slices: Vec<TokenStream> = spec
        .factors
        .iter()
        .map(|f| {
            let v = &f.name;
            if f.per_feature {
                quote!(state.#v.as_slice())
            } else {
                quote!(::std::slice::from_ref(&state.#v))
            }
        })
        .collect();
    let mut fields = TokenStream::new();
    let mut init = TokenStream::new();
    let mut methods = quote! {
        /// The variance-factor graph of the coefficient prior (`dsl::scales`).
        fn __factor_graph(&self) -> #p::Result<#sc::FactorGraph> {
            #sc::FactorGraph::new(::std::vec![#(#nodes),*], self.__p)
        }
        /// The factors' current values, one slice per node.
        fn __factor_values<'s>(&self, state: &'s #state) -> [&'s [f64]; #n] {
            [#(#slices),*]
        }
        /// Recompute the cached product of the coefficient factors (after
        /// setting a factor by hand, call `GenerativeModel::refresh`).
        fn __factor_refresh(&self, state: &mut #state) -> #p::Result<()> {
            let g = self.__factor_graph()?;
            let mut v = ::std::mem::take(&mut state.__vvec);
            g.product(&self.__factor_values(state), v.as_mut_slice());
            state.__vvec = v;
            ::std::result::Result::Ok(())
        }
        /// Every coefficient's full prior variance at the current values.
        fn __coef_vars(&self, state: &#state) -> ::std::vec::Vec<f64> {
            (0..self.__p).map(|__j| self.__var(state.#sig, &state.__vvec, __j)).collect()
        }
    };
    let mut sweep = TokenStream::new();
    let mut names = TokenStream::new();
    let mut values = TokenStream::new();
    for (k, f) in spec.factors.iter().enumerate() {
        let v = &f.name;
        let cond = format_ident!("conditional_{}", v);
        let upd = format_ident!("update_{}", v);
        let role = if f.in_coef {
            "a factor of every coefficient variance"
        } else {
            "the divisor of its children's inverse-gamma scales"
        };
        if f.per_feature {
            let doc = format!("Per-feature variance factors `{v}[j]` ({role}).");
            fields.extend(quote!(#[doc = #doc] pub #v: #p::nalgebra::DVector<f64>,));
            init.extend(quote!(#v: #p::nalgebra::DVector::from_element(self.__p, 1.0),));
            methods.extend(quote! {
                /// The conditional of element `j` given the rest (`dsl::scales`:
                /// registry rules `InvGamma x NormalVariance` and
                /// `InvGamma x InvGammaScale`).
                pub fn #cond(&self, state: &#state, j: usize) -> #p::Result<#c::dist::InvGamma> {
                    self.__factor_graph()?.conditional(#k, j, &self.__factor_values(state), state.#beta.as_slice(), &self.__coef_vars(state))
                }
                /// Draw every element from its conditional (independent given the rest).
                pub fn #upd<R: #p::rand::Rng + ?Sized>(&self, state: &mut #state, rng: &mut R) -> #p::Result<()> {
                    let g = self.__factor_graph()?;
                    let mut out = ::std::vec![0.0; g.width(#k)];
                    g.draw(#k, &self.__factor_values(state), state.#beta.as_slice(), &self.__coef_vars(state), rng, &mut out)?;
                    state.#v.as_mut_slice().copy_from_slice(&out);
                    self.__factor_refresh(state)
                }
            });
        } else {
            let doc = format!("Variance factor `{v}` ({role}).");
            let vs = v.to_string();
            fields.extend(quote!(#[doc = #doc] pub #v: f64,));
            init.extend(quote!(#v: 1.0,));
            methods.extend(quote! {
                /// The conditional given the rest (`dsl::scales`: registry rules
                /// `InvGamma x NormalVariance` and `InvGamma x InvGammaScale`).
                pub fn #cond(&self, state: &#state) -> #p::Result<#c::dist::InvGamma> {
                    self.__factor_graph()?.conditional(#k, 0, &self.__factor_values(state), state.#beta.as_slice(), &self.__coef_vars(state))
                }
                /// Draw it from its conditional.
                pub fn #upd<R: #p::rand::Rng + ?Sized>(&self, state: &mut #state, rng: &mut R) -> #p::Result<()> {
                    let g = self.__factor_graph()?;
                    let mut out = [0.0];
                    g.draw(#k, &self.__factor_values(state), state.#beta.as_slice(), &self.__coef_vars(state), rng, &mut out)?;
                    state.#v = out[0];
                    self.__factor_refresh(state)
                }
            });
            names.extend(quote!(::std::string::String::from(#vs),));
            values.extend(quote!(state.#v,));
        }
        sweep.extend(quote!(self.#upd(state, rng)?;));
    }
    fields.extend(quote!(__vvec: #p::nalgebra::DVector<f64>,));
    init.extend(quote!(__vvec: #p::nalgebra::DVector::from_element(self.__p, 1.0),));
    let ln = quote! {
        + self.__factor_graph().map_or(f64::NEG_INFINITY, |g| g.ln_prior(&self.__factor_values(state)))
    };
    Some((fields, init, methods, sweep, ln, names, values))
}

/// `sample_prior`'s draw of the factors (parents first), then the cached
/// product, for a regression whose `state` is being built.
pub(super) fn prior_draw(spec: &Spec, p: &TokenStream) -> TokenStream {
    if spec.factors.is_empty() {
        return TokenStream::new();
    }
    let sets: Vec<TokenStream> = spec
        .factors
        .iter()
        .enumerate()
        .map(|(k, f)| {
            let v = &f.name;
            if f.per_feature {
                quote!(state.#v = #p::nalgebra::DVector::from_column_slice(&__vals[#k]);)
            } else {
                quote!(state.#v = __vals[#k][0];)
            }
        })
        .collect();
    quote! {
        {
            let __vals = self.__factor_graph()?.sample_prior(rng)?;
            #(#sets)*
            self.__factor_refresh(&mut state)?;
        }
    }
}

/// Geweke test functions of the factors: `ln x` of a global one, the mean
/// of `ln x_j` of a per-feature one (names, value pushes onto `v`).
pub(super) fn tests(spec: &Spec) -> (Vec<String>, TokenStream) {
    let mut names = Vec::new();
    let mut values = TokenStream::new();
    for f in &spec.factors {
        let v = &f.name;
        if f.per_feature {
            names.push(format!("mean ln {v}"));
            values.extend(quote!(v.push(state.#v.iter().map(|x| x.ln()).sum::<f64>() / self.__p.max(1) as f64);));
        } else {
            names.push(format!("ln {v}"));
            values.extend(quote!(v.push(state.#v.ln());));
        }
    }
    (names, values)
}

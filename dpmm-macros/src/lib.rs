//! The `model!` procedural macro of dpmm: a declarative model block becomes a
//! typed Gibbs sampler.
//!
//! Pipeline (one module each): [`ast`] parses (syntax only) -> [`check`]
//! resolves names and checks structure -> [`analysis`] picks the closed-form
//! rule or plug-in for every variable and builds the validated [`ir::Spec`] ->
//! [`codegen`] writes tokens. Errors from every stage are collected by
//! [`ctxt::Ctxt`] and reported together; a stub of the model's types is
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
/// See the `dpmm` facade crate's documentation of `model!` for the grammar and
/// doctested examples.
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
            let mut ts = syn::Error::new(parsed.name.span(), "model could not be analysed").to_compile_error();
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
    quote::quote! {
        #[allow(dead_code)]
        #vis struct #name;
        #[allow(dead_code)]
        #[derive(Default)]
        #vis struct #settings;
        #[allow(dead_code)]
        #vis struct #state;
    }
}

//! The `model!` procedural macro of dpmm (filled in by its own issue).
#![forbid(unsafe_code)]
use proc_macro::TokenStream;

/// Declare a hierarchical model and generate its Gibbs sampler.
#[proc_macro]
pub fn model(input: TokenStream) -> TokenStream {
    let _ = input;
    TokenStream::new()
}

//! The error collector (after serde_derive's `Ctxt`): every check pushes its
//! errors here instead of returning early, and the macro reports them all at
//! once, each at the user's tokens.

/// Collected errors.
#[derive(Default)]
pub struct Ctxt {
    errors: Option<syn::Error>,
}

impl Ctxt {
    /// Record an error.
    pub fn push(&mut self, e: syn::Error) {
        match &mut self.errors {
            Some(all) => all.combine(e),
            None => self.errors = Some(e),
        }
    }
    /// Whether any error has been recorded.
    pub fn has_errors(&self) -> bool {
        self.errors.is_some()
    }
    /// All errors combined, or `Ok` if none.
    pub fn finish(self) -> syn::Result<()> {
        match self.errors {
            Some(e) => Err(e),
            None => Ok(()),
        }
    }
}

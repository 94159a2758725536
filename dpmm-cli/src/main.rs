//! The `dpmm` command line (filled in by its own issue).
fn main() {}

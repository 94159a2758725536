//! PNG figures for dpmm results (filled in by the study/CLI work).
#![forbid(unsafe_code)]
#![deny(missing_docs)]

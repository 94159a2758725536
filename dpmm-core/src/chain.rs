//! Chains: seeds, burn-in, thinning, parallel chains with independent streams,
//! progress callbacks, and draws handed to a writer as they come.
//!
//! SKELETON: to be written by the module owner.

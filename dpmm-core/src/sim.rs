//! The paper's robot arena (Section 5.1), deterministic from a seed.
//!
//! SKELETON: to be written by the module owner.

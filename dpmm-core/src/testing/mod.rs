//! Public Monte Carlo checks for users who write their own variants:
//! marginals against Monte Carlo, conditionals against exact CDFs or
//! importance-weighted prior draws, and whole-sampler joint-distribution tests.
//! Each check is seeded and returns its statistic with a verdict at a stated
//! false-alarm rate.

pub mod conditional;
pub mod geweke;
pub mod ks;
pub mod marginal_check;
pub mod partition;
pub mod reference;
pub mod sbc;

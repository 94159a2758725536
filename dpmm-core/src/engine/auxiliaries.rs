//! The auxiliaries of one sweep of Algorithm 8 ([`Auxiliaries`]): the seed of
//! their random streams, their weights, and which weights are only bounds.
//!
//! Item `i`'s `m_aux` auxiliaries are drawn from `G0` on the stream
//! `indexed_stream(seed, i)`, weighed up front in parallel, and only their
//! weights kept; a chosen one is drawn again from the same stream (the same
//! values). A weight flagged lazy holds an upper bound on the marginal
//! (`super::batch::ln_marginal_bounds`), resolved only if the categorical
//! draw lands where it could matter (`crate::dp::sample_log_weights_lazy`).

/// The auxiliaries of one sweep.
#[derive(Debug, Clone)]
pub(super) struct Auxiliaries {
    /// The seed of this sweep's auxiliary streams.
    pub(super) seed: u64,
    /// `weights[i * m_aux + a]`: `ln F` of auxiliary `a` of item `i`, or its bound.
    pub(super) weights: Vec<f64>,
    /// `lazy[i * m_aux + a]`: `weights` holds only an upper bound.
    pub(super) lazy: Vec<bool>,
    /// How far below an occupied cluster's entry a bound must be to be left
    /// lazy (`crate::tolerances::LAZY_MARGIN`; other margins only in the test
    /// that checks the chain is the same either way).
    pub(super) margin: f64,
    /// Added to every lazy bound (`0`; positive, which keeps them bounds,
    /// only in that test, to make draws resolve them).
    pub(super) bound_offset: f64,
    /// Lazy weights resolved in the draws so far.
    pub(super) resolved: usize,
}

impl Default for Auxiliaries {
    fn default() -> Self {
        Self {
            seed: 0,
            weights: Vec::new(),
            lazy: Vec::new(),
            margin: crate::tolerances::LAZY_MARGIN,
            bound_offset: 0.0,
            resolved: 0,
        }
    }
}

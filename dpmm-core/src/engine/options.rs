//! The switches of the assignment engine's accelerations ([`SweepOptions`])
//! and what its checking mode found ([`CheckReport`]).
//!
//! Every acceleration of [`super::assignment_sweep`] skips work whose result
//! cannot change the categorical draw of an item's step. Each is one switch
//! here, documented with the invariant it relies on and the data it is keyed
//! on. With every switch off ([`SweepOptions::reference`]) the sweep computes
//! every entry of every likelihood row and every auxiliary's marginal: that
//! is the oracle the accelerated engine is compared with. With
//! [`SweepOptions::check`] on, every step also computes its whole row in full
//! and verifies that each entry that was skipped or left at a bound is
//! provably negligible (or equal to its exact value); a failure is a
//! [`crate::DpmmError::Numerical`] error naming the trajectory and the entry.
//!
//! The margins are those of [`crate::dp::NEGLIGIBLE_LOG_WEIGHT`] (750 nats,
//! where the draw's exponential is exactly `0` below 708, checked at compile
//! time) and [`crate::tolerances`].

/// Which accelerations [`super::assignment_sweep`] uses (all on by default)
/// and whether it checks them.
///
/// ```
/// use dpmm_core::engine::{SweepOptions, SweepScratch};
/// let fast: SweepScratch<()> = SweepScratch::new();
/// assert_eq!(fast.options(), SweepOptions::default());
/// let oracle: SweepScratch<()> = SweepScratch::with_options(SweepOptions::reference());
/// assert!(!oracle.options().screen);
/// let checked = SweepOptions { check: true, ..SweepOptions::default() };
/// assert!(checked.screen && checked.check);
/// ```
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct SweepOptions {
    /// **Screened rows.** Item `i`'s entry for a cluster `own` that is sure
    /// to be occupied at `i`'s step (a later item shares it; or, provisionally,
    /// an earlier one, re-checked at the step) is computed first; another
    /// cluster's entry is left at `-inf` once a lower bound on its residual
    /// (the first tiles of `R_i b_k - c_i`) puts `ln m + ll_k` more than
    /// [`crate::dp::NEGLIGIBLE_LOG_WEIGHT`] below `ll_own`.
    /// Invariant: the weight of `own` at `i`'s step is at least `ll_own`, so
    /// the skipped weight is exactly `0` after the draw's exponential.
    /// Keyed on: the partition at the start of the sweep (guards are set
    /// then; a guard whose cluster empties before the step is settled).
    pub screen: bool,
    /// **References across sweeps** (needs `screen`). A norm
    /// `||R_i b_ref - c_i||` stored in an earlier sweep bounds this sweep's
    /// residual from below by the triangle inequality (shift `||R_i||_2
    /// ||b_k - b_ref||`), before any tile is read.
    /// Invariant: the stored norms are lower bounds for the data they were
    /// computed on. Keyed on: the identity of the [`super::LinearShared`]
    /// (a sweep on other data, even of the same shape, starts afresh) and
    /// `(m, p)`.
    pub refs: bool,
    /// **Algorithm 2: own entry at a bound** (needs `refs`). When the
    /// references bound every other existing cluster, and the new cluster's
    /// weight `ln alpha + ln q0_i`, [`crate::dp::NEGLIGIBLE_LOG_WEIGHT`]
    /// below a lower bound on the own entry, the own entry keeps the bound.
    /// Invariant: at the step, every other weight is negligible against the
    /// bound. A cluster opened earlier in the same sweep is not covered by
    /// the references, so such a row's own entry is computed in full at the
    /// step before the draw.
    pub lazy_own: bool,
    /// **Algorithm 8: lazy auxiliaries.** An auxiliary whose weight is
    /// bounded above (no Gram, no Cholesky) at least 10 nats below the
    /// log-likelihood of a cluster occupied at the step keeps its bound; it is
    /// computed only if the draw lands where it could matter
    /// ([`crate::dp::sample_log_weights_lazy`]).
    /// Invariant: the bound is at least the marginal; the lazy draw then
    /// returns the index the exact weights give from the same random number.
    pub lazy_auxiliaries: bool,
    /// **Checking mode** (for tests; slow): at every step compute the full
    /// row and every auxiliary's marginal, and return an error if an entry
    /// that was skipped or bounded is not provably negligible, a bound is on
    /// the wrong side, or a computed entry differs from its full value by
    /// more than [`crate::tolerances::ROW_ENTRY_REL`]. Changes no draw.
    pub check: bool,
}

impl Default for SweepOptions {
    /// Every acceleration on, checking off.
    fn default() -> Self {
        Self {
            screen: true,
            refs: true,
            lazy_own: true,
            lazy_auxiliaries: true,
            check: false,
        }
    }
}

impl SweepOptions {
    /// Every acceleration off: every entry computed in full (the oracle).
    #[must_use]
    pub fn reference() -> Self {
        Self {
            screen: false,
            refs: false,
            lazy_own: false,
            lazy_auxiliaries: false,
            check: false,
        }
    }

    /// Every acceleration on, with the checking mode.
    #[must_use]
    pub fn checked() -> Self {
        Self {
            check: true,
            ..Self::default()
        }
    }

    /// The switches that act: `refs` only with `screen`, `lazy_own` only with `refs`.
    #[must_use]
    pub(crate) fn effective(self) -> Self {
        let refs = self.refs && self.screen;
        Self {
            refs,
            lazy_own: self.lazy_own && refs,
            ..self
        }
    }
}

/// What the checking mode ([`SweepOptions::check`]) verified since the
/// scratch was made (or [`super::SweepScratch::take_check_report`] was
/// last called): counts, so a test can assert that the accelerations acted.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub struct CheckReport {
    /// Steps checked.
    pub steps: usize,
    /// Entries left at `-inf` by the screen and verified negligible.
    pub skipped: usize,
    /// Own entries left at a lower bound (Algorithm 2) and verified to settle the draw.
    pub own_at_bound: usize,
    /// Lazy auxiliaries whose bound was verified to be above the marginal.
    pub lazy_bounds: usize,
    /// Entries computed and verified equal to their full value.
    pub exact: usize,
}

impl CheckReport {
    /// Add `other`'s counts to these.
    pub fn add(&mut self, other: CheckReport) {
        self.steps += other.steps;
        self.skipped += other.skipped;
        self.own_at_bound += other.own_at_bound;
        self.lazy_bounds += other.lazy_bounds;
        self.exact += other.exact;
    }
}

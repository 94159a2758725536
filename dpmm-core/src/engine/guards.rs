//! Which cluster each item's likelihood row is screened against in a sweep
//! ([`Guards`]), and what the screen left at a bound.
//!
//! An item's guard is a cluster sure to be occupied at the item's step, so
//! its weight there is at least the item's entry for it: every entry more
//! than [`crate::tolerances::NEGLIGIBLE_LOG_WEIGHT`] below may be skipped
//! (`super::rows`). The guard is the item's own cluster when a later item
//! shares it (that item cannot leave before its own step), or provisionally
//! when only earlier items do (re-checked at the step: `settle_row`).

/// The guards of one sweep and what was settled.
#[derive(Debug, Clone, Default)]
pub(super) struct Guards {
    /// `guard[i]`: the cluster item `i` is screened against.
    pub(super) guard: Vec<Option<usize>>,
    /// `last_member[k]`: the last item in cluster `k` at the start of the
    /// sweep (`usize::MAX` if none).
    pub(super) last_member: Vec<usize>,
    /// `provisional[i]`: item `i` is its cluster's last member, so its
    /// guard holds only if an earlier member stays.
    pub(super) provisional: Vec<bool>,
    /// `own_at_bound[i]`: item `i`'s own entry holds a lower bound
    /// ([`super::SweepOptions::lazy_own`]), valid against the clusters of its row.
    pub(super) own_at_bound: Vec<bool>,
    /// Clusters opened so far in this sweep (their columns are not covered
    /// by the rows' bounds).
    pub(super) opened: usize,
    /// Rows or entries computed again because a guard or a bound failed, so far.
    pub(super) settled: usize,
}

impl Guards {
    /// For each item, the cluster its likelihood row may be screened
    /// against ([`Screen`]): its own, when a later item shares it (that
    /// item keeps it occupied until its own step, after this one); or,
    /// provisionally, its own when only earlier items share it (occupied at
    /// the item's step unless all of them left, which the step checks:
    /// `SweepScratch::settle_row`); none for a singleton. And each
    /// cluster's last member.
    pub(super) fn set(&mut self, labels: &[usize], k: usize, screen: bool) {
        let last = &mut self.last_member;
        last.clear();
        last.resize(k, usize::MAX);
        self.guard.clear();
        self.guard.resize(labels.len(), None);
        self.provisional.clear();
        self.provisional.resize(labels.len(), false);
        if !screen {
            for (i, &l) in labels.iter().enumerate().rev() {
                if last[l] == usize::MAX {
                    last[l] = i;
                }
            }
            return;
        }
        for (i, &l) in labels.iter().enumerate().rev() {
            if last[l] == usize::MAX {
                last[l] = i;
            }
            self.guard[i] = Some(l);
        }
        // a last member is guarded only provisionally, and only if not alone
        let mut first = vec![usize::MAX; k];
        for (i, &l) in labels.iter().enumerate().rev() {
            first[l] = i;
        }
        for (l, &i) in last.iter().enumerate() {
            if i != usize::MAX {
                self.provisional[i] = true;
                if first[l] == i {
                    self.guard[i] = None;
                }
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn without_the_screen_only_last_members_are_kept() {
        let mut g = Guards::default();
        g.set(&[0, 1, 0, 2, 1, 0], 3, false);
        assert_eq!(g.last_member, [5, 4, 3]);
        assert!(g.guard.iter().all(Option::is_none));
        g.set(&[0, 1, 0, 2, 1, 0], 3, true);
        assert_eq!(g.guard, [Some(0), Some(1), Some(0), None, Some(1), Some(0)]);
    }
}

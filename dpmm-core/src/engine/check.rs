//! The checking mode of the assignment engine ([`super::SweepOptions::check`]):
//! at an item's step, the weights the draw is about to use against the same
//! weights computed in full, entry by entry.
//!
//! An entry may differ from its full value only in one of three ways, each
//! with the condition under which the draw is unchanged:
//!
//! - **skipped** (`-inf`, the screen): its full weight is more than
//!   [`NEGLIGIBLE_LOG_WEIGHT`] below the largest full weight, so the draw's
//!   exponential makes it exactly `0` either way;
//! - **own entry at a lower bound** (Algorithm 2): the bound is at most the
//!   full value, and every other weight, in full, is more than
//!   [`NEGLIGIBLE_LOG_WEIGHT`] below the bound, so the own cluster is drawn
//!   whatever its exact weight;
//! - **lazy auxiliary** (Algorithm 8): its upper bound is at least the full
//!   value (the lazy draw resolves it when the draw lands within it).
//!
//! Every other entry must equal its full value to [`ROW_ENTRY_REL`].

use super::prior::LinearGaussianPrior;
use super::shared::{LikelihoodInputs, LinearShared};
use crate::dp::{NEGLIGIBLE_LOG_WEIGHT, Partition};
use crate::engine::CheckReport;
use crate::error::{DpmmError, Result};
use crate::tolerances::ROW_ENTRY_REL;

/// The weights of one step, as used and in full.
#[derive(Debug)]
pub(crate) struct StepWeights<'a> {
    /// The log weights the draw will use (existing clusters, then the new
    /// cluster or the auxiliaries).
    pub(crate) used: &'a [f64],
    /// The same weights, every entry computed in full.
    pub(crate) exact: &'a [f64],
    /// The entry holding a lower bound on the own cluster's weight, if any.
    pub(crate) own_at_bound: Option<usize>,
    /// The entries holding upper bounds (lazy auxiliaries).
    pub(crate) lazy: &'a [usize],
}

/// `ln n_{-i,k} + log N(Y_i | X_i b_k, s2_k I)` of item `i` for every
/// cluster of `part`, each entry computed alone (no screen, no references).
pub(crate) fn exact_existing<P: LinearGaussianPrior>(
    prior: &P,
    shared: &LinearShared,
    part: &Partition<P::Cluster>,
    i: usize,
    ln_count: &[f64],
) -> Result<Vec<f64>> {
    let p = shared.n_features();
    let mut buf = Vec::new();
    part.params()
        .iter()
        .enumerate()
        .map(|(k, cl)| {
            let noise = [prior.noise(cl)];
            let inputs = LikelihoodInputs::new(p, prior.beta(cl).as_slice(), &noise, &[0]);
            let mut one = [0.0];
            shared.ln_likelihood_row(&inputs, i, None, None, &mut one, &mut buf);
            Ok(ln_count[part.count(k)] + one[0])
        })
        .collect()
}

/// Check one step's weights (module docs); counts go to `report`.
pub(crate) fn check_weights(i: usize, w: &StepWeights<'_>, report: &mut CheckReport) -> Result<()> {
    let fail = |j: usize, what: &str| {
        Err(DpmmError::Numerical {
            context: format!(
                "assignment check, trajectory {i}, weight {j}: {what} (used {}, in full {})",
                w.used[j], w.exact[j]
            ),
        })
    };
    if w.used.len() != w.exact.len() {
        return Err(DpmmError::DimensionMismatch {
            trajectory: i.to_string(),
            field: "assignment check weights".into(),
            expected: w.exact.len(),
            got: w.used.len(),
        });
    }
    let max_exact = w.exact.iter().copied().fold(f64::NEG_INFINITY, f64::max);
    if max_exact.is_nan() || max_exact == f64::NEG_INFINITY {
        return fail(0, "no finite weight in full");
    }
    report.steps += 1;
    for (j, (&u, &e)) in w.used.iter().zip(w.exact).enumerate() {
        let close = (u - e).abs() <= ROW_ENTRY_REL * e.abs().max(1.0);
        if u.to_bits() == e.to_bits() || (u == e) || close {
            report.exact += 1;
        } else if w.own_at_bound == Some(j) {
            if u > e + ROW_ENTRY_REL * e.abs().max(1.0) {
                return fail(j, "the own entry's lower bound is above its value");
            }
            let dominated = w
                .exact
                .iter()
                .enumerate()
                .all(|(l, &x)| l == j || x < u - NEGLIGIBLE_LOG_WEIGHT);
            if !dominated {
                return fail(
                    j,
                    "another weight is not negligible against the own entry's bound",
                );
            }
            report.own_at_bound += 1;
        } else if w.lazy.contains(&j) {
            if u < e - ROW_ENTRY_REL * e.abs().max(1.0) {
                return fail(j, "a lazy auxiliary's upper bound is below its value");
            }
            report.lazy_bounds += 1;
        } else if u == f64::NEG_INFINITY {
            if e.is_nan() || e >= max_exact - NEGLIGIBLE_LOG_WEIGHT {
                return fail(j, "a skipped entry is not negligible");
            }
            report.skipped += 1;
        } else {
            return fail(j, "differs from its value in full");
        }
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    fn check(
        used: &[f64],
        exact: &[f64],
        own: Option<usize>,
        lazy: &[usize],
    ) -> Result<CheckReport> {
        let mut r = CheckReport::default();
        let w = StepWeights {
            used,
            exact,
            own_at_bound: own,
            lazy,
        };
        check_weights(7, &w, &mut r).map(|()| r)
    }

    #[test]
    fn each_kind_of_entry_passes_only_on_its_condition() {
        let ninf = f64::NEG_INFINITY;
        // exact entries, and a skipped one 800 nats below the largest
        let r = check(&[0.0, -1.0, ninf], &[0.0, -1.0, -800.0], None, &[]).unwrap();
        assert_eq!((r.exact, r.skipped), (2, 1));
        // a skipped entry only 700 below is not negligible
        assert!(check(&[0.0, ninf], &[0.0, -700.0], None, &[]).is_err());
        // a computed entry that differs
        assert!(check(&[0.0, -1.0], &[0.0, -1.001], None, &[]).is_err());
        // the own entry at a bound: below its value, every other weight 750 below the bound
        let r = check(&[-5.0, ninf, -900.0], &[-2.0, -760.0, -900.0], Some(0), &[]).unwrap();
        assert_eq!(r.own_at_bound, 1);
        // ... but not if a weight (here one opened mid-sweep) competes with it
        assert!(check(&[-5.0, -6.0], &[-2.0, -6.0], Some(0), &[]).is_err());
        // ... nor a bound above the value
        assert!(check(&[-1.0, ninf], &[-2.0, -900.0], Some(0), &[]).is_err());
        // lazy auxiliaries: upper bounds only
        let r = check(&[0.0, -11.0], &[0.0, -15.0], None, &[1]).unwrap();
        assert_eq!(r.lazy_bounds, 1);
        assert!(check(&[0.0, -16.0], &[0.0, -15.0], None, &[1]).is_err());
        // NaN in full is an error, not a pass
        assert!(check(&[0.0, 0.0], &[0.0, f64::NAN], None, &[]).is_err());
        assert!(check(&[ninf], &[ninf], None, &[]).is_err());
    }
}

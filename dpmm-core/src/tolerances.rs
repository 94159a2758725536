//! The numerical tolerances and margins of the assignment engine, in one
//! place, each with the reason for its value (statrs keeps its `prec.rs`
//! the same way).
//!
//! Two kinds live here. **Margins** decide what the accelerations may skip
//! without changing a draw; they are tied by compile-time assertions to the
//! arithmetic they rely on. **Slacks** inflate a bound so that rounding in
//! the value it bounds can never put the value on the wrong side.

/// Below this, the draw's exponential (`exp_nonpos`, used by
/// [`crate::dp::sample_log_weights_in_place`] and its lazy variant) returns
/// exactly `0` (and so does [`crate::dp::sample_log_weights`]):
/// `exp(-708) = 3.3e-308` is just above the smallest normal double, and the
/// kernel returns `0` below it rather than a subnormal.
pub const EXP_UNDERFLOW: f64 = -708.0;

/// A log weight this far (nats) below another weight of the same draw has
/// probability exactly `0` after the draw's exponential, so it may be left
/// unevaluated (`-inf`). 750 leaves 42 nats above [`EXP_UNDERFLOW`] for the
/// count term `ln n` (at most `ln 10^18`) that the screens fold in.
///
/// ```
/// use rand::SeedableRng;
/// let rng = || rand::rngs::StdRng::seed_from_u64(9);
/// let mut w = [0.0, -dpmm_core::dp::NEGLIGIBLE_LOG_WEIGHT, 0.5];
/// let a = dpmm_core::dp::sample_log_weights(&w, &mut rng()).unwrap();
/// w[1] = f64::NEG_INFINITY;
/// let b = dpmm_core::dp::sample_log_weights(&w, &mut rng()).unwrap();
/// assert_eq!(a, b);
/// ```
pub const NEGLIGIBLE_LOG_WEIGHT: f64 = 750.0;
const _: () = assert!(NEGLIGIBLE_LOG_WEIGHT > -EXP_UNDERFLOW);

/// How far (nats) below an occupied cluster's log-likelihood an auxiliary's
/// upper bound must be for its marginal to be left lazy: the lazy draw then
/// resolves it with probability about `m_aux e^-10 = 1e-4` per item, so
/// almost no marginal is computed, and the draw is exact either way
/// ([`crate::dp::sample_log_weights_lazy`]).
pub const LAZY_MARGIN: f64 = 10.0;

/// Relative slack of the stored norms, shifts and bounds of the references
/// across sweeps: rounding of a sum of `p` squares is about `p u` relative
/// (`u = 1.1e-16`), so `1e-9` covers `p` up to `10^6`.
pub const REFS_REL: f64 = 1e-9;

/// Slack of a product `R b` in the references, relative to `||R||_F ||b||`:
/// its error is at most `p u ||R||_F ||b||`, so `1e-12` covers `p` up to
/// about `10^4`.
pub const REFS_ABS: f64 = 1e-12;

/// Relative slack of the integrated marginals' upper bounds
/// (`sparse::batch::ln_marginal_bounds`): far above their rounding, about
/// `r p` units in the last place.
pub const MARGINAL_BOUND_SLACK: f64 = 1e-6;

/// Inflation of the operator-norm bounds `||R_i||_2 <= sqrt(l_max + 1e-12
/// tr)` and `||R_i||_F`: a backward-stable symmetric eigensolver is off by a
/// small multiple of `1e-16 ||R R'||_2`.
pub const NORM_BOUND_SLACK: f64 = 1e-12;

/// Checking mode ([`crate::sparse::SweepOptions::check`]): how far,
/// relative to `max(1, |value|)`, an entry the accelerated row computed may
/// differ from the same entry computed alone. The two paths differ in the
/// order of their sums (the packed statistics against the tiles of `R_i`):
/// a few hundred ulps of the residual `Y'Y`, relative `1e-13` or so at the
/// scales met; `1e-9` leaves room for residuals cancelling against `Y'Y`.
pub const ROW_ENTRY_REL: f64 = 1e-9;

/// [`crate::sparse::LinearShared::check_items`]: relative agreement of
/// `sum_i (n_i + Y_i'Y_i)` with the statistics the factors were built from
/// (the same sum in the same order agrees exactly; `1e-9` allows a copy made
/// through another summation order).
pub const FINGERPRINT_REL: f64 = 1e-9;

#[cfg(test)]
mod tests {
    use super::*;
    use crate::numeric::exp_nonpos;

    #[test]
    fn the_underflows_are_where_the_margins_say() {
        assert_eq!(exp_nonpos(EXP_UNDERFLOW - 1e-9), 0.0);
        assert!(exp_nonpos(EXP_UNDERFLOW) > 0.0);
        assert_eq!(exp_nonpos(-NEGLIGIBLE_LOG_WEIGHT), 0.0);
        assert_eq!((-NEGLIGIBLE_LOG_WEIGHT).exp(), 0.0);
    }
}

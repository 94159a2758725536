//! The allocation of the members of `S` to the two sides of a proposed
//! split (module docs of `sparse::split_merge`, step 3): one loop serves the
//! sequential allocation (Dahl 2003: every member starts on neither side)
//! and the restricted Gibbs scan (Jain & Neal 2004: every member starts on
//! a side and is reallocated given the others). Either way member `k` joins
//! side `a` with probability proportional to
//! `n_{a,-k} m(Y_{a,-k} + Y_k | t_a) / m(Y_{a,-k} | t_a)`, `n_{a,-k}` and
//! `Y_{a,-k}` the side without `k`, and the returned `ln q` is the sum of
//! the log probabilities of the choices made (or forced).

use super::super::gauss::GaussFactor;
use crate::data::SuffStats;
use crate::error::Result;
use rand::{Rng, RngExt};

/// One side of a proposed split: its members' statistics, size and marginal
/// under the side's allocation scales.
pub(super) struct Side {
    pub(super) n: usize,
    pub(super) stats: SuffStats,
    pub(super) ln_m: f64,
}

/// `log(exp(a) + exp(b))`.
pub(super) fn log_add(a: f64, b: f64) -> f64 {
    let m = a.max(b);
    if m == f64::NEG_INFINITY {
        return m;
    }
    m + ((a - m).exp() + (b - m).exp()).ln()
}

/// Whether side `a` is chosen and the log probability of the choice, from
/// the two log weights (`forced`: the choice to score instead of drawing).
fn choose<R: Rng + ?Sized>(w_a: f64, w_b: f64, forced: Option<bool>, rng: &mut R) -> (bool, f64) {
    let ln_pa = -log_add(0.0, w_b - w_a);
    let ln_pb = -log_add(0.0, w_a - w_b);
    let to_a = forced.unwrap_or_else(|| rng.random::<f64>().ln() < ln_pa);
    (to_a, if to_a { ln_pa } else { ln_pb })
}

/// The allocation machinery of one move: the members' statistics, the two
/// sides' allocation scales and the buffers.
pub(super) struct Allocator<'a> {
    pub(super) stats: &'a [SuffStats],
    pub(super) sigma2: f64,
    pub(super) ta: &'a [f64],
    pub(super) tb: &'a [f64],
    pub(super) factor: GaussFactor,
    trial_a: SuffStats,
    trial_b: SuffStats,
}

/// A side's weight terms for member `k`: `(n without k, ln m without k, ln m
/// with k)`; the side's trial statistics become the other of the two.
struct Probe {
    n_without: usize,
    lm_without: f64,
    lm_with: f64,
}

impl<'a> Allocator<'a> {
    pub(super) fn new(stats: &'a [SuffStats], sigma2: f64, ta: &'a [f64], tb: &'a [f64]) -> Self {
        let p = stats.first().map_or(0, SuffStats::p);
        Self {
            stats,
            sigma2,
            ta,
            tb,
            factor: GaussFactor::new(p),
            trial_a: SuffStats::zeros(p),
            trial_b: SuffStats::zeros(p),
        }
    }

    /// `ln m(Y | t)` (MATH.md section 6) for statistics `s`.
    pub(super) fn ln_m(
        factor: &mut GaussFactor,
        s: &SuffStats,
        t: &[f64],
        sigma2: f64,
    ) -> Result<f64> {
        factor.factor(s, t)?;
        Ok(factor.ln_marginal(s, sigma2))
    }

    /// A side holding only its anchor.
    pub(super) fn anchor(&mut self, k: usize, side_a: bool) -> Result<Side> {
        let stats = self.stats[k].clone();
        let t = if side_a { self.ta } else { self.tb };
        let ln_m = Self::ln_m(&mut self.factor, &stats, t, self.sigma2)?;
        Ok(Side { n: 1, stats, ln_m })
    }

    fn probe(&mut self, side: &Side, k: usize, holds: bool, side_a: bool) -> Result<Probe> {
        let (trial, t) = if side_a {
            (&mut self.trial_a, self.ta)
        } else {
            (&mut self.trial_b, self.tb)
        };
        trial.clone_from(&side.stats);
        if holds {
            trial.subtract(&self.stats[k]);
        } else {
            trial.add(&self.stats[k]);
        }
        let lm = Self::ln_m(&mut self.factor, trial, t, self.sigma2)?;
        Ok(if holds {
            Probe {
                n_without: side.n - 1,
                lm_without: lm,
                lm_with: side.ln_m,
            }
        } else {
            Probe {
                n_without: side.n,
                lm_without: side.ln_m,
                lm_with: lm,
            }
        })
    }

    /// One pass over `order`: `side[pos]` is `Some(true)` if member
    /// `order[pos]` is on side `a`, `Some(false)` on side `b`, `None` not yet
    /// allocated (a sequential allocation). Every member is (re)allocated in
    /// turn; `forced[pos]` (if given) is the choice to score. Returns `ln q`.
    pub(super) fn scan<R: Rng + ?Sized>(
        &mut self,
        order: &[usize],
        side: &mut [Option<bool>],
        a: &mut Side,
        b: &mut Side,
        forced: Option<&[bool]>,
        rng: &mut R,
    ) -> Result<f64> {
        let mut ln_q = 0.0;
        for (pos, &k) in order.iter().enumerate() {
            let cur = side[pos];
            let pa = self.probe(a, k, cur == Some(true), true)?;
            let pb = self.probe(b, k, cur == Some(false), false)?;
            let w_a = (pa.n_without as f64).ln() + pa.lm_with - pa.lm_without;
            let w_b = (pb.n_without as f64).ln() + pb.lm_with - pb.lm_without;
            let (to_a, lp) = choose(w_a, w_b, forced.map(|f| f[pos]), rng);
            ln_q += lp;
            if cur == Some(to_a) {
                continue;
            }
            // the side k joins takes its "with" trial; the side it leaves (if
            // any) its "without" trial
            let (gain, gp, gain_trial, lose, lp_, lose_trial) = if to_a {
                (
                    &mut *a,
                    pa,
                    &mut self.trial_a,
                    &mut *b,
                    pb,
                    &mut self.trial_b,
                )
            } else {
                (
                    &mut *b,
                    pb,
                    &mut self.trial_b,
                    &mut *a,
                    pa,
                    &mut self.trial_a,
                )
            };
            std::mem::swap(&mut gain.stats, gain_trial);
            gain.ln_m = gp.lm_with;
            gain.n += 1;
            if cur.is_some() {
                std::mem::swap(&mut lose.stats, lose_trial);
                lose.ln_m = lp_.lm_without;
                lose.n -= 1;
            }
            side[pos] = Some(to_a);
        }
        Ok(ln_q)
    }
}

//! Exact, order-independent sums of per-trajectory sufficient statistics:
//! each entry of `(X'X upper triangle, X'Y, Y'Y)` is encoded once, at load
//! time, as an integer multiple of a power of two (one exponent per block,
//! from the data set's largest magnitude), so a cluster's statistics are
//! integer sums, and integer addition is associative: any split of the
//! trajectories over shards or ranks, in any reduction order, gives the same
//! bits.
//!
//! Resolution: a block whose largest entry is `M` is encoded on the grid
//! `2^(e_M - GRID_BITS)` (`e_M = ceil(log2 M)`), i.e. `2^-100` relative to
//! `M`: 47 binary orders finer than the unit in the last place of `M`. Entries
//! smaller than the grid step are rounded to it (in practice never: it would
//! take an entry 10^-30 times the block's largest). The decoded sum is the
//! exact sum of the encoded values, rounded once to `f64`, so it is at least
//! as accurate as a plain floating-point sum.
//!
//! Transport ([`Limbs`]): each 128-bit integer is split into three signed
//! 64-bit limbs of 36, 36 and the remaining high bits; limbs are summed with
//! plain 64-bit integer addition (an MPI `SUM` on `i64`), which cannot
//! overflow for fewer than `2^27` trajectories, and recombined afterwards.

use crate::data::SuffStats;
use crate::error::{DpmmError, Result};

/// Bits of the grid below a block's largest magnitude.
const GRID_BITS: i32 = 100;
/// Width of the two low limbs.
const LIMB_BITS: u32 = 36;
const LIMB_MASK: i128 = (1i128 << LIMB_BITS) - 1;
/// Limbs per encoded entry.
pub const LIMBS: usize = 3;
/// Most trajectories whose limbs can be summed without overflow.
pub const MAX_ITEMS: usize = 1 << 27;

/// `x * 2^e`, exact unless the result under- or overflows.
fn ldexp(mut x: f64, mut e: i32) -> f64 {
    while e > 1000 {
        x *= 2f64.powi(1000);
        e -= 1000;
    }
    while e < -1000 {
        x *= 2f64.powi(-1000);
        e += 1000;
    }
    x * 2f64.powi(e)
}

/// The grid exponents of one data set, and the layout of an encoded entry
/// vector: `p (p + 1) / 2` upper-triangle entries of `X'X` (column by
/// column), then `p` of `X'Y`, then `Y'Y`.
#[derive(Debug, Clone, PartialEq)]
pub struct FixedScale {
    p: usize,
    /// Scale exponents of the `X'X`, `X'Y` and `Y'Y` blocks.
    exps: [i32; 3],
}

impl FixedScale {
    /// The scale of a data set's statistics: each block's exponent from its
    /// largest magnitude (the same on every rank: in a distributed run it
    /// is the maximum over all ranks, [`FixedScale::from_max`]).
    ///
    /// ```
    /// use dpmm_core::data::SuffStats;
    /// use dpmm_core::slice::fixed::FixedScale;
    /// let mut s = SuffStats::zeros(2);
    /// s.xtx[(0, 0)] = 3.0;
    /// s.xty[1] = -0.25;
    /// s.yty = 1.0 / 3.0;
    /// let scale = FixedScale::new(std::slice::from_ref(&s)).unwrap();
    /// let mut acc = vec![0i128; scale.len()];
    /// scale.add(&scale.encode(&s).unwrap(), &mut acc);
    /// scale.add(&scale.encode(&s).unwrap(), &mut acc);
    /// let total = scale.decode(&acc, 2 * s.n);
    /// assert_eq!(total.xtx[(0, 0)], 6.0);
    /// assert_eq!(total.yty, 2.0 / 3.0);
    /// ```
    pub fn new(stats: &[SuffStats]) -> Result<Self> {
        let p = stats.first().map_or(0, SuffStats::p);
        Ok(Self::from_max(p, Self::block_max(stats)))
    }

    /// The largest magnitude of each block over `stats` (what a distributed
    /// run reduces with `MAX` once, at load time).
    #[must_use]
    pub fn block_max(stats: &[SuffStats]) -> [f64; 3] {
        let mut max = [0.0f64; 3];
        for s in stats {
            max[0] = s.xtx.iter().fold(max[0], |a, &x| a.max(x.abs()));
            max[1] = s.xty.iter().fold(max[1], |a, &x| a.max(x.abs()));
            max[2] = max[2].max(s.yty.abs());
        }
        max
    }

    /// The scale for `p` features and these block maxima.
    #[must_use]
    pub fn from_max(p: usize, max: [f64; 3]) -> Self {
        let exps = max.map(|m| {
            if m > 0.0 && m.is_finite() {
                GRID_BITS - (m.log2().ceil() as i32)
            } else {
                0
            }
        });
        Self { p, exps }
    }

    /// Entries of an encoded statistic.
    #[must_use]
    pub fn len(&self) -> usize {
        self.p * (self.p + 1) / 2 + self.p + 1
    }

    /// Whether an encoded statistic has no entries (never: `Y'Y` is one).
    #[must_use]
    pub fn is_empty(&self) -> bool {
        false
    }

    fn block(&self, idx: usize) -> usize {
        let tri = self.p * (self.p + 1) / 2;
        if idx < tri {
            0
        } else if idx < tri + self.p {
            1
        } else {
            2
        }
    }

    /// One trajectory's statistics on the grid. Errors on a non-finite entry
    /// or one beyond the grid's range (larger than the block maximum the
    /// scale was built from).
    pub fn encode(&self, s: &SuffStats) -> Result<Vec<i128>> {
        let mut out = Vec::with_capacity(self.len());
        let mut push = |x: f64, e: i32| -> Result<()> {
            let v = ldexp(x, e).round();
            if !v.is_finite() || v.abs() >= 2f64.powi(GRID_BITS + 1) {
                return Err(DpmmError::Numerical {
                    context: format!("slice sampler: statistic {x} outside the fixed-point grid"),
                });
            }
            out.push(v as i128);
            Ok(())
        };
        for l in 0..self.p {
            for j in 0..=l {
                push(s.xtx[(j, l)], self.exps[0])?;
            }
        }
        for &x in s.xty.iter() {
            push(x, self.exps[1])?;
        }
        push(s.yty, self.exps[2])?;
        Ok(out)
    }

    /// `acc += q` (exact; no allocation).
    pub fn add(&self, q: &[i128], acc: &mut [i128]) {
        for (a, &x) in acc.iter_mut().zip(q) {
            *a += x;
        }
    }

    /// The statistics of an integer sum of encoded entries (`n` rows),
    /// rounded once to `f64`.
    #[must_use]
    pub fn decode(&self, acc: &[i128], n: usize) -> SuffStats {
        let mut s = SuffStats::zeros(self.p);
        self.decode_into(acc, n, &mut s);
        s
    }

    /// [`FixedScale::decode`] into `out` (no allocation).
    pub fn decode_into(&self, acc: &[i128], n: usize, out: &mut SuffStats) {
        let p = self.p;
        let val = |idx: usize| ldexp(acc[idx] as f64, -self.exps[self.block(idx)]);
        let mut idx = 0;
        for l in 0..p {
            for j in 0..=l {
                let v = val(idx);
                out.xtx[(j, l)] = v;
                out.xtx[(l, j)] = v;
                idx += 1;
            }
        }
        for j in 0..p {
            out.xty[j] = val(idx);
            idx += 1;
        }
        out.yty = val(idx);
        out.n = n;
    }
}

/// Splitting 128-bit integers into 64-bit limbs whose sums are exact.
pub struct Limbs;

impl Limbs {
    /// Write `q`'s limbs into `out[..LIMBS]`.
    pub fn split(q: i128, out: &mut [i64]) {
        out[0] = (q & LIMB_MASK) as i64;
        out[1] = ((q >> LIMB_BITS) & LIMB_MASK) as i64;
        out[2] = (q >> (2 * LIMB_BITS)) as i64;
    }

    /// The integer whose limbs (possibly sums of limbs) are `l[..LIMBS]`.
    #[must_use]
    pub fn join(l: &[i64]) -> i128 {
        i128::from(l[0]) + (i128::from(l[1]) << LIMB_BITS) + (i128::from(l[2]) << (2 * LIMB_BITS))
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use nalgebra::{DMatrix, DVector};
    use rand::{Rng, RngExt, SeedableRng};

    fn random_stats(rng: &mut impl Rng, p: usize) -> SuffStats {
        let x = DMatrix::from_fn(7, p, |_, _| rng.random::<f64>() * 4.0 - 2.0);
        let y = DVector::from_fn(7, |_, _| rng.random::<f64>() * 10.0 - 5.0);
        SuffStats {
            xtx: x.transpose() * &x,
            xty: x.transpose() * &y,
            yty: y.dot(&y),
            n: 7,
        }
    }

    /// Sums in any grouping give the same bits, and agree with a plain
    /// floating-point sum to round-off.
    #[test]
    fn sums_do_not_depend_on_grouping() {
        let mut rng = rand::rngs::StdRng::seed_from_u64(5);
        let stats: Vec<_> = (0..300).map(|_| random_stats(&mut rng, 4)).collect();
        let scale = FixedScale::new(&stats).unwrap();
        let q: Vec<_> = stats.iter().map(|s| scale.encode(s).unwrap()).collect();
        let total = |groups: &[std::ops::Range<usize>]| {
            // per group: limbs; then limbs summed across groups
            let mut limbs = vec![0i64; scale.len() * LIMBS];
            for g in groups {
                let mut acc = vec![0i128; scale.len()];
                for qi in &q[g.clone()] {
                    scale.add(qi, &mut acc);
                }
                let mut l = [0i64; LIMBS];
                for (e, &a) in acc.iter().enumerate() {
                    Limbs::split(a, &mut l);
                    for (t, &x) in limbs[e * LIMBS..(e + 1) * LIMBS].iter_mut().zip(&l) {
                        *t += x;
                    }
                }
            }
            let acc: Vec<i128> = limbs.chunks(LIMBS).map(Limbs::join).collect();
            scale.decode(&acc, 300 * 7)
        };
        let whole = std::iter::once(0..300).collect::<Vec<_>>();
        let one = total(&whole);
        let three = total(&[0..17, 17..200, 200..300]);
        let many: Vec<_> = (0..300).map(|i| i..i + 1).collect();
        assert_eq!(one, three);
        assert_eq!(one, total(&many));
        let mut plain = SuffStats::zeros(4);
        for s in &stats {
            plain.add(s);
        }
        let err = (&one.xtx - &plain.xtx).amax() + (&one.xty - &plain.xty).amax();
        assert!(err < 1e-10, "{err}");
        assert!((one.yty - plain.yty).abs() < 1e-9 * plain.yty);
    }

    #[test]
    fn limbs_round_trip_negative_values() {
        let mut l = [0i64; LIMBS];
        for q in [0i128, -1, 1 << 90, -(1 << 100) + 12345, (1 << 100) - 1] {
            Limbs::split(q, &mut l);
            assert_eq!(Limbs::join(&l), q);
        }
    }

    #[test]
    fn out_of_range_entries_are_errors() {
        let s = SuffStats::zeros(1);
        let scale = FixedScale::from_max(1, [1.0, 1.0, 1.0]);
        let mut big = s.clone();
        big.yty = 1e10;
        assert!(scale.encode(&big).is_err());
        big.yty = f64::NAN;
        assert!(scale.encode(&big).is_err());
        assert!(scale.encode(&s).is_ok());
    }
}

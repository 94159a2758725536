//! The two collective operations of a sharded sweep, as a trait: one
//! all-reduce of the per-component sums (integer `SUM` on the counts and
//! the statistics' limbs, `MIN` on the next sweep's slice minima) and one
//! broadcast of the global state from rank 0. [`Serial`] is the in-process
//! implementation (one rank: both are no-ops, since the shards of one
//! process are combined by [`Sums::merge`] first); the `mpi` feature of
//! `dpmm-cli` implements it over MPI.

use crate::error::Result;

/// The per-component sums one rank contributes to a sweep's reduction:
/// `ints` (per component: trajectory count, row count, then the limbs of the
/// encoded statistics, [`super::fixed`]) summed, and `mins` (per component:
/// the smallest next-sweep slice uniform of its members) minimised.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct Sums {
    /// Summed entries.
    pub ints: Vec<i64>,
    /// Minimised entries.
    pub mins: Vec<f64>,
}

impl Sums {
    /// Zeros for `k` components of `width` integers each (minima `+inf`).
    pub fn reset(&mut self, k: usize, width: usize) {
        self.ints.clear();
        self.ints.resize(k * width, 0);
        self.mins.clear();
        self.mins.resize(k, f64::INFINITY);
    }

    /// Combine another shard's sums into these (exact and associative:
    /// integer addition and `min`).
    ///
    /// ```
    /// use dpmm_core::slice::reduce::Sums;
    /// let mut a = Sums { ints: vec![1, 2], mins: vec![0.5] };
    /// a.merge(&Sums { ints: vec![3, -2], mins: vec![0.25] });
    /// assert_eq!(a, Sums { ints: vec![4, 0], mins: vec![0.25] });
    /// ```
    pub fn merge(&mut self, other: &Sums) {
        for (a, &b) in self.ints.iter_mut().zip(&other.ints) {
            *a += b;
        }
        for (a, &b) in self.mins.iter_mut().zip(&other.mins) {
            *a = a.min(b);
        }
    }
}

/// The collective operations a sharded sweep needs. Every rank calls them
/// in the same order with buffers of the same length.
pub trait Communicator {
    /// Whether this rank draws the global parameters (rank 0).
    fn is_root(&self) -> bool;
    /// Replace `sums` by the combination over all ranks ([`Sums::merge`]).
    fn all_reduce(&self, sums: &mut Sums) -> Result<()>;
    /// Replace `buf` by rank 0's; its length is first broadcast, so other
    /// ranks may pass any buffer.
    fn broadcast(&self, buf: &mut Vec<f64>) -> Result<()>;
}

/// One process, one rank: the local sums are the total.
#[derive(Debug, Clone, Copy, Default)]
pub struct Serial;

impl Communicator for Serial {
    fn is_root(&self) -> bool {
        true
    }
    fn all_reduce(&self, _sums: &mut Sums) -> Result<()> {
        Ok(())
    }
    fn broadcast(&self, _buf: &mut Vec<f64>) -> Result<()> {
        Ok(())
    }
}

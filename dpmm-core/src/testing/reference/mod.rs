//! The test oracle of the assignment engine: Neal's (2000) Algorithms 2 and 8
//! as short textbook loops over a [`Component`] (the likelihood of an item
//! under one cluster) with [`CollapsedNew`] (Algorithm 2: a closed-form
//! marginal `q0_i`) or [`AuxiliaryNew`] (Algorithm 8: auxiliary components
//! drawn from the prior, possibly partly collapsed).
//!
//! Production samplers never call these: they run
//! [`crate::engine::assignment_sweep`], whose accelerations are compared with
//! its own reference mode ([`crate::engine::SweepOptions::reference`]). These
//! loops serve a different purpose: they are short enough to verify by
//! reading, they accept any component (conjugate or not, with no
//! linear-Gaussian structure), and the partition-enumeration tests check them
//! against the exact posterior, so a user writing a new component can test it
//! here before writing a fast kernel.
//!
//! Reference: R. M. Neal (2000), "Markov chain sampling methods for Dirichlet
//! process mixture models", JCGS 9(2):249-265.

pub mod component;
pub mod kernels;

pub use component::{AuxiliaryNew, CollapsedNew, Component};
pub use kernels::{KernelScratch, algorithm2_sweep, algorithm8_sweep};

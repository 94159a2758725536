//! The paper's comparison methods: sparse EM, TRC, k-means on raw trajectories.
//!
//! SKELETON: to be written by the module owner.

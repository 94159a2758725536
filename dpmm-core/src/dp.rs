//! The DP partition and the assignment kernels (Neal 2000, Algorithms 2 and 8).
//!
//! SKELETON: to be written by the module owner.

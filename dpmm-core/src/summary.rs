//! Summaries of draws: co-clustering, posterior of K, point clustering, ARI,
//! test RMSE, coefficient recovery, reconstruction, R-hat and ESS.
//!
//! SKELETON: to be written by the module owner.

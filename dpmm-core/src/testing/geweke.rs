//! SKELETON: to be written by the owner of chain/summary (whole-sampler tests).

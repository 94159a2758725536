//! PNG plots of a fit, drawn with `dpmm-plot`: the co-clustering heatmap
//! ordered by the point clustering, the histogram of K, trace plots of
//! K / sigma2 / lambda2 / log joint, and for 2-D trajectory input the
//! reconstructed trajectories of each behavior over the data (paper Fig. 7e).
//!
//! NOTE: `dpmm-plot` was still empty on main when this was written; until it
//! lands, `dpmm fit` warns that the plots are not available and writes the
//! other files.

use crate::fit::output::{Draws, Finish};

/// Draw every plot; returns warnings (a failed plot never fails the run).
pub fn draw_all(f: &Finish<'_>, draws: &Draws, cocl: &[f64], point: &[usize]) -> Vec<String> {
    let _ = (f, draws, cocl, point);
    vec!["plots are not available yet in this build (dpmm-plot has not landed)".into()]
}

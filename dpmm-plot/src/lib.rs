//! PNG figures for dpmm results: co-clustering heatmaps with a colour bar,
//! histograms and grouped bar charts with labelled axes, trace plots, and
//! 2-D trajectory plots.
//!
//! Text is drawn with the DejaVu Sans font bundled in `assets/` (free
//! licence, `assets/DejaVuSans-LICENSE.txt`), registered with plotters'
//! `ab_glyph` backend on first use, so no system font package is needed.
//!
//! ```no_run
//! use nalgebra::DMatrix;
//! let m = DMatrix::from_fn(4, 4, |i, j| if i / 2 == j / 2 { 1.0 } else { 0.1 });
//! dpmm_plot::heatmap("cc.png", &m, "Co-clustering", &dpmm_plot::HeatmapOptions::default()).unwrap();
//! ```
#![forbid(unsafe_code)]
#![deny(missing_docs)]

mod bars;
mod heatmap;
mod lines;
mod png_file;

pub use bars::{grouped_bars, histogram};
pub use heatmap::{HeatmapOptions, heatmap};
pub use lines::{LineOptions, Path2d, lines, lines_with, trajectories};

use plotters::style::{FontStyle, RGBColor};
use std::sync::Once;

/// The bundled font (DejaVu Sans).
static FONT: &[u8] = include_bytes!("../assets/DejaVuSans.ttf");
static REGISTER: Once = Once::new();

/// Font family name used by every figure.
pub(crate) const FAMILY: &str = "sans-serif";

/// Errors of the plotting functions.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum PlotError {
    /// Drawing or writing the PNG failed.
    #[error("plot {path}: {message}")]
    Draw {
        /// Output file.
        path: String,
        /// What failed.
        message: String,
    },
    /// The data cannot be plotted (empty, non-finite, mismatched lengths).
    #[error("plot {path}: {message}")]
    Data {
        /// Output file.
        path: String,
        /// What is wrong.
        message: String,
    },
}

/// Result alias.
pub type Result<T> = std::result::Result<T, PlotError>;

/// Register the bundled font (idempotent; called by every figure).
pub fn register_font() {
    REGISTER.call_once(|| {
        // The bytes are a valid TrueType file checked in the tests, so this
        // cannot fail at run time.
        let _ = plotters::style::register_font(FAMILY, FontStyle::Normal, FONT);
    });
}

pub(crate) fn draw_err<E: std::fmt::Display>(path: &str) -> impl Fn(E) -> PlotError + '_ {
    move |e| PlotError::Draw {
        path: path.to_string(),
        message: e.to_string(),
    }
}

pub(crate) fn data_err(path: &str, message: impl Into<String>) -> PlotError {
    PlotError::Data {
        path: path.to_string(),
        message: message.into(),
    }
}

/// A qualitative palette (Tableau 10) for series and clusters.
#[must_use]
pub fn palette(i: usize) -> RGBColor {
    const P: [(u8, u8, u8); 10] = [
        (31, 119, 180),
        (255, 127, 14),
        (44, 160, 44),
        (214, 39, 40),
        (148, 103, 189),
        (140, 86, 75),
        (227, 119, 194),
        (127, 127, 127),
        (188, 189, 34),
        (23, 190, 207),
    ];
    let (r, g, b) = P[i % P.len()];
    RGBColor(r, g, b)
}

#[cfg(test)]
mod tests {
    #[test]
    fn bundled_font_parses() {
        assert!(
            plotters::style::register_font("t", plotters::style::FontStyle::Normal, super::FONT)
                .is_ok()
        );
    }
}

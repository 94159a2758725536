//! Heatmap of a matrix (co-clustering / correspondence matrices, paper
//! Figs. 3 and 5) with a colour bar.

use crate::{FAMILY, Result, data_err, draw_err, register_font};
use nalgebra::DMatrix;
use plotters::prelude::*;
use plotters::style::colors::colormaps::ViridisRGB;

/// Options of [`heatmap`].
#[derive(Debug, Clone, PartialEq)]
pub struct HeatmapOptions {
    /// Colour scale lower end (default 0).
    pub vmin: f64,
    /// Colour scale upper end (default 1).
    pub vmax: f64,
    /// Optional true group of each row/column: white lines are drawn between
    /// consecutive groups (rows are expected sorted by group).
    pub groups: Option<Vec<usize>>,
    /// Image size in pixels.
    pub size: (u32, u32),
    /// Axis description.
    pub axis_label: String,
}

impl Default for HeatmapOptions {
    fn default() -> Self {
        Self {
            vmin: 0.0,
            vmax: 1.0,
            groups: None,
            size: (640, 560),
            axis_label: "trajectory".into(),
        }
    }
}

/// Draw `matrix` as a heatmap (row 0 at the top, viridis colours from
/// `vmin` to `vmax`) with a colour bar on the right, into the PNG `path`.
pub fn heatmap(
    path: &str,
    matrix: &DMatrix<f64>,
    title: &str,
    opts: &HeatmapOptions,
) -> Result<()> {
    register_font();
    let (nr, nc) = matrix.shape();
    if nr == 0 || nc == 0 {
        return Err(data_err(path, "empty matrix"));
    }
    if matrix.iter().any(|v| !v.is_finite()) {
        return Err(data_err(path, "matrix has a non-finite value"));
    }
    if opts.vmax.partial_cmp(&opts.vmin) != Some(std::cmp::Ordering::Greater) {
        return Err(data_err(path, "vmax must exceed vmin"));
    }
    let e = draw_err(path);
    crate::png_file::render_png(path, opts.size, |root| {
        root.fill(&WHITE).map_err(&e)?;
        let (main, bar) = root.split_horizontally(opts.size.0.saturating_sub(110));
        let mut chart = ChartBuilder::on(&main)
            .caption(title, (FAMILY, 20))
            .margin(10)
            .x_label_area_size(40)
            .y_label_area_size(50)
            .build_cartesian_2d(0f64..nc as f64, 0f64..nr as f64)
            .map_err(&e)?;
        let y_fmt = |y: &f64| format!("{}", (nr as f64 - y).round() as i64);
        chart
            .configure_mesh()
            .disable_mesh()
            .x_desc(opts.axis_label.as_str())
            .y_desc(opts.axis_label.as_str())
            .y_label_formatter(&y_fmt)
            .x_label_formatter(&|x| format!("{}", x.round() as i64))
            .label_style((FAMILY, 13))
            .draw()
            .map_err(&e)?;
        let (lo, hi) = (opts.vmin, opts.vmax);
        chart
            .draw_series((0..nr).flat_map(|i| {
                (0..nc).map(move |j| {
                    let v = matrix[(i, j)].clamp(lo, hi);
                    let y = (nr - 1 - i) as f64;
                    Rectangle::new(
                        [(j as f64, y), (j as f64 + 1.0, y + 1.0)],
                        ViridisRGB::get_color_normalized(v, lo, hi).filled(),
                    )
                })
            }))
            .map_err(&e)?;
        if let Some(groups) = &opts.groups {
            for k in 1..groups.len().min(nr) {
                if groups[k] != groups[k - 1] {
                    let b = k as f64;
                    let line = [(b, 0.0), (b, nr as f64)];
                    chart
                        .draw_series(LineSeries::new(line, WHITE.stroke_width(1)))
                        .map_err(&e)?;
                    let yb = (nr - k) as f64;
                    let line = [(0.0, yb), (nc as f64, yb)];
                    chart
                        .draw_series(LineSeries::new(line, WHITE.stroke_width(1)))
                        .map_err(&e)?;
                }
            }
        }
        // Colour bar.
        let mut cb = ChartBuilder::on(&bar)
            .margin_top(40)
            .margin_bottom(50)
            .margin_right(10)
            .y_label_area_size(50)
            .build_cartesian_2d(0f64..1.0, lo..hi)
            .map_err(&e)?;
        cb.configure_mesh()
            .disable_mesh()
            .disable_x_axis()
            .y_labels(6)
            .label_style((FAMILY, 13))
            .draw()
            .map_err(&e)?;
        let steps = 100;
        cb.draw_series((0..steps).map(|s| {
            let a = lo + (hi - lo) * s as f64 / steps as f64;
            let b = lo + (hi - lo) * (s + 1) as f64 / steps as f64;
            Rectangle::new(
                [(0.0, a), (1.0, b)],
                ViridisRGB::get_color_normalized(0.5 * (a + b), lo, hi).filled(),
            )
        }))
        .map_err(&e)?;
        root.present().map_err(&e)?;
        Ok(())
    })
}

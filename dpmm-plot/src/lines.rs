//! Line plots: trace plots of scalar draws, and 2-D trajectories coloured by
//! group (paper Figs. 2 and 7e).

use crate::{FAMILY, Result, data_err, draw_err, palette, register_font};
use plotters::prelude::*;

/// Largest magnitude a plotted value may have: beyond it the padded axis
/// range (and plotters' tick search) would overflow to infinity and never end.
const MAX_MAGNITUDE: f64 = 1e300;

/// The padded axis range of `values`, or an error when they are too large
/// to draw.
fn range(path: &str, values: impl Iterator<Item = f64>) -> Result<(f64, f64)> {
    let (mut lo, mut hi) = (f64::INFINITY, f64::NEG_INFINITY);
    for v in values {
        lo = lo.min(v);
        hi = hi.max(v);
    }
    if lo.abs() > MAX_MAGNITUDE || hi.abs() > MAX_MAGNITUDE {
        return Err(data_err(
            path,
            format!(
                "values up to {:e} are too large to draw",
                lo.abs().max(hi.abs())
            ),
        ));
    }
    let span = hi - lo;
    let scale = lo.abs().max(hi.abs());
    if !(span > 1e-9 * scale && span > 1e-300) {
        // Constant (or constant to plotting precision): a window around it.
        let half = (0.01 * scale).max(0.5);
        let mid = 0.5 * (lo + hi);
        return Ok((mid - half, mid + half));
    }
    let pad = 0.05 * span;
    Ok((lo - pad, hi + pad))
}

/// Options of [`lines_with`].
#[derive(Debug, Clone, Default, PartialEq)]
pub struct LineOptions {
    /// The values are integers (a count such as K): ticks only at integers.
    pub integer_y: bool,
}

/// Line plot of one or more series against their index (trace plots), with
/// a legend when there is more than one series, into the PNG `path`.
pub fn lines(
    path: &str,
    series: &[(String, Vec<f64>)],
    title: &str,
    x_label: &str,
    y_label: &str,
) -> Result<()> {
    lines_with(
        path,
        series,
        title,
        x_label,
        y_label,
        &LineOptions::default(),
    )
}

/// [`lines`] with options. The legend sits in head-room above the data,
/// never on the lines.
pub fn lines_with(
    path: &str,
    series: &[(String, Vec<f64>)],
    title: &str,
    x_label: &str,
    y_label: &str,
    opts: &LineOptions,
) -> Result<()> {
    register_font();
    if series.is_empty() || series.iter().all(|s| s.1.is_empty()) {
        return Err(data_err(path, "no values"));
    }
    if series.iter().flat_map(|s| &s.1).any(|v| !v.is_finite()) {
        return Err(data_err(path, "non-finite value"));
    }
    let e = draw_err(path);
    let n = series.iter().map(|s| s.1.len()).max().unwrap_or(1).max(2);
    let (mut lo, mut hi) = range(path, series.iter().flat_map(|s| s.1.iter().copied()))?;
    if opts.integer_y {
        lo = lo.floor().min(lo - 0.5);
        hi = hi.ceil().max(hi + 0.5);
    }
    let legend = series.len() > 1;
    // Head-room for the legend: about 20 px a series of a ~280 px plot area.
    let data_top = hi;
    if legend {
        let share = ((series.len() as f64 * 20.0 + 16.0) / 280.0).min(0.6);
        hi = lo + (hi - lo) / (1.0 - share);
    }
    let integer_ticks = opts.integer_y;
    let y_fmt = move |y: &f64| {
        if integer_ticks {
            if (y - y.round()).abs() < 1e-6 && *y <= data_top {
                format!("{}", y.round() as i64)
            } else {
                String::new()
            }
        } else if *y > data_top {
            String::new()
        } else {
            format!("{y:.3}")
        }
    };
    let y_ticks = if opts.integer_y {
        ((data_top - lo).round() as usize + 1).clamp(2, 10)
    } else {
        8
    };
    crate::png_file::render_png(path, (720, 360), |root| {
        root.fill(&WHITE).map_err(&e)?;
        let mut chart = ChartBuilder::on(&root)
            .caption(title, (FAMILY, 20))
            .margin(12)
            .x_label_area_size(45)
            .y_label_area_size(70)
            .build_cartesian_2d(0f64..(n - 1) as f64, lo..hi)
            .map_err(&e)?;
        chart
            .configure_mesh()
            .x_desc(x_label)
            .y_desc(y_label)
            .y_labels(y_ticks)
            .y_label_formatter(&y_fmt)
            .label_style((FAMILY, 14))
            .axis_desc_style((FAMILY, 15))
            .draw()
            .map_err(&e)?;
        for (s, (name, vals)) in series.iter().enumerate() {
            let color = palette(s);
            chart
                .draw_series(LineSeries::new(
                    vals.iter().enumerate().map(|(i, &v)| (i as f64, v)),
                    color.stroke_width(1),
                ))
                .map_err(&e)?
                .label(name.as_str())
                .legend(move |(x, y)| {
                    PathElement::new([(x, y), (x + 14, y)], color.stroke_width(2))
                });
        }
        if legend {
            chart
                .configure_series_labels()
                .background_style(WHITE.mix(0.8))
                .border_style(BLACK)
                .label_font((FAMILY, 14))
                .position(SeriesLabelPosition::UpperRight)
                .draw()
                .map_err(&e)?;
        }
        root.present().map_err(&e)?;
        Ok(())
    })
}

/// A 2-D path to draw, with its group (colour) index.
#[derive(Debug, Clone, PartialEq)]
pub struct Path2d {
    /// Points `(u, v)`.
    pub points: Vec<(f64, f64)>,
    /// Group index (selects the colour).
    pub group: usize,
}

/// 2-D trajectories coloured by group, with a legend naming the groups
/// (`group_names[g]`; empty names are left out) in a column to the right of
/// the plot, never on the paths, into the PNG `path`. Equal scales on both
/// axes.
pub fn trajectories(
    path: &str,
    paths: &[Path2d],
    group_names: &[String],
    title: &str,
) -> Result<()> {
    register_font();
    if paths.is_empty() || paths.iter().all(|p| p.points.is_empty()) {
        return Err(data_err(path, "no points"));
    }
    let all = || paths.iter().flat_map(|p| p.points.iter());
    if all().any(|(u, v)| !u.is_finite() || !v.is_finite()) {
        return Err(data_err(path, "non-finite point"));
    }
    let e = draw_err(path);
    let (ulo, uhi) = range(path, all().map(|p| p.0))?;
    let (vlo, vhi) = range(path, all().map(|p| p.1))?;
    let side = (uhi - ulo).max(vhi - vlo);
    // Groups that occur, in group order, for the legend column.
    let mut shown: Vec<usize> = paths
        .iter()
        .map(|p| p.group)
        .filter(|&g| group_names.get(g).is_some_and(|n| !n.is_empty()))
        .collect();
    shown.sort_unstable();
    shown.dedup();
    let legend_width = if shown.is_empty() { 0 } else { 230 };
    crate::png_file::render_png(path, (620 + legend_width, 600), |root| {
        root.fill(&WHITE).map_err(&e)?;
        let (plot_area, legend_area) = root.split_horizontally(620);
        let mut chart = ChartBuilder::on(&plot_area)
            .caption(title, (FAMILY, 20))
            .margin(12)
            .x_label_area_size(40)
            .y_label_area_size(50)
            .build_cartesian_2d(ulo..ulo + side, vlo..vlo + side)
            .map_err(&e)?;
        chart
            .configure_mesh()
            .x_desc("u")
            .y_desc("v")
            .label_style((FAMILY, 14))
            .draw()
            .map_err(&e)?;
        for p in paths {
            let color = palette(p.group);
            chart
                .draw_series(LineSeries::new(
                    p.points.iter().copied(),
                    color.mix(0.7).stroke_width(1),
                ))
                .map_err(&e)?;
        }
        for (row, &g) in shown.iter().enumerate() {
            let y = 60 + 24 * row as i32;
            let color = palette(g);
            legend_area
                .draw(&PathElement::new([(8, y), (30, y)], color.stroke_width(3)))
                .map_err(&e)?;
            legend_area
                .draw(&Text::new(
                    group_names[g].as_str(),
                    (38, y - 8),
                    (FAMILY, 14).into_font(),
                ))
                .map_err(&e)?;
        }
        root.present().map_err(&e)?;
        Ok(())
    })
}

//! Bar charts: a histogram of a discrete quantity (the posterior of the
//! number of clusters, paper Fig. 4) and grouped bars (test RMSE by method
//! and trajectory length, paper Fig. 6).

use crate::{FAMILY, Result, data_err, draw_err, palette, register_font};
use plotters::prelude::*;

/// Histogram of a discrete variable: one bar per `(value, frequency)`,
/// labelled axes, into the PNG `path`.
pub fn histogram(
    path: &str,
    bars: &[(i64, f64)],
    title: &str,
    x_label: &str,
    y_label: &str,
) -> Result<()> {
    register_font();
    if bars.is_empty() {
        return Err(data_err(path, "no bars"));
    }
    if bars.iter().any(|b| !b.1.is_finite() || b.1 < 0.0) {
        return Err(data_err(path, "bar heights must be finite and >= 0"));
    }
    let e = draw_err(path);
    let lo = bars.iter().map(|b| b.0).min().unwrap_or(0) - 1;
    let hi = bars.iter().map(|b| b.0).max().unwrap_or(0) + 1;
    let top = bars.iter().map(|b| b.1).fold(0.0, f64::max).max(1e-9) * 1.1;
    crate::png_file::render_png(path, (560, 420), |root| {
        root.fill(&WHITE).map_err(&e)?;
        let mut chart = ChartBuilder::on(&root)
            .caption(title, (FAMILY, 20))
            .margin(12)
            .x_label_area_size(45)
            .y_label_area_size(60)
            .build_cartesian_2d(lo as f64..hi as f64, 0f64..top)
            .map_err(&e)?;
        let n_ticks = (hi - lo + 1) as usize;
        chart
            .configure_mesh()
            .x_desc(x_label)
            .y_desc(y_label)
            .x_labels(n_ticks.min(12))
            // Ticks only at integers: no repeated labels on a narrow range.
            .x_label_formatter(&|x| {
                if (x - x.round()).abs() < 1e-6 {
                    format!("{}", x.round() as i64)
                } else {
                    String::new()
                }
            })
            .label_style((FAMILY, 14))
            .axis_desc_style((FAMILY, 15))
            .draw()
            .map_err(&e)?;
        chart
            .draw_series(bars.iter().map(|&(v, h)| {
                // At least about two pixels wide when K spans hundreds of values.
                let half = 0.4f64.max((hi - lo) as f64 / 500.0);
                Rectangle::new(
                    [(v as f64 - half, 0.0), (v as f64 + half, h)],
                    palette(0).filled(),
                )
            }))
            .map_err(&e)?;
        root.present().map_err(&e)?;
        Ok(())
    })
}

/// Grouped bar chart: for each group (x position, e.g. a trajectory length)
/// one bar per series (e.g. a method), with a legend, into the PNG `path`.
/// `series[s].1[g]` is the height of series `s` in group `g`.
pub fn grouped_bars(
    path: &str,
    groups: &[String],
    series: &[(String, Vec<f64>)],
    title: &str,
    x_label: &str,
    y_label: &str,
) -> Result<()> {
    register_font();
    if groups.is_empty() || series.is_empty() {
        return Err(data_err(path, "no groups or no series"));
    }
    if series.iter().any(|s| s.1.len() != groups.len()) {
        return Err(data_err(path, "every series needs one value per group"));
    }
    if series.iter().flat_map(|s| &s.1).any(|v| !v.is_finite()) {
        return Err(data_err(path, "non-finite bar height"));
    }
    let e = draw_err(path);
    let ng = groups.len() as f64;
    let ns = series.len() as f64;
    // Head-room so the legend (upper right, about 20 px a series in a plot
    // area of about 340 px) sits above the bars instead of covering them.
    let legend_share = ((ns * 20.0 + 20.0) / 340.0).min(0.6);
    let top = series
        .iter()
        .flat_map(|s| s.1.iter().copied())
        .fold(0.0, f64::max)
        .max(1e-9)
        / (1.0 - legend_share - 0.03);
    crate::png_file::render_png(path, (640, 440), |root| {
        root.fill(&WHITE).map_err(&e)?;
        let mut chart = ChartBuilder::on(&root)
            .caption(title, (FAMILY, 20))
            .margin(12)
            .x_label_area_size(45)
            .y_label_area_size(60)
            .build_cartesian_2d(-0.5f64..ng - 0.5, 0f64..top)
            .map_err(&e)?;
        let g = groups.to_vec();
        let fmt = move |x: &f64| {
            let i = x.round();
            if (x - i).abs() < 1e-6 && i >= 0.0 && (i as usize) < g.len() {
                g[i as usize].clone()
            } else {
                String::new()
            }
        };
        chart
            .configure_mesh()
            .x_desc(x_label)
            .y_desc(y_label)
            .x_labels(groups.len() * 2 + 1)
            .x_label_formatter(&fmt)
            .label_style((FAMILY, 14))
            .axis_desc_style((FAMILY, 15))
            .draw()
            .map_err(&e)?;
        let width = 0.8 / ns;
        for (s, (name, vals)) in series.iter().enumerate() {
            let color = palette(s);
            chart
                .draw_series(vals.iter().enumerate().map(|(gi, &v)| {
                    let x0 = gi as f64 - 0.4 + s as f64 * width;
                    Rectangle::new([(x0, 0.0), (x0 + width * 0.9, v)], color.filled())
                }))
                .map_err(&e)?
                .label(name.as_str())
                .legend(move |(x, y)| {
                    Rectangle::new([(x, y - 5), (x + 12, y + 5)], color.filled())
                });
        }
        chart
            .configure_series_labels()
            .background_style(WHITE.mix(0.8))
            .border_style(BLACK)
            .label_font((FAMILY, 14))
            .position(SeriesLabelPosition::UpperRight)
            .draw()
            .map_err(&e)?;
        root.present().map_err(&e)?;
        Ok(())
    })
}

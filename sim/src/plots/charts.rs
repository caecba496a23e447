//! Charts of the parameter studies: rate lines (Figs. 5, 8) and stacked
//! outcome bars (Figs. 10, 11, 13).

use super::canvas::{fonts, outcome_colour, plot_err, Format};
use crate::analysis::summary::Summary;
use crate::tasks::Outcome;
use anyhow::{bail, Context, Result};
use plotters::coord::Shift;
use plotters::prelude::*;
use std::path::Path;

/// One line of a line chart.
pub struct Series {
    pub label: String,
    pub points: Vec<(f64, f64)>,
}

/// A line chart of rates (0–1) against a parameter, one line per series (Figs. 5, 8).
pub fn rate_lines(
    path: &Path,
    title: &str,
    x_label: &str,
    y_label: &str,
    series: &[Series],
) -> Result<()> {
    let xs = series.iter().flat_map(|s| s.points.iter().map(|p| p.0));
    let (x0, x1) = xs.fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), x| {
        (a.min(x), b.max(x))
    });
    if !x0.is_finite() {
        bail!("{}: nothing to plot", path.display());
    }
    render!(
        path,
        (900, 600),
        |root: &DrawingArea<_, Shift>| -> Result<()> {
            root.fill(&WHITE).map_err(plot_err)?;
            let mut chart = ChartBuilder::on(root)
                .caption(title, ("sans-serif", 22))
                .margin(15)
                .x_label_area_size(45)
                .y_label_area_size(60)
                .build_cartesian_2d(x0..x1, 0.0..1.02)
                .map_err(plot_err)?;
            chart
                .configure_mesh()
                .x_desc(x_label)
                .y_desc(y_label)
                .y_label_formatter(&|v| format!("{:.0}%", v * 100.0))
                .draw()
                .map_err(plot_err)?;
            for (k, s) in series.iter().enumerate() {
                let colour = Palette99::pick(k).to_rgba();
                chart
                    .draw_series(LineSeries::new(s.points.clone(), colour.stroke_width(2)))
                    .map_err(plot_err)?
                    .label(s.label.clone())
                    .legend(move |(x, y)| {
                        PathElement::new(vec![(x, y), (x + 20, y)], colour.stroke_width(2))
                    });
                chart
                    .draw_series(s.points.iter().map(|&p| Circle::new(p, 3, colour.filled())))
                    .map_err(plot_err)?;
            }
            chart
                .configure_series_labels()
                .background_style(WHITE.mix(0.85))
                .border_style(BLACK)
                .position(SeriesLabelPosition::LowerRight)
                .draw()
                .map_err(plot_err)?;
            Ok(())
        }
    )
}

/// One panel of stacked outcome bars: a bar per category (e.g. a parameter value).
pub struct OutcomePanel {
    pub title: String,
    pub x_label: String,
    pub bars: Vec<(String, Summary)>,
}

/// Stacked bars of outcome fractions, one panel per studied parameter (Figs. 10, 11, 13).
pub fn outcome_bars(path: &Path, title: &str, panels: &[OutcomePanel]) -> Result<()> {
    if panels.is_empty() || panels.iter().any(|p| p.bars.is_empty()) {
        bail!("{}: nothing to plot", path.display());
    }
    let width = 420 * panels.len() as u32 + 80;
    render!(
        path,
        (width, 560),
        |root: &DrawingArea<_, Shift>| -> Result<()> {
            root.fill(&WHITE).map_err(plot_err)?;
            let root = root.titled(title, ("sans-serif", 22)).map_err(plot_err)?;
            let areas = root.split_evenly((1, panels.len()));
            for (area, panel) in areas.iter().zip(panels) {
                let n = panel.bars.len();
                let labels: Vec<String> = panel.bars.iter().map(|b| b.0.clone()).collect();
                // bar k is centred on x = k; room above 100 % for the legend
                let mut chart = ChartBuilder::on(area)
                    .caption(&panel.title, ("sans-serif", 18))
                    .margin(12)
                    .x_label_area_size(50)
                    .y_label_area_size(55)
                    .build_cartesian_2d(-0.5..n as f64 - 0.5, 0.0..1.32)
                    .map_err(plot_err)?;
                chart
                    .configure_mesh()
                    .disable_x_mesh()
                    .x_labels(n + 1)
                    .x_label_formatter(&|x| {
                        let k = x.round();
                        if (x - k).abs() < 1e-6 && k >= 0.0 && (k as usize) < labels.len() {
                            labels[k as usize].clone()
                        } else {
                            String::new()
                        }
                    })
                    .y_label_formatter(&|v| {
                        if *v <= 1.0 + 1e-9 {
                            format!("{:.0}%", v * 100.0)
                        } else {
                            String::new()
                        }
                    })
                    .x_desc(panel.x_label.as_str())
                    .y_desc("fraction of trials")
                    .draw()
                    .map_err(plot_err)?;
                let outcomes: Vec<Outcome> = {
                    let mut o: Vec<Outcome> = panel
                        .bars
                        .iter()
                        .flat_map(|b| b.1.task.outcomes().to_vec())
                        .collect();
                    o.sort();
                    o.dedup();
                    o
                };
                for (k, (_, summary)) in panel.bars.iter().enumerate() {
                    let mut bottom = 0.0;
                    for &o in &outcomes {
                        let top = bottom + summary.rate(o);
                        let x = k as f64;
                        chart
                            .draw_series(std::iter::once(Rectangle::new(
                                [(x - 0.35, bottom), (x + 0.35, top)],
                                outcome_colour(o).filled(),
                            )))
                            .map_err(plot_err)?;
                        bottom = top;
                    }
                }
                for &o in &outcomes {
                    let c = outcome_colour(o);
                    chart
                        .draw_series(std::iter::once(Rectangle::new(
                            [(0.0, 0.0), (0.0, 0.0)],
                            c.filled(),
                        )))
                        .map_err(plot_err)?
                        .label(o.name().replace('_', " "))
                        .legend(move |(x, y)| {
                            Rectangle::new([(x, y - 5), (x + 12, y + 5)], c.filled())
                        });
                }
                chart
                    .configure_series_labels()
                    .background_style(WHITE.mix(0.85))
                    .border_style(BLACK)
                    .position(SeriesLabelPosition::UpperRight)
                    .draw()
                    .map_err(plot_err)?;
            }
            Ok(())
        }
    )
}

/// One group of bars (a task): per bar (an arm) its mean and its range across runs.
pub struct BarGroup {
    pub label: String,
    /// (mean, lowest, highest) per bar, in the order of the chart's bar labels.
    pub bars: Vec<(f64, f64, f64)>,
}

/// Grouped bars of rates (0–1) with whiskers from the lowest to the highest run.
pub fn spread_bars(
    path: &Path,
    title: &str,
    bar_labels: &[&str],
    groups: &[BarGroup],
) -> Result<()> {
    if groups.is_empty() || bar_labels.is_empty() {
        bail!("{}: nothing to plot", path.display());
    }
    let n = groups.len();
    let width = bar_labels.len() as f64;
    render!(path, (260 * n as u32 + 120, 560), |root: &DrawingArea<
        _,
        Shift,
    >|
     -> Result<()> {
        root.fill(&WHITE).map_err(plot_err)?;
        let names: Vec<String> = groups.iter().map(|g| g.label.clone()).collect();
        let mut chart = ChartBuilder::on(root)
            .caption(title, ("sans-serif", 20))
            .margin(15)
            .x_label_area_size(40)
            .y_label_area_size(60)
            .build_cartesian_2d(-0.5..n as f64 - 0.5, 0.0..1.3)
            .map_err(plot_err)?;
        chart
            .configure_mesh()
            .disable_x_mesh()
            .x_labels(n + 1)
            .x_label_formatter(&|x| {
                let k = x.round();
                if (x - k).abs() < 1e-6 && k >= 0.0 && (k as usize) < names.len() {
                    names[k as usize].clone()
                } else {
                    String::new()
                }
            })
            .y_label_formatter(&|v| {
                if *v <= 1.0 + 1e-9 {
                    format!("{:.0}%", v * 100.0)
                } else {
                    String::new()
                }
            })
            .y_desc("closed-loop success")
            .draw()
            .map_err(plot_err)?;
        let bar = 0.8 / width;
        for (b, label) in bar_labels.iter().enumerate() {
            let colour = Palette99::pick(b).to_rgba();
            let left = |g: usize| g as f64 - 0.4 + b as f64 * bar;
            chart
                .draw_series(groups.iter().enumerate().map(|(g, group)| {
                    let (mean, _, _) = group.bars[b];
                    Rectangle::new(
                        [(left(g) + 0.1 * bar, 0.0), (left(g) + 0.9 * bar, mean)],
                        colour.filled(),
                    )
                }))
                .map_err(plot_err)?
                .label(label.to_string())
                .legend(move |(x, y)| {
                    Rectangle::new([(x, y - 5), (x + 12, y + 5)], colour.filled())
                });
            for (g, group) in groups.iter().enumerate() {
                let (_, lo, hi) = group.bars[b];
                let x = left(g) + 0.5 * bar;
                chart
                    .draw_series(std::iter::once(PathElement::new(
                        vec![(x, lo), (x, hi)],
                        BLACK.stroke_width(2),
                    )))
                    .map_err(plot_err)?;
            }
        }
        chart
            .configure_series_labels()
            .background_style(WHITE.mix(0.85))
            .border_style(BLACK)
            .position(SeriesLabelPosition::UpperRight)
            .draw()
            .map_err(plot_err)?;
        Ok(())
    })
}

/// One panel of a scatter chart: labelled points (x, y).
pub struct ScatterPanel {
    pub title: String,
    pub points: Vec<(f64, f64, String)>,
}

/// Scatter panels side by side: x a score (lower is better), y a rate (0–1).
pub fn scatter_panels(
    path: &Path,
    title: &str,
    x_label: &str,
    panels: &[ScatterPanel],
) -> Result<()> {
    if panels.is_empty() || panels.iter().any(|p| p.points.is_empty()) {
        bail!("{}: nothing to plot", path.display());
    }
    render!(
        path,
        (380 * panels.len() as u32 + 60, 480),
        |root: &DrawingArea<_, Shift>| -> Result<()> {
            root.fill(&WHITE).map_err(plot_err)?;
            let root = root.titled(title, ("sans-serif", 20)).map_err(plot_err)?;
            for (area, panel) in root.split_evenly((1, panels.len())).iter().zip(panels) {
                let (x0, x1) = panel
                    .points
                    .iter()
                    .fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), p| {
                        (a.min(p.0), b.max(p.0))
                    });
                let pad = (x1 - x0).max(1e-6) * 0.12;
                let mut chart = ChartBuilder::on(area)
                    .caption(&panel.title, ("sans-serif", 16))
                    .margin(12)
                    .x_label_area_size(40)
                    .y_label_area_size(50)
                    .build_cartesian_2d(x0 - pad..x1 + pad, 0.0..1.05)
                    .map_err(plot_err)?;
                chart
                    .configure_mesh()
                    .x_desc(x_label)
                    .y_desc("closed-loop success")
                    .x_labels(5)
                    .x_label_formatter(&|v| format!("{v:.3}"))
                    .y_label_formatter(&|v| format!("{:.0}%", v * 100.0))
                    .draw()
                    .map_err(plot_err)?;
                chart
                    .draw_series(
                        panel
                            .points
                            .iter()
                            .map(|(x, y, _)| Circle::new((*x, *y), 4, BLUE.filled())),
                    )
                    .map_err(plot_err)?;
                chart
                    .draw_series(panel.points.iter().map(|(x, y, label)| {
                        Text::new(label.clone(), (*x, *y + 0.03), ("sans-serif", 12))
                    }))
                    .map_err(plot_err)?;
            }
            Ok(())
        }
    )
}

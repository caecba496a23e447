//! Charts of the parameter studies and the comparison: rate lines (Figs. 5, 6,
//! 8) and stacked outcome bars (Figs. 10, 11, 13–17). Axes run from 0 to 100 %;
//! legends and notes sit below the plots, never over the data.

use super::canvas::{fonts, outcome_colour, plot_err, Format};
use super::legend::{draw_legend, legend_height, Entry, Mark};
use crate::analysis::summary::Summary;
use crate::tasks::Outcome;
use anyhow::{bail, Context, Result};
use plotters::coord::Shift;
use plotters::element::DashedPathElement;
use plotters::prelude::*;
use std::path::Path;

/// One line of a line chart.
pub struct Series {
    pub label: String,
    pub points: Vec<(f64, f64)>,
}

/// A line chart of rates against a parameter.
pub struct RateChart<'a> {
    pub title: &'a str,
    pub x_label: &'a str,
    pub y_label: &'a str,
    /// What the lines stand for, heading their legend (e.g. "N, the number of
    /// training demonstrations:").
    pub legend_heading: &'a str,
    pub series: &'a [Series],
}

/// Height (pixels) of a legend drawn `width` pixels wide, measured on a scratch area.
fn measured_legend_height(lines: &[Vec<Entry>], width: u32) -> Result<u32> {
    let mut scratch = vec![0u8; 3];
    let probe = BitMapBackend::with_buffer(&mut scratch, (1, 1)).into_drawing_area();
    fonts()?;
    Ok(legend_height(&probe, lines, width as i32)? as u32)
}

/// A tick label for a rate: "40 %".
fn percent(v: &f64) -> String {
    format!("{:.0} %", v * 100.0)
}

/// A line chart of rates (0–1) against a parameter, one line per series, the
/// legend below the plot (Figs. 5, 6, 8).
pub fn rate_lines(path: &Path, chart: &RateChart) -> Result<()> {
    let series = chart.series;
    let xs = series.iter().flat_map(|s| s.points.iter().map(|p| p.0));
    let (x0, x1) = xs.fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), x| {
        (a.min(x), b.max(x))
    });
    if !x0.is_finite() {
        bail!("{}: nothing to plot", path.display());
    }
    let colour = |k: usize| Palette99::pick(k).to_rgba();
    let mut entries = vec![Entry::new(Mark::Heading, chart.legend_heading)];
    entries.extend(series.iter().enumerate().map(|(k, s)| {
        let c = colour(k);
        Entry::new(Mark::Line(RGBColor(c.0, c.1, c.2)), s.label.clone())
    }));
    let legend = vec![entries];
    let width = 900;
    let plot_h = 560;
    let legend_h = measured_legend_height(&legend, width)?;
    render!(path, (width, plot_h + legend_h), |root: &DrawingArea<
        _,
        Shift,
    >|
     -> Result<()> {
        root.fill(&WHITE).map_err(plot_err)?;
        let (plot, legend_area) = root.split_vertically(plot_h);
        let mut c = ChartBuilder::on(&plot)
            .caption(chart.title, ("sans-serif", 20))
            .margin(15)
            .x_label_area_size(45)
            .y_label_area_size(60)
            .build_cartesian_2d(x0..x1, 0.0..1.0)
            .map_err(plot_err)?;
        c.configure_mesh()
            .x_desc(chart.x_label)
            .y_desc(chart.y_label)
            .y_labels(11)
            .max_light_lines(1)
            .y_label_formatter(&percent)
            .label_style(("sans-serif", 14))
            .axis_desc_style(("sans-serif", 15))
            .draw()
            .map_err(plot_err)?;
        for (k, s) in series.iter().enumerate() {
            let colour = colour(k);
            c.draw_series(LineSeries::new(s.points.clone(), colour.stroke_width(2)))
                .map_err(plot_err)?;
            c.draw_series(s.points.iter().map(|&p| Circle::new(p, 3, colour.filled())))
                .map_err(plot_err)?;
        }
        draw_legend(&legend_area, &legend)?;
        Ok(())
    })
}

/// One panel of stacked outcome bars: a bar per category (e.g. a parameter value).
pub struct OutcomePanel {
    pub title: String,
    pub x_label: String,
    pub bars: Vec<(String, Summary)>,
    /// The bar framed with a dashed line (the value the paper chose), if any.
    pub marked: Option<usize>,
}

/// A picture of stacked outcome bars: panels in a grid, then the legend and notes.
pub struct BarChart<'a> {
    pub title: &'a str,
    pub panels: &'a [OutcomePanel],
    /// Panels per row.
    pub columns: usize,
    /// Lines of text below the legend (what the bars' names mean).
    pub notes: &'a [String],
}

/// Width and height (pixels) of one panel of stacked bars.
const BAR_PANEL: (u32, u32) = (520, 440);

/// Stacked bars of outcome fractions, one panel per study or protocol, each
/// axis from 0 to 100 % (Figs. 10, 11, 13–17).
pub fn outcome_bars(path: &Path, chart: &BarChart) -> Result<()> {
    let panels = chart.panels;
    if panels.is_empty() || panels.iter().any(|p| p.bars.is_empty()) || chart.columns == 0 {
        bail!("{}: nothing to plot", path.display());
    }
    let columns = chart.columns.min(panels.len());
    let rows = panels.len().div_ceil(columns);
    let outcomes: Vec<Outcome> = {
        let mut o: Vec<Outcome> = panels
            .iter()
            .flat_map(|p| &p.bars)
            .flat_map(|b| b.1.task.outcomes().to_vec())
            .collect();
        o.sort();
        o.dedup();
        o
    };
    let mut key = vec![Entry::new(Mark::Heading, "outcome of the trials:")];
    key.extend(
        outcomes
            .iter()
            .map(|&o| Entry::new(Mark::Swatch(outcome_colour(o)), o.name().replace('_', " "))),
    );
    if panels.iter().any(|p| p.marked.is_some()) {
        key.push(Entry::new(
            Mark::DashedFrame(BLACK),
            "the value the paper chose",
        ));
    }
    let mut legend = vec![key];
    legend.extend(
        chart
            .notes
            .iter()
            .map(|n| vec![Entry::new(Mark::Heading, n.clone())]),
    );
    let width = (BAR_PANEL.0 * columns as u32).max(700);
    let grid_h = BAR_PANEL.1 * rows as u32;
    let legend_h = measured_legend_height(&legend, width)?;
    render!(
        path,
        (width, 40 + grid_h + legend_h),
        |root: &DrawingArea<_, Shift>| -> Result<()> {
            root.fill(&WHITE).map_err(plot_err)?;
            let root = root
                .titled(chart.title, ("sans-serif", 20))
                .map_err(plot_err)?;
            let (grid, legend_area) = root.split_vertically(grid_h);
            let cells = grid.split_evenly((rows, columns));
            for (area, panel) in cells.iter().zip(panels) {
                bar_panel(area, panel, &outcomes)?;
            }
            draw_legend(&legend_area, &legend)?;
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

/// One panel: bar k centred on x = k, its outcomes stacked from the bottom in
/// the order of `outcomes`.
fn bar_panel<DB: DrawingBackend>(
    area: &DrawingArea<DB, Shift>,
    panel: &OutcomePanel,
    outcomes: &[Outcome],
) -> Result<()> {
    let n = panel.bars.len();
    let labels: Vec<String> = panel.bars.iter().map(|b| b.0.clone()).collect();
    let mut chart = ChartBuilder::on(area)
        .caption(&panel.title, ("sans-serif", 17))
        .margin(12)
        .margin_top(22)
        .margin_right(20)
        .x_label_area_size(50)
        .y_label_area_size(60)
        .build_cartesian_2d(-0.5..n as f64 - 0.5, 0.0..1.0)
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
        .y_labels(6)
        .max_light_lines(1)
        .y_label_formatter(&percent)
        .label_style(("sans-serif", 14))
        .axis_desc_style(("sans-serif", 15))
        .x_desc(panel.x_label.as_str())
        .y_desc("fraction of trials")
        .draw()
        .map_err(plot_err)?;
    for (k, (_, summary)) in panel.bars.iter().enumerate() {
        let x = k as f64;
        let mut bottom = 0.0;
        for &o in outcomes {
            let top = bottom + summary.rate(o);
            chart
                .draw_series(std::iter::once(Rectangle::new(
                    [(x - 0.35, bottom), (x + 0.35, top)],
                    outcome_colour(o).filled(),
                )))
                .map_err(plot_err)?;
            bottom = top;
        }
    }
    if let Some(k) = panel.marked {
        let (a, b) = (k as f64 - 0.45, k as f64 + 0.45);
        chart
            .draw_series(std::iter::once(DashedPathElement::new(
                vec![(a, 0.0), (a, 1.0), (b, 1.0), (b, 0.0)],
                6,
                4,
                BLACK.stroke_width(2),
            )))
            .map_err(plot_err)?;
    }
    Ok(())
}

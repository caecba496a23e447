//! The lost study's picture: a replay's surprise s_t over time, clean and with a fault,
//! with the detector's statistic, its threshold, the fault's time and the step the
//! replay was found lost; one panel per fault.

use super::canvas::{fonts, plot_err, Format};
use anyhow::{bail, Context, Result};
use plotters::coord::Shift;
use plotters::prelude::*;
use std::path::Path;

const CLEAN: RGBColor = RGBColor(90, 90, 90);
const FAULTY: RGBColor = RGBColor(210, 40, 30);
const THRESHOLD: RGBColor = RGBColor(30, 90, 220);
const FAULT_TIME: RGBColor = RGBColor(240, 150, 20);

/// One panel: a clean run and the same trial with a fault.
pub struct SurprisePanel {
    pub title: String,
    pub clean: Vec<f64>,
    pub clean_statistic: Vec<f64>,
    pub faulty: Vec<f64>,
    pub faulty_statistic: Vec<f64>,
    /// The fault's step.
    pub at: usize,
    /// The first step the detector found the run with the fault lost.
    pub lost_at: Option<usize>,
}

/// Draws the panels one above the other into a PNG or SVG file.
pub fn surprise_panels(
    path: &Path,
    title: &str,
    threshold: Option<f64>,
    panels: &[SurprisePanel],
) -> Result<()> {
    if panels.is_empty() {
        bail!("{}: nothing to plot", path.display());
    }
    let height = 80 + 260 * panels.len() as u32;
    render!(
        path,
        (1100, height),
        |root: &DrawingArea<_, Shift>| -> Result<()> {
            root.fill(&WHITE).map_err(plot_err)?;
            let (top, body) = root.split_vertically(50);
            top.draw(&Text::new(
                title.to_string(),
                (15, 15),
                ("sans-serif", 20).into_font(),
            ))
            .map_err(plot_err)?;
            for (panel, area) in panels.iter().zip(body.split_evenly((panels.len(), 1))) {
                draw_panel(&area, panel, threshold)?;
            }
            Ok(())
        }
    )
}

fn draw_panel<DB: DrawingBackend>(
    area: &DrawingArea<DB, Shift>,
    panel: &SurprisePanel,
    threshold: Option<f64>,
) -> Result<()> {
    let series = [
        &panel.clean,
        &panel.clean_statistic,
        &panel.faulty,
        &panel.faulty_statistic,
    ];
    let steps = series.iter().map(|s| s.len()).max().unwrap_or(0).max(2);
    let values = series
        .iter()
        .flat_map(|s| s.iter().copied())
        .chain(threshold);
    let (lo, hi) = values.fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), v| {
        (a.min(v), b.max(v))
    });
    let pad = ((hi - lo) * 0.05).max(0.5);
    let mut chart = ChartBuilder::on(area)
        .caption(&panel.title, ("sans-serif", 16))
        .margin(10)
        .x_label_area_size(35)
        .y_label_area_size(55)
        .build_cartesian_2d(0.0..(steps - 1) as f64, (lo - pad)..(hi + pad))
        .map_err(plot_err)?;
    chart
        .configure_mesh()
        .x_desc("step (0.1 s)")
        .y_desc("nats")
        .draw()
        .map_err(plot_err)?;
    let line = |s: &[f64]| -> Vec<(f64, f64)> {
        s.iter().enumerate().map(|(t, &v)| (t as f64, v)).collect()
    };
    for (s, colour, width, label) in [
        (&panel.clean, CLEAN.mix(0.6), 1, "clean s_t"),
        (&panel.faulty, FAULTY.mix(0.6), 1, "with the fault s_t"),
    ] {
        chart
            .draw_series(LineSeries::new(line(s), colour.stroke_width(width)))
            .map_err(plot_err)?
            .label(label)
            .legend(move |(x, y)| PathElement::new(vec![(x, y), (x + 20, y)], colour));
    }
    for (s, colour, label) in [
        (&panel.clean_statistic, CLEAN, "clean S_t"),
        (&panel.faulty_statistic, FAULTY, "with the fault S_t"),
    ] {
        chart
            .draw_series(LineSeries::new(line(s), colour.stroke_width(3)))
            .map_err(plot_err)?
            .label(label)
            .legend(move |(x, y)| {
                PathElement::new(vec![(x, y), (x + 20, y)], colour.stroke_width(3))
            });
    }
    let (y0, y1) = (lo - pad, hi + pad);
    let at = panel.at as f64;
    chart
        .draw_series(std::iter::once(PathElement::new(
            vec![(at, y0), (at, y1)],
            FAULT_TIME.stroke_width(2),
        )))
        .map_err(plot_err)?
        .label("fault")
        .legend(|(x, y)| PathElement::new(vec![(x, y), (x + 20, y)], FAULT_TIME.stroke_width(2)));
    if let Some(h) = threshold {
        let end = (steps - 1) as f64;
        chart
            .draw_series(DashedLineSeries::new(
                vec![(0.0, h), (end, h)],
                8,
                5,
                THRESHOLD.stroke_width(2),
            ))
            .map_err(plot_err)?
            .label("threshold h")
            .legend(|(x, y)| {
                PathElement::new(vec![(x, y), (x + 20, y)], THRESHOLD.stroke_width(2))
            });
    }
    if let Some(l) = panel.lost_at {
        if let Some(&v) = panel.faulty_statistic.get(l) {
            chart
                .draw_series(std::iter::once(Cross::new(
                    (l as f64, v),
                    7,
                    BLACK.stroke_width(2),
                )))
                .map_err(plot_err)?
                .label("found lost")
                .legend(|(x, y)| Cross::new((x + 10, y), 5, BLACK.stroke_width(2)));
        }
    }
    chart
        .configure_series_labels()
        .background_style(WHITE.mix(0.85))
        .border_style(BLACK)
        .position(SeriesLabelPosition::UpperLeft)
        .label_font(("sans-serif", 12))
        .draw()
        .map_err(plot_err)?;
    Ok(())
}

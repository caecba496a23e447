//! The posterior of one replay over time: p(I) per demonstration and p(τ | I)
//! of one of them, with p_end.

use super::canvas::{fonts, plot_err, Format};
use super::legend::{draw_legend, left_centre, legend_height, Entry, Mark};
use crate::posterior::{history, PosteriorHistory};
use anyhow::{bail, Context, Result};
use btr::Model;
use plotters::coord::Shift;
use plotters::prelude::*;
use plotters::style::colors::colormaps::{ColorMap, ViridisRGB};
use std::path::Path;

/// Colour of the p_end curve in the posterior picture.
pub(super) const P_END: RGBColor = RGBColor(255, 120, 0);
/// Colour of the line marking the demonstration whose p(τ | I) is drawn.
pub(super) const CHOSEN: RGBColor = RGBColor(230, 30, 30);
/// Colour of the line marking the step at which the replay finished (drawn
/// over the heat maps, and in the legend over their colour for 0).
pub(super) const FINISHED: RGBColor = RGBColor(255, 255, 255);

/// Width (pixels) of the column naming demonstrations beside the p(I) panel.
pub(super) const NAMES_WIDTH: u32 = 400;
/// Width (pixels) of a colour bar with its labels.
pub(super) const COLOUR_BAR_WIDTH: u32 = 110;

/// A vertical colour bar of the viridis map from 0 to 1, titled `label`.
pub(super) fn colour_bar<DB: DrawingBackend>(
    area: &DrawingArea<DB, Shift>,
    label: &str,
    bottom: u32,
) -> Result<()> {
    let mut chart = ChartBuilder::on(area)
        .caption(label, ("sans-serif", 15))
        .margin_top(4)
        .margin_left(10)
        .margin_right(10)
        .margin_bottom(bottom)
        .right_y_label_area_size(45)
        .build_cartesian_2d(0.0..1.0, 0.0..1.0)
        .map_err(plot_err)?;
    chart
        .configure_mesh()
        .disable_mesh()
        .disable_x_axis()
        .y_labels(6)
        .y_label_formatter(&|v| format!("{v:.1}"))
        .label_style(("sans-serif", 14))
        .draw()
        .map_err(plot_err)?;
    chart
        .draw_series((0..100).map(|k| {
            let v = k as f64 / 100.0;
            Rectangle::new(
                [(0.0, v), (1.0, v + 0.01)],
                ViridisRGB.get_color(v as f32 + 0.005).filled(),
            )
        }))
        .map_err(plot_err)?;
    Ok(())
}

/// The demonstrations named beside the p(I) panel: all of them when few,
/// otherwise the drawn one and those that ever carried a quarter of the mass.
pub(super) fn named_demos(history: &PosteriorHistory) -> Vec<usize> {
    let demos = history.p_demo[0].len();
    if demos <= 16 {
        return (0..demos).collect();
    }
    let peak = |i: usize| history.p_demo.iter().map(|row| row[i]).fold(0.0, f64::max);
    let mut named: Vec<usize> = (0..demos)
        .filter(|&i| i == history.demo || peak(i) >= 0.25)
        .collect();
    // the strongest sixteen, in order
    named.sort_by(|&a, &b| peak(b).total_cmp(&peak(a)));
    named.truncate(16);
    named.sort();
    named
}

/// An integer tick label, empty between integers.
pub(super) fn integer_label(v: &f64) -> String {
    if (v - v.round()).abs() < 1e-6 {
        format!("{:.0}", v)
    } else {
        String::new()
    }
}

/// Heat maps of p(I) per demonstration over time (top) and p(τ | I) of one
/// demonstration over time (bottom), with p_end: why a replay went where it went.
/// Each panel has its colour bar; the demonstrations that matter are named
/// beside the top panel; a legend explains every line.
pub fn posterior(path: &Path, history: &PosteriorHistory, title: &str) -> Result<()> {
    let steps = history.p_demo.len();
    if steps == 0 {
        bail!("{}: the replay has no steps to draw", path.display());
    }
    let demos = history.p_demo[0].len();
    let samples = history.p_time[0].len();
    let name = |i: usize| -> String {
        let n = history
            .demo_names
            .get(i)
            .cloned()
            .unwrap_or_else(|| format!("#{i}"));
        if n.chars().count() > 52 {
            format!("{}…", n.chars().take(51).collect::<String>())
        } else {
            n
        }
    };
    let mut legend = vec![
        Entry::new(
            Mark::Heading,
            "colours: probability, see the bars on the right; one replay step per 0.1 s.",
        ),
        Entry::new(
            Mark::Line(CHOSEN),
            format!(
                "demonstration {}, whose p(τ | I) is drawn below",
                history.demo
            ),
        ),
        Entry::new(
            Mark::Line(P_END),
            "p_end: the replay's end probability (right axis)",
        ),
    ];
    if let Some(t) = history.finished_at {
        legend.push(Entry::new(
            Mark::LineOn(FINISHED, ViridisRGB.get_color(0.0)),
            format!("step {t}: the replay reported it had finished (white line)"),
        ));
    }
    let legend = vec![legend];
    let width = 1300u32;
    let legend_h = {
        let mut scratch = vec![0u8; 3];
        let probe = BitMapBackend::with_buffer(&mut scratch, (1, 1)).into_drawing_area();
        fonts()?;
        legend_height(&probe, &legend, width as i32)?
    };
    render!(
        path,
        (width, 960 + legend_h as u32),
        |root: &DrawingArea<_, Shift>| -> Result<()> {
            root.fill(&WHITE).map_err(plot_err)?;
            let whole = root;
            let root = root.titled(title, ("sans-serif", 22)).map_err(plot_err)?;
            let (panels, legend_area) = root.split_vertically(920);
            let (top, bottom) = panels.split_vertically(450);
            let chart_width = width - NAMES_WIDTH - COLOUR_BAR_WIDTH;
            let (top_chart_area, top_side) = top.split_horizontally(chart_width);
            let (names_area, top_bar) = top_side.split_horizontally(NAMES_WIDTH);
            let (bottom_chart_area, bottom_side) = bottom.split_horizontally(chart_width);
            let (bottom_text, bottom_bar) = bottom_side.split_horizontally(NAMES_WIDTH);
            let axis_font = ("sans-serif", 15);
            let finished = |chart_top: f64| {
                history.finished_at.map(|t| {
                    PathElement::new(
                        vec![(t as f64 + 0.5, -0.5), (t as f64 + 0.5, chart_top)],
                        FINISHED.stroke_width(2),
                    )
                })
            };

            // p(I) per demonstration; row i is centred on y = i
            let mut chart = ChartBuilder::on(&top_chart_area)
                .caption(
                    "p(I = i): how likely each demonstration is after each observation",
                    ("sans-serif", 17),
                )
                .margin(10)
                // no right axis: the margin keeps the x axis aligned with the panel below
                .margin_right(70)
                .x_label_area_size(40)
                .y_label_area_size(65)
                .build_cartesian_2d(0.0..steps as f64, -0.5..demos as f64 - 0.5)
                .map_err(plot_err)?;
            chart
                .configure_mesh()
                .disable_mesh()
                .x_label_formatter(&integer_label)
                .y_labels(demos.min(13))
                .y_label_formatter(&integer_label)
                .x_desc("replay step")
                .y_desc("demonstration i")
                .label_style(axis_font)
                .axis_desc_style(axis_font)
                .draw()
                .map_err(plot_err)?;
            chart
                .draw_series(
                    (0..steps)
                        .flat_map(|t| (0..demos).map(move |i| (t, i)))
                        .map(|(t, i)| {
                            let c =
                                ViridisRGB.get_color(history.p_demo[t][i].clamp(0.0, 1.0) as f32);
                            Rectangle::new(
                                [(t as f64, i as f64 - 0.5), (t as f64 + 1.0, i as f64 + 0.5)],
                                c.filled(),
                            )
                        }),
                )
                .map_err(plot_err)?;
            let d = history.demo as f64;
            chart
                .draw_series(
                    [(d - 0.5).max(-0.5), (d + 0.5).min(demos as f64 - 0.5)].map(|y| {
                        PathElement::new(vec![(0.0, y), (steps as f64, y)], CHOSEN.stroke_width(1))
                    }),
                )
                .map_err(plot_err)?;
            chart
                .draw_series(finished(demos as f64 - 0.5))
                .map_err(plot_err)?;
            // names beside the rows, pushed apart where rows are close
            let (nx, ny) = names_area.get_base_pixel();
            let font = ("sans-serif", 13)
                .into_font()
                .color(&BLACK)
                .pos(left_centre());
            let mut next_free = i32::MIN;
            let named = named_demos(history);
            let mut rows: Vec<(usize, i32)> = named
                .iter()
                .map(|&i| (i, chart.backend_coord(&(steps as f64, i as f64)).1))
                .collect();
            rows.sort_by_key(|r| r.1);
            names_area
                .draw(&Text::new(
                    if named.len() < demos {
                        format!("named: {} of {demos} demonstrations", named.len())
                    } else {
                        format!("the {demos} demonstrations")
                    },
                    (8, 22),
                    ("sans-serif", 14)
                        .into_font()
                        .color(&RGBColor(90, 90, 90))
                        .pos(left_centre()),
                ))
                .map_err(plot_err)?;
            for (i, row_y) in rows {
                let y = row_y.max(next_free).max(ny + 40);
                next_free = y + 17;
                let row_x = chart.backend_coord(&(steps as f64, i as f64)).0;
                // a leader from the row to its name
                whole
                    .draw(&PathElement::new(
                        vec![(row_x + 2, row_y), (nx - 8, row_y), (nx + 4, y)],
                        RGBColor(120, 120, 120).stroke_width(1),
                    ))
                    .map_err(plot_err)?;
                names_area
                    .draw(&Text::new(
                        format!("{i}: {}", name(i)),
                        (8, y - ny),
                        font.clone(),
                    ))
                    .map_err(plot_err)?;
            }
            colour_bar(&top_bar, "p(I = i)", 50)?;

            // p(τ | I) of the chosen demonstration, normalised per step so its shape shows
            let mut chart = ChartBuilder::on(&bottom_chart_area)
                .caption(
                    format!(
                        "p(τ | I = {}): where in demonstration {} the replay is",
                        history.demo, history.demo
                    ),
                    ("sans-serif", 17),
                )
                .margin(10)
                .x_label_area_size(40)
                .y_label_area_size(65)
                .right_y_label_area_size(60)
                .build_cartesian_2d(0.0..steps as f64, 0.0..samples as f64)
                .map_err(plot_err)?
                .set_secondary_coord(0.0..steps as f64, 0.0..1.0);
            chart
                .configure_mesh()
                .disable_mesh()
                .x_label_formatter(&integer_label)
                .y_label_formatter(&integer_label)
                .x_desc("replay step")
                .y_desc("τ: sample of the demonstration")
                .label_style(axis_font)
                .axis_desc_style(axis_font)
                .draw()
                .map_err(plot_err)?;
            chart
                .configure_secondary_axes()
                .y_desc("p_end")
                .y_label_formatter(&|v| format!("{v:.1}"))
                .label_style(axis_font.into_font().color(&P_END))
                .axis_desc_style(axis_font.into_font().color(&P_END))
                .draw()
                .map_err(plot_err)?;
            // at most ~200 rows of cells so the SVG stays small
            let bin = samples.div_ceil(200).max(1);
            chart
                .draw_series((0..steps).flat_map(|t| {
                    let row = &history.p_time[t];
                    let max = row.iter().copied().fold(0.0, f64::max).max(1e-300);
                    (0..samples).step_by(bin).map(move |s| {
                        let v = row[s..(s + bin).min(samples)]
                            .iter()
                            .copied()
                            .fold(0.0, f64::max)
                            / max;
                        let c = ViridisRGB.get_color(v.clamp(0.0, 1.0) as f32);
                        Rectangle::new(
                            [(t as f64, s as f64), (t as f64 + 1.0, (s + bin) as f64)],
                            c.filled(),
                        )
                    })
                }))
                .map_err(plot_err)?;
            chart
                .draw_series(finished(samples as f64))
                .map_err(plot_err)?;
            let p_end: Vec<(f64, f64)> = history
                .p_end
                .iter()
                .enumerate()
                .map(|(t, p)| (t as f64 + 0.5, *p))
                .collect();
            chart
                .draw_secondary_series(LineSeries::new(p_end, P_END.stroke_width(3)))
                .map_err(plot_err)?;
            let note = ("sans-serif", 14)
                .into_font()
                .color(&BLACK)
                .pos(left_centre());
            for (k, line) in [
                format!("demonstration {}:", history.demo),
                name(history.demo),
                String::new(),
                "each step's column is scaled".to_string(),
                "to its largest value, so the".to_string(),
                "shape shows when p(τ | I) is small".to_string(),
            ]
            .iter()
            .enumerate()
            {
                bottom_text
                    .draw(&Text::new(
                        line.clone(),
                        (8, 40 + 18 * k as i32),
                        note.clone(),
                    ))
                    .map_err(plot_err)?;
            }
            colour_bar(&bottom_bar, "p(τ | I) / max", 50)?;
            draw_legend(&legend_area, &legend)?;
            Ok(())
        }
    )
}

/// Replays `observations` through `model` and draws the posterior picture to `path` (PNG or SVG).
pub fn draw_posterior(
    model: &Model,
    observations: &[Vec<f64>],
    demo: Option<usize>,
    path: &Path,
    title: &str,
) -> Result<PosteriorHistory> {
    let h = history(model, observations, demo)?;
    posterior(path, &h, title)?;
    Ok(h)
}

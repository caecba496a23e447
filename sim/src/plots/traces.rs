//! The maze with replay traces coloured by outcome (Figs. 3–4).

use super::canvas::{fonts, outcome_colour, plot_err, rgb, Format};
use super::legend::{draw_legend, legend_height, Entry, Mark, START_RADIUS};
use super::maze::{arrow, body, draw_clipped, draw_maze, room_labels, scale_bar, ZONE};
use crate::analysis::summary::Summary;
use crate::run::trial::Trial;
use crate::tasks::Task;
use crate::world::{self, PosterConfig, Rect};
use anyhow::{Context, Result};
use plotters::coord::Shift;
use plotters::prelude::*;
use std::path::Path;

pub(super) const OUTSIDE: RGBColor = RGBColor(215, 215, 215);

/// Pixels per cm in maze pictures.
pub(super) const MAZE_SCALE: f64 = 8.0;

/// The part of the maze a traces picture shows: all of it, or for the dead-end
/// task the end of the left corridor (and wherever the traces went).
pub(super) fn view_of(task: Task, trials: &[&Trial]) -> Rect {
    let b = world::BOUNDS;
    let full = Rect::new(b.min.x - 3.0, b.min.y - 3.0, b.max.x + 3.0, b.max.y + 3.0);
    if task != Task::DeadEnd {
        return full;
    }
    let h = world::CORRIDOR_HALF_WIDTH;
    let mut view = Rect::new(world::DEAD_END_X - 2.0, -h - 4.0, 32.0, h + 2.0);
    for p in trials.iter().flat_map(|t| &t.episode.trace) {
        view.max.x = view.max.x.max(p.position.x + crate::robot::RADIUS + 2.0);
        view.min.y = view.min.y.min(p.position.y - crate::robot::RADIUS - 4.0);
        view.max.y = view.max.y.max(p.position.y + crate::robot::RADIUS + 2.0);
    }
    Rect::new(
        view.min.x.max(full.min.x),
        view.min.y.max(full.min.y),
        view.max.x.min(full.max.x),
        view.max.y.min(full.max.y),
    )
}

/// One maze panel: its poster configuration and the trials run with it.
pub(super) struct TracePanel<'a> {
    config: PosterConfig,
    trials: Vec<&'a Trial>,
}

/// The panels of a traces picture: one per poster configuration in the room
/// tasks (where the poster decides the way), one for the others.
pub(super) fn trace_panels(task: Task, trials: &[Trial]) -> Vec<TracePanel<'_>> {
    let room_task = matches!(task, Task::GoToRoom | Task::Complex);
    let mut panels: Vec<TracePanel> = vec![];
    for t in trials {
        let config = t.setup.config;
        match panels.iter_mut().find(|p| !room_task || p.config == config) {
            Some(p) => p.trials.push(t),
            None => panels.push(TracePanel {
                config,
                trials: vec![t],
            }),
        }
    }
    if room_task {
        panels.sort_by_key(|p| PosterConfig::ALL.iter().position(|&c| c == p.config));
    }
    if panels.is_empty() {
        panels.push(TracePanel {
            config: PosterConfig::FIG2,
            trials: vec![],
        });
    }
    panels
}

/// A rate as a percentage to a tenth, so that a rare outcome never reads "0 %":
/// "87.6 %", "12 %", "0.4 %", "< 0.1 %".
pub(super) fn percent(rate: f64) -> String {
    let p = 100.0 * rate;
    if p > 0.0 && p < 0.05 {
        return "< 0.1 %".into();
    }
    let tenths = format!("{p:.1}");
    format!("{} %", tenths.strip_suffix(".0").unwrap_or(&tenths))
}

/// "success 80 %, collision 10 %, …" for the trials of one task.
pub(super) fn rates_text(task: Task, trials: &[&Trial]) -> String {
    let summary = Summary::new(task, trials.iter().map(|t| t.outcome));
    task.outcomes()
        .iter()
        .map(|o| {
            format!(
                "{} {}",
                o.name().replace('_', " "),
                percent(summary.rate(*o))
            )
        })
        .collect::<Vec<_>>()
        .join(", ")
}

/// The legend of a traces picture.
pub(super) fn traces_legend(
    task: Task,
    trials: &[Trial],
    panels: &[TracePanel],
) -> Vec<Vec<Entry>> {
    let all: Vec<&Trial> = trials.iter().collect();
    let summary = Summary::new(task, all.iter().map(|t| t.outcome));
    // one entry per sentence, so that a long rule wraps between them
    let (goal, success) = task.rule();
    let rule = vec![
        Entry::new(Mark::Heading, format!("The task: {goal}.")),
        Entry::new(Mark::Heading, format!("Success: {success}.")),
        Entry::new(Mark::Heading, "Any contact with a wall is a collision."),
    ];
    let mut outcomes = vec![Entry::new(
        Mark::Heading,
        format!(
            "{} replays; line colour = how the replay ended:",
            trials.len()
        ),
    )];
    outcomes.extend(task.outcomes().iter().map(|&o| {
        Entry::new(
            Mark::Line(outcome_colour(o)),
            format!(
                "{} {}",
                o.name().replace('_', " "),
                percent(summary.rate(o))
            ),
        )
    }));
    let mut maze = vec![
        Entry::new(
            Mark::Start(BLACK),
            format!(
                "start (each replay placed within ±{} cm, ±{:.0}° of it)",
                crate::tasks::PLACEMENT_POSITION,
                crate::tasks::PLACEMENT_HEADING.to_degrees()
            ),
        ),
        Entry::new(Mark::Arrow(BLACK), "final pose"),
    ];
    if task == Task::DeadEnd {
        maze.push(Entry::new(Mark::Body(BLACK), "body at the end"));
        maze.push(Entry::new(
            Mark::Swatch(TARGET_GAP),
            "where the body's front must end for a success",
        ));
    }
    if has_look(task) {
        maze.push(Entry::new(
            Mark::Swatch(ZONE),
            "zone where the look must end",
        ));
    }
    if let [panel] = panels {
        if task != Task::DeadEnd {
            maze.push(Entry::new(
                Mark::Wall(rgb(panel.config.poster), 7),
                format!("poster: {}", panel.config.poster),
            ));
            maze.push(Entry::new(
                Mark::Wall(rgb(panel.config.background), 4),
                format!("its background: {}", panel.config.background),
            ));
        }
    } else {
        maze.push(Entry::new(
            Mark::Heading,
            "thick wall: the poster, thin: its background (their colours as in each panel's title)",
        ));
    }
    vec![rule, outcomes, maze]
}

/// The distinct nominal start positions of `trials`, in order of appearance.
fn starts(trials: &[&Trial]) -> Vec<(f64, f64)> {
    let mut starts: Vec<(f64, f64)> = vec![];
    for t in trials {
        let p = t.setup.nominal_pose().position;
        if !starts.contains(&(p.x, p.y)) {
            starts.push((p.x, p.y));
        }
    }
    starts
}

/// Whether the task looks at the poster (and its pictures show the look zone).
pub(super) fn has_look(task: Task) -> bool {
    matches!(task, Task::Look | Task::Complex)
}

/// Fill of the dead-end task's target gap.
pub(super) const TARGET_GAP: RGBColor = RGBColor(255, 225, 120);

/// The maze with the replay traces coloured by outcome, an arrow for each final
/// pose, a legend and a scale bar (Figs. 3–4). The room tasks get one panel per
/// poster/background pair; the dead-end task is shown at the end of its corridor.
pub fn traces(path: &Path, task: Task, trials: &[Trial], title: &str) -> Result<()> {
    let panels = trace_panels(task, trials);
    let view = view_of(
        task,
        &panels
            .iter()
            .flat_map(|p| p.trials.clone())
            .collect::<Vec<_>>(),
    );
    // pixels per cm: the whole maze at 8 (5 in a grid of four), the dead end larger
    let (columns, rows, scale) = match (task, panels.len()) {
        (Task::DeadEnd, _) => (1, 1, 30.0),
        (_, 1) => (1, 1, MAZE_SCALE),
        (_, n) => (2, n.div_ceil(2), 5.5),
    };
    let panel_caption = if panels.len() > 1 { 26 } else { 0 };
    let panel_w = ((view.max.x - view.min.x) * scale) as u32 + 20;
    let panel_h = ((view.max.y - view.min.y) * scale) as u32 + 20 + panel_caption;
    let width = (panel_w * columns as u32).max(900);
    let legend = traces_legend(task, trials, &panels);
    // the legend's height depends on the text widths, measured on a scratch area
    let legend_h = {
        let mut scratch = vec![0u8; 3];
        let probe = BitMapBackend::with_buffer(&mut scratch, (1, 1)).into_drawing_area();
        fonts()?;
        legend_height(&probe, &legend, width as i32)?
    };
    let height = 40 + panel_h * rows as u32 + legend_h as u32;
    render!(
        path,
        (width, height),
        |root: &DrawingArea<_, Shift>| -> Result<()> {
            root.fill(&WHITE).map_err(plot_err)?;
            let root = root.titled(title, ("sans-serif", 22)).map_err(plot_err)?;
            let (maze_area, legend_area) = root.split_vertically(panel_h * rows as u32);
            let areas = maze_area.split_evenly((rows, columns));
            for (area, panel) in areas.iter().zip(&panels) {
                area.fill(&OUTSIDE).map_err(plot_err)?;
                let mut builder = ChartBuilder::on(area);
                builder.margin(10);
                let caption;
                if panels.len() > 1 {
                    caption = format!(
                        "{}: {} trials, {}",
                        panel_config_text(panel.config),
                        panel.trials.len(),
                        rates_text(task, &panel.trials)
                    );
                    builder.caption(&caption, ("sans-serif", 16));
                }
                let mut chart = builder
                    .build_cartesian_2d(view.min.x..view.max.x, view.min.y..view.max.y)
                    .map_err(plot_err)?;
                draw_maze(&mut chart, panel.config, view, has_look(task))?;
                room_labels(&mut chart, view)?;
                if task == Task::DeadEnd {
                    let x0 = world::DEAD_END_X + crate::tasks::DEAD_END_TARGET
                        - crate::tasks::DEAD_END_TOLERANCE;
                    let x1 = x0 + 2.0 * crate::tasks::DEAD_END_TOLERANCE;
                    let h = world::CORRIDOR_HALF_WIDTH;
                    chart
                        .draw_series(std::iter::once(Rectangle::new(
                            [(x0, -h), (x1, h)],
                            TARGET_GAP.filled(),
                        )))
                        .map_err(plot_err)?;
                }
                for t in &panel.trials {
                    let colour = outcome_colour(t.outcome);
                    let points: Vec<(f64, f64)> = t
                        .episode
                        .trace
                        .iter()
                        .map(|p| (p.position.x, p.position.y))
                        .collect();
                    draw_clipped(&mut chart, &points, view, colour.mix(0.7).stroke_width(2))?;
                    let end = t.episode.final_pose();
                    if task == Task::DeadEnd {
                        chart
                            .draw_series(std::iter::once(body(
                                &end,
                                colour.mix(0.35).stroke_width(1),
                            )))
                            .map_err(plot_err)?;
                    }
                    // inside the body where the body is drawn
                    let length = if task == Task::DeadEnd {
                        0.8 * crate::robot::RADIUS
                    } else {
                        5.0
                    };
                    chart
                        .draw_series(std::iter::once(arrow(&end, length, colour.stroke_width(2))))
                        .map_err(plot_err)?;
                }
                for p in starts(&panel.trials) {
                    chart
                        .draw_series([
                            Circle::new(p, START_RADIUS, WHITE.filled()),
                            Circle::new(p, START_RADIUS, BLACK.stroke_width(2)),
                        ])
                        .map_err(plot_err)?;
                }
                let (bar, at) = if task == Task::DeadEnd {
                    (5.0, (view.min.x + 3.0, view.min.y + 1.5))
                } else {
                    (10.0, (view.min.x + 4.0, view.min.y + 2.5))
                };
                scale_bar(&mut chart, at, bar)?;
            }
            draw_legend(&legend_area, &legend)?;
            Ok(())
        }
    )
}

/// "green poster on red background".
pub(super) fn panel_config_text(config: PosterConfig) -> String {
    format!(
        "{} poster on {} background",
        config.poster, config.background
    )
}

#[cfg(test)]
mod tests {
    use super::percent;

    #[test]
    fn a_rate_is_given_to_a_tenth_and_a_rare_one_is_never_zero() {
        assert_eq!(percent(0.876), "87.6 %");
        assert_eq!(percent(0.12), "12 %");
        assert_eq!(percent(0.004), "0.4 %");
        assert_eq!(percent(1.0 / 16000.0), "< 0.1 %");
        assert_eq!(percent(0.0), "0 %");
        assert_eq!(percent(1.0), "100 %");
    }
}

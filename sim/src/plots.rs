//! Pictures, as PNG or SVG chosen by the file extension: the maze with replay
//! traces (Figs. 3–4), the parameter studies (Figs. 5, 8, 10, 11, 13) and the
//! posterior of one replay over time.

use crate::eval::{Summary, Trial};
use crate::posterior::PosteriorHistory;
use crate::robot::Pose;
use crate::tasks::{Outcome, Task};
use crate::world::{self, Colour, Maze, PosterConfig, Rect, WallKind};
use anyhow::{anyhow, bail, Context, Result};
use plotters::coord::Shift;
use plotters::prelude::*;
use plotters::style::colors::colormaps::{ColorMap, ViridisRGB};
use std::path::Path;
use std::sync::OnceLock;

/// Image formats, by file extension.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Format {
    Png,
    Svg,
}

impl Format {
    pub fn of(path: &Path) -> Result<Format> {
        match path
            .extension()
            .and_then(|e| e.to_str())
            .map(|e| e.to_ascii_lowercase())
        {
            Some(e) if e == "png" => Ok(Format::Png),
            Some(e) if e == "svg" => Ok(Format::Svg),
            _ => bail!("{}: picture files must end in .png or .svg", path.display()),
        }
    }
}

/// Font files tried, in order, for the text in pictures.
const FONT_FILES: [&str; 4] = [
    "/usr/share/fonts/truetype/dejavu/DejaVuSans.ttf",
    "/usr/share/fonts/TTF/DejaVuSans.ttf",
    "/usr/share/fonts/dejavu/DejaVuSans.ttf",
    "/usr/share/fonts/truetype/liberation/LiberationSans-Regular.ttf",
];

/// Registers a sans-serif font for the pictures' text (once).
fn fonts() -> Result<()> {
    static DONE: OnceLock<std::result::Result<(), String>> = OnceLock::new();
    DONE.get_or_init(|| {
        let path = std::env::var("BTR_SIM_FONT")
            .ok()
            .into_iter()
            .chain(FONT_FILES.iter().map(|s| s.to_string()))
            .find(|p| Path::new(p).is_file())
            .ok_or_else(|| {
                format!("no font for the pictures' text: none of {FONT_FILES:?} exists (install fonts-dejavu-core, or set BTR_SIM_FONT to a .ttf file)")
            })?;
        let bytes = std::fs::read(&path).map_err(|e| format!("{path}: {e}"))?;
        let bytes: &'static [u8] = Box::leak(bytes.into_boxed_slice());
        for style in [FontStyle::Normal, FontStyle::Bold] {
            plotters::style::register_font("sans-serif", style, bytes)
                .map_err(|_| format!("{path}: not a TrueType font"))?;
        }
        Ok(())
    })
    .clone()
    .map_err(|e| anyhow!(e))
}

/// Draws into a PNG or SVG file with one body for both backends.
macro_rules! render {
    ($path:expr, $size:expr, $draw:expr) => {{
        let path: &Path = $path;
        fonts()?;
        if let Some(dir) = path.parent().filter(|d| !d.as_os_str().is_empty()) {
            std::fs::create_dir_all(dir).with_context(|| format!("creating {}", dir.display()))?;
        }
        match Format::of(path)? {
            Format::Png => {
                let root = BitMapBackend::new(path, $size).into_drawing_area();
                $draw(&root)?;
                root.present()
                    .with_context(|| format!("writing {}", path.display()))?;
            }
            Format::Svg => {
                let root = SVGBackend::new(path, $size).into_drawing_area();
                $draw(&root)?;
                root.present()
                    .with_context(|| format!("writing {}", path.display()))?;
            }
        }
        Ok(())
    }};
}

/// Turns a plotters error (which borrows nothing but is not always Send) into anyhow.
fn plot_err<E: std::fmt::Display>(e: E) -> anyhow::Error {
    anyhow!("drawing failed: {e}")
}

fn rgb(c: Colour) -> RGBColor {
    let [r, g, b] = c.rgb();
    RGBColor((r * 255.0) as u8, (g * 255.0) as u8, (b * 255.0) as u8)
}

const FLOOR: RGBColor = RGBColor(250, 250, 250);
const OUTSIDE: RGBColor = RGBColor(215, 215, 215);
const ZONE: RGBColor = RGBColor(150, 150, 150);
const COLLISION: RGBColor = RGBColor(30, 90, 220);
const SUCCESS_GREEN: RGBColor = RGBColor(20, 150, 40);
const FAILURE_RED: RGBColor = RGBColor(210, 30, 30);

/// Pixels per cm in maze pictures.
const MAZE_SCALE: f64 = 8.0;

fn maze_size() -> (u32, u32) {
    let b = world::BOUNDS;
    let margin = 60.0;
    (
        ((b.max.x - b.min.x + 8.0) * MAZE_SCALE) as u32,
        ((b.max.y - b.min.y + 8.0) * MAZE_SCALE + margin) as u32,
    )
}

type MazeChart<'a, DB> = ChartContext<
    'a,
    DB,
    Cartesian2d<plotters::coord::types::RangedCoordf64, plotters::coord::types::RangedCoordf64>,
>;

/// The maze: floors, the look zone, the walls with poster and background colours.
fn draw_maze<DB: DrawingBackend>(
    chart: &mut MazeChart<'_, DB>,
    config: PosterConfig,
) -> Result<()> {
    let h = world::CORRIDOR_HALF_WIDTH;
    let rect =
        |r: Rect, c: RGBColor| Rectangle::new([(r.min.x, r.min.y), (r.max.x, r.max.y)], c.filled());
    let floors = [
        (Rect::new(world::DEAD_END_X, -h, world::AREA_WEST, h), FLOOR),
        (
            Rect::new(world::AREA_WEST, -h, world::AREA_EAST, world::AREA_NORTH),
            FLOOR,
        ),
        (Rect::new(world::AREA_EAST, -h, world::BRANCH_X.1, h), FLOOR),
        (
            Rect::new(
                world::BRANCH_X.0,
                h,
                world::BRANCH_X.1,
                world::GREEN_ROOM_SOUTH,
            ),
            FLOOR,
        ),
        (world::GREEN_ROOM, RGBColor(200, 235, 200)),
        (world::RED_ROOM, RGBColor(245, 205, 205)),
        (world::LOOK_ZONE, ZONE),
    ];
    chart
        .draw_series(floors.iter().map(|&(r, c)| rect(r, c)))
        .map_err(plot_err)?;
    let maze = Maze::new(config);
    chart
        .draw_series(maze.walls().iter().map(|w| {
            let (colour, width) = match w.kind {
                WallKind::Plain => (BLACK, 2),
                WallKind::Poster => (rgb(w.colour), 7),
                WallKind::Background => (rgb(w.colour), 4),
            };
            PathElement::new(
                vec![(w.a.x, w.a.y), (w.b.x, w.b.y)],
                colour.stroke_width(width),
            )
        }))
        .map_err(plot_err)?;
    Ok(())
}

/// An arrow showing a pose: a shaft along the heading and a two-stroke head.
fn arrow(pose: &Pose, style: ShapeStyle) -> PathElement<(f64, f64)> {
    let p = pose.position;
    let tip = p + world::Vec2::from_angle(pose.heading) * 5.0;
    let back =
        |da: f64| tip + world::Vec2::from_angle(pose.heading + std::f64::consts::PI + da) * 2.0;
    let (l, r) = (back(0.5), back(-0.5));
    PathElement::new(
        vec![
            (p.x, p.y),
            (tip.x, tip.y),
            (l.x, l.y),
            (tip.x, tip.y),
            (r.x, r.y),
        ],
        style,
    )
}

/// How a trace is drawn: colour and whether dashed (Figs. 3–4).
fn trace_style(task: Task, trial: &Trial) -> (RGBColor, bool) {
    let room_task = matches!(task, Task::GoToRoom | Task::Complex);
    match trial.outcome {
        Outcome::Collision => (COLLISION, false),
        Outcome::Success if room_task => (rgb(trial.setup.target_room()), false),
        Outcome::Success => (SUCCESS_GREEN, false),
        _ if room_task => (rgb(trial.setup.target_room()), true),
        _ => (FAILURE_RED, false),
    }
}

/// The maze with the replay traces coloured by outcome and an arrow for each final pose (Figs. 3–4).
pub fn traces(path: &Path, task: Task, trials: &[Trial], title: &str) -> Result<()> {
    let config = trials
        .first()
        .map(|t| t.setup.config)
        .unwrap_or(PosterConfig::FIG2);
    render!(
        path,
        maze_size(),
        |root: &DrawingArea<_, Shift>| -> Result<()> {
            root.fill(&OUTSIDE).map_err(plot_err)?;
            let b = world::BOUNDS;
            let mut chart = ChartBuilder::on(root)
                .caption(title, ("sans-serif", 22))
                .margin(10)
                .build_cartesian_2d(b.min.x - 3.0..b.max.x + 3.0, b.min.y - 3.0..b.max.y + 3.0)
                .map_err(plot_err)?;
            draw_maze(&mut chart, config)?;
            for t in trials {
                let (colour, dashed) = trace_style(task, t);
                let points: Vec<(f64, f64)> = t
                    .episode
                    .trace
                    .iter()
                    .map(|p| (p.position.x, p.position.y))
                    .collect();
                let style = colour.mix(0.75).stroke_width(2);
                if dashed {
                    chart
                        .draw_series(DashedLineSeries::new(points, 6, 4, style))
                        .map_err(plot_err)?;
                } else {
                    chart
                        .draw_series(LineSeries::new(points, style))
                        .map_err(plot_err)?;
                }
                chart
                    .draw_series(std::iter::once(arrow(
                        &t.episode.final_pose(),
                        colour.stroke_width(2),
                    )))
                    .map_err(plot_err)?;
            }
            // legend: one line per outcome present
            let summary = Summary::new(task, trials.iter().map(|t| t.outcome));
            let text = task
                .outcomes()
                .iter()
                .map(|o| {
                    format!(
                        "{} {:.0}%",
                        o.name().replace('_', " "),
                        100.0 * summary.rate(*o)
                    )
                })
                .collect::<Vec<_>>()
                .join("   ");
            let style = ("sans-serif", 16).into_font().color(&BLACK);
            root.draw(&Text::new(
                format!("{} trials: {text}", trials.len()),
                (20, 45),
                style,
            ))
            .map_err(plot_err)?;
            Ok(())
        }
    )
}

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

/// Colour of an outcome class in the stacked charts.
pub fn outcome_colour(o: Outcome) -> RGBColor {
    match o {
        Outcome::Success => SUCCESS_GREEN,
        Outcome::Collision => COLLISION,
        Outcome::WrongRoom => RGBColor(230, 140, 20),
        Outcome::NotInFront => RGBColor(200, 60, 160),
        Outcome::NotLooking => RGBColor(120, 60, 200),
        Outcome::Stopped => RGBColor(130, 130, 130),
    }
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

/// Heat maps of p(I) per demonstration over time (top) and p(τ | I) of one
/// demonstration over time (bottom), with p_end: why a replay went where it went.
pub fn posterior(path: &Path, history: &PosteriorHistory, title: &str) -> Result<()> {
    let steps = history.p_demo.len();
    if steps == 0 {
        bail!("{}: the replay has no steps to draw", path.display());
    }
    let demos = history.p_demo[0].len();
    let samples = history.p_time[0].len();
    render!(
        path,
        (1100, 900),
        |root: &DrawingArea<_, Shift>| -> Result<()> {
            root.fill(&WHITE).map_err(plot_err)?;
            let root = root.titled(title, ("sans-serif", 22)).map_err(plot_err)?;
            let (top, bottom) = root.split_vertically(420);
            let cell = |x: usize, y: usize, v: f64| {
                let c = ViridisRGB.get_color(v.clamp(0.0, 1.0) as f32);
                Rectangle::new(
                    [(x as f64, y as f64), (x as f64 + 1.0, y as f64 + 1.0)],
                    c.filled(),
                )
            };
            // p(I) per demonstration
            let mut chart = ChartBuilder::on(&top)
                .caption("p(I = i) after each observation", ("sans-serif", 17))
                .margin(10)
                .x_label_area_size(35)
                .y_label_area_size(60)
                .build_cartesian_2d(0.0..steps as f64, 0.0..demos as f64)
                .map_err(plot_err)?;
            chart
                .configure_mesh()
                .disable_mesh()
                .x_desc("replay step (0.1 s)")
                .y_desc("demonstration i")
                .draw()
                .map_err(plot_err)?;
            chart
                .draw_series(
                    (0..steps)
                        .flat_map(|t| (0..demos).map(move |i| (t, i)))
                        .map(|(t, i)| cell(t, i, history.p_demo[t][i])),
                )
                .map_err(plot_err)?;
            chart
                .draw_series(std::iter::once(PathElement::new(
                    vec![
                        (0.0, history.demo as f64 + 0.5),
                        (steps as f64, history.demo as f64 + 0.5),
                    ],
                    RED.mix(0.5).stroke_width(1),
                )))
                .map_err(plot_err)?;
            // p(τ | I) of the chosen demonstration, normalised per step so its shape shows
            let name = history
                .demo_names
                .get(history.demo)
                .cloned()
                .unwrap_or_default();
            let mut chart = ChartBuilder::on(&bottom)
                .caption(
                    format!(
                        "p(τ | I = {}) {name}, scaled to its maximum per step; white: p_end",
                        history.demo
                    ),
                    ("sans-serif", 17),
                )
                .margin(10)
                .x_label_area_size(35)
                .y_label_area_size(60)
                .build_cartesian_2d(0.0..steps as f64, 0.0..samples as f64)
                .map_err(plot_err)?;
            chart
                .configure_mesh()
                .disable_mesh()
                .x_desc("replay step (0.1 s)")
                .y_desc("τ (sample)")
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
            let p_end: Vec<(f64, f64)> = history
                .p_end
                .iter()
                .enumerate()
                .map(|(t, p)| (t as f64 + 0.5, p * samples as f64))
                .collect();
            chart
                .draw_series(LineSeries::new(p_end, WHITE.stroke_width(2)))
                .map_err(plot_err)?;
            Ok(())
        }
    )
}

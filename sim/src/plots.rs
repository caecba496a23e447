//! Pictures, as PNG or SVG chosen by the file extension: the maze with replay
//! traces (Figs. 3–4), the parameter studies (Figs. 5, 8, 10, 11, 13) and the
//! posterior of one replay over time.

use crate::analysis::summary::Summary;
use crate::posterior::PosteriorHistory;
use crate::robot::Pose;
use crate::run::trial::Trial;
use crate::tasks::{Outcome, Task};
use crate::world::{self, Colour, Maze, PosterConfig, Rect, WallKind};
use anyhow::{anyhow, bail, Context, Result};
use plotters::coord::Shift;
use plotters::prelude::*;
use plotters::style::colors::colormaps::{ColorMap, ViridisRGB};
use plotters::style::text_anchor::{HPos, Pos, VPos};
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

/// Pixels per cm in maze pictures.
const MAZE_SCALE: f64 = 8.0;

type MazeChart<'a, DB> = ChartContext<
    'a,
    DB,
    Cartesian2d<plotters::coord::types::RangedCoordf64, plotters::coord::types::RangedCoordf64>,
>;

/// The maze within `view`: floors, the look zone if `show_zone`, the walls with
/// poster and background colours.
fn draw_maze<DB: DrawingBackend>(
    chart: &mut MazeChart<'_, DB>,
    config: PosterConfig,
    view: Rect,
    show_zone: bool,
) -> Result<()> {
    let h = world::CORRIDOR_HALF_WIDTH;
    // floors cut to the view
    let rect = |r: Rect, c: RGBColor| {
        let (x0, y0) = (r.min.x.max(view.min.x), r.min.y.max(view.min.y));
        let (x1, y1) = (r.max.x.min(view.max.x), r.max.y.min(view.max.y));
        Rectangle::new([(x0, y0), (x1.max(x0), y1.max(y0))], c.filled())
    };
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
    ];
    chart
        .draw_series(floors.iter().map(|&(r, c)| rect(r, c)))
        .map_err(plot_err)?;
    chart
        .draw_series(show_zone.then(|| rect(world::LOOK_ZONE, ZONE)))
        .map_err(plot_err)?;
    let maze = Maze::new(config);
    chart
        .draw_series(maze.walls().iter().filter_map(|w| {
            let (colour, width) = match w.kind {
                WallKind::Plain => (BLACK, 2),
                WallKind::Poster => (rgb(w.colour), 7),
                WallKind::Background => (rgb(w.colour), 4),
            };
            let (a, b) = clip_segment((w.a.x, w.a.y), (w.b.x, w.b.y), view)?;
            Some(PathElement::new(vec![a, b], colour.stroke_width(width)))
        }))
        .map_err(plot_err)?;
    Ok(())
}

/// An arrow showing a pose: a shaft along the heading and a two-stroke head.
fn arrow(pose: &Pose, length: f64, style: ShapeStyle) -> PathElement<(f64, f64)> {
    let p = pose.position;
    let tip = p + world::Vec2::from_angle(pose.heading) * length;
    let back = |da: f64| {
        tip + world::Vec2::from_angle(pose.heading + std::f64::consts::PI + da) * (0.4 * length)
    };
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

/// A mark drawn before a legend entry's text.
#[derive(Clone, Copy)]
enum Mark {
    /// A short line, as the replay traces.
    Line(RGBColor),
    /// An arrow, as the final poses.
    Arrow(RGBColor),
    /// A wall segment of the given width.
    Wall(RGBColor, u32),
    /// A filled square, as a floor or a zone.
    Swatch(RGBColor),
    /// A circle outline, as the robot's body.
    Body(RGBColor),
    /// No mark: the text heads a group of entries.
    Heading,
}

/// One entry of a legend: a mark and what it means.
struct Entry {
    mark: Mark,
    text: String,
}

impl Entry {
    fn new(mark: Mark, text: impl Into<String>) -> Self {
        Entry {
            mark,
            text: text.into(),
        }
    }
}

/// Font size of legend texts.
const LEGEND_FONT: u32 = 16;
/// Height of one legend line (pixels).
const LEGEND_LINE: i32 = 24;

/// Legend lines of `entries` laid out left to right in `width` pixels, each line a list of (x, entry index).
fn legend_layout<DB: DrawingBackend>(
    area: &DrawingArea<DB, Shift>,
    lines: &[Vec<Entry>],
    width: i32,
) -> Result<Vec<Vec<(i32, usize, usize)>>> {
    let font: TextStyle = ("sans-serif", LEGEND_FONT).into();
    let mut rows = vec![];
    for (l, line) in lines.iter().enumerate() {
        let mut row = vec![];
        let mut x = 10;
        for (k, e) in line.iter().enumerate() {
            let (w, _) = area.estimate_text_size(&e.text, &font).map_err(plot_err)?;
            let mark = if matches!(e.mark, Mark::Heading) {
                0
            } else {
                34
            };
            let needed = mark + w as i32 + 22;
            if x > 10 && x + needed > width {
                rows.push(std::mem::take(&mut row));
                x = 30;
            }
            row.push((x, l, k));
            x += needed;
        }
        rows.push(row);
    }
    Ok(rows)
}

/// Height in pixels of the legend of `lines` drawn `width` pixels wide.
fn legend_height<DB: DrawingBackend>(
    area: &DrawingArea<DB, Shift>,
    lines: &[Vec<Entry>],
    width: i32,
) -> Result<i32> {
    Ok(legend_layout(area, lines, width)?.len() as i32 * LEGEND_LINE + 12)
}

/// Draws a legend: each line of entries from the left, wrapped to the area's width.
fn draw_legend<DB: DrawingBackend>(
    area: &DrawingArea<DB, Shift>,
    lines: &[Vec<Entry>],
) -> Result<()> {
    let (width, _) = area.dim_in_pixel();
    let rows = legend_layout(area, lines, width as i32)?;
    let font = ("sans-serif", LEGEND_FONT).into_font().color(&BLACK);
    for (r, row) in rows.iter().enumerate() {
        let y = 6 + r as i32 * LEGEND_LINE + LEGEND_LINE / 2;
        for &(x, l, k) in row {
            let e = &lines[l][k];
            let tx = match e.mark {
                Mark::Heading => x,
                _ => x + 34,
            };
            match e.mark {
                Mark::Line(c) => area
                    .draw(&PathElement::new(
                        vec![(x, y), (x + 26, y)],
                        c.stroke_width(3),
                    ))
                    .map_err(plot_err)?,
                Mark::Arrow(c) => area
                    .draw(&PathElement::new(
                        vec![
                            (x, y),
                            (x + 26, y),
                            (x + 19, y - 6),
                            (x + 26, y),
                            (x + 19, y + 6),
                        ],
                        c.stroke_width(2),
                    ))
                    .map_err(plot_err)?,
                Mark::Wall(c, w) => area
                    .draw(&PathElement::new(
                        vec![(x, y), (x + 26, y)],
                        c.stroke_width(w),
                    ))
                    .map_err(plot_err)?,
                Mark::Swatch(c) => {
                    area.draw(&Rectangle::new([(x, y - 8), (x + 26, y + 8)], c.filled()))
                        .map_err(plot_err)?;
                    area.draw(&Rectangle::new([(x, y - 8), (x + 26, y + 8)], BLACK))
                        .map_err(plot_err)?;
                }
                Mark::Body(c) => area
                    .draw(&Circle::new((x + 13, y), 8, c.stroke_width(2)))
                    .map_err(plot_err)?,
                Mark::Heading => {}
            }
            area.draw(&Text::new(e.text.clone(), (tx, y), font.pos(left_centre())))
                .map_err(plot_err)?;
        }
    }
    Ok(())
}

/// Text anchored at its left end, centred vertically.
fn left_centre() -> Pos {
    Pos::new(HPos::Left, VPos::Center)
}

/// Clips the segment a–b to `view` (Liang–Barsky); None when it lies outside.
fn clip_segment(a: (f64, f64), b: (f64, f64), view: Rect) -> Option<((f64, f64), (f64, f64))> {
    let (dx, dy) = (b.0 - a.0, b.1 - a.1);
    let (mut t0, mut t1) = (0.0_f64, 1.0_f64);
    for (p, q) in [
        (-dx, a.0 - view.min.x),
        (dx, view.max.x - a.0),
        (-dy, a.1 - view.min.y),
        (dy, view.max.y - a.1),
    ] {
        if p == 0.0 {
            if q < 0.0 {
                return None;
            }
        } else {
            let t = q / p;
            if p < 0.0 {
                t0 = t0.max(t);
            } else {
                t1 = t1.min(t);
            }
        }
    }
    (t0 <= t1).then_some((
        (a.0 + t0 * dx, a.1 + t0 * dy),
        (a.0 + t1 * dx, a.1 + t1 * dy),
    ))
}

/// The parts of a polyline inside `view`, as separate polylines.
fn clip_path(points: &[(f64, f64)], view: Rect) -> Vec<Vec<(f64, f64)>> {
    let mut parts: Vec<Vec<(f64, f64)>> = vec![];
    let mut open = false;
    for w in points.windows(2) {
        match clip_segment(w[0], w[1], view) {
            Some((a, b)) => {
                if !open {
                    parts.push(vec![a]);
                }
                parts.last_mut().expect("an open part").push(b);
                // a segment cut at its end closes the part
                open = b == w[1];
            }
            None => open = false,
        }
    }
    parts
}

/// Draws the visible parts of a polyline.
fn draw_clipped<DB: DrawingBackend>(
    chart: &mut MazeChart<'_, DB>,
    points: &[(f64, f64)],
    view: Rect,
    style: ShapeStyle,
) -> Result<()> {
    for part in clip_path(points, view) {
        chart
            .draw_series(std::iter::once(PathElement::new(part, style)))
            .map_err(plot_err)?;
    }
    Ok(())
}

/// The part of the maze a traces picture shows: all of it, or for the dead-end
/// task the end of the left corridor (and wherever the traces went).
fn view_of(task: Task, trials: &[&Trial]) -> Rect {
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
struct TracePanel<'a> {
    config: PosterConfig,
    trials: Vec<&'a Trial>,
}

/// The panels of a traces picture: one per poster configuration in the room
/// tasks (where the poster decides the way), one for the others.
fn trace_panels(task: Task, trials: &[Trial]) -> Vec<TracePanel<'_>> {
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

/// "success 80 %, collision 10 %, …" for the trials of one task.
fn rates_text(task: Task, trials: &[&Trial]) -> String {
    let summary = Summary::new(task, trials.iter().map(|t| t.outcome));
    task.outcomes()
        .iter()
        .map(|o| {
            format!(
                "{} {:.0} %",
                o.name().replace('_', " "),
                100.0 * summary.rate(*o)
            )
        })
        .collect::<Vec<_>>()
        .join(", ")
}

/// A scale bar of `cm` centimetres with its label, its left end at `at`.
fn scale_bar<DB: DrawingBackend>(
    chart: &mut MazeChart<'_, DB>,
    at: (f64, f64),
    cm: f64,
) -> Result<()> {
    let tick = cm / 12.0;
    chart
        .draw_series(std::iter::once(PathElement::new(
            vec![
                (at.0, at.1 + tick),
                (at.0, at.1),
                (at.0 + cm, at.1),
                (at.0 + cm, at.1 + tick),
            ],
            BLACK.stroke_width(3),
        )))
        .map_err(plot_err)?;
    chart
        .draw_series(std::iter::once(Text::new(
            format!("{cm} cm"),
            (at.0 + cm + tick, at.1),
            ("sans-serif", 15)
                .into_font()
                .color(&BLACK)
                .pos(left_centre()),
        )))
        .map_err(plot_err)?;
    Ok(())
}

/// Names the rooms on their floors (when in view).
fn room_labels<DB: DrawingBackend>(chart: &mut MazeChart<'_, DB>, view: Rect) -> Result<()> {
    // in corners away from the way in, where few traces go
    let (g, r) = (world::GREEN_ROOM, world::RED_ROOM);
    for (name, at, anchor) in [
        (
            "green room",
            (g.min.x + 1.0, g.max.y - 1.0),
            Pos::new(HPos::Left, VPos::Top),
        ),
        (
            "red room",
            (r.max.x - 1.0, r.min.y + 1.0),
            Pos::new(HPos::Right, VPos::Bottom),
        ),
    ] {
        if view.contains(world::Vec2::new(at.0, at.1)) {
            chart
                .draw_series(std::iter::once(Text::new(
                    name,
                    at,
                    ("sans-serif", 15)
                        .into_font()
                        .color(&RGBColor(60, 60, 60))
                        .pos(anchor),
                )))
                .map_err(plot_err)?;
        }
    }
    Ok(())
}

/// The robot's body (a circle of its radius) at a pose, as a polygon in maze coordinates.
fn body(pose: &Pose, style: ShapeStyle) -> PathElement<(f64, f64)> {
    let r = crate::robot::RADIUS;
    let p = pose.position;
    PathElement::new(
        (0..=36)
            .map(|k| {
                let a = k as f64 * std::f64::consts::TAU / 36.0;
                (p.x + r * a.cos(), p.y + r * a.sin())
            })
            .collect::<Vec<_>>(),
        style,
    )
}

/// The legend of a traces picture.
fn traces_legend(task: Task, trials: &[Trial], panels: &[TracePanel]) -> Vec<Vec<Entry>> {
    let all: Vec<&Trial> = trials.iter().collect();
    let summary = Summary::new(task, all.iter().map(|t| t.outcome));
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
                "{} {:.0} %",
                o.name().replace('_', " "),
                100.0 * summary.rate(o)
            ),
        )
    }));
    let mut maze = vec![Entry::new(Mark::Arrow(BLACK), "final pose")];
    if task == Task::DeadEnd {
        maze.push(Entry::new(Mark::Body(BLACK), "body at the end"));
        maze.push(Entry::new(
            Mark::Swatch(TARGET_GAP),
            format!(
                "success: the body ends {} ± {} cm from the wall, here",
                crate::tasks::DEAD_END_TARGET,
                crate::tasks::DEAD_END_TOLERANCE
            ),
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
    vec![outcomes, maze]
}

/// Whether the task looks at the poster (and its pictures show the look zone).
fn has_look(task: Task) -> bool {
    matches!(task, Task::Look | Task::Complex)
}

/// Fill of the dead-end task's target gap.
const TARGET_GAP: RGBColor = RGBColor(255, 225, 120);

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
fn panel_config_text(config: PosterConfig) -> String {
    format!(
        "{} poster on {} background",
        config.poster, config.background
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

/// Colour of the p_end curve in the posterior picture.
const P_END: RGBColor = RGBColor(255, 120, 0);
/// Colour of the line marking the demonstration whose p(τ | I) is drawn.
const CHOSEN: RGBColor = RGBColor(230, 30, 30);
/// Colour of the line marking the step at which the replay finished.
const FINISHED: RGBColor = RGBColor(235, 235, 235);

/// Width (pixels) of the column naming demonstrations beside the p(I) panel.
const NAMES_WIDTH: u32 = 400;
/// Width (pixels) of a colour bar with its labels.
const COLOUR_BAR_WIDTH: u32 = 110;

/// A vertical colour bar of the viridis map from 0 to 1, titled `label`.
fn colour_bar<DB: DrawingBackend>(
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
fn named_demos(history: &PosteriorHistory) -> Vec<usize> {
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
fn integer_label(v: &f64) -> String {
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
            Mark::Swatch(FINISHED),
            format!("step {t}: the replay reported it had finished (light line)"),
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

//! The maze in a picture: floors, walls and poster, the robot's body and
//! arrows, traces clipped to the view, a scale bar and the rooms' names.

use super::canvas::{plot_err, rgb};
use super::legend::left_centre;
use crate::robot::Pose;
use crate::world::{self, Maze, PosterConfig, Rect, WallKind};
use anyhow::Result;
use plotters::prelude::*;
use plotters::style::text_anchor::{HPos, Pos, VPos};

pub(super) const FLOOR: RGBColor = RGBColor(250, 250, 250);

pub(super) const ZONE: RGBColor = RGBColor(150, 150, 150);

pub(super) type MazeChart<'a, DB> = ChartContext<
    'a,
    DB,
    Cartesian2d<plotters::coord::types::RangedCoordf64, plotters::coord::types::RangedCoordf64>,
>;

/// The maze within `view`: floors, the look zone if `show_zone`, the walls with
/// poster and background colours.
pub(super) fn draw_maze<DB: DrawingBackend>(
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
pub(super) fn arrow(pose: &Pose, length: f64, style: ShapeStyle) -> PathElement<(f64, f64)> {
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

/// Clips the segment a–b to `view` (Liang–Barsky); None when it lies outside.
pub(super) fn clip_segment(
    a: (f64, f64),
    b: (f64, f64),
    view: Rect,
) -> Option<((f64, f64), (f64, f64))> {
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
pub(super) fn clip_path(points: &[(f64, f64)], view: Rect) -> Vec<Vec<(f64, f64)>> {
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
pub(super) fn draw_clipped<DB: DrawingBackend>(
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

/// A scale bar of `cm` centimetres with its label, its left end at `at`.
pub(super) fn scale_bar<DB: DrawingBackend>(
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
pub(super) fn room_labels<DB: DrawingBackend>(
    chart: &mut MazeChart<'_, DB>,
    view: Rect,
) -> Result<()> {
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
pub(super) fn body(pose: &Pose, style: ShapeStyle) -> PathElement<(f64, f64)> {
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

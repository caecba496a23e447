//! Legends: entries of a mark and a text, laid out in lines.

use super::canvas::plot_err;
use anyhow::Result;
use plotters::coord::Shift;
use plotters::element::DashedPathElement;
use plotters::prelude::*;
use plotters::style::text_anchor::{HPos, Pos, VPos};

/// A mark drawn before a legend entry's text.
#[derive(Clone, Copy)]
pub(super) enum Mark {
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
    /// A small circle outline, as a start position.
    Start(RGBColor),
    /// A line over a filled square: a line drawn over a background of that colour.
    LineOn(RGBColor, RGBColor),
    /// A dashed frame, as around a marked bar.
    DashedFrame(RGBColor),
    /// No mark: the text heads a group of entries.
    Heading,
}

/// One entry of a legend: a mark and what it means.
pub(super) struct Entry {
    pub(super) mark: Mark,
    pub(super) text: String,
}

impl Entry {
    pub(super) fn new(mark: Mark, text: impl Into<String>) -> Self {
        Entry {
            mark,
            text: text.into(),
        }
    }
}

/// Radius (pixels) of the circle marking a start position, in pictures and legends.
pub(super) const START_RADIUS: i32 = 6;

/// Font size of legend texts.
pub(super) const LEGEND_FONT: u32 = 16;
/// Height of one legend line (pixels).
pub(super) const LEGEND_LINE: i32 = 24;

/// Legend lines of `entries` laid out left to right in `width` pixels, each line a list of (x, entry index).
pub(super) fn legend_layout<DB: DrawingBackend>(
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
pub(super) fn legend_height<DB: DrawingBackend>(
    area: &DrawingArea<DB, Shift>,
    lines: &[Vec<Entry>],
    width: i32,
) -> Result<i32> {
    Ok(legend_layout(area, lines, width)?.len() as i32 * LEGEND_LINE + 12)
}

/// Draws a legend: each line of entries from the left, wrapped to the area's width.
pub(super) fn draw_legend<DB: DrawingBackend>(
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
                Mark::Start(c) => area
                    .draw(&Circle::new((x + 13, y), START_RADIUS, c.stroke_width(2)))
                    .map_err(plot_err)?,
                Mark::LineOn(line, background) => {
                    area.draw(&Rectangle::new(
                        [(x, y - 8), (x + 26, y + 8)],
                        background.filled(),
                    ))
                    .map_err(plot_err)?;
                    area.draw(&PathElement::new(
                        vec![(x + 13, y - 8), (x + 13, y + 8)],
                        line.stroke_width(2),
                    ))
                    .map_err(plot_err)?;
                }
                Mark::DashedFrame(c) => area
                    .draw(&DashedPathElement::new(
                        vec![
                            (x, y - 8),
                            (x + 26, y - 8),
                            (x + 26, y + 8),
                            (x, y + 8),
                            (x, y - 8),
                        ],
                        4,
                        3,
                        c.stroke_width(2),
                    ))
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
pub(super) fn left_centre() -> Pos {
    Pos::new(HPos::Left, VPos::Center)
}

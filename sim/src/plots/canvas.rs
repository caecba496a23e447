//! What every picture uses: the file formats, the fonts, drawing into a PNG
//! or SVG file with one body for both (`render!`), and the outcome colours.

use crate::tasks::Outcome;
use crate::world::Colour;
use anyhow::{anyhow, bail, Result};
use plotters::prelude::*;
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
pub(super) const FONT_FILES: [&str; 4] = [
    "/usr/share/fonts/truetype/dejavu/DejaVuSans.ttf",
    "/usr/share/fonts/TTF/DejaVuSans.ttf",
    "/usr/share/fonts/dejavu/DejaVuSans.ttf",
    "/usr/share/fonts/truetype/liberation/LiberationSans-Regular.ttf",
];

/// Registers a sans-serif font for the pictures' text (once).
pub(super) fn fonts() -> Result<()> {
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
pub(super) fn plot_err<E: std::fmt::Display>(e: E) -> anyhow::Error {
    anyhow!("drawing failed: {e}")
}

pub(super) fn rgb(c: Colour) -> RGBColor {
    let [r, g, b] = c.rgb();
    RGBColor((r * 255.0) as u8, (g * 255.0) as u8, (b * 255.0) as u8)
}

pub(super) const COLLISION: RGBColor = RGBColor(30, 90, 220);
pub(super) const SUCCESS_GREEN: RGBColor = RGBColor(20, 150, 40);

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

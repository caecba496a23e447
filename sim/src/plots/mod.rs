//! Pictures, as PNG or SVG chosen by the file extension: the maze with replay
//! traces (Figs. 3–4, `traces.rs`), the parameter studies (Figs. 5, 8, 10, 11,
//! 13, `charts.rs`) and the posterior of one replay over time (`posterior.rs`).
//! `canvas.rs` holds the formats, the fonts and the outcome colours, `maze.rs`
//! draws the maze and `legend.rs` the legends.

// `render!` (in canvas) is used by the modules declared after it.
#[macro_use]
mod canvas;
mod charts;
mod legend;
mod maze;
mod posterior;
mod traces;

pub use canvas::{outcome_colour, Format};
pub use charts::{
    outcome_bars, rate_lines, scatter_panels, spread_bars, BarChart, BarGroup, OutcomePanel,
    RateChart, ScatterPanel, Series,
};
pub use posterior::{draw_posterior, posterior};
pub use traces::traces;

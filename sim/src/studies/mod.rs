//! The parameter studies of §4.3–§4.6 (`btr-sim sweep`), one module per
//! quantity studied, scaled down in trial counts (the paper runs 100–4000
//! trials per point):
//!
//! - [`time_stretch`]: θ_τ, the time stretch (Figs. 5 and 8);
//! - [`demo_count`]: the number of demonstrations (Figs. 6 and 13);
//! - [`jumps`]: θ_I, the jumps between demonstrations (Fig. 10);
//! - [`parameters`]: θ_τ, θ_I and α one at a time on the complex task (Fig. 11);
//! - [`tuning`]: the parameters `btr tune` chooses from the demonstrations, in closed loop.
//!
//! This module holds what they share: the sizes of a run, the points and bars
//! they write, their pictures, and [`redraw`], which draws the pictures again
//! from the JSON files a sweep wrote.

use crate::analysis::summary::{StoredSummary, Summary};
use crate::plots::{self, OutcomePanel, Series};
use crate::run::record::Recording;
use crate::run::streams::{stream_rng, Stream};
use crate::run::trial::Trial;
use crate::run::{model, parallel, record};
use crate::tasks::{self, Outcome, Setup, Task};
use anyhow::{Context, Result};
use btr::Params;
use serde::{Deserialize, Serialize};
use std::path::{Path, PathBuf};

pub mod demo_count;
pub mod jumps;
pub mod parameters;
pub mod time_stretch;
pub mod tuning;

/// Sizes of a sweep run.
#[derive(Clone, Copy, Debug)]
pub struct SweepSize {
    /// Trials per plotted point.
    pub trials: usize,
    /// Random selections of training demonstrations per point (Figs. 6, 8, 13 right).
    pub selections: usize,
}

/// A point of a rate curve, written to the sweep's JSON file too.
#[derive(Clone, Debug, Serialize, Deserialize)]
pub struct Point {
    pub series: String,
    pub x: f64,
    pub rate: f64,
}

fn with(base: &Params, f: impl FnOnce(&mut Params)) -> Params {
    let mut p = base.clone();
    f(&mut p);
    p
}

fn success_rate(task: Task, trials: &[Trial]) -> f64 {
    Summary::new(task, trials.iter().map(|t| t.outcome)).rate(Outcome::Success)
}

fn median(mut v: Vec<f64>) -> f64 {
    v.sort_by(f64::total_cmp);
    let n = v.len();
    if n % 2 == 1 {
        v[n / 2]
    } else {
        (v[n / 2 - 1] + v[n / 2]) / 2.0
    }
}

/// Median over random selections of `n` dead-end demonstrations of the success rate at each test gap.
fn dead_end_curve(
    recordings: &[Recording],
    n: usize,
    params: &Params,
    seed: u64,
    size: SweepSize,
    series: &str,
) -> Result<Vec<Point>> {
    let gaps = tasks::dead_end_test_gaps();
    let mut rates = vec![vec![]; gaps.len()];
    for s in 0..size.selections {
        let chosen = record::select_random(
            recordings,
            n,
            &mut stream_rng(seed, Stream::Select, s as u64),
        );
        let model = model::build_model(&chosen, params)?;
        for (g, &gap) in gaps.iter().enumerate() {
            let setups = vec![Setup::dead_end(gap); size.trials];
            let trials = parallel::run_trials(
                &model,
                &setups,
                seed ^ (((s * 1000 + g) as u64) << 32),
                None,
            )?;
            rates[g].push(success_rate(Task::DeadEnd, &trials));
        }
    }
    Ok(gaps
        .iter()
        .zip(rates)
        .map(|(&x, r)| Point {
            series: series.to_string(),
            x,
            rate: median(r),
        })
        .collect())
}

/// A bar of a stacked outcome chart, also written to the sweep's JSON file.
#[derive(Clone, Debug, Serialize)]
pub struct Bar {
    pub panel: String,
    pub label: String,
    pub summary: Summary,
}

fn summarise(task: Task, trials: &[Trial]) -> Summary {
    Summary::new(task, trials.iter().map(|t| t.outcome))
}

/// Writes `base`.png and `base`.svg.
fn both(base: &Path) -> [PathBuf; 2] {
    [base.with_extension("png"), base.with_extension("svg")]
}

/// Draws rate lines, one per series of `points`, to `base`.png and .svg.
fn draw_lines(
    base: &Path,
    title: &str,
    x_label: &str,
    legend_heading: &str,
    points: &[Point],
) -> Result<()> {
    let mut series: Vec<Series> = vec![];
    for p in points {
        match series.iter_mut().find(|s| s.label == p.series) {
            Some(s) => s.points.push((p.x, p.rate)),
            None => series.push(Series {
                label: p.series.clone(),
                points: vec![(p.x, p.rate)],
            }),
        }
    }
    let chart = plots::RateChart {
        title,
        x_label,
        y_label: "success rate",
        legend_heading,
        series: &series,
    };
    for path in both(base) {
        plots::rate_lines(&path, &chart)?;
    }
    Ok(())
}

/// Draws stacked outcome bars, one panel per panel name of `bars`, to
/// `base`.png and .svg; `paper` gives the bar to mark in a panel (the value the
/// paper chose), by panel name and bar label.
fn draw_bars(
    base: &Path,
    title: &str,
    x_label: Option<&str>,
    bars: &[Bar],
    paper: &[(&str, &str)],
) -> Result<()> {
    let mut panels: Vec<OutcomePanel> = vec![];
    for b in bars {
        match panels.iter_mut().find(|p| p.title == b.panel) {
            Some(p) => p.bars.push((b.label.clone(), b.summary.clone())),
            None => panels.push(OutcomePanel {
                title: b.panel.clone(),
                x_label: x_label.unwrap_or(&b.panel).to_string(),
                bars: vec![(b.label.clone(), b.summary.clone())],
                marked: None,
            }),
        }
    }
    for p in &mut panels {
        p.marked = paper
            .iter()
            .find(|(panel, _)| *panel == p.title)
            .and_then(|(_, label)| p.bars.iter().position(|b| b.0 == *label));
    }
    let chart = plots::BarChart {
        title,
        columns: panels.len(),
        panels: &panels,
        notes: &[],
    };
    for path in both(base) {
        plots::outcome_bars(&path, &chart)?;
    }
    Ok(())
}

/// The JSON file a sweep writes for each figure, and the pictures beside it.
pub const FIGURES: [&str; 6] = [
    "fig5-look-theta-tau",
    "fig6-dead-end-demos",
    "fig8-dead-end-theta-tau",
    "fig10-go-to-room-theta-i",
    "fig11-complex-parameters",
    "fig13-complex-demo-count",
];

/// A sweep's JSON file as read back: its sizes and its points or bars.
#[derive(Deserialize)]
struct Stored {
    run: StoredRun,
    #[serde(default)]
    points: Vec<Point>,
    #[serde(default)]
    bars: Vec<StoredBar>,
}

#[derive(Deserialize)]
struct StoredRun {
    trials: usize,
    selections: usize,
}

#[derive(Deserialize)]
struct StoredBar {
    panel: String,
    label: String,
    summary: StoredSummary,
}

/// Redraws the pictures of every figure whose JSON file is in `dir` (written
/// by `btr-sim sweep`), from the numbers in it, without running anything.
/// Returns the JSON files read.
pub fn redraw(dir: &Path) -> Result<Vec<PathBuf>> {
    let mut read = vec![];
    for name in FIGURES {
        let path = dir.join(format!("{name}.json"));
        if !path.is_file() {
            continue;
        }
        let text = std::fs::read_to_string(&path)
            .with_context(|| format!("reading {}", path.display()))?;
        let stored: Stored =
            serde_json::from_str(&text).with_context(|| format!("{}", path.display()))?;
        let size = SweepSize {
            trials: stored.run.trials,
            selections: stored.run.selections,
        };
        let bars = stored
            .bars
            .iter()
            .map(|b| {
                Ok(Bar {
                    panel: b.panel.clone(),
                    label: b.label.clone(),
                    summary: b.summary.summary()?,
                })
            })
            .collect::<Result<Vec<Bar>>>()
            .with_context(|| format!("{}", path.display()))?;
        let p = &stored.points;
        let drawn = match name {
            "fig5-look-theta-tau" => time_stretch::draw_look(dir, size, p),
            "fig6-dead-end-demos" => demo_count::draw_dead_end(dir, size, p),
            "fig8-dead-end-theta-tau" => time_stretch::draw_dead_end(dir, size, p),
            "fig10-go-to-room-theta-i" => jumps::draw(dir, size, &bars),
            "fig11-complex-parameters" => parameters::draw(dir, size, &bars),
            _ => demo_count::draw_complex(dir, size, &bars),
        };
        drawn.with_context(|| format!("redrawing {}", path.display()))?;
        read.push(path);
    }
    Ok(read)
}

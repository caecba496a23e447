//! The number of demonstrations: dead-end success by start gap for 2 to 20
//! demonstrations (Fig. 6), and complex-task outcomes for 12, 36 and 120,
//! chosen evenly or at random (Fig. 13).

use super::{dead_end_curve, draw_bars, draw_lines, summarise, Bar, Point, SweepSize};
use crate::analysis::summary::Summary;
use crate::run::model::paper_params;
use crate::run::streams::{stream_rng, Stream};
use crate::run::{model, parallel, record};
use crate::tasks::{self, Task};
use anyhow::Result;
use std::path::Path;

/// Fig. 6: dead-end success against the start gap for several numbers of demonstrations.
pub fn dead_end(dir: &Path, record_seed: u64, seed: u64, size: SweepSize) -> Result<Vec<Point>> {
    let recordings = record::record(Task::DeadEnd, record_seed);
    let mut points = vec![];
    let counts = [2, 5, 10, 20];
    let bar = parallel::progress(counts.len(), Some("fig. 6 (dead-end)"));
    for (k, &n) in counts.iter().enumerate() {
        points.extend(dead_end_curve(
            &recordings,
            n,
            &paper_params(),
            seed + k as u64,
            size,
            &format!("N = {n}"),
        )?);
        bar.inc(1);
    }
    bar.finish_and_clear();
    draw_dead_end(dir, size, &points)?;
    Ok(points)
}

/// The pictures of Fig. 6 (`fig6-dead-end-demos`.png and .svg in `dir`).
pub fn draw_dead_end(dir: &Path, size: SweepSize, points: &[Point]) -> Result<()> {
    draw_lines(
        &dir.join("fig6-dead-end-demos"),
        &format!(
            "Dead-end: success vs start gap, median of {} selections of N demonstrations ({} trials each)",
            size.selections, size.trials
        ),
        "starting distance between robot and wall (cm)",
        "N, the number of training demonstrations (chosen at random out of 140):",
        points,
    )
}

/// Fig. 13: complex-task outcomes for 12, 36 and 120 demonstrations, chosen evenly or at random.
pub fn complex(dir: &Path, record_seed: u64, seed: u64, size: SweepSize) -> Result<Vec<Bar>> {
    let recordings = record::record(Task::Complex, record_seed);
    let setups = tasks::test_setups(Task::Complex, size.trials);
    let mut bars = vec![];
    let bar = parallel::progress(2 + 2 * size.selections + 1, Some("fig. 13 (complex)"));
    for n in [12, 36] {
        let model = model::build_model(&record::select_even(&recordings, n), &paper_params())?;
        let trials = parallel::run_trials(&model, &setups, seed, None)?;
        bars.push(Bar {
            panel: "evenly chosen".into(),
            label: n.to_string(),
            summary: summarise(Task::Complex, &trials),
        });
        bar.inc(1);
    }
    let model = model::build_model(&recordings, &paper_params())?;
    let all = summarise(
        Task::Complex,
        &parallel::run_trials(&model, &setups, seed, None)?,
    );
    bar.inc(1);
    bars.push(Bar {
        panel: "evenly chosen".into(),
        label: "120".into(),
        summary: all.clone(),
    });
    for n in [12, 36] {
        let mut outcomes = vec![];
        for s in 0..size.selections {
            let chosen = record::select_random(
                &recordings,
                n,
                &mut stream_rng(seed, Stream::Select, (n * 1000 + s) as u64),
            );
            let model = model::build_model(&chosen, &paper_params())?;
            outcomes.extend(
                parallel::run_trials(&model, &setups, seed + s as u64, None)?
                    .into_iter()
                    .map(|t| t.outcome),
            );
            bar.inc(1);
        }
        bars.push(Bar {
            panel: "randomly chosen".into(),
            label: n.to_string(),
            summary: Summary::new(Task::Complex, outcomes),
        });
    }
    bars.push(Bar {
        panel: "randomly chosen".into(),
        label: "120".into(),
        summary: all,
    });
    bar.finish_and_clear();
    draw_complex(dir, size, &bars)?;
    Ok(bars)
}

/// The pictures of Fig. 13 (`fig13-complex-demo-count`.png and .svg in `dir`).
pub fn draw_complex(dir: &Path, size: SweepSize, bars: &[Bar]) -> Result<()> {
    draw_bars(
        &dir.join("fig13-complex-demo-count"),
        &format!(
            "Complex task outcomes vs number of demonstrations ({} trials per bar; 12 and 36 at random: {} selections × {})",
            size.trials, size.selections, size.trials
        ),
        Some("number of training demonstrations"),
        bars,
        &[],
    )
}

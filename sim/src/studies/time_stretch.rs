//! θ_τ, the time stretch: how far a replay may run faster or slower than its
//! demonstration (Figs. 5 and 8).

use super::{dead_end_curve, draw_lines, success_rate, with, Point, SweepSize};
use crate::run::model::paper_params;
use crate::run::{model, parallel, record};
use crate::tasks::{Setup, Task};
use anyhow::Result;
use std::path::Path;

/// θ_τ values of Figs. 5 and 8 (seven, as in the paper; the paper does not list them).
pub const THETA_TAU_VALUES: [f64; 7] = [0.05, 0.1, 0.2, 0.3, 0.5, 0.8, 1.2];
/// Start offsets of Fig. 5 (cm).
pub fn look_offsets() -> Vec<f64> {
    (-6..=6).map(|k| k as f64).collect()
}

/// Fig. 5: look-task success against the start offset, for several θ_τ (10 demonstrations).
pub fn look(dir: &Path, record_seed: u64, seed: u64, size: SweepSize) -> Result<Vec<Point>> {
    let recordings = record::record(Task::Look, record_seed);
    let mut points = vec![];
    let bar = parallel::progress(THETA_TAU_VALUES.len(), Some("fig. 5 (look)"));
    for &tt in &THETA_TAU_VALUES {
        let model = model::build_model(&recordings, &with(&paper_params(), |p| p.theta_tau = tt))?;
        for (j, &offset) in look_offsets().iter().enumerate() {
            let setups = vec![Setup::look(offset); size.trials];
            let trials = parallel::run_trials(&model, &setups, seed ^ ((j as u64) << 32), None)?;
            points.push(Point {
                series: format!("θτ = {tt}"),
                x: offset,
                rate: success_rate(Task::Look, &trials),
            });
        }
        bar.inc(1);
    }
    bar.finish_and_clear();
    draw_look(dir, size, &points)?;
    Ok(points)
}

/// The pictures of Fig. 5 (`fig5-look-theta-tau`.png and .svg in `dir`).
pub fn draw_look(dir: &Path, size: SweepSize, points: &[Point]) -> Result<()> {
    draw_lines(
        &dir.join("fig5-look-theta-tau"),
        &format!(
            "Look task, 10 training demonstrations: success vs start ({} trials per point)",
            size.trials
        ),
        "start offset from the training start (cm; + is nearer the wider area)",
        "θτ, the time stretch (the paper's: 0.3):",
        points,
    )
}

/// Fig. 8: dead-end success against the start gap for several θ_τ, 5 demonstrations.
pub fn dead_end(dir: &Path, record_seed: u64, seed: u64, size: SweepSize) -> Result<Vec<Point>> {
    let recordings = record::record(Task::DeadEnd, record_seed);
    let mut points = vec![];
    let bar = parallel::progress(THETA_TAU_VALUES.len(), Some("fig. 8 (dead-end)"));
    for &tt in &THETA_TAU_VALUES {
        let params = with(&paper_params(), |p| p.theta_tau = tt);
        // the same selections of demonstrations for every θ_τ
        points.extend(dead_end_curve(
            &recordings,
            5,
            &params,
            seed,
            size,
            &format!("θτ = {tt}"),
        )?);
        bar.inc(1);
    }
    bar.finish_and_clear();
    draw_dead_end(dir, size, &points)?;
    Ok(points)
}

/// The pictures of Fig. 8 (`fig8-dead-end-theta-tau`.png and .svg in `dir`).
pub fn draw_dead_end(dir: &Path, size: SweepSize, points: &[Point]) -> Result<()> {
    draw_lines(
        &dir.join("fig8-dead-end-theta-tau"),
        &format!(
            "Dead-end, N = 5 training demonstrations: success, median of {} selections ({} trials each)",
            size.selections, size.trials
        ),
        "starting distance between robot and wall (cm)",
        "θτ, the time stretch (the paper's: 0.3), N = 5 demonstrations chosen at random:",
        points,
    )
}

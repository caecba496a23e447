//! θ_I, the jumps between demonstrations: go-to-room outcomes against θ_I
//! (Fig. 10); a small θ_I keeps the memory of the poster.

use super::{draw_bars, summarise, with, Bar, SweepSize};
use crate::run::model::paper_params;
use crate::run::{model, parallel, record};
use crate::tasks::{self, Task};
use anyhow::Result;
use std::path::Path;

/// θ_I values of Fig. 10.
pub const THETA_I_VALUES: [f64; 7] = [1e-14, 1e-11, 1e-8, 1e-5, 1e-3, 1e-2, 1e-1];

/// Fig. 10: go-to-room outcomes against θ_I (120 demonstrations).
pub fn go_to_room(dir: &Path, record_seed: u64, seed: u64, size: SweepSize) -> Result<Vec<Bar>> {
    let recordings = record::record(Task::GoToRoom, record_seed);
    let setups = tasks::test_setups(Task::GoToRoom, size.trials);
    let mut bars = vec![];
    let bar = parallel::progress(THETA_I_VALUES.len(), Some("fig. 10 (go-to-room)"));
    for &ti in &THETA_I_VALUES {
        let model = model::build_model(&recordings, &with(&paper_params(), |p| p.theta_i = ti))?;
        let trials = parallel::run_trials(&model, &setups, seed, None)?;
        bars.push(Bar {
            panel: "θI".into(),
            label: format!("{ti:e}"),
            summary: summarise(Task::GoToRoom, &trials),
        });
        bar.inc(1);
    }
    bar.finish_and_clear();
    draw(dir, size, &bars)?;
    Ok(bars)
}

/// The pictures of Fig. 10 (`fig10-go-to-room-theta-i`.png and .svg in `dir`).
pub fn draw(dir: &Path, size: SweepSize, bars: &[Bar]) -> Result<()> {
    draw_bars(
        &dir.join("fig10-go-to-room-theta-i"),
        &format!(
            "Go-to-room outcomes vs θI ({} trials each, 120 demonstrations)",
            size.trials
        ),
        Some("θI, the probability of a jump between demonstrations"),
        bars,
        &[("θI", "1e-8")],
    )
}

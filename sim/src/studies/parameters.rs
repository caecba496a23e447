//! The three parameters θ_τ, θ_I and α, one at a time, on the complex task
//! (Fig. 11).

use super::{draw_bars, summarise, with, Bar, SweepSize};
use crate::run::model::paper_params;
use crate::run::{model, parallel, record};
use crate::tasks::{self, Task};
use anyhow::Result;
use btr::Params;
use std::path::Path;

/// Fig. 11: complex-task outcomes against θ_τ, θ_I and α, one at a time (120 demonstrations).
pub fn complex(dir: &Path, record_seed: u64, seed: u64, size: SweepSize) -> Result<Vec<Bar>> {
    let recordings = record::record(Task::Complex, record_seed);
    let setups = tasks::test_setups(Task::Complex, size.trials);
    let studies: Vec<(&str, Vec<Params>, Vec<String>)> = vec![
        (
            "θτ",
            [0.1, 0.2, 0.3, 0.5, 0.8]
                .iter()
                .map(|&v| with(&paper_params(), |p| p.theta_tau = v))
                .collect(),
            ["0.1", "0.2", "0.3", "0.5", "0.8"]
                .map(String::from)
                .to_vec(),
        ),
        (
            "θI",
            [1e-12, 1e-8, 1e-4, 1e-2]
                .iter()
                .map(|&v| with(&paper_params(), |p| p.theta_i = v))
                .collect(),
            ["1e-12", "1e-8", "1e-4", "1e-2"].map(String::from).to_vec(),
        ),
        (
            "α",
            [0.0, 0.001, 0.01, 0.1, 0.3]
                .iter()
                .map(|&v| with(&paper_params(), |p| p.alpha = v))
                .collect(),
            ["0", "0.001", "0.01", "0.1", "0.3"]
                .map(String::from)
                .to_vec(),
        ),
    ];
    let total: usize = studies.iter().map(|s| s.1.len()).sum();
    let bar = parallel::progress(total, Some("fig. 11 (complex)"));
    let mut bars = vec![];
    for (panel, params, labels) in studies {
        for (p, label) in params.iter().zip(labels) {
            let model = model::build_model(&recordings, p)?;
            let trials = parallel::run_trials(&model, &setups, seed, None)?;
            bars.push(Bar {
                panel: panel.into(),
                label,
                summary: summarise(Task::Complex, &trials),
            });
            bar.inc(1);
        }
    }
    bar.finish_and_clear();
    draw(dir, size, &bars)?;
    Ok(bars)
}

/// The values the paper chose (§4.6: θ_τ = 0.3, θ_I = 1e-8, α = 0.01), by panel.
pub const PAPER_VALUES: [(&str, &str); 3] = [("θτ", "0.3"), ("θI", "1e-8"), ("α", "0.01")];

/// The pictures of Fig. 11 (`fig11-complex-parameters`.png and .svg in `dir`).
pub fn draw(dir: &Path, size: SweepSize, bars: &[Bar]) -> Result<()> {
    draw_bars(
        &dir.join("fig11-complex-parameters"),
        &format!(
            "Complex task outcomes vs meta parameters, one at a time ({} trials each, 120 demonstrations)",
            size.trials
        ),
        None,
        bars,
        &PAPER_VALUES,
    )
}

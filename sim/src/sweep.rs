//! The parameter studies of §4.3–§4.6: Figs. 5, 6, 8, 10, 11 and 13, scaled
//! down in trial counts (the paper runs 100–4000 trials per point).

use crate::analysis::summary::Summary;
use crate::plots::{self, OutcomePanel, Series};
use crate::run::model::paper_params;
use crate::run::record::Recording;
use crate::run::streams::stream_rng;
use crate::run::streams::Stream;
use crate::run::{model, parallel, record, trial};
use crate::tasks::{self, Outcome, Setup, Task};
use anyhow::Result;
use btr::Params;
use serde::Serialize;
use std::path::{Path, PathBuf};

/// Sizes of a sweep run.
#[derive(Clone, Copy, Debug)]
pub struct SweepSize {
    /// Trials per plotted point.
    pub trials: usize,
    /// Random selections of training demonstrations per point (Figs. 6, 8, 13 right).
    pub selections: usize,
}

/// θ_τ values of Figs. 5 and 8 (seven, as in the paper; the paper does not list them).
pub const THETA_TAU_VALUES: [f64; 7] = [0.05, 0.1, 0.2, 0.3, 0.5, 0.8, 1.2];
/// θ_I values of Fig. 10.
pub const THETA_I_VALUES: [f64; 7] = [1e-14, 1e-11, 1e-8, 1e-5, 1e-3, 1e-2, 1e-1];
/// Start offsets of Fig. 5 (cm).
pub fn look_offsets() -> Vec<f64> {
    (-6..=6).map(|k| k as f64).collect()
}

/// A point of a rate curve, written to the sweep's JSON file too.
#[derive(Clone, Debug, Serialize)]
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

fn success_rate(task: Task, trials: &[trial::Trial]) -> f64 {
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

/// Fig. 5: look-task success against the start offset, for several θ_τ (10 demonstrations).
pub fn fig5(dir: &Path, record_seed: u64, seed: u64, size: SweepSize) -> Result<Vec<Point>> {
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
    draw_lines(
        &dir.join("fig5-look-theta-tau"),
        &format!(
            "Look task: success vs start offset ({} trials per point, 10 demonstrations)",
            size.trials
        ),
        "start offset (cm)",
        &points,
    )?;
    Ok(points)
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

/// Fig. 6: dead-end success against the start gap for several numbers of demonstrations.
pub fn fig6(dir: &Path, record_seed: u64, seed: u64, size: SweepSize) -> Result<Vec<Point>> {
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
    draw_lines(
        &dir.join("fig6-dead-end-demos"),
        &format!(
            "Dead-end: median success vs start gap ({} selections × {} trials per point)",
            size.selections, size.trials
        ),
        "starting distance between robot and wall (cm)",
        &points,
    )?;
    Ok(points)
}

/// Fig. 8: dead-end success against the start gap for several θ_τ, 5 demonstrations.
pub fn fig8(dir: &Path, record_seed: u64, seed: u64, size: SweepSize) -> Result<Vec<Point>> {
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
    draw_lines(
        &dir.join("fig8-dead-end-theta-tau"),
        &format!(
            "Dead-end, N = 5: median success vs start gap ({} selections × {} trials)",
            size.selections, size.trials
        ),
        "starting distance between robot and wall (cm)",
        &points,
    )?;
    Ok(points)
}

/// A bar of a stacked outcome chart, also written to the sweep's JSON file.
#[derive(Clone, Debug, Serialize)]
pub struct Bar {
    pub panel: String,
    pub label: String,
    pub summary: Summary,
}

fn summarise(task: Task, trials: &[trial::Trial]) -> Summary {
    Summary::new(task, trials.iter().map(|t| t.outcome))
}

/// Fig. 10: go-to-room outcomes against θ_I (120 demonstrations).
pub fn fig10(dir: &Path, record_seed: u64, seed: u64, size: SweepSize) -> Result<Vec<Bar>> {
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
    draw_bars(
        &dir.join("fig10-go-to-room-theta-i"),
        &format!("Go-to-room outcomes vs θI ({} trials each)", size.trials),
        None,
        &bars,
    )?;
    Ok(bars)
}

/// Fig. 11: complex-task outcomes against θ_τ, θ_I and α, one at a time (120 demonstrations).
pub fn fig11(dir: &Path, record_seed: u64, seed: u64, size: SweepSize) -> Result<Vec<Bar>> {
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
    draw_bars(
        &dir.join("fig11-complex-parameters"),
        &format!(
            "Complex task outcomes vs meta parameters ({} trials each, 120 demonstrations)",
            size.trials
        ),
        None,
        &bars,
    )?;
    Ok(bars)
}

/// Fig. 13: complex-task outcomes for 12, 36 and 120 demonstrations, chosen evenly or at random.
pub fn fig13(dir: &Path, record_seed: u64, seed: u64, size: SweepSize) -> Result<Vec<Bar>> {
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
    draw_bars(
        &dir.join("fig13-complex-demo-count"),
        &format!(
            "Complex task outcomes vs number of demonstrations ({} trials per bar)",
            size.trials
        ),
        Some("number of training demonstrations"),
        &bars,
    )?;
    Ok(bars)
}

/// Writes `base`.png and `base`.svg.
fn both(base: &Path) -> [PathBuf; 2] {
    [base.with_extension("png"), base.with_extension("svg")]
}

fn draw_lines(base: &Path, title: &str, x_label: &str, points: &[Point]) -> Result<()> {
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
    for path in both(base) {
        plots::rate_lines(&path, title, x_label, "success rate", &series)?;
    }
    Ok(())
}

fn draw_bars(base: &Path, title: &str, x_label: Option<&str>, bars: &[Bar]) -> Result<()> {
    let mut panels: Vec<OutcomePanel> = vec![];
    for b in bars {
        match panels.iter_mut().find(|p| p.title == b.panel) {
            Some(p) => p.bars.push((b.label.clone(), b.summary.clone())),
            None => panels.push(OutcomePanel {
                title: b.panel.clone(),
                x_label: x_label.unwrap_or(&b.panel).to_string(),
                bars: vec![(b.label.clone(), b.summary.clone())],
            }),
        }
    }
    for path in both(base) {
        plots::outcome_bars(&path, title, &panels)?;
    }
    Ok(())
}

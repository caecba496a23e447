//! The posterior of one replay over time, for any model and observation log:
//! p(I) of every demonstration and p(τ | I) of one of them, step by step.

use anyhow::{bail, Context, Result};
use btr::Model;
use std::path::Path;

/// What a replay believed after each observation.
#[derive(Clone, Debug)]
pub struct PosteriorHistory {
    /// p(I = i) after each step's observation, one row per step.
    pub p_demo: Vec<Vec<f64>>,
    /// The demonstration whose time distribution is kept.
    pub demo: usize,
    /// p(τ | I = demo) over its samples after each step (after its prediction), one row per step.
    pub p_time: Vec<Vec<f64>>,
    /// p_end after each step.
    pub p_end: Vec<f64>,
    /// Step at which the replay first reported it had finished, if it did.
    pub finished_at: Option<usize>,
    /// Names of the demonstrations, for labels.
    pub demo_names: Vec<String>,
}

/// Replays `observations` (raw sensor units, NaN = missing) through `model` and
/// records the posterior after every step. The time distribution is kept for
/// `demo`, or, when None, for the demonstration most likely after the last step.
pub fn history(
    model: &Model,
    observations: &[Vec<f64>],
    demo: Option<usize>,
) -> Result<PosteriorHistory> {
    if observations.is_empty() {
        bail!("no observations to replay");
    }
    let mut replay = model.replay()?;
    let mut p_demo = Vec::with_capacity(observations.len());
    let mut p_end = Vec::with_capacity(observations.len());
    let mut finished_at = None;
    let mut p_time = Vec::new();
    let keep = demo;
    if let Some(d) = keep {
        if d >= model.demo_count() {
            bail!(
                "demonstration {d} does not exist: the model has {}",
                model.demo_count()
            );
        }
    }
    for (t, z) in observations.iter().enumerate() {
        let step = replay.step(z).with_context(|| format!("observation {t}"))?;
        p_demo.push(replay.trajectory_probabilities().to_vec());
        p_end.push(step.p_end);
        if step.finished && finished_at.is_none() {
            finished_at = Some(t);
        }
        if let Some(d) = keep {
            p_time.push(replay.time_distribution(d)?);
        }
    }
    let demo = match keep {
        Some(d) => d,
        None => {
            let last = p_demo.last().expect("at least one step");
            let best = (0..last.len())
                .max_by(|&a, &b| last[a].total_cmp(&last[b]))
                .unwrap_or(0);
            // second pass for the chosen demonstration's time distribution
            let mut replay = model.replay()?;
            for z in observations {
                replay.step(z)?;
                p_time.push(replay.time_distribution(best)?);
            }
            best
        }
    };
    let demo_names = (0..model.demo_count())
        .map(|i| {
            model
                .demonstration(i)
                .and_then(|d| d.name.clone())
                .unwrap_or_else(|| format!("#{i}"))
        })
        .collect();
    Ok(PosteriorHistory {
        p_demo,
        demo,
        p_time,
        p_end,
        finished_at,
        demo_names,
    })
}

/// Reads an observation log: a CSV file with a header naming the model's sensor
/// channels (other columns are ignored); an empty cell or `nan` is a missing reading.
pub fn read_observations(path: &Path, model: &Model) -> Result<Vec<Vec<f64>>> {
    let mut reader =
        csv::Reader::from_path(path).with_context(|| format!("opening {}", path.display()))?;
    let header = reader
        .headers()
        .with_context(|| format!("{}: reading the header", path.display()))?
        .clone();
    let columns = model
        .sensor_names()
        .iter()
        .map(|name| {
            header
                .iter()
                .position(|h| h.trim() == *name)
                .with_context(|| {
                    format!("{}: no column for sensor channel `{name}`", path.display())
                })
        })
        .collect::<Result<Vec<usize>>>()?;
    let mut rows = vec![];
    for (k, record) in reader.records().enumerate() {
        let line = k + 2;
        let record = record.with_context(|| format!("{}: line {line}", path.display()))?;
        let row = columns
            .iter()
            .map(|&c| {
                let cell = record.get(c).unwrap_or("").trim();
                if cell.is_empty() || cell.eq_ignore_ascii_case("nan") {
                    return Ok(f64::NAN);
                }
                let v: f64 = cell.parse().with_context(|| {
                    format!(
                        "{}: line {line}, column `{}`: `{cell}` is not a number",
                        path.display(),
                        &header[c]
                    )
                })?;
                if !v.is_finite() {
                    bail!(
                        "{}: line {line}, column `{}`: `{cell}` is not finite",
                        path.display(),
                        &header[c]
                    );
                }
                Ok(v)
            })
            .collect::<Result<Vec<f64>>>()?;
        rows.push(row);
    }
    if rows.is_empty() {
        bail!("{}: no observations after the header", path.display());
    }
    Ok(rows)
}

/// Writes an observation log that [`read_observations`] reads back.
pub fn write_observations(path: &Path, model: &Model, observations: &[Vec<f64>]) -> Result<()> {
    let mut w =
        csv::Writer::from_path(path).with_context(|| format!("creating {}", path.display()))?;
    w.write_record(model.sensor_names())?;
    for row in observations {
        w.write_record(row.iter().map(|v| {
            if v.is_nan() {
                String::new()
            } else {
                format!("{v}")
            }
        }))?;
    }
    w.flush()?;
    Ok(())
}

//! `btr-sim posterior`: the posterior of one replay, simulated or from an
//! observation log: p(I) per demonstration and p(τ | I) over time.

use super::args::{check_output_dir, check_picture_path, default_output, ModelArgs};
use anyhow::Result;
use btr_sim::run::poster::PosterGroups;
use btr_sim::run::replay;
use btr_sim::run::streams::{stream_rng, Stream};
use btr_sim::sensors::SensorNoise;
use btr_sim::tasks;
use btr_sim::{plots, posterior};
use clap::Args;
use std::path::{Path, PathBuf};

#[derive(Args)]
pub struct PosteriorArgs {
    #[command(flatten)]
    model: ModelArgs,
    /// Observation log (CSV, a header naming the sensor channels) to replay instead of simulating.
    #[arg(long)]
    observations: Option<PathBuf>,
    /// Evaluation seed of the simulated replay.
    #[arg(long, default_value_t = 2)]
    seed: u64,
    /// Which trial of the task's test sequence to simulate.
    #[arg(long, default_value_t = 0)]
    trial: usize,
    /// Demonstration whose p(τ | I) is drawn; the most likely one at the end by default.
    #[arg(long)]
    demo: Option<usize>,
    /// Also write the simulated replay's observation log (CSV).
    #[arg(long)]
    save_observations: Option<PathBuf>,
    /// Output picture (.png or .svg) [default: ~/btr-sim/posterior-TASK-trialK.png, or
    /// ~/btr-sim/posterior-LOG.png for an observation log LOG.csv].
    #[arg(long, short)]
    output: Option<PathBuf>,
}

pub fn run(args: PosteriorArgs) -> Result<()> {
    let PosteriorArgs {
        model: m,
        observations,
        seed,
        trial,
        demo,
        save_observations,
        output,
    } = args;
    let output = match (output, &observations) {
        (Some(path), _) => path,
        (None, Some(log)) => {
            let stem = log.file_stem().unwrap_or_default().to_string_lossy();
            default_output(&format!("posterior-{stem}.png"))?
        }
        (None, None) => default_output(&format!("posterior-{}-trial{trial}.png", m.task()?))?,
    };
    check_picture_path(&output)?;
    if let Some(path) = &save_observations {
        check_output_dir(path.parent().unwrap_or(Path::new("")))?;
    }
    let model = m.model_for(observations.is_none())?;
    let (obs, title) = match observations {
        Some(path) => {
            let obs = posterior::read_observations(&path, &model)?;
            (
                obs,
                format!("Posterior of the replay of {}", path.display()),
            )
        }
        None => {
            let task = m.task()?;
            let setup = tasks::test_setups(task, trial + 1)[trial];
            let noise = SensorNoise::default();
            let mut rng = stream_rng(seed, Stream::Evaluate, trial as u64);
            let groups = PosterGroups::of(&model);
            let result = replay::replay(&model, &setup, groups.as_ref(), &noise, &mut rng)?;
            let memory = result
                .memory
                .map(|m| format!(", memory of the poster {m}"))
                .unwrap_or_default();
            let title = format!(
                "{task} trial {trial} ({}): {}{memory}",
                setup.label(),
                result.outcome
            );
            eprintln!("{title}");
            (result.episode.sensors, title)
        }
    };
    if let Some(path) = save_observations {
        posterior::write_observations(&path, &model, &obs)?;
    }
    let h = plots::draw_posterior(&model, &obs, demo, &output, &title)?;
    eprintln!(
        "wrote {} ({} steps, p(τ | I) of demonstration {}{})",
        output.display(),
        obs.len(),
        h.demo,
        h.finished_at
            .map(|t| format!(", finished at step {t}"))
            .unwrap_or_default()
    );
    Ok(())
}

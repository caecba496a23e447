//! `btr-sim traces`: the maze with replay traces coloured by outcome (Figs. 3–4).

use super::args::{check_picture_path, default_output, run_trials, ModelArgs, TrialArgs};
use anyhow::Result;
use btr::Model;
use btr_sim::analysis::summary::Summary;
use btr_sim::plots;
use btr_sim::tasks::Task;
use clap::Args;
use std::path::PathBuf;

#[derive(Args)]
pub struct TracesArgs {
    #[command(flatten)]
    model: ModelArgs,
    #[command(flatten)]
    trials: TrialArgs,
    /// Output picture (.png or .svg) [default: ~/btr-sim/traces-TASK.png].
    #[arg(long, short)]
    output: Option<PathBuf>,
}

pub fn run(args: TracesArgs) -> Result<()> {
    let TracesArgs {
        model: m,
        trials: t,
        output,
    } = args;
    let task = m.task()?;
    let output = match output {
        Some(path) => path,
        None => default_output(&format!("traces-{task}.png"))?,
    };
    check_picture_path(&output)?;
    let model = m.model()?;
    let trials = run_trials(&model, task, &t)?;
    plots::traces(
        &output,
        task,
        &trials,
        &traces_title(task, &model, t.trials),
    )?;
    print!(
        "{}",
        Summary::new(task, trials.iter().map(|x| x.outcome)).table()
    );
    eprintln!("wrote {}", output.display());
    Ok(())
}

/// The title of a traces picture: the task, the trials and the parameters.
pub fn traces_title(task: Task, model: &Model, trials: usize) -> String {
    let p = model.params();
    format!(
        "{task}: {trials} replays, {} demonstrations, θτ = {}, θI = {:e}, α = {}",
        model.demo_count(),
        p.theta_tau,
        p.theta_i,
        p.alpha
    )
}

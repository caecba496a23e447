//! What several commands share: where the model comes from (`--task`,
//! `--demos-file`, the parameters), how many trials and from which seed, and
//! the checks that an output can be written before anything is simulated.

use anyhow::{bail, Context, Result};
use btr::Model;
use btr_sim::plots;
use btr_sim::run::trial::Trial;
use btr_sim::run::{model, parallel, record, spread};
use btr_sim::tasks::{self, Task};
use clap::{Args, ValueEnum};
use std::path::{Path, PathBuf};

/// Where the model comes from and its parameters.
#[derive(Args, Clone)]
pub struct ModelArgs {
    /// The task (required unless a demo set and observation log are given to `posterior`).
    #[arg(long, value_enum)]
    pub task: Option<Task>,
    /// Seed of the recorded demonstrations (a stream disjoint from the evaluation's).
    #[arg(long, default_value_t = 1)]
    pub record_seed: u64,
    /// Use this many of the task's training demonstrations, taken evenly across its conditions.
    #[arg(long)]
    pub demos: Option<usize>,
    /// Load the demonstrations from this demo-set file instead of recording them.
    #[arg(long)]
    pub demos_file: Option<PathBuf>,
    /// θ_τ (default 0.3, or the demo set's).
    #[arg(long)]
    pub theta_tau: Option<f64>,
    /// θ_I (default 1e-8, or the demo set's).
    #[arg(long)]
    pub theta_i: Option<f64>,
    /// α (default 0.01, or the demo set's).
    #[arg(long)]
    pub alpha: Option<f64>,
    /// How the command is made from the posterior (default mean, the paper's).
    #[arg(long, value_enum)]
    pub command_mode: Option<Mode>,
}

#[derive(Clone, Copy, PartialEq, Eq, ValueEnum)]
pub enum Mode {
    /// Probability-weighted mean of all demonstrations' commands.
    Mean,
    /// The most likely demonstration's own command (paper §6.2.2).
    MostLikely,
}

#[derive(Args, Clone)]
pub struct TrialArgs {
    /// Number of replays.
    #[arg(long, default_value_t = 40)]
    pub trials: usize,
    /// Evaluation seed.
    #[arg(long, default_value_t = 2)]
    pub seed: u64,
    /// Diagnosis: spread the test starts further, by Gaussian amounts of these
    /// standard deviations along the corridor (cm) and of the heading (degrees),
    /// e.g. `4.4,7`; the extra draws come from their own random stream.
    #[arg(long, value_name = "CM,DEG", value_parser = parse_spread)]
    pub start_spread: Option<(f64, f64)>,
}

fn parse_spread(s: &str) -> std::result::Result<(f64, f64), String> {
    let parts: Vec<&str> = s.split(',').collect();
    let value = |v: &str, what: &str| -> std::result::Result<f64, String> {
        match v.trim().parse::<f64>() {
            Ok(x) if x.is_finite() && x >= 0.0 => Ok(x),
            _ => Err(format!("{what} must be a number ≥ 0, not {v:?}")),
        }
    };
    match parts[..] {
        [along] => Ok((value(along, "the spread along the corridor (cm)")?, 0.0)),
        [along, heading] => Ok((
            value(along, "the spread along the corridor (cm)")?,
            value(heading, "the heading spread (degrees)")?,
        )),
        _ => Err(format!("expected CM or CM,DEG, not {s:?}")),
    }
}

impl ModelArgs {
    pub fn task(&self) -> Result<Task> {
        self.task.context("--task is required")
    }

    pub fn model(&self) -> Result<Model> {
        self.model_for(true)
    }

    /// The model; `simulated` asks for the simulator's channel layout (a demo set only
    /// replayed on logged observations may have any channels).
    pub fn model_for(&self, simulated: bool) -> Result<Model> {
        let mut model = match &self.demos_file {
            Some(path) => {
                let m = Model::from_file(path)
                    .with_context(|| format!("loading {}", path.display()))?;
                if simulated {
                    model::check_channels(&m).with_context(|| path.display().to_string())?;
                }
                m
            }
            None => {
                let task = self.task()?;
                let all = record::record(task, self.record_seed);
                let chosen = match self.demos {
                    Some(0) => bail!("--demos must be at least 1"),
                    Some(k) if k > all.len() => bail!(
                        "--demos {k}: the {task} task has {} training demonstrations",
                        all.len()
                    ),
                    Some(k) => record::select_even(&all, k),
                    None => all,
                };
                model::build_model(&chosen, &model::paper_params())?
            }
        };
        let mut p = model.params().clone();
        if let Some(v) = self.theta_tau {
            p.theta_tau = v;
        }
        if let Some(v) = self.theta_i {
            p.theta_i = v;
        }
        if let Some(v) = self.alpha {
            p.alpha = v;
        }
        if let Some(mode) = self.command_mode {
            p.command_mode = match mode {
                Mode::Mean => btr::CommandMode::Mean,
                Mode::MostLikely => btr::CommandMode::MostLikely,
            };
        }
        model.set_params(p).context("invalid parameter")?;
        Ok(model)
    }
}

/// The trials of `--trials` and `--seed` (and `--start-spread`), run in parallel.
pub fn run_trials(model: &Model, task: Task, t: &TrialArgs) -> Result<Vec<Trial>> {
    if t.trials == 0 {
        bail!("--trials must be at least 1");
    }
    let mut setups = tasks::test_setups(task, t.trials);
    if let Some((along, heading)) = t.start_spread {
        spread::spread_starts(&mut setups, along, heading.to_radians(), t.seed)?;
    }
    parallel::run_trials(model, &setups, t.seed, Some(&format!("{task} replays")))
}

/// The folder, in the home folder, where commands write what they are given no
/// output path for: outside any checkout of the repository, so that running a
/// command never changes the tree.
pub const USER_FOLDER: &str = "btr-sim";

/// `name` inside `~/btr-sim` (`USER_FOLDER`): the default output of a command
/// run without an output path.
pub fn default_output(name: &str) -> Result<PathBuf> {
    match std::env::var_os("HOME") {
        Some(home) if !home.is_empty() => Ok(PathBuf::from(home).join(USER_FOLDER).join(name)),
        _ => bail!(
            "HOME is not set, so there is no ~/{USER_FOLDER}/{name}: give the output path (-o)"
        ),
    }
}

/// Checks, before anything is simulated, that a picture can be written at `path`: a
/// .png or .svg name, not a folder, and a folder for it that exists or can be made
/// (pictures make their folders) and in which files can be created.
pub fn check_picture_path(path: &Path) -> Result<()> {
    plots::Format::of(path)?;
    if path.is_dir() {
        bail!("{}: is a folder, not a picture file", path.display());
    }
    check_output_dir(path.parent().unwrap_or(Path::new("")))
        .with_context(|| format!("picture {}", path.display()))
}

/// Checks that files can be written in `dir`: it is a writable folder, or the
/// nearest part of it that exists is one (the rest is made when writing).
pub fn check_output_dir(dir: &Path) -> Result<()> {
    let mut existing = dir;
    while !existing.as_os_str().is_empty() && !existing.exists() {
        existing = existing.parent().unwrap_or(Path::new(""));
    }
    let existing = if existing.as_os_str().is_empty() {
        Path::new(".")
    } else {
        existing
    };
    if !existing.is_dir() {
        bail!(
            "{}: cannot write there: {} is not a folder",
            dir.display(),
            existing.display()
        );
    }
    tempfile::tempfile_in(existing)
        .with_context(|| format!("{}: cannot write in {}", dir.display(), existing.display()))?;
    Ok(())
}

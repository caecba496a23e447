//! `btr-sim compare`: btr against the Gaussian-process baselines DGP, RaGP and
//! RpGP on the protocols of §5.2 (Figs. 14–17).

use super::args::{check_output_dir, check_picture_path};
use anyhow::{bail, Context, Result};
use btr_sim::compare::{self, Protocol};
use clap::{Args, ValueEnum};
use std::path::PathBuf;

#[derive(Args)]
pub struct CompareArgs {
    /// The protocol of §5.2, or all five.
    #[arg(long, value_enum)]
    task: CompareTask,
    /// Trials per protocol: one number for all, or one per protocol of `--task all`, comma-separated.
    #[arg(long, value_delimiter = ',', default_value = "40")]
    trials: Vec<usize>,
    /// Evaluation seed (also seeds the Gaussian processes' fits).
    #[arg(long, default_value_t = 2)]
    seed: u64,
    /// Seed of the recorded demonstrations.
    #[arg(long, default_value_t = 1)]
    record_seed: u64,
    /// Use this many of the protocol's demonstrations, taken evenly across its conditions.
    #[arg(long)]
    demos: Option<usize>,
    /// Print JSON instead of the table: one object per protocol, one per line.
    #[arg(long)]
    json: bool,
    /// Draw the stacked outcome bars to this PNG or SVG file (may be repeated).
    #[arg(long)]
    plot: Vec<PathBuf>,
    /// Most training points each Gaussian process conditions on (a uniform subsample).
    #[arg(long, default_value_t = btr_baselines::fit::MAX_POINTS)]
    gp_points: usize,
    /// Most training points the Gaussian processes' hyperparameters are fitted on.
    #[arg(long, default_value_t = btr_baselines::fit::MAX_FIT_POINTS)]
    gp_fit_points: usize,
    /// Draw each controller's traces (its first 100 trials) to DIR/traces-TASK-CONTROLLER.png.
    #[arg(long, value_name = "DIR")]
    traces: Option<PathBuf>,
}

/// The protocols of the comparison (§5.2).
#[derive(Clone, Copy, PartialEq, Eq, ValueEnum)]
enum CompareTask {
    /// Look task from one start, 40 demonstrations (Fig. 14 left).
    Look,
    /// Look task from three starts, 3 × 40 demonstrations (Fig. 14 right).
    #[value(name = "look-3")]
    Look3,
    /// Dead-end task (Fig. 15).
    DeadEnd,
    /// Go-to-room task (Fig. 16).
    GoToRoom,
    /// Complex task (Fig. 17).
    Complex,
    /// The five in turn.
    All,
}

impl CompareTask {
    fn protocols(self) -> Vec<Protocol> {
        match self {
            CompareTask::Look => vec![Protocol::Look],
            CompareTask::Look3 => vec![Protocol::Look3],
            CompareTask::DeadEnd => vec![Protocol::DeadEnd],
            CompareTask::GoToRoom => vec![Protocol::GoToRoom],
            CompareTask::Complex => vec![Protocol::Complex],
            CompareTask::All => Protocol::ALL.to_vec(),
        }
    }
}

pub fn run(args: CompareArgs) -> Result<()> {
    let CompareArgs {
        task,
        trials,
        seed,
        record_seed,
        demos,
        json,
        plot,
        traces,
        gp_points,
        gp_fit_points,
    } = args;
    let protocols = task.protocols();
    let trials = match trials[..] {
        [n] => vec![n; protocols.len()],
        _ if trials.len() == protocols.len() => trials,
        _ => bail!(
            "--trials has {} values: give one, or one per protocol ({})",
            trials.len(),
            protocols
                .iter()
                .map(|p| p.name())
                .collect::<Vec<_>>()
                .join(", ")
        ),
    };
    if trials.contains(&0) {
        bail!("--trials must be at least 1");
    }
    if gp_points == 0 || gp_fit_points == 0 {
        bail!("--gp-points and --gp-fit-points must be at least 1");
    }
    if demos == Some(0) {
        bail!("--demos must be at least 1");
    }
    // check the picture paths before the long run
    for path in &plot {
        check_picture_path(path)?;
    }
    if let Some(dir) = &traces {
        check_output_dir(dir)?;
    }
    let mut results = vec![];
    for (protocol, n) in protocols.iter().zip(trials) {
        let options = compare::RunOptions {
            trials: n,
            seed,
            record_seed,
            demos,
            progress: true,
            traces: traces.clone(),
            fit: btr_baselines::FitOptions {
                max_points: gp_points,
                max_fit_points: gp_fit_points,
                ..Default::default()
            },
        };
        let c = compare::run(*protocol, &options)
            .with_context(|| format!("comparison on {protocol}"))?;
        if json {
            println!("{}", serde_json::to_string(&c)?);
        } else {
            println!("{}", c.table());
        }
        results.push(c);
    }
    let bars: Vec<_> = results.iter().map(compare::Comparison::bars).collect();
    for path in &plot {
        compare::draw(path, &bars)?;
        eprintln!("wrote {}", path.display());
    }
    Ok(())
}

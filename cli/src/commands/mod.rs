//! Sub-commands of the `btr` program.

mod calibrate;
mod check;
mod param;
mod replay;
mod tune;

use clap::{Parser, Subcommand};
use std::process::ExitCode;

/// Bayesian Trajectory Replay: replay teleoperated demonstrations from live sensors.
#[derive(Parser, Debug)]
#[command(name = "btr", version, about, long_about = None)]
pub struct Cli {
    #[command(subcommand)]
    command: Command,
}

#[derive(Subcommand, Debug)]
enum Command {
    /// Replay a demo set on observations; prints one JSON object per step.
    ///
    /// The observations come from the file itself (a case file's `observations`)
    /// or from `--observations OBS.csv`; a file without either is an error. Each
    /// line is {"step", "p_trajectory", "p_end", "finished", "command"} (SPEC §10);
    /// `p_trajectory[i]` is demonstration i of the file, named by `--names`.
    Replay(replay::Args),
    /// Check a demo set: print a summary and every problem found (exit 1 if any).
    Check(check::Args),
    /// Choose θ_τ, θ_I, α and the sensors' σ from the demonstrations alone: each
    /// demonstration is replayed by a model of the others (SPEC §14); writes the demo
    /// set with the parameters that replay them best and prints a table of them.
    Tune(tune::Args),
    /// Set the lost detector's threshold from the demonstrations alone: each is replayed
    /// by a model of the others (SPEC §17); writes the demo set with `lost_threshold` and
    /// `lost_level` in its params and prints how the threshold was found.
    Calibrate(calibrate::Args),
}

/// Runs the parsed command line.
pub fn run(cli: Cli) -> Result<ExitCode, btr::Error> {
    match cli.command {
        Command::Replay(args) => replay::run(args),
        Command::Check(args) => check::run(args),
        Command::Tune(args) => tune::run(args),
        Command::Calibrate(args) => calibrate::run(args),
    }
}

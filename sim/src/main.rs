//! `btr-sim`: record demonstrations in the simulated maze, replay them with btr,
//! and draw what happened. This file parses the command line and hands each
//! subcommand to its module in `commands/`.

mod commands;

use clap::{Parser, Subcommand};
use commands::{compare, demo, eval, posterior, record, redraw, robot, sweep, traces, tuning};
use std::process::ExitCode;

#[derive(Parser)]
#[command(
    name = "btr-sim",
    version,
    about = "Capability analysis of Bayesian Trajectory Replay in a simulated maze (paper §4)"
)]
struct Cli {
    #[command(subcommand)]
    command: Command,
}

#[derive(Subcommand)]
enum Command {
    /// Record demonstrations of all four tasks, replay them, print the outcomes, draw the traces.
    Demo(demo::DemoArgs),
    /// Replay a task N times and print the outcome table.
    Eval(eval::EvalArgs),
    /// Draw the maze with replay traces coloured by outcome (Figs. 3–4).
    Traces(traces::TracesArgs),
    /// Record the training demonstrations of a task and write them as a demo-set JSON file.
    Record(record::RecordArgs),
    /// Run the parameter studies (Figs. 5, 6, 8, 10, 11, 13) and draw them.
    Sweep(sweep::SweepArgs),
    /// Draw the pictures of `sweep` and `compare` again from the JSON files they wrote.
    Redraw(redraw::RedrawArgs),
    /// Compare btr with the Gaussian-process baselines DGP, RaGP and RpGP (paper §5, Figs. 14–17).
    Compare(compare::CompareArgs),
    /// The simulated robot on a pipe for a middleware bridge: JSON lines on stdin/stdout (link.rs).
    Robot(btr_sim::link::RobotArgs),
    /// Draw the posterior of one replay: p(I) per demonstration and p(τ | I) over time.
    Posterior(posterior::PosteriorArgs),
    /// The parameters `btr tune` chooses from the training demonstrations, in closed loop;
    /// the score against closed-loop success on the studies' grids.
    Tuning(tuning::TuningArgs),
}

fn main() -> ExitCode {
    let result = match Cli::parse().command {
        Command::Demo(args) => demo::run(args),
        Command::Eval(args) => eval::run(args),
        Command::Traces(args) => traces::run(args),
        Command::Record(args) => record::run(args),
        Command::Sweep(args) => sweep::run(args),
        Command::Redraw(args) => redraw::run(args),
        Command::Compare(args) => compare::run(args),
        Command::Robot(args) => robot::run(args),
        Command::Posterior(args) => posterior::run(args),
        Command::Tuning(args) => tuning::run(args),
    };
    match result {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("btr-sim: {e:#}");
            ExitCode::FAILURE
        }
    }
}

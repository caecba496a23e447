//! Sub-commands of the `btr-dev` program.

mod bench;
mod soak;

use clap::{Parser, Subcommand};
use std::process::ExitCode;

/// The development instruments of btr: benchmark and soak-test the tracker.
#[derive(Parser, Debug)]
#[command(name = "btr-dev", version, about, long_about = None)]
pub struct Cli {
    #[command(subcommand)]
    command: Command,
}

#[derive(Subcommand, Debug)]
enum Command {
    /// Time the tracker on synthetic demonstration sets, beside the straightforward
    /// transcription of the SPEC (median, p99, max, memory, allocations per step).
    Bench(bench::Args),
    /// Step a replay a long time (10^6 steps by default) on adversarial observations,
    /// checking every step: no error, no NaN, posterior summing to 1 within 1e-12,
    /// command in range, constant memory (exit 1 on any violation).
    Soak(soak::Args),
}

/// Runs the parsed command line.
pub fn run(cli: Cli) -> Result<ExitCode, btr::Error> {
    match cli.command {
        Command::Bench(args) => bench::run(args),
        Command::Soak(args) => soak::run(args),
    }
}

//! The `btr` command: replay a demo set on observations, check a demo set.

mod alloc_count;
mod cli;

use clap::Parser;
use std::process::ExitCode;

fn main() -> ExitCode {
    let args = cli::Cli::parse();
    match cli::run(args) {
        Ok(code) => code,
        Err(error) => {
            eprintln!("btr: {error}");
            ExitCode::FAILURE
        }
    }
}

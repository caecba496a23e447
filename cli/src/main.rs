//! The `btr` command: replay a demo set on observations, check a demo set. (The
//! benchmark and the soak test are `btr-dev`'s, in devtools/.)

mod commands;

use clap::Parser;
use std::process::ExitCode;

fn main() -> ExitCode {
    let args = commands::Cli::parse();
    match commands::run(args) {
        Ok(code) => code,
        Err(error) => {
            eprintln!("btr: {error}");
            ExitCode::FAILURE
        }
    }
}

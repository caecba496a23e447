//! The `btr` command: replay a demo set on observations, check a demo set, time and
//! soak-test the tracker.

mod commands;

use clap::Parser;
use std::process::ExitCode;

// `btr bench` and `btr soak` count the heap allocations of a step.
#[global_allocator]
static ALLOCATOR: btr_testkit::alloc_count::CountingAllocator =
    btr_testkit::alloc_count::CountingAllocator;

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

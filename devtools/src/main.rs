//! `btr-dev`: the development instruments of btr — time the tracker (`bench`) and
//! soak-test it (`soak`). Not installed with `btr`: it counts every heap allocation of
//! the process, to show that a step allocates nothing.

mod commands;

use clap::Parser;
use std::process::ExitCode;

// `btr-dev bench` and `btr-dev soak` count the heap allocations of a step.
#[global_allocator]
static ALLOCATOR: btr_testkit::alloc_count::CountingAllocator =
    btr_testkit::alloc_count::CountingAllocator;

fn main() -> ExitCode {
    let args = commands::Cli::parse();
    match commands::run(args) {
        Ok(code) => code,
        Err(error) => {
            eprintln!("btr-dev: {error}");
            ExitCode::FAILURE
        }
    }
}

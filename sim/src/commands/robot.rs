//! `btr-sim robot`: the simulated robot on a pipe for a middleware bridge; the
//! session itself is [`btr_sim::link`].

use anyhow::Result;
use btr_sim::link::{self, RobotArgs};

pub fn run(args: RobotArgs) -> Result<()> {
    link::run(&args)
}

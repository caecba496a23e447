//! `btr-sim demo`: record all four tasks, replay them at the paper's defaults,
//! print the outcomes and draw the traces.

use super::args::{check_output_dir, default_output};
use super::traces::traces_title;
use anyhow::Result;
use btr_sim::analysis::summary::Summary;
use btr_sim::plots;
use btr_sim::run::{model, parallel, record};
use btr_sim::tasks::{self, Task};
use clap::Args;
use std::path::{Path, PathBuf};
use std::time::Instant;

#[derive(Args)]
pub struct DemoArgs {
    /// Directory for the pictures [default: ~/btr-sim/demo].
    #[arg(long, short)]
    out: Option<PathBuf>,
}

pub fn run(args: DemoArgs) -> Result<()> {
    let out = match args.out {
        Some(dir) => dir,
        None => default_output("demo")?,
    };
    check_output_dir(&out)?;
    demo(&out)
}

fn demo(out: &Path) -> Result<()> {
    let start = Instant::now();
    let plan = [
        (Task::Look, 40),
        (Task::DeadEnd, 40),
        (Task::GoToRoom, 40),
        (Task::Complex, 24),
    ];
    println!("Recording the paper's training demonstrations with scripted teleoperators, then replaying them with btr");
    println!("(θτ = 0.3, θI = 1e-8, α = 0.01; the full-size evaluations are in sim/RESULTS.md).\n");
    for (task, trials) in plan {
        let recordings = record::record(task, 1);
        let model = model::build_model(&recordings, &model::paper_params())?;
        let setups = tasks::test_setups(task, trials);
        let result = parallel::run_trials(&model, &setups, 2, Some(&format!("{task} replays")))?;
        let summary = Summary::new(task, result.iter().map(|t| t.outcome));
        println!(
            "{} demonstrations recorded, {} replays:",
            recordings.len(),
            trials
        );
        println!("{}", summary.table());
        let path = out.join(format!("traces-{task}.png"));
        plots::traces(&path, task, &result, &traces_title(task, &model, trials))?;
        println!("  traces: {}\n", path.display());
    }
    println!("done in {:.1} s", start.elapsed().as_secs_f64());
    Ok(())
}

//! `btr-sim record`: the training demonstrations of a task as a demo-set file.

use super::args::ModelArgs;
use anyhow::{Context, Result};
use clap::Args;
use std::path::PathBuf;

#[derive(Args)]
pub struct RecordArgs {
    #[command(flatten)]
    model: ModelArgs,
    /// Output demo-set file.
    #[arg(long, short)]
    output: PathBuf,
}

pub fn run(args: RecordArgs) -> Result<()> {
    let RecordArgs { model: m, output } = args;
    let model = m.model()?;
    std::fs::write(&output, model.to_json_string())
        .with_context(|| format!("writing {}", output.display()))?;
    eprintln!(
        "wrote {} demonstrations to {}",
        model.demo_count(),
        output.display()
    );
    Ok(())
}

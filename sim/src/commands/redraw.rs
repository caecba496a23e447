//! `btr-sim redraw`: the pictures of the parameter studies and of the
//! comparison drawn again from the numbers their runs wrote, without running
//! anything (for a change to the drawing code).

use anyhow::{bail, Result};
use btr_sim::{compare, studies};
use clap::Args;
use std::path::PathBuf;

#[derive(Args)]
pub struct RedrawArgs {
    /// The folder holding the JSON files: `btr-sim sweep`'s fig*.json, and
    /// compare.jsonl (what `compare --task all --json` printed); the pictures
    /// are written beside them (fig*.png and .svg, compare.png and .svg).
    dir: PathBuf,
}

pub fn run(args: RedrawArgs) -> Result<()> {
    let dir = args.dir;
    if !dir.is_dir() {
        bail!("{}: not a folder", dir.display());
    }
    let mut read = studies::redraw(&dir)?;
    let comparison = dir.join("compare.jsonl");
    if comparison.is_file() {
        let bars = compare::read_results(&comparison)?;
        if bars.is_empty() {
            bail!("{}: no comparison in it", comparison.display());
        }
        for picture in ["compare.png", "compare.svg"] {
            compare::draw(&dir.join(picture), &bars)?;
        }
        read.push(comparison);
    }
    if read.is_empty() {
        bail!(
            "{}: none of {}.json or compare.jsonl is there",
            dir.display(),
            studies::FIGURES.join(".json, ")
        );
    }
    for path in read {
        eprintln!("redrew the pictures of {}", path.display());
    }
    Ok(())
}

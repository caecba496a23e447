//! `btr-sim sweep`: the parameter studies (Figs. 5, 6, 8, 10, 11, 13), drawn
//! and written as JSON.

use super::args::{check_output_dir, default_output};
use anyhow::{bail, Context, Result};
use btr_sim::studies::{self, demo_count, jumps, parameters, time_stretch};
use clap::{Args, ValueEnum};
use std::path::PathBuf;
use std::time::Instant;

#[derive(Args)]
pub struct SweepArgs {
    /// Which figure; all of them by default.
    #[arg(long, value_enum, default_value_t = Figure::All)]
    figure: Figure,
    /// Trials per plotted point.
    #[arg(long, default_value_t = 40)]
    trials: usize,
    /// Random selections of demonstrations per point (Figs. 6, 8, 13).
    #[arg(long, default_value_t = 10)]
    selections: usize,
    /// Evaluation seed.
    #[arg(long, default_value_t = 2)]
    seed: u64,
    /// Seed of the recorded demonstrations.
    #[arg(long, default_value_t = 1)]
    record_seed: u64,
    /// Output directory (pictures as PNG and SVG, numbers as JSON) [default: ~/btr-sim/sweeps].
    #[arg(long, short)]
    out: Option<PathBuf>,
}

#[derive(Clone, Copy, PartialEq, Eq, ValueEnum)]
enum Figure {
    All,
    #[value(name = "5")]
    Fig5,
    #[value(name = "6")]
    Fig6,
    #[value(name = "8")]
    Fig8,
    #[value(name = "10")]
    Fig10,
    #[value(name = "11")]
    Fig11,
    #[value(name = "13")]
    Fig13,
}

pub fn run(args: SweepArgs) -> Result<()> {
    let SweepArgs {
        figure,
        trials,
        selections,
        seed,
        record_seed,
        out,
    } = args;
    if trials == 0 || selections == 0 {
        bail!("--trials and --selections must be at least 1");
    }
    let out = match out {
        Some(dir) => dir,
        None => default_output("sweeps")?,
    };
    check_output_dir(&out)?;
    let size = studies::SweepSize { trials, selections };
    std::fs::create_dir_all(&out).with_context(|| format!("creating {}", out.display()))?;
    let want = |f: Figure| figure == Figure::All || figure == f;
    let write = |name: &str, value: serde_json::Value| -> Result<()> {
        let path = out.join(format!("{name}.json"));
        std::fs::write(&path, serde_json::to_string_pretty(&value)?)
            .with_context(|| format!("writing {}", path.display()))
    };
    let meta = serde_json::json!({"trials": trials, "selections": selections, "seed": seed, "record_seed": record_seed});
    let started = Instant::now();
    if want(Figure::Fig5) {
        let p = time_stretch::look(&out, record_seed, seed, size)?;
        write(
            "fig5-look-theta-tau",
            serde_json::json!({"run": meta, "points": p}),
        )?;
    }
    if want(Figure::Fig6) {
        let p = demo_count::dead_end(&out, record_seed, seed, size)?;
        write(
            "fig6-dead-end-demos",
            serde_json::json!({"run": meta, "points": p}),
        )?;
    }
    if want(Figure::Fig8) {
        let p = time_stretch::dead_end(&out, record_seed, seed, size)?;
        write(
            "fig8-dead-end-theta-tau",
            serde_json::json!({"run": meta, "points": p}),
        )?;
    }
    if want(Figure::Fig10) {
        let b = jumps::go_to_room(&out, record_seed, seed, size)?;
        write(
            "fig10-go-to-room-theta-i",
            serde_json::json!({"run": meta, "bars": b}),
        )?;
    }
    if want(Figure::Fig11) {
        let b = parameters::complex(&out, record_seed, seed, size)?;
        write(
            "fig11-complex-parameters",
            serde_json::json!({"run": meta, "bars": b}),
        )?;
    }
    if want(Figure::Fig13) {
        let b = demo_count::complex(&out, record_seed, seed, size)?;
        write(
            "fig13-complex-demo-count",
            serde_json::json!({"run": meta, "bars": b}),
        )?;
    }
    eprintln!(
        "sweep written to {} in {:.0} s",
        out.display(),
        started.elapsed().as_secs_f64()
    );
    Ok(())
}

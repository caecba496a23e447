//! `btr-sim lost`: the lost study (studies/lost.rs): faults injected into replays, the
//! surprise's separation of them from clean runs, and the stop at thresholds given here.

use super::args::check_output_dir;
use anyhow::{bail, Context, Result};
use btr_sim::studies::lost::{study, LostConfig};
use btr_sim::tasks::Task;
use clap::{Args, ValueEnum};
use std::collections::BTreeMap;
use std::path::PathBuf;

#[derive(Args)]
pub struct LostArgs {
    /// The task; all four by default.
    #[arg(long, value_enum)]
    task: Option<Task>,
    /// Trials per task (each: a clean run and one run per fault, with and without the stop).
    #[arg(long, default_value_t = 50)]
    trials: usize,
    /// Evaluation seed.
    #[arg(long, default_value_t = 2)]
    seed: u64,
    /// Seed of the recorded demonstrations.
    #[arg(long, default_value_t = 1)]
    record_seed: u64,
    /// The detector's window, steps (`lost_window`).
    #[arg(long, default_value_t = 5)]
    window: usize,
    /// The detector's hysteresis, nats (`lost_hysteresis`).
    #[arg(long, default_value_t = 1.0)]
    hysteresis: f64,
    /// Steps after a fault that a run's score looks at.
    #[arg(long, default_value_t = 20)]
    horizon: usize,
    /// `lost_threshold` for a task, as TASK=VALUE (repeat it), or one VALUE for every
    /// task; a task without one is calibrated from its training demonstrations (SPEC
    /// §17), or run without the stop with `--no-calibrate`.
    #[arg(long, value_name = "TASK=VALUE")]
    threshold: Vec<String>,
    /// Do not calibrate: a task without `--threshold` is run without the stop.
    #[arg(long)]
    no_calibrate: bool,
    /// The calibration's false-alarm share (`lost_level`).
    #[arg(long, default_value_t = 0.01)]
    level: f64,
    /// Also write every run's and fold's surprise, step by step (traces-TASK.json).
    #[arg(long)]
    traces: bool,
    /// The calibration's closed-loop allowance, nats per unit of sensor weight
    /// (`lost_margin`).
    #[arg(long, default_value_t = btr::Params::default().lost_margin)]
    margin: f64,
    /// Output directory (lost.json, the pictures as PNG and SVG).
    #[arg(long, short, default_value = "lost")]
    out: PathBuf,
}

/// The thresholds by task name, from TASK=VALUE or VALUE arguments.
fn thresholds(args: &[String], tasks: &[Task]) -> Result<BTreeMap<String, f64>> {
    let mut out = BTreeMap::new();
    for arg in args {
        let (names, value) = match arg.split_once('=') {
            Some((task, value)) => {
                let task = Task::from_str(task, false)
                    .map_err(|_| anyhow::anyhow!("--threshold {arg}: no task '{task}'"))?;
                (vec![task], value)
            }
            None => (tasks.to_vec(), arg.as_str()),
        };
        let value: f64 = value
            .parse()
            .ok()
            .filter(|v: &f64| v.is_finite())
            .with_context(|| format!("--threshold {arg}: '{value}' is not a finite number"))?;
        for task in names {
            out.insert(task.name().to_string(), value);
        }
    }
    Ok(out)
}

pub fn run(args: LostArgs) -> Result<()> {
    if args.trials == 0 || args.horizon == 0 {
        bail!("--trials and --horizon must be at least 1");
    }
    // the window and hysteresis are checked as the parameters they become
    let mut params = btr::Params::default();
    params.set("lost_window", args.window as u64)?;
    params.set("lost_hysteresis", args.hysteresis)?;
    params.set("lost_level", args.level)?;
    params.set("lost_margin", args.margin)?;
    check_output_dir(&args.out)?;
    std::fs::create_dir_all(&args.out)
        .with_context(|| format!("creating {}", args.out.display()))?;
    let tasks = match args.task {
        Some(task) => vec![task],
        None => Task::ALL.to_vec(),
    };
    let config = LostConfig {
        thresholds: thresholds(&args.threshold, &tasks)?,
        tasks,
        trials: args.trials,
        seed: args.seed,
        record_seed: args.record_seed,
        window: args.window,
        hysteresis: args.hysteresis,
        horizon: args.horizon,
        calibrate: !args.no_calibrate,
        level: args.level,
        margin: args.margin,
        traces: args.traces,
    };
    let table = study(&config, &args.out)?;
    let path = args.out.join("lost.json");
    std::fs::write(&path, serde_json::to_string_pretty(&table)?)
        .with_context(|| format!("writing {}", path.display()))?;
    let pct = |x: Option<f64>| x.map_or("-".into(), |x| format!("{:.1} %", 100.0 * x));
    let num = |x: Option<f64>| x.map_or("-".into(), |x| format!("{x:.3}"));
    println!("| task | clean trials | threshold (rule, folds kept, singular) | clean max S_t median / q90 / max | fold max S_t median / q90 / max | clean stopped (all / successes) | clean success (free / stop) |");
    println!("|---|---|---|---|---|---|---|");
    for c in &table.clean {
        let m = |k: &str| num(c.max_statistic[k]);
        let f = |k: &str| num(c.fold_max_statistic[k]);
        println!(
            "| {} | {} | {} ({}, {}, {}) | {} / {} / {} | {} / {} / {} | {} / {} | {} / {} |",
            c.task.name(),
            c.trials,
            num(c.threshold),
            c.threshold_rule.as_deref().unwrap_or("-"),
            c.folds_kept.map_or("-".into(), |k| k.to_string()),
            c.singular.len(),
            m("median"),
            m("q90"),
            m("max"),
            f("median"),
            f("q90"),
            f("max"),
            pct(c.stopped),
            pct(c.successes_stopped),
            pct(c.success_free),
            pct(c.success_stopped)
        );
    }
    println!();
    let windows: Vec<String> = table.faults[0]
        .auroc_by_window
        .keys()
        .map(|w| format!("W={w}"))
        .collect();
    println!(
        "| task | fault | struck | AUROC {} | detected | lost before | delay median / 90 % | collisions free / stop |",
        windows.join(" ")
    );
    println!("|---|---|---|---|---|---|---|---|");
    for r in &table.faults {
        let aurocs: Vec<String> = r.auroc_by_window.values().map(|a| num(*a)).collect();
        println!(
            "| {} | {} | {} | {} | {} | {} | {} / {} | {} / {} |",
            r.task.name(),
            r.fault.name(),
            r.struck,
            aurocs.join(" "),
            pct(r.detected),
            pct(r.lost_before),
            num(r.delay_median),
            num(r.delay_90),
            r.collisions_free,
            r.collisions_stopped.map_or("-".into(), |c| c.to_string())
        );
    }
    println!();
    println!("The stop read from the runs without it, at the threshold and at the clean runs' own 1 % level (a reference, not a calibration):");
    println!();
    println!("| task | at | threshold | clean stopped (all / successes) | detected kidnapped / new wall / proximeter / camera | delay median | collisions with the stop | runs unlike their twin |");
    println!("|---|---|---|---|---|---|---|---|");
    for c in &table.clean {
        let mut rows: Vec<(String, Option<&btr_sim::studies::lost::StopAt>)> = vec![
            ("threshold".into(), c.at_threshold.as_ref()),
            ("clean 1 %".into(), c.at_clean_level.as_ref()),
        ];
        rows.extend(
            c.at_margins
                .iter()
                .map(|(m, at)| (format!("margin {m}"), Some(at))),
        );
        for (name, at) in rows {
            let Some(at) = at else { continue };
            let detected: Vec<String> = at.faults.iter().map(|f| pct(f.detected)).collect();
            let delays: Vec<String> = at.faults.iter().map(|f| num(f.delay_median)).collect();
            let collisions: Vec<String> = at
                .faults
                .iter()
                .map(|f| f.collisions_stopped.to_string())
                .collect();
            println!(
                "| {} | {} | {} | {} / {} | {} | {} | {} | {} |",
                c.task.name(),
                name,
                num(Some(at.threshold)),
                pct(at.clean_stopped),
                pct(at.successes_stopped),
                detected.join(" / "),
                delays.join(" / "),
                collisions.join(" / "),
                if name == "threshold" {
                    c.twin_mismatches.map_or("-".into(), |m| m.to_string())
                } else {
                    "-".into()
                }
            );
        }
    }
    eprintln!("lost study written to {}", args.out.display());
    Ok(())
}

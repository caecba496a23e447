//! `btr-sim tuning`: the parameters `btr tune` chooses from the training demonstrations,
//! judged in closed loop, and the score against closed-loop success on the grids of the
//! parameter studies; written as JSON and pictures.

use super::args::check_output_dir;
use anyhow::{bail, Context, Result};
use btr::tune::TuneOptions;
use btr_sim::plots::{self, BarGroup, ScatterPanel};
use btr_sim::studies::tuning::{self, ArmResult, GridPoint, ARMS};
use btr_sim::tasks::Task;
use clap::{Args, ValueEnum};
use std::path::PathBuf;

#[derive(Args)]
pub struct TuningArgs {
    /// Which part: the closed-loop arms, the score on the studies' grids, the cost of
    /// one evaluation.
    #[arg(long, value_enum, default_value_t = Part::ClosedLoop)]
    part: Part,
    /// Seeds of the closed-loop part: each gives the training demonstrations (record
    /// seed) and the trials (evaluation seed).
    #[arg(long, value_delimiter = ',', default_value = "1")]
    seeds: Vec<u64>,
    /// Tasks of the closed-loop part (all four by default).
    #[arg(long, value_enum, value_delimiter = ',')]
    tasks: Vec<Task>,
    /// Trials per arm, task and seed.
    #[arg(long, default_value_t = 80)]
    trials: usize,
    /// The tuner's budget in evaluations for demo sets of more than 16 demonstrations
    /// (the default budget otherwise, and for smaller sets).
    #[arg(long)]
    budget: Option<f64>,
    /// Folder of the parameter studies' results (the grids part reads them).
    #[arg(long, default_value = "sim/results")]
    results: PathBuf,
    /// Output folder (JSON and pictures).
    #[arg(long, short, default_value = "sim/results")]
    out: PathBuf,
    /// The report part: closed-loop result files to put together.
    #[arg(long, value_delimiter = ',')]
    inputs: Vec<PathBuf>,
}

#[derive(Clone, Copy, PartialEq, Eq, ValueEnum)]
enum Part {
    ClosedLoop,
    Grids,
    Cost,
    /// The table and picture of closed-loop results already written (`--inputs`).
    Report,
}

pub fn run(args: TuningArgs) -> Result<()> {
    check_output_dir(&args.out)?;
    std::fs::create_dir_all(&args.out)
        .with_context(|| format!("creating {}", args.out.display()))?;
    let options = TuneOptions::default();
    if let Some(b) = args.budget {
        if !(b.is_finite() && b >= 1.0) {
            bail!("--budget must be at least 1 evaluation");
        }
    }
    let write = |name: &str, value: serde_json::Value| -> Result<()> {
        let path = args.out.join(name);
        std::fs::write(&path, serde_json::to_string_pretty(&value)?)
            .with_context(|| format!("writing {}", path.display()))
    };
    match args.part {
        Part::ClosedLoop => {
            if args.trials == 0 || args.seeds.is_empty() {
                bail!("--trials and --seeds must not be empty or 0");
            }
            let tasks = if args.tasks.is_empty() {
                Task::ALL.to_vec()
            } else {
                args.tasks.clone()
            };
            let name = if args.seeds.len() == 1 {
                format!("tuning-closed-loop-seed{}", args.seeds[0])
            } else {
                "tuning-closed-loop".to_string()
            };
            let run = serde_json::json!({"seeds": args.seeds, "trials": args.trials,
                                         "budget": args.budget, "tasks": tasks});
            // One line per arm as it is done, and the file written again after each:
            // the part takes hours on 2 cores.
            let mut done: Vec<ArmResult> = Vec::new();
            let results = tuning::closed_loop(
                &tasks,
                &args.seeds,
                args.trials,
                &options,
                args.budget,
                |r| {
                    eprintln!(
                        "{} seed {} {:<16} success {:>5.1} %  score {:.5}",
                        r.task,
                        r.seed,
                        r.arm,
                        100.0 * r.success,
                        r.score
                    );
                    done.push(r.clone());
                    let partial = serde_json::json!({"run": run, "arms": done});
                    if let Err(e) = write(&format!("{name}.json"), partial) {
                        eprintln!("{e:#}");
                    }
                },
            )?;
            write(
                &format!("{name}.json"),
                serde_json::json!({"run": run, "arms": results}),
            )?;
            draw_arms(&args.out.join(&name), &tasks, &results, args.trials)?;
            print!("{}", arms_table(&tasks, &results));
        }
        Part::Grids => {
            let points = tuning::grids(&args.results, 0)?;
            let mut correlations = serde_json::Map::new();
            for task in Task::ALL {
                let (score, success): (Vec<f64>, Vec<f64>) = points
                    .iter()
                    .filter(|p| p.task == task)
                    .map(|p| (-p.score, p.success))
                    .unzip();
                correlations.insert(
                    task.name().into(),
                    tuning::spearman(&score, &success).into(),
                );
            }
            write(
                "tuning-grids.json",
                serde_json::json!({"points": points, "spearman": correlations}),
            )?;
            draw_grids(&args.out.join("tuning-grids"), &points)?;
            print!("{}", grids_table(&points));
        }
        Part::Report => {
            if args.inputs.is_empty() {
                bail!("--part report needs --inputs FILE,…");
            }
            let mut results: Vec<ArmResult> = Vec::new();
            let mut runs = Vec::new();
            for path in &args.inputs {
                let text = std::fs::read_to_string(path)
                    .with_context(|| format!("reading {}", path.display()))?;
                let v: serde_json::Value = serde_json::from_str(&text)
                    .with_context(|| format!("parsing {}", path.display()))?;
                runs.push(v["run"].clone());
                let arms: Vec<ArmResult> = serde_json::from_value(v["arms"].clone())
                    .with_context(|| format!("{}: arms", path.display()))?;
                results.extend(arms);
            }
            let mut tasks: Vec<Task> = Vec::new();
            for r in &results {
                if !tasks.contains(&r.task) {
                    tasks.push(r.task);
                }
            }
            let trials = results.iter().map(|r| r.trials).min().unwrap_or(0);
            write(
                "tuning-closed-loop.json",
                serde_json::json!({"runs": runs, "arms": results}),
            )?;
            draw_arms(
                &args.out.join("tuning-closed-loop"),
                &tasks,
                &results,
                trials,
            )?;
            print!("{}", arms_table(&tasks, &results));
            print!("\n{}", targets_table(&tasks, &results));
            print!("\n{}", chosen_table(&results));
        }
        Part::Cost => {
            let cost = tuning::cost(Task::GoToRoom, 1, 0)?;
            println!("{}", serde_json::to_string_pretty(&cost)?);
            write("tuning-cost.json", serde_json::to_value(&cost)?)?;
        }
    }
    Ok(())
}

/// Mean, lowest and highest success of an arm on a task across the seeds.
fn spread(results: &[ArmResult], task: Task, arm: &str) -> (f64, f64, f64) {
    let rates: Vec<f64> = results
        .iter()
        .filter(|r| r.task == task && r.arm == arm)
        .map(|r| r.success)
        .collect();
    let n = rates.len().max(1) as f64;
    let mean = rates.iter().sum::<f64>() / n;
    let lo = rates.iter().copied().fold(f64::INFINITY, f64::min);
    let hi = rates.iter().copied().fold(f64::NEG_INFINITY, f64::max);
    (mean, lo, hi)
}

/// Mean success of each arm per task, each seed's in brackets (in seed order).
fn arms_table(tasks: &[Task], results: &[ArmResult]) -> String {
    let mut out = String::from("| task | seeds | ");
    out += &ARMS.join(" | ");
    out += " |\n|---|---|";
    out += &"---|".repeat(ARMS.len());
    out += "\n";
    for &task in tasks {
        let mut seeds: Vec<u64> = results
            .iter()
            .filter(|r| r.task == task)
            .map(|r| r.seed)
            .collect();
        seeds.sort_unstable();
        seeds.dedup();
        let names: Vec<String> = seeds.iter().map(u64::to_string).collect();
        out += &format!("| {task} | {} |", names.join(","));
        for arm in ARMS {
            let each: Vec<String> = seeds
                .iter()
                .filter_map(|&s| {
                    results
                        .iter()
                        .find(|r| r.task == task && r.arm == arm && r.seed == s)
                })
                .map(|r| format!("{:.1}", 100.0 * r.success))
                .collect();
            let (mean, _, _) = spread(results, task, arm);
            out += &format!(" {:.1} % ({}) |", 100.0 * mean, each.join(", "));
        }
        out += "\n";
    }
    out
}

/// The study's targets: (b) and (c) each within 3
/// points of (a) or better, averaged over the seeds; (c) recovers at least 80 % of
/// the distance from (d) to (a) wherever (d) is more than 10 points below (a).
fn targets_table(tasks: &[Task], results: &[ArmResult]) -> String {
    let mut out = String::from("| target |");
    for task in tasks {
        out += &format!(" {task} |");
    }
    out += "\n|---|";
    out += &"---|".repeat(tasks.len());
    out += "\n";
    let mean = |task, arm| 100.0 * spread(results, task, arm).0;
    let verdict = |met: bool| if met { "**met**" } else { "**not met**" };
    for (label, arm) in [
        ("(b) within 3 points of (a) or better", ARMS[1]),
        ("(c) within 3 points of (a) or better", ARMS[2]),
    ] {
        out += &format!("| {label} |");
        for &task in tasks {
            let d = mean(task, arm) - mean(task, ARMS[0]);
            out += &format!(" {} ({d:+.1}) |", verdict(d >= -3.0));
        }
        out += "\n";
    }
    out += "| (c) recovers ≥ 80 % of (d) → (a) where (d) is > 10 points below (a) |";
    for &task in tasks {
        let (a, c, d) = (
            mean(task, ARMS[0]),
            mean(task, ARMS[2]),
            mean(task, ARMS[3]),
        );
        if a - d > 10.0 {
            let share = 100.0 * (c - d) / (a - d);
            out += &format!(" {} ({share:.0} %) |", verdict(share >= 80.0));
        } else {
            out += &format!(" — ((d) is {:.1} points below) |", a - d);
        }
    }
    out + "\n"
}

/// The parameters of every tuned arm, its score before and after, and its cost.
fn chosen_table(results: &[ArmResult]) -> String {
    let mut out = String::from(
        "| task | seed | arm | θτ | θI | α | σ prox | σ cam | score start → chosen \
         | success | evaluations | points | s |\n|---|---|---|---|---|---|---|---|---|---|---|---|---|\n",
    );
    for r in results {
        let Some(t) = &r.tune else { continue };
        let p = &r.params;
        out += &format!(
            "| {} | {} | {} | {} | {} | {} | {} | {} | {:.5} → {:.5} | {:.1} % | {:.2} | {} | {:.0} |\n",
            r.task,
            r.seed,
            r.arm,
            short(p.theta_tau),
            short(p.theta_i),
            short(p.alpha),
            short(p.sigma_proximeter),
            short(p.sigma_camera),
            t.score_start,
            t.score_chosen,
            100.0 * r.success,
            t.evaluations,
            t.points,
            t.seconds
        );
    }
    out
}

/// A parameter's value as the tables show it: 1e-8 rather than 0.00000001.
fn short(x: f64) -> String {
    if x != 0.0 && x.abs() < 1e-3 {
        format!("{x:e}")
    } else {
        x.to_string()
    }
}

fn draw_arms(
    base: &std::path::Path,
    tasks: &[Task],
    results: &[ArmResult],
    trials: usize,
) -> Result<()> {
    let groups: Vec<BarGroup> = tasks
        .iter()
        .map(|&task| BarGroup {
            label: task.name().to_string(),
            bars: ARMS.iter().map(|arm| spread(results, task, arm)).collect(),
        })
        .collect();
    let seeds = results
        .iter()
        .map(|r| r.seed)
        .collect::<std::collections::BTreeSet<_>>()
        .len();
    for ext in ["png", "svg"] {
        plots::spread_bars(
            &base.with_extension(ext),
            &format!(
                "Closed-loop success, mean and range over {seeds} seed(s), {trials} trials each"
            ),
            &ARMS,
            &groups,
        )?;
    }
    Ok(())
}

fn grids_table(points: &[GridPoint]) -> String {
    let mut out =
        String::from("| task | parameter | value | score | success |\n|---|---|---|---|---|\n");
    for p in points {
        out += &format!(
            "| {} | {} | {} | {:.5} | {:.1} % |\n",
            p.task,
            p.parameter,
            p.value,
            p.score,
            100.0 * p.success
        );
    }
    out
}

fn draw_grids(base: &std::path::Path, points: &[GridPoint]) -> Result<()> {
    let panels: Vec<ScatterPanel> = Task::ALL
        .iter()
        .map(|&task| {
            let mine: Vec<&GridPoint> = points.iter().filter(|p| p.task == task).collect();
            let (score, success): (Vec<f64>, Vec<f64>) =
                mine.iter().map(|p| (-p.score, p.success)).unzip();
            ScatterPanel {
                title: format!("{task}: Spearman {:.2}", tuning::spearman(&score, &success)),
                points: mine
                    .iter()
                    .map(|p| (p.score, p.success, format!("{} {}", p.parameter, p.value)))
                    .collect(),
            }
        })
        .collect();
    for ext in ["png", "svg"] {
        plots::scatter_panels(
            &base.with_extension(ext),
            "Leave-one-out score (lower is better) against closed-loop success",
            "score",
            &panels,
        )?;
    }
    Ok(())
}

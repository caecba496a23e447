//! `btr-sim`: record demonstrations in the simulated maze, replay them with btr,
//! and draw what happened.

use anyhow::{bail, Context, Result};
use btr::Model;
use btr_sim::analysis::concentration::Concentration;
use btr_sim::analysis::memory::MemoryTable;
use btr_sim::analysis::summary::Summary;
use btr_sim::analysis::{collisions, corridor, facing};
use btr_sim::compare::{self, Protocol};
use btr_sim::run::{model, parallel, record, replay, spread, streams, trial};
use btr_sim::tasks::{self, Task};
use btr_sim::{plots, posterior, sweep};
use clap::{Args, Parser, Subcommand, ValueEnum};
use std::path::{Path, PathBuf};
use std::process::ExitCode;
use std::time::Instant;

#[derive(Parser)]
#[command(
    name = "btr-sim",
    version,
    about = "Capability analysis of Bayesian Trajectory Replay in a simulated maze (paper §4)"
)]
struct Cli {
    #[command(subcommand)]
    command: Command,
}

#[derive(Subcommand)]
enum Command {
    /// Record demonstrations of all four tasks, replay them, print the outcomes, draw the traces.
    Demo {
        /// Directory for the pictures.
        #[arg(long, short, default_value = "btr-sim-demo")]
        out: PathBuf,
    },
    /// Replay a task N times and print the outcome table.
    Eval {
        #[command(flatten)]
        model: ModelArgs,
        #[command(flatten)]
        trials: TrialArgs,
        /// Print one JSON object instead of the table.
        #[arg(long)]
        json: bool,
        /// Also draw the traces to this PNG or SVG file.
        #[arg(long)]
        traces: Option<PathBuf>,
    },
    /// Draw the maze with replay traces coloured by outcome (Figs. 3–4).
    Traces {
        #[command(flatten)]
        model: ModelArgs,
        #[command(flatten)]
        trials: TrialArgs,
        /// Output picture (.png or .svg).
        #[arg(long, short)]
        output: PathBuf,
    },
    /// Record the training demonstrations of a task and write them as a demo-set JSON file.
    Record {
        #[command(flatten)]
        model: ModelArgs,
        /// Output demo-set file.
        #[arg(long, short)]
        output: PathBuf,
    },
    /// Run the parameter studies (Figs. 5, 6, 8, 10, 11, 13) and draw them.
    Sweep {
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
        /// Output directory (pictures as PNG and SVG, numbers as JSON).
        #[arg(long, short, default_value = "sweeps")]
        out: PathBuf,
    },
    /// Compare btr with the Gaussian-process baselines DGP, RaGP and RpGP (paper §5, Figs. 14–17).
    Compare {
        /// The protocol of §5.2, or all five.
        #[arg(long, value_enum)]
        task: CompareTask,
        /// Trials per protocol: one number for all, or one per protocol of `--task all`, comma-separated.
        #[arg(long, value_delimiter = ',', default_value = "40")]
        trials: Vec<usize>,
        /// Evaluation seed (also seeds the Gaussian processes' fits).
        #[arg(long, default_value_t = 2)]
        seed: u64,
        /// Seed of the recorded demonstrations.
        #[arg(long, default_value_t = 1)]
        record_seed: u64,
        /// Use this many of the protocol's demonstrations, taken evenly across its conditions.
        #[arg(long)]
        demos: Option<usize>,
        /// Print JSON instead of the table: one object per protocol, one per line.
        #[arg(long)]
        json: bool,
        /// Draw the stacked outcome bars to this PNG or SVG file (may be repeated).
        #[arg(long)]
        plot: Vec<PathBuf>,
        /// Most training points each Gaussian process conditions on (a uniform subsample).
        #[arg(long, default_value_t = btr_baselines::fit::MAX_POINTS)]
        gp_points: usize,
        /// Most training points the Gaussian processes' hyperparameters are fitted on.
        #[arg(long, default_value_t = btr_baselines::fit::MAX_FIT_POINTS)]
        gp_fit_points: usize,
        /// Draw each controller's traces (its first 100 trials) to DIR/traces-TASK-CONTROLLER.png.
        #[arg(long, value_name = "DIR")]
        traces: Option<PathBuf>,
    },
    /// The simulated robot on a pipe for a middleware bridge: JSON lines on stdin/stdout (link.rs).
    Robot(btr_sim::link::RobotArgs),
    /// Draw the posterior of one replay: p(I) per demonstration and p(τ | I) over time.
    Posterior {
        #[command(flatten)]
        model: ModelArgs,
        /// Observation log (CSV, a header naming the sensor channels) to replay instead of simulating.
        #[arg(long)]
        observations: Option<PathBuf>,
        /// Evaluation seed of the simulated replay.
        #[arg(long, default_value_t = 2)]
        seed: u64,
        /// Which trial of the task's test sequence to simulate.
        #[arg(long, default_value_t = 0)]
        trial: usize,
        /// Demonstration whose p(τ | I) is drawn; the most likely one at the end by default.
        #[arg(long)]
        demo: Option<usize>,
        /// Also write the simulated replay's observation log (CSV).
        #[arg(long)]
        save_observations: Option<PathBuf>,
        /// Output picture (.png or .svg).
        #[arg(long, short)]
        output: PathBuf,
    },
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

/// The protocols of the comparison (§5.2).
#[derive(Clone, Copy, PartialEq, Eq, ValueEnum)]
enum CompareTask {
    /// Look task from one start, 40 demonstrations (Fig. 14 left).
    Look,
    /// Look task from three starts, 3 × 40 demonstrations (Fig. 14 right).
    #[value(name = "look-3")]
    Look3,
    /// Dead-end task (Fig. 15).
    DeadEnd,
    /// Go-to-room task (Fig. 16).
    GoToRoom,
    /// Complex task (Fig. 17).
    Complex,
    /// The five in turn.
    All,
}

impl CompareTask {
    fn protocols(self) -> Vec<Protocol> {
        match self {
            CompareTask::Look => vec![Protocol::Look],
            CompareTask::Look3 => vec![Protocol::Look3],
            CompareTask::DeadEnd => vec![Protocol::DeadEnd],
            CompareTask::GoToRoom => vec![Protocol::GoToRoom],
            CompareTask::Complex => vec![Protocol::Complex],
            CompareTask::All => Protocol::ALL.to_vec(),
        }
    }
}

/// Where the model comes from and its parameters.
#[derive(Args, Clone)]
struct ModelArgs {
    /// The task (required unless a demo set and observation log are given to `posterior`).
    #[arg(long, value_enum)]
    task: Option<Task>,
    /// Seed of the recorded demonstrations (a stream disjoint from the evaluation's).
    #[arg(long, default_value_t = 1)]
    record_seed: u64,
    /// Use this many of the task's training demonstrations, taken evenly across its conditions.
    #[arg(long)]
    demos: Option<usize>,
    /// Load the demonstrations from this demo-set file instead of recording them.
    #[arg(long)]
    demos_file: Option<PathBuf>,
    /// θ_τ (default 0.3, or the demo set's).
    #[arg(long)]
    theta_tau: Option<f64>,
    /// θ_I (default 1e-8, or the demo set's).
    #[arg(long)]
    theta_i: Option<f64>,
    /// α (default 0.01, or the demo set's).
    #[arg(long)]
    alpha: Option<f64>,
    /// How the command is made from the posterior (default mean, the paper's).
    #[arg(long, value_enum)]
    command_mode: Option<Mode>,
}

#[derive(Clone, Copy, PartialEq, Eq, ValueEnum)]
enum Mode {
    /// Probability-weighted mean of all demonstrations' commands.
    Mean,
    /// The most likely demonstration's own command (paper §6.2.2).
    MostLikely,
}

#[derive(Args, Clone)]
struct TrialArgs {
    /// Number of replays.
    #[arg(long, default_value_t = 40)]
    trials: usize,
    /// Evaluation seed.
    #[arg(long, default_value_t = 2)]
    seed: u64,
    /// Diagnosis: spread the test starts further, by Gaussian amounts of these
    /// standard deviations along the corridor (cm) and of the heading (degrees),
    /// e.g. `4.4,7`; the extra draws come from their own random stream.
    #[arg(long, value_name = "CM,DEG", value_parser = parse_spread)]
    start_spread: Option<(f64, f64)>,
}

fn parse_spread(s: &str) -> std::result::Result<(f64, f64), String> {
    let parts: Vec<&str> = s.split(',').collect();
    let value = |v: &str, what: &str| -> std::result::Result<f64, String> {
        match v.trim().parse::<f64>() {
            Ok(x) if x.is_finite() && x >= 0.0 => Ok(x),
            _ => Err(format!("{what} must be a number ≥ 0, not {v:?}")),
        }
    };
    match parts[..] {
        [along] => Ok((value(along, "the spread along the corridor (cm)")?, 0.0)),
        [along, heading] => Ok((
            value(along, "the spread along the corridor (cm)")?,
            value(heading, "the heading spread (degrees)")?,
        )),
        _ => Err(format!("expected CM or CM,DEG, not {s:?}")),
    }
}

impl ModelArgs {
    fn task(&self) -> Result<Task> {
        self.task.context("--task is required")
    }

    fn model(&self) -> Result<Model> {
        self.model_for(true)
    }

    /// The model; `simulated` asks for the simulator's channel layout (a demo set only
    /// replayed on logged observations may have any channels).
    fn model_for(&self, simulated: bool) -> Result<Model> {
        let mut model = match &self.demos_file {
            Some(path) => {
                let m = Model::from_file(path)
                    .with_context(|| format!("loading {}", path.display()))?;
                if simulated {
                    model::check_channels(&m).with_context(|| path.display().to_string())?;
                }
                m
            }
            None => {
                let task = self.task()?;
                let all = record::record(task, self.record_seed);
                let chosen = match self.demos {
                    Some(0) => bail!("--demos must be at least 1"),
                    Some(k) if k > all.len() => bail!(
                        "--demos {k}: the {task} task has {} training demonstrations",
                        all.len()
                    ),
                    Some(k) => record::select_even(&all, k),
                    None => all,
                };
                model::build_model(&chosen, &model::paper_params())?
            }
        };
        let mut p = model.params().clone();
        if let Some(v) = self.theta_tau {
            p.theta_tau = v;
        }
        if let Some(v) = self.theta_i {
            p.theta_i = v;
        }
        if let Some(v) = self.alpha {
            p.alpha = v;
        }
        if let Some(mode) = self.command_mode {
            p.command_mode = match mode {
                Mode::Mean => btr::CommandMode::Mean,
                Mode::MostLikely => btr::CommandMode::MostLikely,
            };
        }
        model.set_params(p).context("invalid parameter")?;
        Ok(model)
    }
}

fn run(model: &Model, task: Task, t: &TrialArgs) -> Result<Vec<trial::Trial>> {
    if t.trials == 0 {
        bail!("--trials must be at least 1");
    }
    let mut setups = tasks::test_setups(task, t.trials);
    if let Some((along, heading)) = t.start_spread {
        spread::spread_starts(&mut setups, along, heading.to_radians(), t.seed)?;
    }
    parallel::run_trials(model, &setups, t.seed, Some(&format!("{task} replays")))
}

fn json_summary(
    s: &Summary,
    trials: &[trial::Trial],
    model: &Model,
    t: &TrialArgs,
    m: &ModelArgs,
) -> serde_json::Value {
    let p = model.params();
    // outcome counts per test condition (Fig. 12)
    let mut labels: Vec<String> = vec![];
    for x in trials {
        if !labels.contains(&x.setup.label()) {
            labels.push(x.setup.label());
        }
    }
    let by_condition: serde_json::Map<String, serde_json::Value> = labels
        .iter()
        .map(|l| {
            let outcomes = trials
                .iter()
                .filter(|x| &x.setup.label() == l)
                .map(|x| x.outcome);
            (
                l.clone(),
                serde_json::to_value(Summary::new(s.task, outcomes).counts)
                    .expect("counts serialise"),
            )
        })
        .collect();
    serde_json::json!({
        "by_condition": by_condition,
        "task": s.task,
        "trials": s.trials,
        "outcomes": s.outcomes,
        "counts": s.counts,
        "demos": model.demo_count(),
        "seed": t.seed,
        "record_seed": m.record_seed,
        "params": {"theta_tau": p.theta_tau, "theta_i": p.theta_i, "alpha": p.alpha, "command_mode": p.command_mode.name()},
    })
}

/// Named counts as a JSON object.
fn counts_object<'a>(counts: impl Iterator<Item = (&'a str, usize)>) -> serde_json::Value {
    counts
        .map(|(name, n)| (name.to_string(), n.into()))
        .collect::<serde_json::Map<_, _>>()
        .into()
}

fn traces_title(task: Task, model: &Model, trials: usize) -> String {
    let p = model.params();
    format!(
        "{task}: {trials} replays, {} demonstrations, θτ = {}, θI = {:e}, α = {}",
        model.demo_count(),
        p.theta_tau,
        p.theta_i,
        p.alpha
    )
}

/// Checks, before anything is simulated, that a picture can be written at `path`: a
/// .png or .svg name, not a folder, and a folder for it that exists or can be made
/// (pictures make their folders) and in which files can be created.
fn check_picture_path(path: &Path) -> Result<()> {
    plots::Format::of(path)?;
    if path.is_dir() {
        bail!("{}: is a folder, not a picture file", path.display());
    }
    check_output_dir(path.parent().unwrap_or(Path::new("")))
        .with_context(|| format!("picture {}", path.display()))
}

/// Checks that files can be written in `dir`: it is a writable folder, or the
/// nearest part of it that exists is one (the rest is made when writing).
fn check_output_dir(dir: &Path) -> Result<()> {
    let mut existing = dir;
    while !existing.as_os_str().is_empty() && !existing.exists() {
        existing = existing.parent().unwrap_or(Path::new(""));
    }
    let existing = if existing.as_os_str().is_empty() {
        Path::new(".")
    } else {
        existing
    };
    if !existing.is_dir() {
        bail!(
            "{}: cannot write there: {} is not a folder",
            dir.display(),
            existing.display()
        );
    }
    tempfile::tempfile_in(existing)
        .with_context(|| format!("{}: cannot write in {}", dir.display(), existing.display()))?;
    Ok(())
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
    println!("(θτ = 0.3, θI = 1e-8, α = 0.01; the full-size evaluations are in sim/README.md).\n");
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

fn main() -> ExitCode {
    match run_command(Cli::parse()) {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("btr-sim: {e:#}");
            ExitCode::FAILURE
        }
    }
}

fn run_command(cli: Cli) -> Result<()> {
    match cli.command {
        Command::Demo { out } => {
            check_output_dir(&out)?;
            demo(&out)?
        }
        Command::Robot(args) => btr_sim::link::run(&args)?,
        Command::Eval {
            model: m,
            trials: t,
            json,
            traces,
        } => {
            if let Some(path) = &traces {
                check_picture_path(path)?;
            }
            let task = m.task()?;
            let model = m.model()?;
            let trials = run(&model, task, &t)?;
            let summary = Summary::new(task, trials.iter().map(|x| x.outcome));
            let memory = MemoryTable::of(task, &trials);
            let concentration = Concentration::of(task, &trials);
            if json {
                let mut v = json_summary(&summary, &trials, &model, &t, &m);
                if let Some(memory) = &memory {
                    v["memory"] = serde_json::to_value(memory).expect("counts serialise");
                }
                if let Some(l) = facing::LookPose::of(task, &trials) {
                    v["facing_the_poster"] = serde_json::to_value(l).expect("numbers serialise");
                }
                if let Some(e) = corridor::CorridorEntry::of(task, &trials) {
                    v["entering_right_corridor"] =
                        serde_json::to_value(e).expect("numbers serialise");
                }
                if let Some(c) = &concentration {
                    v["effective_demos"] = serde_json::to_value(c).expect("numbers serialise");
                }
                if let Some((along, heading)) = t.start_spread {
                    v["start_spread"] =
                        serde_json::json!({"along_cm": along, "heading_deg": heading});
                }
                v["trial_outcomes"] = trials.iter().map(|x| x.outcome.name()).collect();
                v["first_contact"] = counts_object(
                    collisions::first_contacts(&trials)
                        .iter()
                        .map(|(p, n)| (p.name(), *n)),
                );
                v["collision_ends"] = counts_object(
                    collisions::collision_ends(task, &trials)
                        .iter()
                        .map(|(o, n)| (o.name(), *n)),
                );
                println!("{v}");
            } else {
                print!("{}", summary.table());
                if let Some(memory) = &memory {
                    print!("{}", memory.table());
                }
                if let Some(l) = facing::LookPose::of(task, &trials) {
                    print!("{}", l.line());
                }
                if let Some(e) = corridor::CorridorEntry::of(task, &trials) {
                    print!("{}", e.line());
                }
                if let Some(c) = &concentration {
                    print!("{}", c.line());
                }
                print!("{}", collisions::first_contacts_line(&trials));
                print!("{}", collisions::collision_ends_line(task, &trials));
            }
            if let Some(path) = traces {
                plots::traces(&path, task, &trials, &traces_title(task, &model, t.trials))?;
            }
        }
        Command::Traces {
            model: m,
            trials: t,
            output,
        } => {
            check_picture_path(&output)?;
            let task = m.task()?;
            let model = m.model()?;
            let trials = run(&model, task, &t)?;
            plots::traces(
                &output,
                task,
                &trials,
                &traces_title(task, &model, t.trials),
            )?;
            print!(
                "{}",
                Summary::new(task, trials.iter().map(|x| x.outcome)).table()
            );
            eprintln!("wrote {}", output.display());
        }
        Command::Record { model: m, output } => {
            let model = m.model()?;
            std::fs::write(&output, model.to_json_string())
                .with_context(|| format!("writing {}", output.display()))?;
            eprintln!(
                "wrote {} demonstrations to {}",
                model.demo_count(),
                output.display()
            );
        }
        Command::Sweep {
            figure,
            trials,
            selections,
            seed,
            record_seed,
            out,
        } => {
            if trials == 0 || selections == 0 {
                bail!("--trials and --selections must be at least 1");
            }
            check_output_dir(&out)?;
            let size = sweep::SweepSize { trials, selections };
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
                let p = sweep::fig5(&out, record_seed, seed, size)?;
                write(
                    "fig5-look-theta-tau",
                    serde_json::json!({"run": meta, "points": p}),
                )?;
            }
            if want(Figure::Fig6) {
                let p = sweep::fig6(&out, record_seed, seed, size)?;
                write(
                    "fig6-dead-end-demos",
                    serde_json::json!({"run": meta, "points": p}),
                )?;
            }
            if want(Figure::Fig8) {
                let p = sweep::fig8(&out, record_seed, seed, size)?;
                write(
                    "fig8-dead-end-theta-tau",
                    serde_json::json!({"run": meta, "points": p}),
                )?;
            }
            if want(Figure::Fig10) {
                let b = sweep::fig10(&out, record_seed, seed, size)?;
                write(
                    "fig10-go-to-room-theta-i",
                    serde_json::json!({"run": meta, "bars": b}),
                )?;
            }
            if want(Figure::Fig11) {
                let b = sweep::fig11(&out, record_seed, seed, size)?;
                write(
                    "fig11-complex-parameters",
                    serde_json::json!({"run": meta, "bars": b}),
                )?;
            }
            if want(Figure::Fig13) {
                let b = sweep::fig13(&out, record_seed, seed, size)?;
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
        }
        Command::Compare {
            task,
            trials,
            seed,
            record_seed,
            demos,
            json,
            plot,
            traces,
            gp_points,
            gp_fit_points,
        } => {
            let protocols = task.protocols();
            let trials = match trials[..] {
                [n] => vec![n; protocols.len()],
                _ if trials.len() == protocols.len() => trials,
                _ => bail!(
                    "--trials has {} values: give one, or one per protocol ({})",
                    trials.len(),
                    protocols
                        .iter()
                        .map(|p| p.name())
                        .collect::<Vec<_>>()
                        .join(", ")
                ),
            };
            if trials.contains(&0) {
                bail!("--trials must be at least 1");
            }
            if gp_points == 0 || gp_fit_points == 0 {
                bail!("--gp-points and --gp-fit-points must be at least 1");
            }
            if demos == Some(0) {
                bail!("--demos must be at least 1");
            }
            // check the picture paths before the long run
            for path in &plot {
                check_picture_path(path)?;
            }
            if let Some(dir) = &traces {
                check_output_dir(dir)?;
            }
            let mut results = vec![];
            for (protocol, n) in protocols.iter().zip(trials) {
                let options = compare::RunOptions {
                    trials: n,
                    seed,
                    record_seed,
                    demos,
                    progress: true,
                    traces: traces.clone(),
                    fit: btr_baselines::FitOptions {
                        max_points: gp_points,
                        max_fit_points: gp_fit_points,
                        ..Default::default()
                    },
                };
                let c = compare::run(*protocol, &options)
                    .with_context(|| format!("comparison on {protocol}"))?;
                if json {
                    println!("{}", serde_json::to_string(&c)?);
                } else {
                    println!("{}", c.table());
                }
                results.push(c);
            }
            for path in &plot {
                compare::draw(path, &results)?;
                eprintln!("wrote {}", path.display());
            }
        }
        Command::Posterior {
            model: m,
            observations,
            seed,
            trial,
            demo,
            save_observations,
            output,
        } => {
            check_picture_path(&output)?;
            if let Some(path) = &save_observations {
                check_output_dir(path.parent().unwrap_or(Path::new("")))?;
            }
            let model = m.model_for(observations.is_none())?;
            let (obs, title) = match observations {
                Some(path) => {
                    let obs = posterior::read_observations(&path, &model)?;
                    (
                        obs,
                        format!("Posterior of the replay of {}", path.display()),
                    )
                }
                None => {
                    let task = m.task()?;
                    let setup = tasks::test_setups(task, trial + 1)[trial];
                    let noise = btr_sim::sensors::SensorNoise::default();
                    let mut rng =
                        streams::stream_rng(seed, streams::Stream::Evaluate, trial as u64);
                    let groups = btr_sim::run::poster::PosterGroups::of(&model);
                    let result = replay::replay(&model, &setup, groups.as_ref(), &noise, &mut rng)?;
                    let memory = result
                        .memory
                        .map(|m| format!(", memory of the poster {m}"))
                        .unwrap_or_default();
                    let title = format!(
                        "{task} trial {trial} ({}): {}{memory}",
                        setup.label(),
                        result.outcome
                    );
                    eprintln!("{title}");
                    (result.episode.sensors, title)
                }
            };
            if let Some(path) = save_observations {
                posterior::write_observations(&path, &model, &obs)?;
            }
            let h = posterior::draw(&model, &obs, demo, &output, &title)?;
            eprintln!(
                "wrote {} ({} steps, p(τ | I) of demonstration {}{})",
                output.display(),
                obs.len(),
                h.demo,
                h.finished_at
                    .map(|t| format!(", finished at step {t}"))
                    .unwrap_or_default()
            );
        }
    }
    Ok(())
}

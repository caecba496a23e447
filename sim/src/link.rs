//! The simulated robot on a pipe (`btr-sim robot`), for middleware bridges.
//!
//! The simulator runs the world, the robot and the scripted teleoperator, and
//! speaks line-delimited JSON: one event per line on stdout, answered by one
//! line on stdin. A bridge on the other end puts the robot on a middleware
//! (ROS 1, LCM) where btr runs in its own program; the simulator never calls
//! the library here. The events, in order:
//!
//! - `{"event": "hello", "phase": "record"|"replay", "task", "clock", "period",
//!   "sensors": [names], "motors": [names], "demos" | "trials", "time_limit"}`;
//! - recording, per demonstration: `demo_start` {demo, index, label}, then one
//!   `sample` {demo, step, time, sensors, teleop} per period (the reading and the
//!   teleoperator's command for the period that follows it), then `demo_end`
//!   {demo, samples};
//! - replay, per trial: `trial_start` {trial, label}, then one `sensors` {trial,
//!   step, time, sensors} per period, answered by `{"command": [left, right] |
//!   null, "finished": bool}` (null: no command answered this reading, a missed
//!   period: the command in force stays), then `trial_end` {trial, outcome,
//!   steps, missed, finished};
//! - `end`.
//!
//! Every other event is answered by `{"ok": true}`; an answer `{"error": "…"}`
//! ends the session with that message. `time` is the simulated clock (s): it
//! starts at one period and advances one period per sample or reading, through
//! the whole session; a bridge in lockstep publishes it as the middleware's
//! clock. Randomness is drawn exactly as in-process (`run::record::demonstrate`,
//! `run::replay::replay`): demonstration k from stream (record seed, Record, k), trial k
//! from (seed, Evaluate, k), so a controller that answers every reading as the
//! in-process replay does gives the same runs.

use crate::analysis::summary::Summary;
use crate::episode::{self, Decision};
use crate::robot::{WheelSpeeds, PERIOD};
use crate::run::streams::stream_rng;
use crate::run::streams::Stream;
use crate::run::{model, record, replay, trial};
use crate::sensors::{self, SensorNoise};
use crate::tasks::{self, Outcome, Setup, Task};
use crate::world::Maze;
use anyhow::{anyhow, bail, Context, Result};
use clap::{Args, ValueEnum};
use serde_json::{json, Value};
use std::io::{BufRead, Write};
use std::path::PathBuf;

/// What the session does.
#[derive(Clone, Copy, Debug, PartialEq, Eq, ValueEnum)]
pub enum Phase {
    /// The scripted teleoperator drives the task's training demonstrations.
    Record,
    /// The controller on the other end of the pipe drives the test trials.
    Replay,
}

/// How the world's time follows the controller (it is the bridge that keeps it;
/// the simulator only tells it which one).
#[derive(Clone, Copy, Debug, PartialEq, Eq, ValueEnum)]
pub enum Clock {
    /// The world advances one period when the answer for the current reading
    /// arrives, or after the bridge's timeout (a missed period).
    Lockstep,
    /// 10 Hz on the wall clock: the command in force is the last one received.
    Realtime,
}

impl Clock {
    fn name(self) -> &'static str {
        match self {
            Clock::Lockstep => "lockstep",
            Clock::Realtime => "realtime",
        }
    }
}

/// `btr-sim robot`: the simulated robot, speaking JSON lines on stdin/stdout.
#[derive(Args, Clone, Debug)]
pub struct RobotArgs {
    /// record: drive the training demonstrations with the scripted teleoperator;
    /// replay: let the other end drive the test trials.
    #[arg(value_enum)]
    pub phase: Phase,
    /// The task.
    #[arg(long, value_enum)]
    pub task: Task,
    /// Seed of the recorded demonstrations.
    #[arg(long, default_value_t = 1)]
    pub record_seed: u64,
    /// Record (and count, for replay) this many of the task's training
    /// demonstrations, taken evenly across its conditions as `eval --demos`.
    #[arg(long)]
    pub demos: Option<usize>,
    /// Replay: number of trials.
    #[arg(long, default_value_t = 40)]
    pub trials: usize,
    /// Replay: evaluation seed.
    #[arg(long, default_value_t = 2)]
    pub seed: u64,
    /// Replay: periods a trial may last; by default twice the longest
    /// demonstration of the record seed, as `eval`.
    #[arg(long)]
    pub time_limit: Option<usize>,
    /// Which clock the bridge keeps (passed on in the hello event).
    #[arg(long, value_enum, default_value_t = Clock::Lockstep)]
    pub clock: Clock,
    /// Write what happened as JSON (replay: the object of `eval --json` with the
    /// outcome of every trial; record: the demonstrations' lengths).
    #[arg(long, short)]
    pub output: Option<PathBuf>,
    /// Replay: also draw the trials' traces to this PNG or SVG file.
    #[arg(long)]
    pub traces: Option<PathBuf>,
    /// Record: also write the demo-set skeleton (channels, parameters, no
    /// demonstrations) a recorder needs.
    #[arg(long)]
    pub channels: Option<PathBuf>,
}

/// The pipe to the bridge: one event out, one answer in.
pub struct Link<R, W> {
    input: R,
    output: W,
    line: String,
}

impl<R: BufRead, W: Write> Link<R, W> {
    pub fn new(input: R, output: W) -> Self {
        Link {
            input,
            output,
            line: String::new(),
        }
    }

    /// Sends `event` and returns the bridge's answer.
    pub fn ask(&mut self, event: &Value) -> Result<Value> {
        writeln!(self.output, "{event}").context("writing to the bridge")?;
        self.output.flush().context("writing to the bridge")?;
        self.line.clear();
        let n = self
            .input
            .read_line(&mut self.line)
            .context("reading the bridge's answer")?;
        let what = event["event"].as_str().unwrap_or("?");
        if n == 0 {
            bail!("the bridge closed the pipe instead of answering the {what} event");
        }
        let answer: Value = serde_json::from_str(self.line.trim_end()).with_context(|| {
            format!(
                "the bridge's answer to the {what} event is not JSON: {:?}",
                self.line.trim_end()
            )
        })?;
        if let Some(e) = answer.get("error") {
            bail!(
                "the bridge reported an error at the {what} event: {}",
                e.as_str()
                    .map(str::to_string)
                    .unwrap_or_else(|| e.to_string())
            );
        }
        if !answer.is_object() {
            bail!("the bridge's answer to the {what} event is not a JSON object: {answer}");
        }
        Ok(answer)
    }
}

/// The simulated clock: one period per sample or reading, from one period on.
struct SimClock {
    periods: u64,
}

impl SimClock {
    fn now(&self) -> f64 {
        (self.periods + 1) as f64 * PERIOD
    }
    fn tick(&mut self) {
        self.periods += 1;
    }
}

/// Indices into `setups` of `count` of them taken evenly across the
/// conditions, in the order of [`record::select_even`]: the first of each
/// condition, then the second of each, and so on.
pub fn select_even_indices(setups: &[Setup], count: usize) -> Vec<usize> {
    let mut groups: Vec<(Setup, Vec<usize>)> = vec![];
    for (k, s) in setups.iter().enumerate() {
        match groups.iter_mut().find(|(g, _)| g == s) {
            Some((_, members)) => members.push(k),
            None => groups.push((*s, vec![k])),
        }
    }
    let mut out = vec![];
    let mut round = 0;
    while out.len() < count.min(setups.len()) {
        for (_, members) in &groups {
            if let Some(&k) = members.get(round) {
                if out.len() < count {
                    out.push(k);
                }
            }
        }
        round += 1;
    }
    out
}

/// The training demonstrations a session records: indices into the task's
/// training setups (all of them, or `demos` evenly across the conditions).
pub fn chosen_demos(task: Task, demos: Option<usize>) -> Result<Vec<usize>> {
    let setups = tasks::training_setups(task);
    match demos {
        None => Ok((0..setups.len()).collect()),
        Some(0) => bail!("--demos must be at least 1"),
        Some(k) if k > setups.len() => bail!(
            "--demos {k}: the {task} task has {} training demonstrations",
            setups.len()
        ),
        Some(k) => Ok(select_even_indices(&setups, k)),
    }
}

/// The demo-set skeleton of the simulator's channels and the paper's parameters.
pub fn channel_layout() -> Value {
    let p = model::paper_params();
    json!({
        "channels": model::channels(),
        "params": {"theta_tau": p.theta_tau, "theta_i": p.theta_i, "alpha": p.alpha},
        "demos": [],
    })
}

fn hello(args: &RobotArgs, count: (&str, usize)) -> Value {
    let mut v = json!({
        "event": "hello",
        "phase": match args.phase { Phase::Record => "record", Phase::Replay => "replay" },
        "task": args.task,
        "clock": args.clock.name(),
        "period": PERIOD,
        "sensors": sensors::channel_names(),
        "motors": ["left_wheel", "right_wheel"],
    });
    v[count.0] = count.1.into();
    v
}

/// Runs one session over stdin/stdout.
pub fn run(args: &RobotArgs) -> Result<()> {
    let stdin = std::io::stdin();
    let stdout = std::io::stdout();
    let mut link = Link::new(stdin.lock(), stdout.lock());
    let report = match args.phase {
        Phase::Record => record(args, &mut link)?,
        Phase::Replay => replay(args, &mut link)?,
    };
    if let Some(path) = &args.output {
        std::fs::write(path, format!("{report}\n"))
            .with_context(|| format!("writing {}", path.display()))?;
    }
    Ok(())
}

/// Records the chosen training demonstrations, each sample passed to the bridge.
pub fn record<R: BufRead, W: Write>(args: &RobotArgs, link: &mut Link<R, W>) -> Result<Value> {
    let chosen = chosen_demos(args.task, args.demos)?;
    if let Some(path) = &args.channels {
        std::fs::write(
            path,
            serde_json::to_string_pretty(&channel_layout())? + "\n",
        )
        .with_context(|| format!("writing {}", path.display()))?;
    }
    let setups = tasks::training_setups(args.task);
    let noise = SensorNoise::default();
    let mut clock = SimClock { periods: 0 };
    link.ask(&hello(args, ("demos", chosen.len())))?;
    let mut lengths = vec![];
    for (i, &k) in chosen.iter().enumerate() {
        let setup = &setups[k];
        link.ask(&json!({"event": "demo_start", "demo": i, "index": k, "label": setup.label()}))?;
        let mut rng = stream_rng(args.record_seed, Stream::Record, k as u64);
        let mut failure = None;
        let mut step = 0usize;
        let recording =
            record::demonstrate_observed(setup, k % 2, &noise, &mut rng, |reading, command| {
                let sample = json!({
                    "event": "sample", "demo": i, "step": step, "time": clock.now(),
                    "sensors": reading, "teleop": [command.left, command.right],
                });
                clock.tick();
                step += 1;
                match link.ask(&sample) {
                    Ok(_) => true,
                    Err(e) => {
                        failure = Some(e);
                        false
                    }
                }
            });
        if let Some(e) = failure {
            return Err(e.context(format!("demonstration {i} ({})", setup.label())));
        }
        let samples = recording.episode.len();
        link.ask(&json!({"event": "demo_end", "demo": i, "samples": samples}))?;
        lengths.push(json!({"index": k, "label": setup.label(), "samples": samples}));
    }
    link.ask(&json!({"event": "end"}))?;
    Ok(json!({
        "phase": "record", "task": args.task, "record_seed": args.record_seed,
        "clock": args.clock.name(), "demos": lengths,
    }))
}

/// The time limit `eval` gives a replay of the chosen demonstrations.
pub fn default_time_limit(task: Task, record_seed: u64, chosen: &[usize]) -> usize {
    let setups: Vec<Setup> = chosen
        .iter()
        .map(|&k| tasks::training_setups(task)[k])
        .collect();
    let noise = SensorNoise::default();
    let longest = chosen
        .iter()
        .zip(&setups)
        .map(|(&k, s)| {
            let mut rng = stream_rng(record_seed, Stream::Record, k as u64);
            record::demonstrate(s, k % 2, &noise, &mut rng)
                .episode
                .len()
        })
        .max()
        .unwrap_or(0);
    (longest as f64 * replay::TIME_LIMIT_FACTOR).ceil() as usize
}

/// The bridge's answer to a reading: the command (None: a missed period) and
/// whether the replay has finished.
fn parse_answer(answer: &Value) -> Result<(Option<WheelSpeeds>, bool)> {
    let finished = match answer.get("finished") {
        None | Some(Value::Null) => false,
        Some(Value::Bool(b)) => *b,
        Some(v) => bail!("\"finished\" must be true or false, not {v}"),
    };
    let command = match answer.get("command") {
        None => {
            bail!("the answer to a reading needs \"command\" ([left, right] or null): {answer}")
        }
        Some(Value::Null) => None,
        Some(Value::Array(values)) => {
            let wheels: Vec<f64> = values
                .iter()
                .map(|v| v.as_f64().filter(|x| x.is_finite()))
                .collect::<Option<_>>()
                .ok_or_else(|| anyhow!("the command must hold finite numbers: {answer}"))?;
            match wheels[..] {
                [left, right] => Some(WheelSpeeds { left, right }),
                _ => bail!(
                    "the command has {} values instead of the two wheels: {answer}",
                    wheels.len()
                ),
            }
        }
        Some(v) => bail!("\"command\" must be [left, right] or null, not {v}"),
    };
    Ok((command, finished))
}

/// One trial driven from the other end of the pipe.
pub struct RemoteTrial {
    pub setup: Setup,
    pub outcome: Outcome,
    pub steps: usize,
    pub missed: usize,
    pub finished: bool,
}

/// Runs the test trials, each reading answered over the pipe.
pub fn replay<R: BufRead, W: Write>(args: &RobotArgs, link: &mut Link<R, W>) -> Result<Value> {
    if args.trials == 0 {
        bail!("--trials must be at least 1");
    }
    let chosen = chosen_demos(args.task, args.demos)?;
    let limit = match args.time_limit {
        Some(0) => bail!("--time-limit must be at least 1"),
        Some(n) => n,
        None => default_time_limit(args.task, args.record_seed, &chosen),
    };
    if let Some(path) = &args.traces {
        crate::plots::Format::of(path)?;
    }
    let setups = tasks::test_setups(args.task, args.trials);
    let noise = SensorNoise::default();
    let mut clock = SimClock { periods: 0 };
    let mut drawn = vec![];
    let mut h = hello(args, ("trials", args.trials));
    h["time_limit"] = limit.into();
    link.ask(&h)?;
    let mut trials = vec![];
    for (k, setup) in setups.iter().enumerate() {
        // as replay::replay: the placement first, then the readings and the wheels
        let mut rng = stream_rng(args.seed, Stream::Evaluate, k as u64);
        let maze = Maze::new(setup.config);
        let start = setup.place(&mut rng);
        link.ask(&json!({"event": "trial_start", "trial": k, "label": setup.label()}))?;
        let mut in_force = WheelSpeeds::default();
        let (mut step, mut missed) = (0usize, 0usize);
        let mut failure = None;
        let episode = episode::run(&maze, start, &noise, limit, &mut rng, |reading, _| {
            let event = json!({
                "event": "sensors", "trial": k, "step": step, "time": clock.now(), "sensors": reading,
            });
            clock.tick();
            step += 1;
            match link.ask(&event).and_then(|a| parse_answer(&a)) {
                Ok((command, finished)) => {
                    match command {
                        Some(c) => in_force = c,
                        None => missed += 1,
                    }
                    if finished {
                        Decision::Last(in_force)
                    } else {
                        Decision::Drive(in_force)
                    }
                }
                Err(e) => {
                    failure = Some(e);
                    Decision::Stop
                }
            }
        });
        if let Some(e) = failure {
            return Err(e.context(format!("trial {k} ({}), step {step}", setup.label())));
        }
        let outcome = tasks::classify(setup, &maze, &episode);
        link.ask(&json!({
            "event": "trial_end", "trial": k, "outcome": outcome, "steps": episode.len(),
            "missed": missed, "finished": episode.finished,
        }))?;
        trials.push(RemoteTrial {
            setup: *setup,
            outcome,
            steps: episode.len(),
            missed,
            finished: episode.finished,
        });
        if args.traces.is_some() {
            drawn.push(trial::Trial {
                setup: *setup,
                episode,
                outcome,
                target_mass: vec![],
                memory: None,
                effective_demos: vec![],
            });
        }
    }
    link.ask(&json!({"event": "end"}))?;
    if let Some(path) = &args.traces {
        let title = format!(
            "{}: {} replays over the middleware ({}), {} demonstrations",
            args.task,
            args.trials,
            args.clock.name(),
            chosen.len()
        );
        crate::plots::traces(path, args.task, &drawn, &title)?;
    }
    Ok(summary(args, chosen.len(), &trials))
}

/// The object of `eval --json` (outcomes, counts, by condition, seeds,
/// parameters), with every trial's outcome, length and missed periods.
pub fn summary(args: &RobotArgs, demos: usize, trials: &[RemoteTrial]) -> Value {
    let s = Summary::new(args.task, trials.iter().map(|t| t.outcome));
    let mut by_condition = serde_json::Map::new();
    for t in trials {
        let label = t.setup.label();
        if !by_condition.contains_key(&label) {
            let outcomes = trials
                .iter()
                .filter(|x| x.setup.label() == label)
                .map(|x| x.outcome);
            let counts = serde_json::to_value(Summary::new(args.task, outcomes).counts)
                .expect("counts serialise");
            by_condition.insert(label, counts);
        }
    }
    let p = model::paper_params();
    json!({
        "by_condition": by_condition,
        "task": s.task,
        "trials": s.trials,
        "outcomes": s.outcomes,
        "counts": s.counts,
        "demos": demos,
        "seed": args.seed,
        "record_seed": args.record_seed,
        "params": {"theta_tau": p.theta_tau, "theta_i": p.theta_i, "alpha": p.alpha, "command_mode": p.command_mode.name()},
        "clock": args.clock.name(),
        "trial_outcomes": trials.iter().map(|t| t.outcome).collect::<Vec<_>>(),
        "trial_steps": trials.iter().map(|t| t.steps).collect::<Vec<_>>(),
        "trial_finished": trials.iter().map(|t| t.finished).collect::<Vec<_>>(),
        "missed_periods": trials.iter().map(|t| t.missed).sum::<usize>(),
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn even_indices_pick_what_select_even_picks() {
        for task in Task::ALL {
            let setups = tasks::training_setups(task);
            for count in [1, 3, 7, setups.len()] {
                let idx = select_even_indices(&setups, count);
                assert_eq!(idx.len(), count.min(setups.len()));
                // the same conditions, in the same order, as select_even on recordings
                let fake: Vec<record::Recording> = setups
                    .iter()
                    .enumerate()
                    .map(|(k, s)| record::Recording {
                        setup: *s,
                        episode: episode::Episode {
                            sensors: vec![vec![k as f64]],
                            ..Default::default()
                        },
                    })
                    .collect();
                let picked: Vec<usize> = record::select_even(&fake, count)
                    .iter()
                    .map(|r| r.episode.sensors[0][0] as usize)
                    .collect();
                assert_eq!(idx, picked, "{task}, {count}");
            }
        }
    }

    #[test]
    fn answers_are_checked() {
        let ok = parse_answer(&json!({"command": [1.5, -2.0], "finished": true})).unwrap();
        assert_eq!(
            ok,
            (
                Some(WheelSpeeds {
                    left: 1.5,
                    right: -2.0
                }),
                true
            )
        );
        assert_eq!(
            parse_answer(&json!({"command": null})).unwrap(),
            (None, false)
        );
        for bad in [
            json!({}),
            json!({"command": [1.0]}),
            json!({"command": [1.0, "x"]}),
            json!({"command": 3}),
            json!({"command": [1.0, 2.0], "finished": "yes"}),
        ] {
            assert!(parse_answer(&bad).is_err(), "{bad}");
        }
    }
}

//! The lost study: how well the replay's surprise (SPEC §15) and its lost detector
//! (SPEC §16) tell a replay that meets a fault from one that does not, and what the
//! stop buys.
//!
//! Every trial of a task is run from its own stream, as `eval` runs it: once clean
//! without the stop, once clean with it, and for each of the four faults
//! ([`Fault`]) once without and once with the stop, the fault striking at a time drawn
//! for it in [`INJECT_FROM`, `INJECT_UNTIL` × the shortest demonstration). A run and
//! its clean twin are the same up to the fault (its choices come from a stream of
//! their own). With the stop, the run ends at the first step the detector finds the
//! replay lost (the robot halts: zero command); without it, the replay drives on.
//!
//! The separation is measured on the runs without the stop: a run's score is the
//! largest windowed mean surprise S_t over the `horizon` steps from the fault's time
//! (only what the detector sees after it), the clean twin's over the same steps; the
//! AUROC is the share of (fault, clean) pairs whose fault score is higher (ties count
//! half). It is given for several windows, the model's among them; the thresholds are
//! not used. The stop's metrics need a threshold for the task: clean runs stopped,
//! steps from the fault to `lost`, collisions after the fault with and without the
//! stop, and clean success with and without it.

use crate::episode::{self, Decision, Disturbance, Undisturbed};
use crate::inject::{Fault, Injection, Sources, Struck};
use crate::plots::{surprise_panels, SurprisePanel};
use crate::robot::WheelSpeeds;
use crate::run::record::{self, Recording};
use crate::run::replay::time_limit;
use crate::run::streams::{stream_rng, Stream};
use crate::run::{model, parallel};
use crate::sensors::SensorNoise;
use crate::tasks::{self, Outcome, Setup, Task};
use crate::world::Maze;
use anyhow::{anyhow, Result};
use btr::calibration::{self, Calibration};
use btr::{Model, Params};
use rand::Rng;
use rand_chacha::ChaCha8Rng;
use rayon::prelude::*;
use serde::Serialize;
use std::collections::BTreeMap;
use std::path::Path;

/// The earliest period a fault strikes (0.6 s in: past a detector window of 5).
pub const INJECT_FROM: usize = 6;
/// The latest, as a share of the shortest demonstration's length.
pub const INJECT_UNTIL: f64 = 0.6;
/// The windows whose AUROC the study reports besides the model's.
pub const WINDOWS: [usize; 5] = [1, 2, 3, 5, 10];

/// What a study run is asked.
#[derive(Clone, Debug, Serialize)]
pub struct LostConfig {
    pub tasks: Vec<Task>,
    /// Trials per task (each gives one clean run and one run per fault).
    pub trials: usize,
    pub seed: u64,
    pub record_seed: u64,
    /// `lost_window` of the models.
    pub window: usize,
    /// `lost_hysteresis` of the models.
    pub hysteresis: f64,
    /// Steps after the fault's time that a run's score looks at.
    pub horizon: usize,
    /// `lost_threshold` per task, given; a task without one is calibrated (SPEC §17)
    /// from its training demonstrations when `calibrate`, else gets no stop.
    pub thresholds: BTreeMap<String, f64>,
    /// Calibrate the tasks without a given threshold.
    pub calibrate: bool,
    /// `lost_level` of the calibration.
    pub level: f64,
    /// `lost_margin` of the calibration (nats per unit of sensor weight).
    pub margin: f64,
    /// Also write every run's and every fold's surprise, step by step
    /// (`traces-TASK.json`), for analyses of other statistics.
    pub traces: bool,
}

/// One replay of the study.
#[derive(Clone, Debug)]
pub struct LostRun {
    pub surprise: Vec<f64>,
    /// Per step, at the most likely cell: the sensors' outlier shares summed, and the
    /// largest |reading − recorded| / σ (an analysis signal, traces only).
    pub outliers: Vec<f64>,
    pub zmax: Vec<f64>,
    /// The model's detector statistic after each step.
    pub statistic: Vec<f64>,
    /// The first step the detector found the replay lost.
    pub lost_at: Option<usize>,
    pub outcome: Outcome,
    pub first_contact_step: Option<usize>,
    pub struck: Option<Struck>,
}

impl LostRun {
    fn steps(&self) -> usize {
        self.surprise.len()
    }

    /// Whether the body first touched a wall at or after step `at`.
    fn collided_from(&self, at: usize) -> bool {
        self.first_contact_step.is_some_and(|s| s >= at)
    }
}

/// Replays `model` once in `setup`: the trial's placement and noise from `rng`, the
/// disturbance acting as it will; with `stop`, the run ends when the detector finds the
/// replay lost.
pub fn lost_run(
    model: &Model,
    setup: &Setup,
    disturbance: &mut impl Disturbance,
    stop: bool,
    rng: &mut ChaCha8Rng,
) -> Result<LostRun> {
    let maze = Maze::new(setup.config);
    let start = setup.place(rng);
    let mut tracker = model.replay()?;
    let mut command = vec![0.0; 2];
    let (mut surprise, mut statistic, mut lost_at) = (Vec::new(), Vec::new(), None);
    let (mut outliers, mut zmax) = (Vec::new(), Vec::new());
    let mut failure = None;
    let (episode, maze) = episode::run_disturbed(
        &maze,
        start,
        &SensorNoise::default(),
        time_limit(model),
        rng,
        |reading, _| match tracker.step_into(reading, &mut command) {
            Ok(status) => {
                let (o, z) = residuals(model, tracker.most_likely(), reading);
                outliers.push(o);
                zmax.push(z);
                surprise.push(status.surprise);
                statistic.push(tracker.lost_statistic());
                if status.lost && lost_at.is_none() {
                    lost_at = Some(surprise.len() - 1);
                }
                if stop && status.lost {
                    Decision::Stop // the robot halts where it is
                } else if status.finished {
                    Decision::Last(WheelSpeeds::default())
                } else {
                    Decision::Drive(WheelSpeeds {
                        left: command[0],
                        right: command[1],
                    })
                }
            }
            Err(e) => {
                failure = Some(e);
                Decision::Stop
            }
        },
        disturbance,
    );
    if let Some(e) = failure {
        return Err(anyhow!("replay of {} failed: {e}", setup.label()));
    }
    Ok(LostRun {
        outcome: tasks::classify(setup, &maze, &episode),
        first_contact_step: episode.first_contact_step,
        surprise,
        outliers,
        zmax,
        statistic,
        lost_at,
        struck: None,
    })
}

/// Two signals the study's traces hold besides the surprise, read at the most likely
/// cell (i, c) after a step: the sensors' outlier shares summed, Σ_k (α/2) / ((1 − α)
/// N_k + α/2) with N_k the Gaussian density of the reading about sample c / C_r of
/// demonstration i in `range` units (SPEC §6, the simulator's models), and the largest
/// deviation of a reading from the recorded one, in σ.
fn residuals(model: &Model, (i, c): (usize, usize), reading: &[f64]) -> (f64, f64) {
    let (alpha, t) = (model.params().alpha, c / model.params().oversampling);
    let (mut outliers, mut zmax) = (0.0, 0.0f64);
    for (k, (channel, sigma)) in model
        .sensor_channels()
        .iter()
        .zip(model.sigmas())
        .enumerate()
    {
        let recorded = model
            .recorded_sensor(i, k)
            .map_or(f64::NAN, |r| r[t.min(r.len() - 1)]);
        let z = (reading[k].clamp(channel.min, channel.max) - recorded) / sigma;
        let width = 2.0 * sigma / (channel.max - channel.min);
        let density = (-0.5 * z * z).exp() / (width * (2.0 * std::f64::consts::PI).sqrt());
        outliers += (alpha / 2.0) / ((1.0 - alpha) * density + alpha / 2.0);
        zmax = zmax.max(z.abs());
    }
    (outliers, zmax)
}

/// One fault's pair of runs in a trial.
#[derive(Clone, Debug)]
pub struct FaultRuns {
    pub fault: Fault,
    pub at: usize,
    pub free: LostRun,
    pub stopped: Option<LostRun>,
}

/// All the runs of one trial.
#[derive(Clone, Debug)]
pub struct LostTrial {
    pub clean: LostRun,
    pub clean_stopped: Option<LostRun>,
    pub faults: Vec<FaultRuns>,
}

/// Runs trial `k` of a task: the clean twins, then every fault with and without the stop.
fn lost_trial(
    models: (&Model, Option<&Model>),
    setup: &Setup,
    sources: &Sources,
    seed: u64,
    k: usize,
) -> Result<LostTrial> {
    let (free_model, stop_model) = models;
    let trial_rng = || stream_rng(seed, Stream::Evaluate, k as u64);
    let latest = ((free_model.demo_lengths().into_iter().min().unwrap_or(0) as f64) * INJECT_UNTIL)
        .floor() as usize;
    let latest = latest.max(INJECT_FROM + 1);
    let clean = lost_run(free_model, setup, &mut Undisturbed, false, &mut trial_rng())?;
    let clean_stopped = stop_model
        .map(|m| lost_run(m, setup, &mut Undisturbed, true, &mut trial_rng()))
        .transpose()?;
    let mut faults = Vec::new();
    for (j, fault) in Fault::ALL.into_iter().enumerate() {
        let mut choices = stream_rng(seed, Stream::Inject, (k * Fault::ALL.len() + j) as u64);
        let at = choices.random_range(INJECT_FROM..latest);
        let one = |model: &Model, stop: bool| -> Result<LostRun> {
            // both runs of the fault make the same choices
            let mut injection = Injection::new(fault, at, sources, choices.clone());
            let mut run = lost_run(model, setup, &mut injection, stop, &mut trial_rng())?;
            run.struck = injection.struck;
            Ok(run)
        };
        let free = one(free_model, false)?;
        let stopped = stop_model.map(|m| one(m, true)).transpose()?;
        faults.push(FaultRuns {
            fault,
            at,
            free,
            stopped,
        });
    }
    Ok(LostTrial {
        clean,
        clean_stopped,
        faults,
    })
}

/// The windowed mean of the last `w` surprises after each step (SPEC §16 without
/// missing readings, which the simulator never has).
pub fn windowed(surprise: &[f64], w: usize) -> Vec<f64> {
    (0..surprise.len())
        .map(|t| {
            let from = (t + 1).saturating_sub(w);
            surprise[from..=t].iter().sum::<f64>() / (t + 1 - from) as f64
        })
        .collect()
}

/// The largest of `series` over steps [at, at + horizon), if the run reached `at`.
fn score(series: &[f64], at: usize, horizon: usize) -> Option<f64> {
    let end = (at + horizon).min(series.len());
    (at < end).then(|| series[at..end].iter().copied().fold(f64::MIN, f64::max))
}

/// P(a fault score > a clean score), ties counting half (the Mann–Whitney AUROC).
pub fn auroc(faults: &[f64], clean: &[f64]) -> Option<f64> {
    if faults.is_empty() || clean.is_empty() {
        return None;
    }
    let mut wins = 0.0;
    for &f in faults {
        for &c in clean {
            wins += if f > c {
                1.0
            } else if f == c {
                0.5
            } else {
                0.0
            };
        }
    }
    Some(wins / (faults.len() * clean.len()) as f64)
}

fn quantile(mut v: Vec<f64>, q: f64) -> Option<f64> {
    if v.is_empty() {
        return None;
    }
    v.sort_by(f64::total_cmp);
    let i = ((v.len() - 1) as f64 * q).round() as usize;
    Some(v[i])
}

fn rate(count: usize, of: usize) -> Option<f64> {
    (of > 0).then(|| count as f64 / of as f64)
}

/// The first step a detector with threshold `h` and window `w` finds a run lost, read
/// from its statistic (the simulator has no missing readings, so the window is full from
/// step w − 1). A run with the stop is the run without it up to that step (the same
/// stream, the same commands), so what the stop does at any h can be read from the runs
/// without it; [`StopAt`] does, and the study checks it against the runs with the stop
/// at the task's threshold.
fn first_crossing(run: &LostRun, h: f64, w: usize) -> Option<usize> {
    (w.max(1) - 1..run.statistic.len()).find(|&t| run.statistic[t] > h)
}

/// What the stop at threshold `threshold` does to a task's runs, read from the runs
/// without it (`first_crossing`): stopping ends a run where it is, so a success
/// stopped counts as lost and a contact from the step of the stop on does not happen.
#[derive(Clone, Debug, Serialize)]
pub struct StopAt {
    pub threshold: f64,
    /// Clean runs found lost, and clean successes (without the stop) found lost.
    pub clean_stopped: Option<f64>,
    pub successes_stopped: Option<f64>,
    /// Per fault, in [`Fault::ALL`]'s order.
    pub faults: Vec<StopAtFault>,
}

/// One fault's runs at a [`StopAt`] threshold.
#[derive(Clone, Debug, Serialize)]
pub struct StopAtFault {
    pub fault: Fault,
    /// Found lost at or after the fault; before it.
    pub detected: Option<f64>,
    pub lost_before: Option<f64>,
    /// Steps from the fault to `lost` (the fault's own step counts as 1).
    pub delay_median: Option<f64>,
    /// Runs whose body first touches a wall at or after the fault, with the stop.
    pub collisions_stopped: usize,
}

fn stop_at(trials: &[LostTrial], h: f64, w: usize) -> StopAt {
    let clean: Vec<Option<usize>> = trials
        .iter()
        .map(|t| first_crossing(&t.clean, h, w))
        .collect();
    let successes: Vec<bool> = trials
        .iter()
        .zip(&clean)
        .filter(|(t, _)| t.clean.outcome == Outcome::Success)
        .map(|(_, c)| c.is_some())
        .collect();
    let faults = Fault::ALL
        .into_iter()
        .map(|fault| {
            let runs: Vec<(usize, &LostRun)> = trials
                .iter()
                .flat_map(|t| {
                    t.faults
                        .iter()
                        .filter(move |f| f.fault == fault && t.clean.steps() > f.at)
                        .map(|f| (f.at, &f.free))
                })
                .collect();
            let crossings: Vec<(usize, Option<usize>, &LostRun)> = runs
                .iter()
                .map(|&(at, r)| (at, first_crossing(r, h, w), r))
                .collect();
            let delays: Vec<f64> = crossings
                .iter()
                .filter_map(|&(at, l, _)| l.filter(|&l| l >= at).map(|l| (l - at + 1) as f64))
                .collect();
            StopAtFault {
                fault,
                detected: rate(delays.len(), runs.len()),
                lost_before: rate(
                    crossings
                        .iter()
                        .filter(|(at, l, _)| l.is_some_and(|l| l < *at))
                        .count(),
                    runs.len(),
                ),
                delay_median: quantile(delays, 0.5),
                collisions_stopped: crossings
                    .iter()
                    .filter(|&&(at, l, r)| {
                        r.first_contact_step
                            .is_some_and(|c| c >= at && l.is_none_or(|l| c < l))
                    })
                    .count(),
            }
        })
        .collect();
    StopAt {
        threshold: h,
        clean_stopped: rate(clean.iter().filter(|c| c.is_some()).count(), clean.len()),
        successes_stopped: rate(successes.iter().filter(|&&s| s).count(), successes.len()),
        faults,
    }
}

/// The lowest threshold at which at most 1 % of `trials`' clean runs are found lost
/// (strictly above the clean maxima but floor(n / 100) of them): the level the goal on
/// clean runs needs, read from the clean runs themselves — a reference, not a
/// calibration.
fn clean_level(trials: &[LostTrial], w: usize) -> Option<f64> {
    let mut maxima: Vec<f64> = trials
        .iter()
        .filter(|t| t.clean.steps() >= w)
        .map(|t| {
            t.clean.statistic[w - 1..]
                .iter()
                .copied()
                .fold(f64::MIN, f64::max)
        })
        .collect();
    maxima.sort_by(|a, b| b.total_cmp(a));
    maxima.get(maxima.len() / 100).copied()
}

/// One row of the study's table: a task and a fault.
#[derive(Clone, Debug, Serialize)]
pub struct FaultRow {
    pub task: Task,
    pub fault: Fault,
    /// Trials whose replay reached the fault's time (the others finished before).
    pub struck: usize,
    /// AUROC of the model's window.
    pub auroc: Option<f64>,
    /// AUROC per window W of the statistic.
    pub auroc_by_window: BTreeMap<usize, Option<f64>>,
    /// Of the struck runs with the stop: found lost at or after the fault.
    pub detected: Option<f64>,
    /// Found lost before the fault struck (a false alarm on the way).
    pub lost_before: Option<f64>,
    /// Steps from the fault to `lost` (the fault's own step counts as 1): median, 90 %.
    pub delay_median: Option<f64>,
    pub delay_90: Option<f64>,
    /// Runs whose body first touched a wall at or after the fault, without and with the stop.
    pub collisions_free: usize,
    pub collisions_stopped: Option<usize>,
}

/// The clean runs of a task.
#[derive(Clone, Debug, Serialize)]
pub struct CleanRow {
    pub task: Task,
    pub trials: usize,
    pub threshold: Option<f64>,
    /// How the threshold was set: `given`, or the calibration's rule (`conformal`,
    /// `fitted`); `None` without one.
    pub threshold_rule: Option<String>,
    /// The calibration's folds kept (K) and the demonstrations found singular.
    pub folds_kept: Option<usize>,
    pub singular: Vec<usize>,
    /// Largest S_t of each clean run (the model's window, full windows only): quantiles.
    pub max_statistic: BTreeMap<String, Option<f64>>,
    /// The same quantiles of the leave-one-out folds' largest S_t (the calibration's
    /// M_d, SPEC §17: training demonstrations replayed by the others, open loop).
    pub fold_max_statistic: BTreeMap<String, Option<f64>>,
    /// Clean runs the detector stopped: all, and those that succeed without the stop.
    pub stopped: Option<f64>,
    pub successes_stopped: Option<f64>,
    pub success_free: Option<f64>,
    pub success_stopped: Option<f64>,
    /// The stop at the task's threshold, read from the runs without it: its counts must
    /// be those of the runs with the stop (`twin_mismatches` says how many runs differ).
    pub at_threshold: Option<StopAt>,
    pub twin_mismatches: Option<usize>,
    /// The stop at `clean_level`, read from the runs without it.
    pub at_clean_level: Option<StopAt>,
    /// The stop at the calibration's folds' level plus each of [`MARGINS`] (nats per
    /// unit of sensor weight), read from the runs without it.
    pub at_margins: Vec<(f64, StopAt)>,
}

/// The margins (`lost_margin`) the study also reads the stop at.
pub const MARGINS: [f64; 7] = [0.0, 0.5, 1.0, 1.5, 2.0, 2.5, 3.0];

/// One fault's runs of one trial, as the study's JSON lists them.
#[derive(Clone, Debug, Serialize)]
pub struct RunRecord {
    pub task: Task,
    pub trial: usize,
    pub fault: Fault,
    pub at: usize,
    pub struck: Option<Struck>,
    /// The run's score and its clean twin's (the model's window; `None`: not reached).
    pub score: Option<f64>,
    pub clean_score: Option<f64>,
    /// With the stop: the step found lost, and the outcome.
    pub lost_at: Option<usize>,
    pub outcome_free: Outcome,
    pub outcome_stopped: Option<Outcome>,
    pub collided_free: bool,
    pub collided_stopped: Option<bool>,
}

/// A clean run without the stop, as the study's JSON lists it.
#[derive(Clone, Debug, Serialize)]
pub struct CleanRecord {
    pub task: Task,
    pub trial: usize,
    pub steps: usize,
    pub outcome: Outcome,
    /// Its largest S_t over full windows, and the step of it.
    pub max_statistic: Option<f64>,
    pub max_at: Option<usize>,
    /// With the stop: the step it was found lost, and the outcome.
    pub lost_at: Option<usize>,
    pub outcome_stopped: Option<Outcome>,
}

/// The study's results.
#[derive(Clone, Debug, Serialize)]
pub struct LostTable {
    pub config: LostConfig,
    pub clean: Vec<CleanRow>,
    pub faults: Vec<FaultRow>,
    pub clean_runs: Vec<CleanRecord>,
    pub runs: Vec<RunRecord>,
}

fn clean_records(task: Task, trials: &[LostTrial], config: &LostConfig) -> Vec<CleanRecord> {
    let w = config.window;
    trials
        .iter()
        .enumerate()
        .map(|(k, t)| {
            let full = t.clean.statistic.get(w - 1..).unwrap_or(&[]);
            let best = full
                .iter()
                .enumerate()
                .max_by(|a, b| a.1.total_cmp(b.1))
                .map(|(i, &v)| (i + w - 1, v));
            CleanRecord {
                task,
                trial: k,
                steps: t.clean.steps(),
                outcome: t.clean.outcome,
                max_statistic: best.map(|b| b.1),
                max_at: best.map(|b| b.0),
                lost_at: t.clean_stopped.as_ref().and_then(|s| s.lost_at),
                outcome_stopped: t.clean_stopped.as_ref().map(|s| s.outcome),
            }
        })
        .collect()
}

fn run_records(task: Task, trials: &[LostTrial], config: &LostConfig) -> Vec<RunRecord> {
    let w = config.window;
    let mut out = Vec::new();
    for (k, t) in trials.iter().enumerate() {
        for f in &t.faults {
            let stopped = f.stopped.as_ref();
            out.push(RunRecord {
                task,
                trial: k,
                fault: f.fault,
                at: f.at,
                struck: f.free.struck.clone(),
                score: score(&windowed(&f.free.surprise, w), f.at, config.horizon),
                clean_score: score(&windowed(&t.clean.surprise, w), f.at, config.horizon),
                lost_at: stopped.and_then(|s| s.lost_at),
                outcome_free: f.free.outcome,
                outcome_stopped: stopped.map(|s| s.outcome),
                collided_free: f.free.collided_from(f.at),
                collided_stopped: stopped.map(|s| s.collided_from(f.at)),
            });
        }
    }
    out
}

fn fault_row(
    task: Task,
    fault: Fault,
    trials: &[LostTrial],
    config: &LostConfig,
    stop: bool,
) -> FaultRow {
    let pairs: Vec<(&LostRun, &FaultRuns)> = trials
        .iter()
        .flat_map(|t| {
            t.faults
                .iter()
                .filter(move |f| f.fault == fault && t.clean.steps() > f.at)
                .map(move |f| (&t.clean, f))
        })
        .collect();
    let mut windows: Vec<usize> = WINDOWS.to_vec();
    if !windows.contains(&config.window) {
        windows.push(config.window);
    }
    let auroc_by_window: BTreeMap<usize, Option<f64>> = windows
        .iter()
        .map(|&w| {
            let (mut faulty, mut clean) = (Vec::new(), Vec::new());
            for (c, f) in &pairs {
                faulty.extend(score(&windowed(&f.free.surprise, w), f.at, config.horizon));
                clean.extend(score(&windowed(&c.surprise, w), f.at, config.horizon));
            }
            (w, auroc(&faulty, &clean))
        })
        .collect();
    let stopped: Vec<(usize, &LostRun)> = pairs
        .iter()
        .filter_map(|(_, f)| f.stopped.as_ref().map(|s| (f.at, s)))
        .collect();
    let delays: Vec<f64> = stopped
        .iter()
        .filter_map(|(at, s)| s.lost_at.filter(|l| l >= at).map(|l| (l - at + 1) as f64))
        .collect();
    let before = stopped
        .iter()
        .filter(|(at, s)| s.lost_at.is_some_and(|l| l < *at))
        .count();
    FaultRow {
        task,
        fault,
        struck: pairs.len(),
        auroc: auroc_by_window[&config.window],
        auroc_by_window,
        detected: stop.then(|| rate(delays.len(), stopped.len())).flatten(),
        lost_before: stop.then(|| rate(before, stopped.len())).flatten(),
        delay_median: quantile(delays.clone(), 0.5),
        delay_90: quantile(delays, 0.9),
        collisions_free: pairs
            .iter()
            .filter(|(_, f)| f.free.collided_from(f.at))
            .count(),
        collisions_stopped: stop.then(|| {
            stopped
                .iter()
                .filter(|(at, s)| s.collided_from(*at))
                .count()
        }),
    }
}

fn clean_row(
    task: Task,
    trials: &[LostTrial],
    config: &LostConfig,
    threshold: &Threshold,
) -> CleanRow {
    let folds: Vec<f64> = threshold
        .calibration
        .iter()
        .flat_map(|c| c.folds.iter().filter_map(|f| f.maximum))
        .collect();
    let folds = &folds[..];
    let w = config.window;
    let maxima: Vec<f64> = trials
        .iter()
        .filter(|t| t.clean.steps() >= w)
        .map(|t| {
            t.clean.statistic[w - 1..]
                .iter()
                .copied()
                .fold(f64::MIN, f64::max)
        })
        .collect();
    let quantiles = |v: &[f64]| -> BTreeMap<String, Option<f64>> {
        [("median", 0.5), ("q90", 0.9), ("q99", 0.99), ("max", 1.0)]
            .into_iter()
            .map(|(name, q)| (name.to_string(), quantile(v.to_vec(), q)))
            .collect()
    };
    let success = |runs: Vec<&LostRun>| {
        let n = runs.len();
        rate(
            runs.iter()
                .filter(|r| r.outcome == Outcome::Success)
                .count(),
            n,
        )
    };
    let stopped: Vec<&LostRun> = trials
        .iter()
        .filter_map(|t| t.clean_stopped.as_ref())
        .collect();
    let pairs: Vec<(&LostRun, &LostRun)> = trials
        .iter()
        .filter_map(|t| t.clean_stopped.as_ref().map(|s| (&t.clean, s)))
        .filter(|(free, _)| free.outcome == Outcome::Success)
        .collect();
    CleanRow {
        task,
        trials: trials.len(),
        threshold: threshold.value,
        threshold_rule: threshold.rule(),
        folds_kept: threshold.calibration.as_ref().map(|c| c.kept),
        singular: threshold
            .calibration
            .as_ref()
            .map_or_else(Vec::new, |c| c.singular()),
        max_statistic: quantiles(&maxima),
        fold_max_statistic: quantiles(folds),
        stopped: rate(
            stopped.iter().filter(|r| r.lost_at.is_some()).count(),
            stopped.len(),
        ),
        successes_stopped: rate(
            pairs.iter().filter(|(_, s)| s.lost_at.is_some()).count(),
            pairs.len(),
        ),
        success_free: success(trials.iter().map(|t| &t.clean).collect()),
        success_stopped: success(stopped),
        at_threshold: threshold.value.map(|h| stop_at(trials, h, w)),
        twin_mismatches: threshold.value.map(|h| twin_mismatches(trials, h, w)),
        at_clean_level: clean_level(trials, w).map(|h| stop_at(trials, h, w)),
        at_margins: threshold
            .calibration
            .iter()
            .flat_map(|c| {
                MARGINS.map(|m| (m, stop_at(trials, c.fold_level + m * threshold.weight, w)))
            })
            .collect(),
    }
}

/// Runs with the stop whose step found lost, or whose contact after the fault, differs
/// from what [`stop_at`] reads from their twin without it at threshold `h`.
fn twin_mismatches(trials: &[LostTrial], h: f64, w: usize) -> usize {
    let mut pairs: Vec<(&LostRun, &LostRun, usize)> = Vec::new();
    for t in trials {
        if let Some(s) = &t.clean_stopped {
            pairs.push((&t.clean, s, 0));
        }
        for f in &t.faults {
            if let Some(s) = &f.stopped {
                pairs.push((&f.free, s, f.at));
            }
        }
    }
    pairs
        .iter()
        .filter(|(free, stopped, at)| {
            let l = first_crossing(free, h, w);
            let contact = free
                .first_contact_step
                .filter(|&c| c >= *at && l.is_none_or(|l| c < l));
            l != stopped.lost_at || contact.is_some() != stopped.collided_from(*at)
        })
        .count()
}

/// A task's threshold: given, calibrated, or none.
struct Threshold {
    value: Option<f64>,
    calibration: Option<Calibration>,
    /// The sensors' weight, summed: the allowance is the margin times it (SPEC §17).
    weight: f64,
}

impl Threshold {
    fn rule(&self) -> Option<String> {
        match (&self.calibration, self.value) {
            (Some(c), _) => Some(c.rule.name().to_string()),
            (None, Some(_)) => Some("given".to_string()),
            (None, None) => None,
        }
    }
}

/// The threshold of `task`: the one given, else (with `calibrate`) the calibration of
/// the model of its training demonstrations at `level` (SPEC §17).
fn task_threshold(task: Task, model: &Model, config: &LostConfig) -> Result<Threshold> {
    let given = config.thresholds.get(task.name()).copied();
    let weight = model.sensor_channels().iter().map(|c| c.weight).sum();
    if given.is_some() || !config.calibrate {
        return Ok(Threshold {
            value: given,
            calibration: None,
            weight,
        });
    }
    let mut at_level = model.clone();
    let mut params = model.params().clone();
    params.lost_level = config.level;
    params.lost_margin = config.margin;
    at_level.set_params(params)?;
    let calibration = calibration::calibrate(&at_level, 0)?;
    Ok(Threshold {
        value: Some(calibration.threshold),
        calibration: Some(calibration),
        weight,
    })
}

/// Runs the study and draws, per task, the surprise of its first trial's runs.
pub fn study(config: &LostConfig, dir: &Path) -> Result<LostTable> {
    let mut clean = Vec::new();
    let mut faults = Vec::new();
    let mut runs = Vec::new();
    let mut clean_runs = Vec::new();
    for &task in &config.tasks {
        let recordings: Vec<Recording> = record::record(task, config.record_seed);
        let sources = Sources::of(&recordings);
        let params = Params {
            lost_window: config.window,
            lost_hysteresis: config.hysteresis,
            ..model::paper_params()
        };
        let free_model = model::build_model(&recordings, &params)?;
        let threshold = task_threshold(task, &free_model, config)?;
        let stop_model = threshold
            .value
            .map(|h| {
                model::build_model(
                    &recordings,
                    &Params {
                        lost_threshold: Some(h),
                        ..params.clone()
                    },
                )
            })
            .transpose()?;
        let setups = tasks::test_setups(task, config.trials);
        let bar = parallel::progress(setups.len(), Some(task.name()));
        let trials = setups
            .par_iter()
            .enumerate()
            .map(|(k, setup)| {
                let t = lost_trial(
                    (&free_model, stop_model.as_ref()),
                    setup,
                    &sources,
                    config.seed,
                    k,
                );
                bar.inc(1);
                t
            })
            .collect::<Result<Vec<_>>>()?;
        bar.finish_and_clear();
        for fault in Fault::ALL {
            faults.push(fault_row(
                task,
                fault,
                &trials,
                config,
                threshold.value.is_some(),
            ));
        }
        clean.push(clean_row(task, &trials, config, &threshold));
        runs.extend(run_records(task, &trials, config));
        clean_runs.extend(clean_records(task, &trials, config));
        draw(task, &trials, threshold.value, config, dir)?;
        if config.traces {
            write_traces(task, &free_model, &trials, dir)?;
        }
    }
    Ok(LostTable {
        config: config.clone(),
        clean,
        faults,
        clean_runs,
        runs,
    })
}

/// Every fold's surprise (the held-out demonstration replayed by the others, SPEC §14.1;
/// a degenerate step is no evidence, NaN) and every run's without the stop.
fn write_traces(task: Task, model: &Model, trials: &[LostTrial], dir: &Path) -> Result<()> {
    struct Trace(Vec<f64>);
    impl btr::leave_one_out::FoldVisitor for Trace {
        fn step(&mut self, step: &btr::leave_one_out::HeldOutStep<'_>) {
            self.0.push(step.log_evidence.map_or(f64::NAN, |l| -l));
        }
    }
    let folds = btr::leave_one_out::LeaveOneOut::new(model)?;
    let folds = folds.run(model.params(), &model.sigmas(), 0, |_| Trace(Vec::new()))?;
    let run = |r: &LostRun| {
        serde_json::json!({
            "outcome": r.outcome.name(),
            "first_contact_step": r.first_contact_step,
            "surprise": r.surprise,
            "outliers": r.outliers,
            "zmax": r.zmax,
        })
    };
    let runs: Vec<serde_json::Value> = trials
        .iter()
        .map(|t| {
            let faults: Vec<serde_json::Value> = t
                .faults
                .iter()
                .map(|f| {
                    let mut v = run(&f.free);
                    v["fault"] = f.fault.name().into();
                    v["at"] = f.at.into();
                    v
                })
                .collect();
            serde_json::json!({ "clean": run(&t.clean), "faults": faults })
        })
        .collect();
    let folds: Vec<Vec<f64>> = folds.into_iter().map(|t| t.0).collect();
    let traces = serde_json::json!({ "task": task.name(), "folds": folds, "trials": runs });
    let path = dir.join(format!("traces-{}.json", task.name()));
    std::fs::write(&path, serde_json::to_string(&traces)?)?;
    Ok(())
}

/// s_t and S_t of the first trial whose replay every fault reached: its clean run and
/// each fault's run without the stop, one panel per fault.
fn draw(
    task: Task,
    trials: &[LostTrial],
    threshold: Option<f64>,
    config: &LostConfig,
    dir: &Path,
) -> Result<()> {
    let Some(trial) = trials
        .iter()
        .find(|t| t.faults.iter().all(|f| t.clean.steps() > f.at))
    else {
        return Ok(());
    };
    let panels: Vec<SurprisePanel> = trial
        .faults
        .iter()
        .map(|f| SurprisePanel {
            title: f.fault.name().replace('_', " "),
            clean: trial.clean.surprise.clone(),
            clean_statistic: trial.clean.statistic.clone(),
            faulty: f.free.surprise.clone(),
            faulty_statistic: f.free.statistic.clone(),
            at: f.at,
            lost_at: f
                .free
                .lost_at
                .or(f.stopped.as_ref().and_then(|s| s.lost_at)),
        })
        .collect();
    let title = format!(
        "{}: surprise s_t (thin) and its mean over {} steps (thick), clean and with a fault",
        task.name(),
        config.window
    );
    for ext in ["png", "svg"] {
        let path = dir.join(format!("lost-surprise-{}.{ext}", task.name()));
        surprise_panels(&path, &title, threshold, &panels)?;
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_auroc_counts_pairs_and_ties() {
        assert_eq!(auroc(&[2.0, 3.0], &[1.0]), Some(1.0));
        assert_eq!(auroc(&[1.0], &[2.0, 3.0]), Some(0.0));
        assert_eq!(auroc(&[2.0], &[2.0, 1.0]), Some(0.75));
        assert_eq!(auroc(&[], &[1.0]), None);
    }

    #[test]
    fn the_windowed_mean_starts_short_then_slides() {
        let s = [1.0, 3.0, 5.0, 7.0];
        assert_eq!(windowed(&s, 2), vec![1.0, 2.0, 4.0, 6.0]);
        assert_eq!(windowed(&s, 1), s.to_vec());
        assert_eq!(score(&windowed(&s, 2), 1, 2), Some(4.0));
        assert_eq!(score(&s, 4, 3), None);
    }

    fn run_of(statistic: Vec<f64>) -> LostRun {
        LostRun {
            surprise: statistic.clone(),
            outliers: Vec::new(),
            zmax: Vec::new(),
            statistic,
            lost_at: None,
            outcome: Outcome::Success,
            first_contact_step: None,
            struck: None,
        }
    }

    #[test]
    fn the_stop_is_read_from_full_windows_and_the_clean_level_lets_one_in_a_hundred_cross() {
        // the window is full from step w − 1: a high first step does not count
        let run = run_of(vec![9.0, 1.0, 3.0, 5.0]);
        assert_eq!(first_crossing(&run, 2.0, 2), Some(2));
        assert_eq!(first_crossing(&run, 2.0, 1), Some(0));
        assert_eq!(first_crossing(&run, 5.0, 2), None, "strictly above");
        let trial = |m: f64| LostTrial {
            clean: run_of(vec![0.0, m]),
            clean_stopped: None,
            faults: Vec::new(),
        };
        // 150 clean runs with maxima 1…150: one may cross, the level is the second largest
        let trials: Vec<LostTrial> = (1..=150).map(|m| trial(m as f64)).collect();
        assert_eq!(clean_level(&trials, 2), Some(149.0));
        let at = stop_at(&trials, 149.0, 2);
        assert_eq!(at.clean_stopped, Some(1.0 / 150.0));
        // 50: none may
        assert_eq!(clean_level(&trials[..50], 2), Some(50.0));
    }

    #[test]
    fn the_study_windowed_mean_is_the_replays_statistic() {
        // the model's detector, read back step by step, is `windowed` of its surprises
        let recordings = record::record_setups(&[Setup::look(0.0), Setup::look(0.0)], 1);
        let params = Params {
            lost_window: 4,
            ..model::paper_params()
        };
        let model = model::build_model(&recordings, &params).unwrap();
        let mut rng = stream_rng(9, Stream::Evaluate, 0);
        let run = lost_run(&model, &Setup::look(0.0), &mut Undisturbed, false, &mut rng).unwrap();
        let mine = windowed(&run.surprise, 4);
        for (t, (a, b)) in mine.iter().zip(&run.statistic).enumerate() {
            assert!(
                (a - b).abs() <= 1e-9 * a.abs().max(1.0),
                "step {t}: {a} vs {b}"
            );
        }
        assert!(run.lost_at.is_none(), "no threshold, never lost");
    }
}

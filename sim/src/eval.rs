//! Recording demonstrations and replaying them with the btr library.
//!
//! Recording goes through the same loop a real robot runs: every period the
//! sensor vector is read and the teleoperator's wheel command is sent; both
//! are kept as one sample of a `btr::Demonstration`. A replay uses only the
//! library's public API: the live sensor vector goes into `Replay::step_into`,
//! the wheel command that comes out drives the robot, every period, until the
//! replay reports it has finished or a time limit is reached.

use crate::demonstrators::{Driver, Teleoperator};
use crate::episode::{self, Decision, Episode};
use crate::memory::{self, Memory, PosterGroups};
use crate::robot::{WheelSpeeds, MAX_WHEEL_SPEED};
use crate::sensors::{SensorNoise, CAMERA, PROXIMETERS, PROX_MAX};
use crate::tasks::{self, Outcome, Setup, Task};
use crate::world::{Maze, Place};
use anyhow::{anyhow, bail, Context, Result};
use btr::{Channel, Demonstration, Model, Params};
use btr_baselines::Controller;
use indicatif::{ProgressBar, ProgressStyle};
use rand::seq::SliceRandom;
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use rayon::prelude::*;
use serde::Serialize;
use std::collections::BTreeMap;
use std::io::IsTerminal;

/// σ of the proximeter channels (cm), as in §4.1.
pub const SIGMA_PROXIMETER: f64 = 0.5;
/// σ of the camera channel (10 % of its range), as in §4.1.
pub const SIGMA_CAMERA: f64 = 0.1;
/// Replays are stopped after this many times the longest demonstration's length.
pub const TIME_LIMIT_FACTOR: f64 = 2.0;
/// Upper bound on a recording (periods) in case a script never ends.
const MAX_RECORDING_STEPS: usize = 2000;

/// Independent random streams, so recording and evaluation never share draws.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
#[repr(u64)]
pub enum Stream {
    Record = 1,
    Evaluate = 2,
    Select = 3,
    /// The extra start spread of a diagnostic run ([`spread_starts`]).
    Spread = 4,
}

/// The generator for item `index` of `stream` under `seed`; distinct
/// (seed, stream, index) triples give independent ChaCha streams.
pub fn stream_rng(seed: u64, stream: Stream, index: u64) -> ChaCha8Rng {
    let mut key = [0u8; 32];
    key[..8].copy_from_slice(&seed.to_le_bytes());
    key[8..16].copy_from_slice(&(stream as u64).to_le_bytes());
    key[16..24].copy_from_slice(&index.to_le_bytes());
    ChaCha8Rng::from_seed(key)
}

/// The model's channels: six proximeters (cm), the camera pixel, two wheels (cm/s).
pub fn channels() -> Vec<Channel> {
    let mut c: Vec<Channel> = PROXIMETERS
        .iter()
        .map(|p| Channel::sensor(p.name, 0.0, PROX_MAX, SIGMA_PROXIMETER))
        .collect();
    c.push(Channel::sensor(CAMERA, 0.0, 1.0, SIGMA_CAMERA));
    c.push(Channel::motor(
        "left_wheel",
        -MAX_WHEEL_SPEED,
        MAX_WHEEL_SPEED,
    ));
    c.push(Channel::motor(
        "right_wheel",
        -MAX_WHEEL_SPEED,
        MAX_WHEEL_SPEED,
    ));
    c
}

/// The paper's defaults θ_τ = 0.3, θ_I = 1e-8, α = 0.01 (also the library's).
pub fn paper_params() -> Params {
    Params {
        theta_tau: 0.3,
        theta_i: 1e-8,
        alpha: 0.01,
        ..Params::default()
    }
}

/// One recorded demonstration with the conditions it was recorded in.
#[derive(Clone, Debug)]
pub struct Recording {
    pub setup: Setup,
    pub episode: Episode,
}

impl Recording {
    pub fn demonstration(&self, name: &str) -> Demonstration {
        Demonstration::new(self.episode.sensors.clone(), self.wheel_rows()).with_name(name)
    }

    /// The same samples as training data of the Gaussian-process controllers:
    /// sensor rows and [left, right] wheel rows.
    pub fn gp_demonstration(&self) -> btr_baselines::Demonstration {
        (self.episode.sensors.clone(), self.wheel_rows())
    }

    /// The commands as [left, right] rows, one per sample.
    fn wheel_rows(&self) -> Vec<Vec<f64>> {
        self.episode
            .commands
            .iter()
            .map(|c| vec![c.left, c.right])
            .collect()
    }
}

/// Teleoperates one demonstration of `setup` by `person` (0 or 1, see
/// [`crate::demonstrators::Person`]); all its randomness comes from `rng`.
pub fn demonstrate(
    setup: &Setup,
    person: usize,
    noise: &SensorNoise,
    rng: &mut ChaCha8Rng,
) -> Recording {
    demonstrate_observed(setup, person, noise, rng, |_, _| true)
}

/// [`demonstrate`], showing every sample (reading, command) to `observe` as it
/// is taken, before the robot drives; `observe` returning false ends the run
/// there, without that sample.
pub fn demonstrate_observed(
    setup: &Setup,
    person: usize,
    noise: &SensorNoise,
    rng: &mut ChaCha8Rng,
    mut observe: impl FnMut(&[f64], WheelSpeeds) -> bool,
) -> Recording {
    let maze = Maze::new(setup.config);
    let start = setup.place(rng);
    let driver = Driver::for_run(person, rng);
    let script = tasks::script(setup, driver.habits(), rng);
    let mut operator = Teleoperator::new(driver, script);
    let mut hand = ChaCha8Rng::from_rng(&mut *rng);
    let episode = episode::run(
        &maze,
        start,
        noise,
        MAX_RECORDING_STEPS,
        rng,
        |reading, pose| match operator.decide(pose, &mut hand) {
            Decision::Drive(c) if !observe(reading, c) => Decision::Stop,
            Decision::Last(c) if !observe(reading, c) => Decision::Stop,
            d => d,
        },
    );
    Recording {
        setup: *setup,
        episode,
    }
}

/// Records the paper's training set for `task` (§4.2–§4.5), demonstration k
/// from stream (seed, Record, k).
pub fn record(task: Task, seed: u64) -> Vec<Recording> {
    record_setups(&tasks::training_setups(task), seed)
}

/// Records one demonstration per setup, demonstration k from stream (seed,
/// Record, k), driven by the two people alternately (k even: the first).
pub fn record_setups(setups: &[Setup], seed: u64) -> Vec<Recording> {
    let noise = SensorNoise::default();
    setups
        .par_iter()
        .enumerate()
        .map(|(k, s)| {
            demonstrate(
                s,
                k % 2,
                &noise,
                &mut stream_rng(seed, Stream::Record, k as u64),
            )
        })
        .collect()
}

/// `count` recordings taken evenly across the training conditions: the first
/// of each condition, then the second of each, and so on (Fig. 13, left).
pub fn select_even(recordings: &[Recording], count: usize) -> Vec<Recording> {
    let mut groups: Vec<(Setup, Vec<&Recording>)> = vec![];
    for r in recordings {
        match groups.iter_mut().find(|(s, _)| *s == r.setup) {
            Some((_, g)) => g.push(r),
            None => groups.push((r.setup, vec![r])),
        }
    }
    let mut out = vec![];
    let mut round = 0;
    while out.len() < count.min(recordings.len()) {
        for (_, g) in &groups {
            if let Some(r) = g.get(round) {
                if out.len() < count {
                    out.push((*r).clone());
                }
            }
        }
        round += 1;
    }
    out
}

/// `count` recordings drawn uniformly without replacement (Fig. 13, right).
pub fn select_random(
    recordings: &[Recording],
    count: usize,
    rng: &mut ChaCha8Rng,
) -> Vec<Recording> {
    let mut all: Vec<Recording> = recordings.to_vec();
    all.shuffle(rng);
    all.truncate(count);
    all
}

/// A model of the recordings with `params`.
pub fn build_model(recordings: &[Recording], params: &Params) -> Result<Model> {
    let mut model = Model::new(channels(), params.clone())?;
    for (k, r) in recordings.iter().enumerate() {
        model
            .add_demo(r.demonstration(&format!(
                "{}-{k:03} {}",
                r.setup.task,
                r.setup.label()
            )))
            .with_context(|| format!("demonstration {k}"))?;
    }
    Ok(model)
}

/// Checks that a model loaded from a file has this simulator's channels.
pub fn check_channels(model: &Model) -> Result<()> {
    let want: Vec<String> = channels().iter().map(|c| c.name.clone()).collect();
    let got: Vec<String> = model.channels().iter().map(|c| c.name.clone()).collect();
    if want != got {
        bail!("the demo set's channels are {got:?}; the simulator needs {want:?} in this order");
    }
    Ok(())
}

/// One replay's result.
#[derive(Clone, Debug)]
pub struct Trial {
    pub setup: Setup,
    pub episode: Episode,
    pub outcome: Outcome,
    /// For a task with a poster: the mass on the target room's demonstrations
    /// after each reading, and where it was lost ([`crate::memory`]).
    pub target_mass: Vec<f64>,
    pub memory: Option<Memory>,
    /// The effective number of demonstrations 1/Σ p(I = i)² after each reading:
    /// 1 when one demonstration carries all the mass, N when all carry the same.
    pub effective_demos: Vec<f64>,
}

/// Number of periods a replay may run for this model.
pub fn time_limit(model: &Model) -> usize {
    let longest = model.demo_lengths().into_iter().max().unwrap_or(0);
    (longest as f64 * TIME_LIMIT_FACTOR).ceil() as usize
}

/// Replays `model` once in `setup`, with the robot placed and the noise drawn from `rng`.
/// With `groups` and a task with a poster, follows the memory of the poster too.
pub fn replay(
    model: &Model,
    setup: &Setup,
    groups: Option<&PosterGroups>,
    noise: &SensorNoise,
    rng: &mut ChaCha8Rng,
) -> Result<Trial> {
    let groups = groups.filter(|_| memory::applies(setup.task));
    let mut target_mass = Vec::new();
    let mut effective_demos = Vec::new();
    let maze = Maze::new(setup.config);
    let start = setup.place(rng);
    let mut tracker = model.replay()?;
    let mut command = vec![0.0; 2];
    let mut failure = None;
    let episode = episode::run(&maze, start, noise, time_limit(model), rng, |reading, _| {
        let status = tracker.step_into(reading, &mut command);
        if status.is_ok() {
            let p = tracker.trajectory_probabilities();
            effective_demos.push(1.0 / p.iter().map(|x| x * x).sum::<f64>());
            if let Some(g) = groups {
                target_mass.push(g.mass_on(setup.target_room(), p));
            }
        }
        match status {
            // finished: the robot stops where it is
            Ok(status) if status.finished => Decision::Last(WheelSpeeds::default()),
            Ok(_) => Decision::Drive(WheelSpeeds {
                left: command[0],
                right: command[1],
            }),
            Err(e) => {
                failure = Some(e);
                Decision::Stop
            }
        }
    });
    if let Some(e) = failure {
        bail!(
            "replay of {} stopped after {} steps: {e}",
            setup.label(),
            episode.len()
        );
    }
    let outcome = tasks::classify(setup, &maze, &episode);
    let memory = Memory::classify(&episode.trace, &target_mass);
    Ok(Trial {
        setup: *setup,
        episode,
        outcome,
        target_mass,
        memory,
        effective_demos,
    })
}

/// Moves each setup's nominal start along the corridor (x) and turns it, by
/// Gaussian amounts of standard deviation `along` (cm) and `heading` (rad),
/// drawn from stream (seed, Spread, k) for setup k. A diagnostic: it puts a
/// task's start where an earlier part of a longer task may leave the robot
/// (e.g. go-to-room from where the look of the complex task ends).
pub fn spread_starts(setups: &mut [Setup], along: f64, heading: f64, seed: u64) -> Result<()> {
    let normal = |sd: f64| {
        rand_distr::Normal::new(0.0, sd)
            .map_err(|_| anyhow!("a start spread must be finite and ≥ 0, not {sd}"))
    };
    let (dx, dh) = (normal(along)?, normal(heading)?);
    for (k, s) in setups.iter_mut().enumerate() {
        let mut rng = stream_rng(seed, Stream::Spread, k as u64);
        s.x += rand_distr::Distribution::sample(&dx, &mut rng);
        s.heading =
            crate::robot::wrap_angle(s.heading + rand_distr::Distribution::sample(&dh, &mut rng));
    }
    Ok(())
}

/// Replays `model` once per setup, in parallel; trial k draws from stream (seed, Evaluate, k).
/// Shows a progress bar when `label` is given and stderr is a terminal.
pub fn run_trials(
    model: &Model,
    setups: &[Setup],
    seed: u64,
    label: Option<&str>,
) -> Result<Vec<Trial>> {
    let groups = PosterGroups::of(model);
    in_parallel(setups, seed, label, |s, noise, rng| {
        replay(model, s, groups.as_ref(), noise, rng)
    })
}

/// Runs `trial` once per setup, in parallel; trial k draws from stream (seed, Evaluate,
/// k). Shows a progress bar when `label` is given and stderr is a terminal.
fn in_parallel(
    setups: &[Setup],
    seed: u64,
    label: Option<&str>,
    trial: impl Fn(&Setup, &SensorNoise, &mut ChaCha8Rng) -> Result<Trial> + Sync,
) -> Result<Vec<Trial>> {
    let noise = SensorNoise::default();
    let bar = progress(setups.len(), label);
    let trials = setups
        .par_iter()
        .enumerate()
        .map(|(k, s)| {
            let t = trial(s, &noise, &mut stream_rng(seed, Stream::Evaluate, k as u64));
            bar.inc(1);
            t
        })
        .collect::<Result<Vec<_>>>();
    bar.finish_and_clear();
    trials
}

/// Runs `controller` once in `setup` for at most `limit` periods, passing it
/// the period's index and the live sensor vector. The start pose and the noise
/// are drawn from `rng` in the same order as [`replay`] draws them, so trial k
/// starts from the same placement for btr and for every controller.
pub fn replay_controller<C: Controller>(
    controller: &mut C,
    limit: usize,
    setup: &Setup,
    noise: &SensorNoise,
    rng: &mut ChaCha8Rng,
) -> Result<Trial> {
    let maze = Maze::new(setup.config);
    let start = setup.place(rng);
    controller.reset();
    let mut step = 0;
    let mut failure = None;
    let episode = episode::run(&maze, start, noise, limit, rng, |reading, _| {
        let command = controller.command(step, reading);
        step += 1;
        match command {
            Ok(u) => match u[..] {
                [left, right] => Decision::Drive(WheelSpeeds { left, right }),
                _ => {
                    failure = Some(anyhow!(
                        "a command of {} values instead of the two wheels",
                        u.len()
                    ));
                    Decision::Stop
                }
            },
            Err(e) => {
                failure = Some(e.into());
                Decision::Stop
            }
        }
    });
    if let Some(e) = failure {
        bail!(
            "{} in {} stopped after {} steps: {e}",
            controller.name(),
            setup.label(),
            episode.len()
        );
    }
    let outcome = tasks::classify(setup, &maze, &episode);
    Ok(Trial {
        setup: *setup,
        episode,
        outcome,
        target_mass: Vec::new(),
        memory: None,
        effective_demos: Vec::new(),
    })
}

/// Runs `controller` once per setup, in parallel, each trial on its own clone;
/// trial k draws from stream (seed, Evaluate, k), as in [`run_trials`].
/// Shows a progress bar when `label` is given and stderr is a terminal.
pub fn run_controller_trials<C: Controller + Clone + Sync>(
    controller: &C,
    limit: usize,
    setups: &[Setup],
    seed: u64,
    label: Option<&str>,
) -> Result<Vec<Trial>> {
    in_parallel(setups, seed, label, |s, noise, rng| {
        replay_controller(&mut controller.clone(), limit, s, noise, rng)
    })
}

/// A progress bar on stderr if it is a terminal and a label is given, else a hidden one.
pub fn progress(len: usize, label: Option<&str>) -> ProgressBar {
    match label {
        Some(l) if std::io::stderr().is_terminal() => {
            let bar = ProgressBar::new(len as u64);
            bar.set_style(
                ProgressStyle::with_template(
                    "{msg} [{bar:30}] {pos}/{len} {elapsed_precise} eta {eta}",
                )
                .expect("valid template")
                .progress_chars("=> "),
            );
            bar.set_message(l.to_string());
            bar
        }
        _ => ProgressBar::hidden(),
    }
}

/// Where the trials' first contacts with a wall happened, in the order of
/// [`Place::ALL`] (trials without contact are not counted).
pub fn first_contacts(trials: &[Trial]) -> Vec<(Place, usize)> {
    Place::ALL
        .iter()
        .map(|&place| {
            let n = trials
                .iter()
                .filter_map(|t| t.episode.first_contact)
                .filter(|p| Place::of(p.position) == place)
                .count();
            (place, n)
        })
        .collect()
}

/// How the runs that touched a wall ended apart from the contact: the outcome
/// each would have been given had the contact not counted, over the task's
/// outcomes other than collision (zeros included). A brush after which a replay
/// still reaches its goal shows up here as a success.
pub fn collision_ends(task: Task, trials: &[Trial]) -> Vec<(Outcome, usize)> {
    let mut counts: Vec<(Outcome, usize)> = task
        .outcomes()
        .iter()
        .filter(|o| **o != Outcome::Collision)
        .map(|o| (*o, 0))
        .collect();
    for t in trials.iter().filter(|t| t.episode.collided) {
        let mut untouched = t.episode.clone();
        untouched.collided = false;
        let outcome = tasks::classify(&t.setup, &Maze::new(t.setup.config), &untouched);
        if let Some(c) = counts.iter_mut().find(|(o, _)| *o == outcome) {
            c.1 += 1;
        }
    }
    counts
}

/// One line: how the runs that touched a wall ended otherwise.
pub fn collision_ends_line(task: Task, trials: &[Trial]) -> String {
    let ends = collision_ends(task, trials);
    let (total, list) = list_counts(ends.iter().map(|(o, n)| (o.name(), *n)));
    format!("runs that touched a wall ({total}), by how they ended otherwise: {list}\n")
}

/// One line: where the first contacts happened.
pub fn first_contacts_line(trials: &[Trial]) -> String {
    let contacts = first_contacts(trials);
    let (total, list) = list_counts(contacts.iter().map(|(p, n)| (p.name(), *n)));
    format!("first contact with a wall ({total} runs): {list}\n")
}

/// The sum of named counts, and the counts as "name n, name n, …".
fn list_counts<'a>(counts: impl Iterator<Item = (&'a str, usize)>) -> (usize, String) {
    let (mut total, mut parts) = (0, vec![]);
    for (name, n) in counts {
        total += n;
        parts.push(format!("{name} {n}"));
    }
    (total, parts.join(", "))
}

/// Where the replays faced the poster: mean and standard deviation of the
/// position along the corridor (cm) and of the heading (degrees) at the
/// greatest heading reached before leaving the wider area. For the tasks that
/// turn to the poster after a drive (look, complex); `None` otherwise.
#[derive(Clone, Debug, Serialize)]
pub struct LookPose {
    pub trials: usize,
    pub x_mean: f64,
    pub x_sd: f64,
    pub heading_mean_deg: f64,
    pub heading_sd_deg: f64,
    /// Outcome counts by where the replay faced the poster, in 4 cm bands of
    /// x around the poster's centre.
    pub by_position: Vec<FacingBand>,
}

/// The replays that faced the poster within one band of x, and how they ended.
#[derive(Clone, Debug, Serialize)]
pub struct FacingBand {
    /// The band, relative to the poster's centre (cm); open-ended at the ends.
    pub from_cm: Option<f64>,
    pub to_cm: Option<f64>,
    pub trials: usize,
    pub counts: BTreeMap<&'static str, usize>,
}

/// Edges of the bands of [`FacingBand`], relative to the poster's centre (cm).
const FACING_BAND_EDGES: [f64; 3] = [-4.0, 0.0, 4.0];

impl LookPose {
    pub fn of(task: Task, trials: &[Trial]) -> Option<LookPose> {
        if !matches!(task, Task::Look | Task::Complex) {
            return None;
        }
        // (x, heading, outcome) where each replay faced the poster
        let poses: Vec<(f64, f64, Outcome)> = trials
            .iter()
            .filter_map(|t| {
                facing_the_poster(&t.episode.trace)
                    .map(|p| (p.position.x, p.heading.to_degrees(), t.outcome))
            })
            .collect();
        if poses.is_empty() {
            return None;
        }
        let (x_mean, x_sd) = mean_sd(poses.iter().map(|p| p.0));
        let (heading_mean_deg, heading_sd_deg) = mean_sd(poses.iter().map(|p| p.1));
        let centre = (crate::world::POSTER_X.0 + crate::world::POSTER_X.1) / 2.0;
        let edges: Vec<Option<f64>> = std::iter::once(None)
            .chain(FACING_BAND_EDGES.iter().map(|e| Some(*e)))
            .chain(std::iter::once(None))
            .collect();
        let by_position = edges
            .windows(2)
            .map(|w| {
                let (from, to) = (w[0], w[1]);
                let inside = |x: f64| {
                    let d = x - centre;
                    from.is_none_or(|f| d >= f) && to.is_none_or(|t| d < t)
                };
                let mut counts: BTreeMap<&'static str, usize> =
                    task.outcomes().iter().map(|o| (o.name(), 0)).collect();
                let mut n = 0;
                for p in poses.iter().filter(|p| inside(p.0)) {
                    n += 1;
                    *counts.entry(p.2.name()).or_insert(0) += 1;
                }
                FacingBand {
                    from_cm: from,
                    to_cm: to,
                    trials: n,
                    counts,
                }
            })
            .collect();
        Some(LookPose {
            trials: poses.len(),
            x_mean,
            x_sd,
            heading_mean_deg,
            heading_sd_deg,
            by_position,
        })
    }

    pub fn line(&self) -> String {
        let bands: Vec<String> = self
            .by_position
            .iter()
            .map(|b| {
                let band = match (b.from_cm, b.to_cm) {
                    (None, Some(t)) => format!("< {t:+}"),
                    (Some(f), None) => format!(">= {f:+}"),
                    (Some(f), Some(t)) => format!("{f:+}..{t:+}"),
                    (None, None) => "all".to_string(),
                };
                let success = b.counts.get("success").copied().unwrap_or(0);
                format!("{band} cm: {success} of {}", b.trials)
            })
            .collect();
        format!(
            "facing the poster ({} runs): x {:.1} ± {:.1} cm, heading {:.1} ± {:.1}° (mean ± sd); \
             successes by x from the poster's centre: {}\n",
            self.trials,
            self.x_mean,
            self.x_sd,
            self.heading_mean_deg,
            self.heading_sd_deg,
            bands.join(", ")
        )
    }
}

/// The pose of greatest heading before the robot leaves the wider area: where
/// a replay faced the poster.
fn facing_the_poster(trace: &[crate::robot::Pose]) -> Option<crate::robot::Pose> {
    trace
        .iter()
        .take_while(|p| p.position.x <= crate::world::AREA_EAST)
        .max_by(|a, b| a.heading.total_cmp(&b.heading))
        .copied()
}

/// Mean and (population) standard deviation.
fn mean_sd(values: impl Iterator<Item = f64> + Clone) -> (f64, f64) {
    let n = values.clone().count() as f64;
    let mean = values.clone().sum::<f64>() / n;
    let var = values.map(|v| (v - mean).powi(2)).sum::<f64>() / n;
    (mean, var.sqrt())
}

/// How the replays entered the right corridor (go-to-room and complex): mean
/// and standard deviation of the lateral position (cm, + = north) and of the
/// heading (degrees, + = to the left, towards the north wall) on first
/// crossing x = 80, and how that heading follows the position along the
/// corridor where the replay faced the poster.
#[derive(Clone, Copy, Debug, Serialize)]
pub struct CorridorEntry {
    pub trials: usize,
    pub y_mean: f64,
    pub y_sd: f64,
    pub heading_mean_deg: f64,
    pub heading_sd_deg: f64,
    /// Least-squares slope of the heading against the x where the replay
    /// faced the poster (degrees per cm); `None` if that x did not vary.
    pub heading_per_facing_cm: Option<f64>,
    /// Correlation of the heading with the x where the replay faced the poster.
    pub heading_facing_correlation: Option<f64>,
}

impl CorridorEntry {
    pub fn of(task: Task, trials: &[Trial]) -> Option<CorridorEntry> {
        if !memory::applies(task) {
            return None;
        }
        let x = crate::world::AREA_EAST;
        // (x where it faced the poster, y and heading on entering)
        let entries: Vec<(f64, f64, f64)> = trials
            .iter()
            .filter_map(|t| {
                let facing = facing_the_poster(&t.episode.trace)?;
                t.episode
                    .trace
                    .windows(2)
                    .find(|w| w[0].position.x < x && w[1].position.x >= x)
                    .map(|w| {
                        (
                            facing.position.x,
                            w[1].position.y,
                            w[1].heading.to_degrees(),
                        )
                    })
            })
            .collect();
        if entries.is_empty() {
            return None;
        }
        let (facing_mean, facing_sd) = mean_sd(entries.iter().map(|e| e.0));
        let (y_mean, y_sd) = mean_sd(entries.iter().map(|e| e.1));
        let (heading_mean_deg, heading_sd_deg) = mean_sd(entries.iter().map(|e| e.2));
        let n = entries.len() as f64;
        let covariance = entries
            .iter()
            .map(|e| (e.0 - facing_mean) * (e.2 - heading_mean_deg))
            .sum::<f64>()
            / n;
        let spread = facing_sd > 1e-9;
        Some(CorridorEntry {
            trials: entries.len(),
            y_mean,
            y_sd,
            heading_mean_deg,
            heading_sd_deg,
            heading_per_facing_cm: spread.then(|| covariance / (facing_sd * facing_sd)),
            heading_facing_correlation: (spread && heading_sd_deg > 1e-9)
                .then(|| covariance / (facing_sd * heading_sd_deg)),
        })
    }

    pub fn line(&self) -> String {
        let follows = match (self.heading_per_facing_cm, self.heading_facing_correlation) {
            (Some(slope), Some(r)) => {
                format!(", against the x where it faced the poster: {slope:+.2}°/cm (r = {r:.2})")
            }
            _ => String::new(),
        };
        format!(
            "entering the right corridor ({} runs): y {:+.2} ± {:.2} cm, heading {:+.1} ± {:.1}° (mean ± sd){follows}\n",
            self.trials, self.y_mean, self.y_sd, self.heading_mean_deg, self.heading_sd_deg
        )
    }
}

/// Outcome counts of a set of trials.
#[derive(Clone, Debug, Serialize)]
pub struct Summary {
    pub task: Task,
    pub trials: usize,
    /// Fraction of trials per outcome class of the task.
    pub outcomes: BTreeMap<&'static str, f64>,
    pub counts: BTreeMap<&'static str, usize>,
}

impl Summary {
    pub fn new(task: Task, outcomes: impl IntoIterator<Item = Outcome>) -> Self {
        let mut counts: BTreeMap<&'static str, usize> =
            task.outcomes().iter().map(|o| (o.name(), 0)).collect();
        let mut trials = 0;
        for o in outcomes {
            *counts.entry(o.name()).or_default() += 1;
            trials += 1;
        }
        let outcomes = counts
            .iter()
            .map(|(k, &c)| (*k, c as f64 / trials.max(1) as f64))
            .collect();
        Summary {
            task,
            trials,
            outcomes,
            counts,
        }
    }

    pub fn rate(&self, outcome: Outcome) -> f64 {
        self.outcomes.get(outcome.name()).copied().unwrap_or(0.0)
    }

    /// A plain-text table, one line per outcome class.
    pub fn table(&self) -> String {
        let mut s = format!(
            "{:<14}{:>8}{:>9}\n",
            format!("{}", self.task),
            "count",
            "rate"
        );
        for o in self.task.outcomes() {
            let c = self.counts.get(o.name()).copied().unwrap_or(0);
            s += &format!(
                "  {:<12}{:>8}{:>8.1}%\n",
                o.name(),
                c,
                100.0 * self.rate(*o)
            );
        }
        s += &format!("  {:<12}{:>8}\n", "trials", self.trials);
        s
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::robot::Pose;
    use crate::world::PosterConfig;
    use std::f64::consts::FRAC_PI_2;

    /// A go-to-room trial that faces the poster at `x`, turns east and enters
    /// the right corridor with `heading` degrees.
    fn trial(x: f64, heading: f64, outcome: Outcome) -> Trial {
        let h = heading.to_radians();
        Trial {
            setup: Setup::go_to_room(PosterConfig::FIG2),
            episode: Episode {
                trace: vec![
                    Pose::new(x, 0.0, FRAC_PI_2),
                    Pose::new(x, 0.0, h),
                    Pose::new(79.0, 0.1, h),
                    Pose::new(81.0, 0.3, h),
                ],
                ..Default::default()
            },
            outcome,
            target_mass: vec![],
            memory: None,
            effective_demos: vec![],
        }
    }

    #[test]
    fn corridor_entry_heading_follows_where_the_poster_was_faced() {
        // heading = 2 × (x − 60): slope 2°/cm, correlation 1
        let trials: Vec<Trial> = [58.0, 60.0, 62.0, 63.0]
            .iter()
            .map(|&x| trial(x, 2.0 * (x - 60.0), Outcome::Success))
            .collect();
        let e = CorridorEntry::of(Task::GoToRoom, &trials).unwrap();
        assert_eq!(e.trials, 4);
        assert!((e.heading_per_facing_cm.unwrap() - 2.0).abs() < 1e-9);
        assert!((e.heading_facing_correlation.unwrap() - 1.0).abs() < 1e-9);
        assert!((e.y_mean - 0.3).abs() < 1e-12 && e.y_sd < 1e-12);
        assert!(e.line().contains("+2.00°/cm (r = 1.00)"));
        // all faced it at the same place: no slope to give
        let same: Vec<Trial> = [1.0, 3.0]
            .iter()
            .map(|&h| trial(60.0, h, Outcome::Success))
            .collect();
        let e = CorridorEntry::of(Task::GoToRoom, &same).unwrap();
        assert!(e.heading_per_facing_cm.is_none() && e.heading_facing_correlation.is_none());
        assert!(CorridorEntry::of(Task::Look, &same).is_none());
    }

    #[test]
    fn a_brush_on_the_way_to_the_right_room_ends_as_a_success() {
        // green poster: the green room is the target
        let ended_at = |x: f64, y: f64, collided: bool| {
            let mut t = trial(60.0, 0.0, Outcome::Collision);
            t.episode.trace.push(Pose::new(x, y, FRAC_PI_2));
            t.episode.collided = collided;
            t
        };
        let trials = [
            ended_at(113.0, 30.0, true),  // in the green room
            ended_at(133.0, 0.0, true),   // in the red room
            ended_at(100.0, 0.0, true),   // in the corridor
            ended_at(113.0, 30.0, false), // no contact: not counted
        ];
        let ends = collision_ends(Task::GoToRoom, &trials);
        assert_eq!(
            ends,
            [
                (Outcome::Success, 1),
                (Outcome::WrongRoom, 1),
                (Outcome::Stopped, 1)
            ]
        );
        assert_eq!(
            collision_ends_line(Task::GoToRoom, &trials),
            "runs that touched a wall (3), by how they ended otherwise: success 1, wrong_room 1, stopped 1\n"
        );
    }

    #[test]
    fn facing_bands_count_each_replay_once() {
        let trials = [
            trial(50.0, 0.0, Outcome::Collision),
            trial(57.0, 0.0, Outcome::Success),
            trial(60.0, 0.0, Outcome::Success),
            trial(63.9, 0.0, Outcome::WrongRoom),
            trial(64.0, 0.0, Outcome::Success),
        ];
        let l = LookPose::of(Task::Complex, &trials).unwrap();
        let per_band: Vec<usize> = l.by_position.iter().map(|b| b.trials).collect();
        assert_eq!(per_band, [1, 1, 2, 1]);
        assert_eq!(l.by_position[2].counts["success"], 1);
        assert_eq!(l.by_position[2].counts["wrong_room"], 1);
        assert_eq!(l.by_position[0].counts["collision"], 1);
        assert!(l.line().contains("+0..+4 cm: 1 of 2"));
        assert!(LookPose::of(Task::GoToRoom, &trials).is_none());
    }
}

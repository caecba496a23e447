//! Replaying one trial.
//!
//! A replay uses only the library's public API: the live sensor vector goes
//! into `Replay::step_into`, the wheel command that comes out drives the
//! robot, every period, until the replay reports it has finished or a time
//! limit is reached. Another controller (a Gaussian-process baseline) is run
//! in the same loop.

use crate::episode::{self, Decision};
use crate::robot::WheelSpeeds;
use crate::run::poster::{self, Memory, PosterGroups};
use crate::run::trial::Trial;
use crate::sensors::SensorNoise;
use crate::tasks::{self, Setup};
use crate::world::Maze;
use anyhow::{anyhow, bail, Result};
use btr::Model;
use btr_baselines::Controller;
use rand_chacha::ChaCha8Rng;

/// Replays are stopped after this many times the longest demonstration's length.
pub const TIME_LIMIT_FACTOR: f64 = 2.0;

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
    let groups = groups.filter(|_| poster::applies(setup.task));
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

//! Recording demonstrations.
//!
//! Recording goes through the same loop a real robot runs: every period the
//! sensor vector is read and the teleoperator's wheel command is sent; both
//! are kept as one sample of a `btr::Demonstration`.

use crate::demonstrators::{Driver, Teleoperator};
use crate::episode::{self, Decision, Episode};
use crate::robot::WheelSpeeds;
use crate::run::streams::{stream_rng, Stream};
use crate::sensors::SensorNoise;
use crate::tasks::{self, Setup, Task};
use crate::world::Maze;
use btr::Demonstration;
use rand::seq::SliceRandom;
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use rayon::prelude::*;

/// Upper bound on a recording (periods) in case a script never ends.
const MAX_RECORDING_STEPS: usize = 2000;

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

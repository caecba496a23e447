//! Synthetic demonstration sets of any size, for benchmarks and tests: smooth
//! sensor trajectories (sums of sines with per-run phases and speeds, a little
//! noise) and commands that follow them; or demonstrations unlike each other (every
//! sensor a random walk of its own), the costly case where no demonstration's mass
//! vanishes.

use btr::channel::Channel;
use btr::demonstration::Demonstration;
use btr::error::Result;
use btr::model::Model;
use btr::params::Params;

/// A small deterministic generator (xorshift64*), so sets are the same everywhere.
#[derive(Clone, Debug)]
pub struct Rng(u64);

impl Rng {
    /// A generator from a seed (any value).
    pub fn new(seed: u64) -> Self {
        Rng(seed.wrapping_mul(0x9e37_79b9_7f4a_7c15) | 1)
    }

    /// Uniform in [0, 1).
    pub fn uniform(&mut self) -> f64 {
        self.0 ^= self.0 >> 12;
        self.0 ^= self.0 << 25;
        self.0 ^= self.0 >> 27;
        (self.0.wrapping_mul(0x2545_f491_4f6c_dd1d) >> 11) as f64 / (1u64 << 53) as f64
    }
}

/// Sensor k of a run with phase `phase` and speed `speed`, at sample t.
fn trajectory(k: usize, t: f64, phase: f64, speed: f64) -> f64 {
    let x = t * speed * 0.05;
    0.6 * (x + phase + k as f64).sin() + 0.3 * (2.3 * x + 0.7 * k as f64).cos()
}

/// `sensors` sensor channels in [−1, 1] (σ = 0.1) and two motors.
fn channels(sensors: usize) -> Vec<Channel> {
    let mut channels: Vec<Channel> = (0..sensors)
        .map(|k| Channel::sensor(&format!("s{k}"), -1.0, 1.0, 0.1))
        .collect();
    channels.push(Channel::motor("left", -1.0, 1.0));
    channels.push(Channel::motor("right", -1.0, 1.0));
    channels
}

/// The two motor commands of a sensor row: they follow the first and last sensor.
fn motor_row(row: &[f64]) -> Vec<f64> {
    vec![0.5 + 0.4 * row[0], 0.5 - 0.4 * row[row.len() - 1]]
}

/// A model of `demos` demonstrations of `samples` samples with `sensors` sensors in
/// [−1, 1] (σ = 0.1) and two motors, SPEC §8 defaults otherwise.
pub fn model(
    demos: usize,
    samples: usize,
    sensors: usize,
    params: Params,
    seed: u64,
) -> Result<Model> {
    let mut model = Model::new(channels(sensors), params)?;
    let mut rng = Rng::new(seed);
    for _ in 0..demos {
        let phase = rng.uniform() * 0.6;
        let speed = 0.8 + 0.4 * rng.uniform();
        let mut sensor_rows = Vec::with_capacity(samples);
        let mut motor_rows = Vec::with_capacity(samples);
        for t in 0..samples {
            let row: Vec<f64> = (0..sensors)
                .map(|k| trajectory(k, t as f64, phase, speed) + 0.02 * (rng.uniform() - 0.5))
                .collect();
            motor_rows.push(motor_row(&row));
            sensor_rows.push(row);
        }
        model.add_demo(Demonstration::new(sensor_rows, motor_rows))?;
    }
    Ok(model)
}

/// `steps` observations of a new run like those of [`model`], with noise.
pub fn observations(steps: usize, sensors: usize, seed: u64) -> Vec<Vec<f64>> {
    let mut rng = Rng::new(seed ^ 0x5eed);
    let phase = rng.uniform() * 0.6;
    let speed = 0.8 + 0.4 * rng.uniform();
    (0..steps)
        .map(|t| {
            (0..sensors)
                .map(|k| trajectory(k, t as f64, phase, speed) + 0.05 * (rng.uniform() - 0.5))
                .collect()
        })
        .collect()
}

/// `steps` observations that follow no demonstration: every reading uniform in [−1, 1],
/// drawn anew each step (a replay that has lost track, the costly case for the tracker).
pub fn unmatched_observations(steps: usize, sensors: usize, seed: u64) -> Vec<Vec<f64>> {
    let mut rng = Rng::new(seed ^ 0x1057);
    (0..steps)
        .map(|_| (0..sensors).map(|_| 2.0 * rng.uniform() - 1.0).collect())
        .collect()
}

/// A model like [`model`]'s whose demonstrations are unlike each other: every sensor
/// of every demonstration is a random walk of its own over its whole range [−1, 1]
/// (start uniform, steps uniform in ±0.08, reflected at the ends), as for robots whose
/// demonstrations cover different routes or conditions. A run that follows one of
/// them leaves the others' mass small but not zero, and their bands stay wide (about
/// half of the cells live over a 120×300×7 replay, a quarter at 10,000×1,000×8): the
/// costly case for the tracker.
pub fn unlike_model(
    demos: usize,
    samples: usize,
    sensors: usize,
    params: Params,
    seed: u64,
) -> Result<Model> {
    let mut model = Model::new(channels(sensors), params)?;
    let mut rng = Rng::new(seed ^ 0x0dd5);
    for _ in 0..demos {
        let mut row: Vec<f64> = (0..sensors).map(|_| 2.0 * rng.uniform() - 1.0).collect();
        let mut sensor_rows = Vec::with_capacity(samples);
        let mut motor_rows = Vec::with_capacity(samples);
        for _ in 0..samples {
            sensor_rows.push(row.clone());
            motor_rows.push(motor_row(&row));
            for x in &mut row {
                let next = *x + 0.16 * (rng.uniform() - 0.5);
                // reflected into [−1, 1]
                *x = if next > 1.0 {
                    2.0 - next
                } else if next < -1.0 {
                    -2.0 - next
                } else {
                    next
                };
            }
        }
        model.add_demo(Demonstration::new(sensor_rows, motor_rows))?;
    }
    Ok(model)
}

/// `steps` observations of a new run that follows the first demonstration of `model`
/// (its sensor rows with uniform noise in ±0.025, clamped to [−1, 1]); past the
/// demonstration's end the run stays at its last row.
pub fn following_observations(model: &Model, steps: usize, seed: u64) -> Vec<Vec<f64>> {
    let mut rng = Rng::new(seed ^ 0xf011);
    let Some(first) = model.demonstration(0) else {
        return Vec::new();
    };
    let last = first.sensors.len() - 1;
    (0..steps)
        .map(|t| {
            first.sensors[t.min(last)]
                .iter()
                .map(|&x| (x + 0.05 * (rng.uniform() - 0.5)).clamp(-1.0, 1.0))
                .collect()
        })
        .collect()
}

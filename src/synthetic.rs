//! Synthetic demonstration sets of any size, for benchmarks and tests: smooth
//! sensor trajectories (sums of sines with per-run phases and speeds, a little
//! noise) and commands that follow them.

use crate::channel::Channel;
use crate::demonstration::Demonstration;
use crate::error::Result;
use crate::model::Model;
use crate::params::Params;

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

/// A model of `demos` demonstrations of `samples` samples with `sensors` sensors in
/// [−1, 1] (σ = 0.1) and two motors, SPEC §8 defaults otherwise.
pub fn model(
    demos: usize,
    samples: usize,
    sensors: usize,
    params: Params,
    seed: u64,
) -> Result<Model> {
    let mut channels: Vec<Channel> = (0..sensors)
        .map(|k| Channel::sensor(&format!("s{k}"), -1.0, 1.0, 0.1))
        .collect();
    channels.push(Channel::motor("left", -1.0, 1.0));
    channels.push(Channel::motor("right", -1.0, 1.0));
    let mut model = Model::new(channels, params)?;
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
            motor_rows.push(vec![0.5 + 0.4 * row[0], 0.5 - 0.4 * row[sensors - 1]]);
            sensor_rows.push(row);
        }
        model.add_demonstration(Demonstration::new(sensor_rows, motor_rows))?;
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

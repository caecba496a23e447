//! The three Gaussian-process controllers of the paper's §5.1, built from the
//! same demonstrations as Bayesian Trajectory Replay. They differ in how they
//! consider time:
//!
//! - [`Dgp`] (direct): t ↦ u, one process over all samples, sensors ignored.
//! - [`Ragp`] (reactive): z ↦ u, one process over all samples, time ignored.
//! - [`Rpgp`] (replay): for every time step t, z_t ↦ u_t, one process per step
//!   over the demonstrations' samples at that step.
//!
//! Time steps count control periods from 0 at the first reading of a run, as
//! the rows of a demonstration do. All three have a zero prior mean, so away
//! from their training inputs their command decays to zero and the robot stops:
//! that is the behaviour §5.2 discusses.
//!
//! The trained processes are shared behind [`Arc`], so a controller is cheap
//! to clone: one per parallel trial.

use crate::error::{Error, Result};
use crate::fit::{derive_seed, FitOptions, Regressor};
use crate::gp::TrainingSet;
use rayon::prelude::*;
use std::sync::Arc;

/// One recorded run: sensor rows and motor rows, one of each per sample.
pub type Demonstration = (Vec<Vec<f64>>, Vec<Vec<f64>>);

/// What a simulator or robot loop drives: every period it passes the time
/// step and the live sensor vector and sends the returned motor command.
pub trait Controller {
    /// Forgets any state of the previous run (before each run).
    fn reset(&mut self);
    /// The motor command for the reading `sensors` taken at `time_step`.
    fn command(&mut self, time_step: usize, sensors: &[f64]) -> Result<Vec<f64>>;
    fn name(&self) -> &str;
}

/// Replays run at most this many times the longest demonstration's length
/// (§5.2.2: "10% more time steps than the longest duration training trajectories").
pub const TIME_LIMIT_FACTOR: f64 = 1.1;

/// The number of periods a GP controller runs for: ⌈1.1 × longest demonstration⌉.
pub fn time_limit(demos: &[Demonstration]) -> usize {
    let longest = demos.iter().map(|(s, _)| s.len()).max().unwrap_or(0);
    (longest as f64 * TIME_LIMIT_FACTOR).ceil() as usize
}

/// Sizes shared by all demonstrations.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
struct Shape {
    sensors: usize,
    motors: usize,
    longest: usize,
}

fn check_rows(demo: usize, rows: &[Vec<f64>], what: &str, width: usize) -> Result<()> {
    for (row, r) in rows.iter().enumerate() {
        if r.len() != width {
            return Err(Error::Demonstration {
                demo,
                message: format!("{what} row {row} has {} values, expected {width}", r.len()),
            });
        }
        if let Some((column, v)) = r.iter().enumerate().find(|(_, v)| !v.is_finite()) {
            return Err(Error::Demonstration {
                demo,
                message: format!("{what} row {row}, column {column} is {v}, not a finite number"),
            });
        }
    }
    Ok(())
}

fn check_demonstrations(demos: &[Demonstration]) -> Result<Shape> {
    let (first_sensors, first_motors) = demos
        .first()
        .ok_or_else(|| Error::Empty("no demonstrations".into()))?;
    let sensors = first_sensors.first().map_or(0, Vec::len);
    let motors = first_motors.first().map_or(0, Vec::len);
    if sensors == 0 || motors == 0 {
        return Err(Error::Demonstration {
            demo: 0,
            message: "needs at least one sensor and one motor value".into(),
        });
    }
    for (demo, (s, m)) in demos.iter().enumerate() {
        if s.is_empty() {
            return Err(Error::Demonstration {
                demo,
                message: "has no samples".into(),
            });
        }
        if s.len() != m.len() {
            return Err(Error::Demonstration {
                demo,
                message: format!("{} sensor rows but {} motor rows", s.len(), m.len()),
            });
        }
        check_rows(demo, s, "sensor", sensors)?;
        check_rows(demo, m, "motor", motors)?;
    }
    let longest = demos.iter().map(|(s, _)| s.len()).max().unwrap_or(0);
    Ok(Shape {
        sensors,
        motors,
        longest,
    })
}

fn check_sensors(controller: &str, expected: usize, sensors: &[f64]) -> Result<()> {
    if sensors.len() != expected {
        return Err(Error::SensorDimension {
            controller: controller.into(),
            got: sensors.len(),
            expected,
        });
    }
    if let Some((index, &value)) = sensors.iter().enumerate().find(|(_, v)| !v.is_finite()) {
        return Err(Error::SensorNotFinite {
            controller: controller.into(),
            index,
            value,
        });
    }
    Ok(())
}

fn training_set(rows: impl Iterator<Item = (Vec<f64>, Vec<f64>)>) -> Result<TrainingSet> {
    let (inputs, targets): (Vec<_>, Vec<_>) = rows.unzip();
    TrainingSet::new(&inputs, &targets)
}

/// Direct GP: time step ↦ command, over all demonstrations' samples.
#[derive(Clone, Debug)]
pub struct Dgp {
    regressor: Arc<Regressor>,
    shape: Shape,
}

impl Dgp {
    pub fn train(demos: &[Demonstration], options: &FitOptions) -> Result<Self> {
        let shape = check_demonstrations(demos)?;
        let rows = demos.iter().flat_map(|(_, m)| {
            m.iter()
                .enumerate()
                .map(|(t, u)| (vec![t as f64], u.clone()))
        });
        let regressor = Regressor::fit(&training_set(rows)?, options)?;
        Ok(Dgp {
            regressor: Arc::new(regressor),
            shape,
        })
    }
    pub fn regressor(&self) -> &Regressor {
        &self.regressor
    }
}

impl Controller for Dgp {
    fn reset(&mut self) {}
    fn command(&mut self, time_step: usize, sensors: &[f64]) -> Result<Vec<f64>> {
        // the sensors are ignored, but still checked: a wrong vector is a wiring error
        check_sensors(self.name(), self.shape.sensors, sensors)?;
        self.regressor.predict_mean(&[time_step as f64])
    }
    fn name(&self) -> &str {
        "DGP"
    }
}

/// Reactive GP: sensor vector ↦ command, over all demonstrations' samples.
#[derive(Clone, Debug)]
pub struct Ragp {
    regressor: Arc<Regressor>,
    shape: Shape,
}

impl Ragp {
    pub fn train(demos: &[Demonstration], options: &FitOptions) -> Result<Self> {
        let shape = check_demonstrations(demos)?;
        let rows = demos
            .iter()
            .flat_map(|(s, m)| s.iter().cloned().zip(m.iter().cloned()));
        let regressor = Regressor::fit(&training_set(rows)?, options)?;
        Ok(Ragp {
            regressor: Arc::new(regressor),
            shape,
        })
    }
    pub fn regressor(&self) -> &Regressor {
        &self.regressor
    }
}

impl Controller for Ragp {
    fn reset(&mut self) {}
    fn command(&mut self, _time_step: usize, sensors: &[f64]) -> Result<Vec<f64>> {
        check_sensors(self.name(), self.shape.sensors, sensors)?;
        self.regressor.predict_mean(sensors)
    }
    fn name(&self) -> &str {
        "RaGP"
    }
}

/// Below this many samples at a step (or the number of demonstrations, if
/// smaller), RpGP does not fit that step's hyperparameters but borrows them.
pub const MIN_FIT_POINTS: usize = 8;

/// One time step of RpGP.
#[derive(Clone, Debug)]
struct Step {
    regressor: Regressor,
    /// The step whose fitted hyperparameters this one uses (itself when fitted).
    kernel_from: usize,
}

/// Replay GP: for each time step t, sensors at t ↦ command at t, over the
/// demonstrations that are longer than t.
///
/// - Step t conditions on one sample per demonstration that has a row t;
///   a demonstration shorter than t + 1 contributes nothing from t on.
/// - A step is fitted on its own when it has at least [`MIN_FIT_POINTS`]
///   samples (or as many as there are demonstrations, if fewer); sparser
///   steps (the tail, where only the longest runs remain) condition on their
///   own samples with the hyperparameters of the nearest fitted step (the
///   earlier one on a tie).
/// - From the longest demonstration's length on there is no data: the
///   command is the prior mean, zero.
#[derive(Clone, Debug)]
pub struct Rpgp {
    steps: Arc<Vec<Step>>,
    shape: Shape,
}

impl Rpgp {
    /// Fits the steps in parallel; step t's fit is seeded by (options.seed, t),
    /// so the result does not depend on the number of threads.
    pub fn train(demos: &[Demonstration], options: &FitOptions) -> Result<Self> {
        let shape = check_demonstrations(demos)?;
        let data: Vec<TrainingSet> = (0..shape.longest)
            .map(|t| {
                let rows = demos
                    .iter()
                    .filter(|(s, _)| s.len() > t)
                    .map(|(s, m)| (s[t].clone(), m[t].clone()));
                training_set(rows)
            })
            .collect::<Result<_>>()?;
        let min_points = MIN_FIT_POINTS.min(demos.len());
        let fitted: Vec<Option<Regressor>> = data
            .par_iter()
            .enumerate()
            .map(|(t, d)| {
                if d.len() < min_points {
                    return Ok(None);
                }
                let step_options = FitOptions {
                    seed: derive_seed(options.seed, t as u64),
                    ..options.clone()
                };
                Regressor::fit(d, &step_options).map(Some)
            })
            .collect::<Result<_>>()?;
        let fitted_steps: Vec<usize> = (0..fitted.len()).filter(|&t| fitted[t].is_some()).collect();
        let mut steps = Vec::with_capacity(data.len());
        for (t, (d, own)) in data.iter().zip(fitted.iter()).enumerate() {
            let step = match own {
                Some(regressor) => Step {
                    regressor: regressor.clone(),
                    kernel_from: t,
                },
                None => {
                    // step 0 has every demonstration, so at least one step is fitted
                    let source = *fitted_steps
                        .iter()
                        .min_by_key(|&&s| (s.abs_diff(t), s))
                        .expect("step 0 is always fitted");
                    let kernels = fitted[source]
                        .as_ref()
                        .expect("source steps are fitted")
                        .kernels();
                    Step {
                        regressor: Regressor::with_kernels(d, &kernels)?,
                        kernel_from: source,
                    }
                }
            };
            steps.push(step);
        }
        Ok(Rpgp {
            steps: Arc::new(steps),
            shape,
        })
    }

    /// Number of steps with a process (the longest demonstration's length).
    pub fn steps(&self) -> usize {
        self.steps.len()
    }

    /// The process of step `t`, if there is one.
    pub fn regressor(&self, t: usize) -> Option<&Regressor> {
        self.steps.get(t).map(|s| &s.regressor)
    }

    /// The step whose fitted hyperparameters step `t` uses.
    pub fn kernel_from(&self, t: usize) -> Option<usize> {
        self.steps.get(t).map(|s| s.kernel_from)
    }
}

impl Controller for Rpgp {
    fn reset(&mut self) {}
    fn command(&mut self, time_step: usize, sensors: &[f64]) -> Result<Vec<f64>> {
        check_sensors(self.name(), self.shape.sensors, sensors)?;
        match self.steps.get(time_step) {
            Some(step) => step.regressor.predict_mean(sensors),
            None => Ok(vec![0.0; self.shape.motors]),
        }
    }
    fn name(&self) -> &str {
        "RpGP"
    }
}

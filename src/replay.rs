//! The tracker (SPEC §3, §7): the posterior p(I = i, τ = c) over every latent cell of
//! every demonstration, updated once per sampling period.

use crate::channel::Channel;
use crate::demonstration::DemoStore;
use crate::error::{Error, ErrorKind, Result};
use crate::jump::jump_factors;
use crate::model::Model;
use crate::observation::{Scaled, SensorModel};
use crate::params::{CommandMode, Params};
use crate::window::TimeWindow;
use std::sync::Arc;

/// A posterior total below this is renormalised against the samples that carry mass.
const TINY_TOTAL: f64 = 1e-280;

/// What one [`Replay::step`] reports.
#[derive(Clone, Debug, PartialEq)]
pub struct Step {
    /// U_t, raw motor units, one value per motor channel.
    pub command: Vec<f64>,
    /// p_end > C_fp (SPEC §7 step 2).
    pub finished: bool,
    /// Mass in the last `end_steps` samples of every demonstration.
    pub p_end: f64,
}

/// The end test of one step, without the command.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct StepStatus {
    /// p_end > C_fp.
    pub finished: bool,
    /// End probability p_end.
    pub p_end: f64,
}

/// One replay of a model's demonstrations: the tracking state and the buffers a step
/// needs, all allocated here so that [`Replay::step_into`] allocates nothing.
///
/// ```
/// # use btr::{Channel, Demonstration, Model, Params};
/// # let mut model = Model::new(
/// #     vec![Channel::sensor("d", 0.0, 1.0, 0.1), Channel::motor("v", -1.0, 1.0)],
/// #     Params::default())?;
/// # model.add_demonstration(Demonstration::new(
/// #     vec![vec![0.9], vec![0.5], vec![0.1]], vec![vec![1.0], vec![0.5], vec![0.0]]))?;
/// let mut replay = model.replay()?;
/// let mut command = [0.0];
/// let status = replay.step_into(&[0.8], &mut command)?;      // no allocation
/// assert!(status.p_end >= 0.0 && !command[0].is_nan());
/// let p = replay.trajectory_probabilities();                 // p(I = i)
/// assert!((p.iter().sum::<f64>() - 1.0).abs() < 1e-12);
/// let tau = replay.time_distribution(0)?;                    // p(τ | I = 0), per sample
/// assert_eq!(tau.len(), 3);
/// # Ok::<(), btr::Error>(())
/// ```
#[derive(Clone, Debug)]
pub struct Replay {
    store: Arc<DemoStore>,
    params: Params,
    sensor_channels: Vec<Channel>,
    sensors: Vec<SensorModel>,
    window: TimeWindow,
    /// p(i, c), demonstration after demonstration.
    cells: Vec<f64>,
    /// Index of the first cell of each demonstration.
    first_cell: Vec<usize>,
    /// mass_i = p(I = i).
    mass: Vec<f64>,
    p_end: f64,
    finished: bool,
    steps: u64,
    // Buffers of one step.
    likelihood: Vec<Scaled>,
    relative: Vec<f64>,
    shared: Vec<f64>,
    predicted: Vec<f64>,
    jump: Vec<f64>,
    sums: Vec<f64>,
    demo_commands: Vec<f64>,
    reading: Vec<Option<f64>>,
}

impl Replay {
    /// A replay at the initial state (SPEC §3): 1/N on cell 0 of every demonstration.
    pub fn new(model: &Model) -> Result<Self> {
        let store = Arc::clone(model.store());
        let n = store.demos.len();
        if n == 0 {
            return Err(Error::new(
                ErrorKind::NoDemonstrations,
                "the model has no demonstrations to replay",
            ));
        }
        let params = model.params().clone();
        let window = TimeWindow::new(params.theta_tau, params.oversampling, params.window_cut)?;
        let sensor_channels: Vec<Channel> = model.sensor_channels().into_iter().cloned().collect();
        let sensors = sensor_channels
            .iter()
            .map(|c| SensorModel {
                model: params.observation_model,
                sigma: c.sigma.expect("sensor channels are validated"),
                scale: params.normalization.affine(c).0,
                alpha: params.alpha,
                epsilon: params.obs_epsilon,
                range: params.normalization.range(c),
                weight: c.weight,
            })
            .collect();
        let cr = params.oversampling;
        let mut first_cell = Vec::with_capacity(n);
        let mut cells_total = 0;
        for d in &store.demos {
            first_cell.push(cells_total);
            cells_total += d.samples * cr;
        }
        let longest = store.demos.iter().map(|d| d.samples).max().unwrap_or(0);
        let mut replay = Replay {
            params,
            sensor_channels,
            sensors,
            window,
            cells: vec![0.0; cells_total],
            first_cell,
            mass: vec![0.0; n],
            p_end: 0.0,
            finished: false,
            steps: 0,
            likelihood: vec![Scaled::ONE; store.total_samples],
            relative: vec![0.0; store.total_samples],
            shared: vec![0.0; longest],
            predicted: vec![0.0; longest * cr],
            jump: vec![0.0; n],
            sums: vec![0.0; n],
            demo_commands: vec![0.0; n * store.motor_count],
            reading: vec![None; store.sensor_count],
            store,
        };
        replay.reset();
        Ok(replay)
    }

    /// Back to the initial state: 1/N on cell 0 of every demonstration, step count 0.
    pub fn reset(&mut self) {
        let n = self.demo_count();
        self.cells.fill(0.0);
        for i in 0..n {
            self.cells[self.first_cell[i]] = 1.0 / n as f64;
        }
        self.mass.fill(1.0 / n as f64);
        self.steps = 0;
        let status = self.end_test();
        self.p_end = status.p_end;
        self.finished = false;
    }

    /// One period (SPEC §7): observe, end test, command, predict. `observation` has one
    /// raw value per sensor channel, NaN for a missing reading. On error the state is
    /// unchanged.
    pub fn step(&mut self, observation: &[f64]) -> Result<Step> {
        let mut command = vec![0.0; self.motor_count()];
        let status = self.step_into(observation, &mut command)?;
        Ok(Step {
            command,
            finished: status.finished,
            p_end: status.p_end,
        })
    }

    /// [`Replay::step`] writing the command into `command` (length n_m); allocates nothing.
    pub fn step_into(&mut self, observation: &[f64], command: &mut [f64]) -> Result<StepStatus> {
        if command.len() != self.motor_count() {
            return Err(Error::size(format!(
                "command has room for {} values, the model has {} motor channels",
                command.len(),
                self.motor_count()
            )));
        }
        self.update(observation)?;
        self.mix_command(command);
        let status = StepStatus {
            finished: self.p_end > self.params.end_probability,
            p_end: self.p_end,
        };
        self.finished = status.finished;
        self.predict();
        Ok(status)
    }

    /// Stage 1 alone (SPEC §7 step 1): multiply every cell by jump_i · like_i(c / C_r)
    /// and normalise. On error (bad observation, degenerate posterior) nothing changes.
    pub fn observe(&mut self, observation: &[f64]) -> Result<()> {
        self.update(observation)
    }

    /// Stage 2 alone (SPEC §7 step 2) on the current state.
    pub fn end_test(&self) -> StepStatus {
        let p_end: f64 = (0..self.demo_count())
            .map(|i| {
                let (cells, samples) = (self.demo_cells(i), self.store.demos[i].samples);
                let end = self.params.end_steps.min(samples) * self.params.oversampling;
                cells[cells.len() - end..].iter().sum::<f64>()
            })
            .sum();
        StepStatus {
            finished: p_end > self.params.end_probability,
            p_end,
        }
    }

    /// Stage 3 alone (SPEC §7 step 3): the command of the current state into `command`.
    pub fn command_into(&self, command: &mut [f64]) -> Result<()> {
        let m = self.motor_count();
        if command.len() != m {
            return Err(Error::size(format!(
                "command has room for {} values, the model has {m} motor channels",
                command.len()
            )));
        }
        let mut per_demo = vec![0.0; self.demo_count() * m];
        let cr = self.params.oversampling;
        for i in 0..self.demo_count() {
            let motors = self.store.motors(i);
            let out = &mut per_demo[i * m..(i + 1) * m];
            for (sample, v) in self.demo_cells(i).chunks(cr).zip(motors.chunks(m)) {
                let q: f64 = sample.iter().sum();
                out.iter_mut().zip(v).for_each(|(u, v)| *u += q * v);
            }
        }
        self.combine_commands(&per_demo, command);
        Ok(())
    }

    /// Stage 4 alone (SPEC §7 step 4, §4): move mass forward in time.
    pub fn predict(&mut self) {
        for i in 0..self.demo_count() {
            let range = self.first_cell[i]
                ..self.first_cell[i] + self.store.demos[i].samples * self.params.oversampling;
            let scratch = &mut self.predicted[..range.len()];
            self.window.predict(&mut self.cells[range], scratch);
        }
    }

    /// p(I = i) for every demonstration, as of the last observation.
    pub fn trajectory_probabilities(&self) -> &[f64] {
        &self.mass
    }

    /// p(τ | I = demo), one value per sample of that demonstration (its C_r cells summed);
    /// all zeros for a demonstration without mass.
    pub fn time_distribution(&self, demo: usize) -> Result<Vec<f64>> {
        if demo >= self.demo_count() {
            return Err(Error::invalid(format!(
                "demonstration {demo} does not exist (the replay has {})",
                self.demo_count()
            )));
        }
        let cells = self.demo_cells(demo);
        let mass: f64 = cells.iter().sum();
        let per_sample = cells
            .chunks(self.params.oversampling)
            .map(|s| s.iter().sum::<f64>());
        Ok(if mass > 0.0 {
            per_sample.map(|q| q / mass).collect()
        } else {
            vec![0.0; self.store.demos[demo].samples]
        })
    }

    /// The latent cells p(i, c) of one demonstration (C_r per sample), if it exists.
    pub fn cells(&self, demo: usize) -> Option<&[f64]> {
        (demo < self.demo_count()).then(|| self.demo_cells(demo))
    }

    /// The most likely demonstration and, in it, the most likely sample.
    pub fn most_likely(&self) -> (usize, usize) {
        let demo = argmax(self.mass.iter().copied());
        let sample = argmax(
            self.demo_cells(demo)
                .chunks(self.params.oversampling)
                .map(|s| s.iter().sum::<f64>()),
        );
        (demo, sample)
    }

    /// p_end of the last step (of the initial state before any).
    pub fn end_probability(&self) -> f64 {
        self.p_end
    }

    /// Whether the last step found the replay finished (SPEC §7); stepping may go on.
    pub fn finished(&self) -> bool {
        self.finished
    }

    /// Steps taken since creation or the last reset.
    pub fn step_count(&self) -> u64 {
        self.steps
    }

    /// N.
    pub fn demo_count(&self) -> usize {
        self.store.demos.len()
    }

    /// n_s.
    pub fn sensor_count(&self) -> usize {
        self.store.sensor_count
    }

    /// n_m.
    pub fn motor_count(&self) -> usize {
        self.store.motor_count
    }

    /// The parameters this replay was made with.
    pub fn params(&self) -> &Params {
        &self.params
    }

    /// The time window in use (SPEC §4).
    pub fn window(&self) -> &TimeWindow {
        &self.window
    }

    /// Bytes of tracking state and step buffers (the demonstrations are shared).
    pub fn state_bytes(&self) -> usize {
        use std::mem::size_of;
        (self.cells.len() + self.relative.len() + self.predicted.len() + self.shared.len())
            * size_of::<f64>()
            + self.likelihood.len() * size_of::<Scaled>()
            + (self.mass.len() * 3 + self.demo_commands.len()) * size_of::<f64>()
    }

    fn demo_cells(&self, i: usize) -> &[f64] {
        let start = self.first_cell[i];
        &self.cells[start..start + self.store.demos[i].samples * self.params.oversampling]
    }

    /// Reads and checks one observation into `self.reading` (clamped, None = missing).
    fn read(&mut self, observation: &[f64]) -> Result<()> {
        if observation.len() != self.sensor_count() {
            return Err(Error::size(format!(
                "observation has {} values, the model has {} sensor channels",
                observation.len(),
                self.sensor_count()
            )));
        }
        for (k, (&z, channel)) in observation.iter().zip(&self.sensor_channels).enumerate() {
            if z.is_infinite() {
                return Err(Error::invalid(format!(
                    "observation[{k}] (sensor '{}') is {z}; use NaN for a missing reading",
                    channel.name
                )));
            }
        }
        for ((slot, &z), channel) in self
            .reading
            .iter_mut()
            .zip(observation)
            .zip(&self.sensor_channels)
        {
            *slot = (!z.is_nan()).then(|| channel.clamp(z));
        }
        Ok(())
    }

    /// like_i(t) of every sample into `self.likelihood` (SPEC §6), scaled form.
    fn compute_likelihood(&mut self) {
        self.likelihood.fill(Scaled::ONE);
        for (i, demo) in self.store.demos.iter().enumerate() {
            let range = demo.first_sample..demo.first_sample + demo.samples;
            for (k, sensor) in self.sensors.iter().enumerate() {
                let Some(z) = self.reading[k] else { continue };
                if sensor.weight == 0.0 {
                    continue;
                }
                sensor.apply(
                    self.store.sensor(i, k),
                    z,
                    &mut self.shared[..demo.samples],
                    &mut self.likelihood[range.clone()],
                );
            }
        }
    }

    /// Writes like(t)/2^reference into `self.relative`.
    fn scale_likelihood(&mut self, reference: i32) {
        for (r, l) in self.relative.iter_mut().zip(&self.likelihood) {
            *r = l.relative(reference);
        }
    }

    /// Σ_c p(i, c) · jump_i · like_i(c / C_r) per demonstration into `self.sums`; the total.
    fn unnormalised_mass(&mut self) -> f64 {
        let cr = self.params.oversampling;
        for (i, demo) in self.store.demos.iter().enumerate() {
            let start = self.first_cell[i];
            let cells = &self.cells[start..start + demo.samples * cr];
            let like = &self.relative[demo.first_sample..demo.first_sample + demo.samples];
            let s: f64 = cells
                .chunks(cr)
                .zip(like)
                .map(|(sample, &l)| l * sample.iter().sum::<f64>())
                .sum();
            self.sums[i] = s * self.jump[i];
        }
        self.sums.iter().sum()
    }

    /// SPEC §7 step 1, with the end test and the per-demonstration commands of steps 2–3
    /// computed in the same pass over the cells.
    fn update(&mut self, observation: &[f64]) -> Result<()> {
        self.read(observation)?;
        self.compute_likelihood();
        // Largest exponent among samples: the best sample has relative likelihood in [1, 2).
        let best = self
            .likelihood
            .iter()
            .filter(|l| l.mantissa > 0.0)
            .map(|l| l.exponent)
            .max();
        let Some(best) = best else {
            return Err(self.degenerate("every sample has likelihood 0"));
        };
        self.scale_likelihood(best);
        jump_factors(self.params.theta_i, &self.mass, &mut self.jump);
        let mut total = self.unnormalised_mass();
        if !(total.is_finite() && total >= TINY_TOTAL) {
            // The likeliest samples carry no mass: scale against those that do.
            if let Some(reference) = self.best_exponent_with_mass() {
                self.scale_likelihood(reference);
                total = self.unnormalised_mass();
            }
        }
        if !(total.is_finite() && total > 0.0) {
            return Err(self.degenerate(&format!("posterior total is {total}")));
        }
        self.normalise(total);
        self.steps += 1;
        Ok(())
    }

    fn best_exponent_with_mass(&self) -> Option<i32> {
        let cr = self.params.oversampling;
        let mut best = None;
        for (i, demo) in self.store.demos.iter().enumerate() {
            let cells = self.demo_cells(i);
            for (t, sample) in cells.chunks(cr).enumerate() {
                let l = self.likelihood[demo.first_sample + t];
                if l.mantissa > 0.0 && sample.iter().any(|&p| p > 0.0) {
                    best = best.max(Some(l.exponent));
                }
            }
        }
        best
    }

    fn degenerate(&self, what: &str) -> Error {
        Error::new(
            ErrorKind::Degenerate,
            format!(
                "degenerate posterior at step {}: {what}; the observation matches no \
                 possible state, the state is unchanged",
                self.steps
            ),
        )
    }

    /// p ← p · jump_i · like / total; accumulates p(I = i), p_end and Σ_c p · v per
    /// demonstration (SPEC §7 steps 1–3).
    fn normalise(&mut self, total: f64) {
        let cr = self.params.oversampling;
        let m = self.store.motor_count;
        let mut p_end = 0.0;
        for (i, demo) in self.store.demos.iter().enumerate() {
            let start = self.first_cell[i];
            let cells = &mut self.cells[start..start + demo.samples * cr];
            let like = &self.relative[demo.first_sample..demo.first_sample + demo.samples];
            let motors = self.store.motors(i);
            let command = &mut self.demo_commands[i * m..(i + 1) * m];
            command.fill(0.0);
            let factor = self.jump[i] / total;
            let end_from = demo.samples - self.params.end_steps.min(demo.samples);
            let (mut mass, mut end) = (0.0, 0.0);
            for (t, ((sample, &l), v)) in cells
                .chunks_mut(cr)
                .zip(like)
                .zip(motors.chunks(m))
                .enumerate()
            {
                let scale = l * factor;
                let mut q = 0.0;
                for p in sample.iter_mut() {
                    *p *= scale;
                    q += *p;
                }
                mass += q;
                if t >= end_from {
                    end += q;
                }
                command.iter_mut().zip(v).for_each(|(u, v)| *u += q * v);
            }
            self.mass[i] = mass;
            p_end += end;
        }
        self.p_end = p_end;
    }

    /// Combines per-demonstration Σ p·v into the command (SPEC §7 step 3, `command_mode`).
    fn mix_command(&self, command: &mut [f64]) {
        self.combine_commands(&self.demo_commands, command);
    }

    fn combine_commands(&self, per_demo: &[f64], command: &mut [f64]) {
        let m = self.motor_count();
        command.fill(0.0);
        match self.params.command_mode {
            CommandMode::Mean => {
                for demo in per_demo.chunks(m) {
                    command.iter_mut().zip(demo).for_each(|(u, d)| *u += d);
                }
            }
            CommandMode::MostLikely => {
                let best = argmax(self.mass.iter().copied());
                let mass = self.mass[best];
                if mass > 0.0 {
                    let demo = &per_demo[best * m..(best + 1) * m];
                    command
                        .iter_mut()
                        .zip(demo)
                        .for_each(|(u, d)| *u = d / mass);
                }
            }
        }
    }
}

/// Index of the largest value (the first of equals).
fn argmax(values: impl Iterator<Item = f64>) -> usize {
    let mut best = (0, f64::NEG_INFINITY);
    for (i, v) in values.enumerate() {
        if v > best.1 {
            best = (i, v);
        }
    }
    best.0
}

//! The tracker's API: a replay, its steps and stages (SPEC §7), and what it answers
//! about its state. A step runs the blocks' passes and, between them, combines the
//! demonstrations (SPEC §5, §7 step 1), in demonstration order.

use super::block::{filled, split_blocks, Block};
use super::cost::StepCost;
use super::fault::{Degenerate, Fault, FaultText, StepFault};
use super::kernels::{add_commands, argmax, split_power};
use super::lost::LostDetector;
use super::setup::Setup;
use crate::demonstration::DemoStore;
use crate::error::{Error, ErrorKind, Result};
use crate::jump::transition;
use crate::model::Model;
use crate::observation::pow2_nonpositive;
use crate::params::{CommandMode, Params};
use crate::tally::{tally, Work};
use crate::window::TimeWindow;
use crate::workers::Workers;
use std::sync::Arc;

/// What one [`Replay::step`] reports.
#[derive(Clone, Debug, PartialEq)]
pub struct Step {
    /// U_t, raw motor units, one value per motor channel.
    pub command: Vec<f64>,
    /// p_end > C_fp (SPEC §7 step 2).
    pub finished: bool,
    /// Mass in the last `end_steps` samples of every demonstration.
    pub p_end: f64,
    /// s_t = −ln p(Z_t | Z_1…Z_{t−1}, demonstrations), nats (SPEC §15).
    pub surprise: f64,
    /// The lost detector's state after this step (SPEC §16).
    pub lost: bool,
}

/// The end test of one step, its surprise and the detector's state, without the command.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct StepStatus {
    /// p_end > C_fp.
    pub finished: bool,
    /// End probability p_end.
    pub p_end: f64,
    /// s_t, nats (SPEC §15).
    pub surprise: f64,
    /// The lost detector's state (SPEC §16).
    pub lost: bool,
}

// Made here rather than in `model.rs`, so that the model does not depend on its replay.
impl Model {
    /// A new replay of this model's current demonstrations (fails without
    /// demonstrations, and beyond the model's [`Limits`](crate::Limits):
    /// `max_latent_cells`, `max_step_work`).
    pub fn replay(&self) -> Result<Replay> {
        Replay::new(self)
    }

    /// What a step of a replay made now would cost (the model of `max_step_work`, see
    /// [`StepCost`]); fails on parameters that give no time window.
    pub fn step_cost(&self) -> Result<StepCost> {
        let setup = Setup::new(self, self.store())?;
        Ok(StepCost::of(self.store(), &setup, self.effective_threads()))
    }

    /// The replay's shape, as a refusal names it.
    fn replay_shape(&self, window: usize) -> String {
        format!(
            "{} demonstrations, {} samples, {} sensors, {} motors, oversampling {}, W = {}",
            self.demo_count(),
            self.store().total_samples,
            self.sensor_count(),
            self.motor_count(),
            self.params().oversampling,
            window
        )
    }
}

/// One replay of a model's demonstrations: the tracking state and the buffers a step
/// needs, all allocated here so that [`Replay::step_into`] allocates nothing.
///
/// ```
/// # use btr::{Channel, Demonstration, Model, Params};
/// # let mut model = Model::new(
/// #     vec![Channel::sensor("d", 0.0, 1.0, 0.1), Channel::motor("v", -1.0, 1.0)],
/// #     Params::default())?;
/// # model.add_demo(Demonstration::new(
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
    setup: Arc<Setup>,
    pool: Option<Arc<Workers>>,
    blocks: Vec<Block>,
    /// (block, index in block) of every demonstration.
    locate: Vec<(usize, usize)>,
    /// mass_i = p(I = i).
    mass: Vec<f64>,
    /// (T·mass)_i (SPEC §5).
    transferred: Vec<f64>,
    p_end: f64,
    finished: bool,
    steps: u64,
    reading: Vec<Option<f64>>,
    /// s_t of the last observation (0 before any).
    surprise: f64,
    detector: LostDetector,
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
        let setup = Setup::new(model, &store)?;
        let cr = setup.params.oversampling;
        // Parameters may have changed since the demonstrations were loaded: the caps are
        // checked on what this replay would allocate and compute.
        let limits = model.limits();
        limits.check_replay(store.total_samples, cr)?;
        let threads = model.effective_threads();
        StepCost::of(&store, &setup, threads)
            .check(limits, &model.replay_shape(setup.window.len()))?;
        let pool = if threads > 1 {
            let pool = Workers::new(threads).map_err(|e| {
                Error::invalid(format!(
                    "parameter 'threads' = {threads}: cannot start the worker threads: {e}"
                ))
            })?;
            Some(Arc::new(pool))
        } else {
            None
        };
        let blocks = split_blocks(&store, threads)
            .into_iter()
            .map(|demos| Block::new(&store, demos, &setup.sensors, cr))
            .collect::<Result<Vec<_>>>()?;
        let mut locate = filled(n, (0, 0), "demonstration index")?;
        let places = blocks
            .iter()
            .enumerate()
            .flat_map(|(b, block)| (0..block.demos.len()).map(move |i| (b, i)));
        locate
            .iter_mut()
            .zip(places)
            .for_each(|(slot, place)| *slot = place);
        let mut replay = Replay {
            detector: LostDetector::new(&setup.params),
            surprise: 0.0,
            reading: filled(store.sensor_count, None, "reading")?,
            store,
            setup: Arc::new(setup),
            pool,
            blocks,
            locate,
            mass: filled(n, 0.0, "masses")?,
            transferred: filled(n, 0.0, "masses")?,
            p_end: 0.0,
            finished: false,
            steps: 0,
        };
        replay.reset();
        Ok(replay)
    }

    /// Every latent cell with the same mass, 1 / cells: the state of a replay that has
    /// lost track, where a step costs the most (no cell is 0, none is skipped). For the
    /// benchmarks of the cost model; not part of the stable API.
    #[cfg(any(test, feature = "unstable-internals"))]
    pub fn lose_track(&mut self) {
        let p = 1.0 / self.cell_count() as f64;
        let cr = self.setup.params.oversampling;
        for block in &mut self.blocks {
            block.cells.fill(p);
            for (j, band) in block.band.iter_mut().enumerate() {
                *band = (0, (block.cell_start[j + 1] - block.cell_start[j]) / cr);
            }
        }
        for (i, &(b, j)) in self.locate.iter().enumerate() {
            let block = &self.blocks[b];
            self.mass[i] = p * (block.cell_start[j + 1] - block.cell_start[j]) as f64;
        }
        self.p_end = self.end_test().p_end;
        self.finished = false;
    }

    /// Back to the initial state: 1/N on cell 0 of every demonstration, step count 0,
    /// surprise 0, the lost detector's window empty and the replay tracking.
    pub fn reset(&mut self) {
        let p = 1.0 / self.demo_count() as f64;
        for block in &mut self.blocks {
            block.cells.fill(0.0);
            for i in 0..block.demos.len() {
                block.cells[block.cell_start[i]] = p;
            }
            block.band.fill((0, 1));
        }
        self.mass.fill(p);
        self.steps = 0;
        self.p_end = self.end_test().p_end;
        self.finished = false;
        self.surprise = 0.0;
        self.detector.reset();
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
            surprise: status.surprise,
            lost: status.lost,
        })
    }

    /// [`Replay::step`] writing the command into `command` (length n_m); allocates
    /// nothing when it succeeds (the error, when it fails, holds a message on the heap;
    /// the C ABI's step allocates in neither case).
    pub fn step_into(&mut self, observation: &[f64], command: &mut [f64]) -> Result<StepStatus> {
        self.try_step(observation, command)
            .map_err(|fault| self.fault_error(fault))
    }

    /// [`Replay::step_into`] with the failure as a value that needs no heap to
    /// describe ([`Replay::describe`]): allocates nothing, whether it succeeds or fails.
    pub fn try_step_into(
        &mut self,
        observation: &[f64],
        command: &mut [f64],
    ) -> Result<StepStatus, StepFault> {
        self.try_step(observation, command).map_err(StepFault)
    }

    fn try_step(&mut self, observation: &[f64], command: &mut [f64]) -> Result<StepStatus, Fault> {
        self.check_command(command.len())?;
        self.update(observation, true)?;
        self.mix_command(command);
        self.finished = self.p_end > self.setup.params.end_probability;
        Ok(StepStatus {
            finished: self.finished,
            p_end: self.p_end,
            surprise: self.surprise,
            lost: self.detector.lost(),
        })
    }

    /// Stage 1 alone (SPEC §7 step 1): multiply every cell by jump_i · like_i(c / C_r)
    /// and normalise; the surprise and the lost detector take the observation as a step's
    /// would. On error (bad observation, degenerate posterior) nothing changes.
    pub fn observe(&mut self, observation: &[f64]) -> Result<()> {
        self.update(observation, false)
            .map_err(|fault| self.fault_error(fault))
    }

    /// The error of a failed step.
    fn fault_error(&self, fault: Fault) -> Error {
        Error::new(fault.kind(), self.describe(StepFault(fault)).to_string())
    }

    /// The message of a failed step, formatted without allocating.
    pub fn describe(&self, fault: StepFault) -> impl std::fmt::Display + '_ {
        FaultText {
            fault: fault.0,
            motors: self.motor_count(),
            sensors: &self.setup.sensor_channels,
        }
    }

    /// Stage 2 alone (SPEC §7 step 2) on the current state.
    pub fn end_test(&self) -> StepStatus {
        let params = &self.setup.params;
        let p_end: f64 = (0..self.demo_count())
            .map(|i| {
                let (cells, samples) = (self.demo_cells(i), self.store.demos[i].samples);
                let end = params.end_steps.min(samples) * params.oversampling;
                cells[cells.len() - end..].iter().sum::<f64>()
            })
            .sum::<f64>()
            .min(1.0);
        StepStatus {
            finished: p_end > params.end_probability,
            p_end,
            surprise: self.surprise,
            lost: self.detector.lost(),
        }
    }

    /// Stage 3 alone (SPEC §7 step 3): the command of the current state into `command`.
    pub fn command_into(&self, command: &mut [f64]) -> Result<()> {
        self.check_command(command.len())
            .map_err(|fault| self.fault_error(fault))?;
        let m = self.motor_count();
        let cr = self.setup.params.oversampling;
        let mut per_demo = vec![0.0; self.demo_count() * m];
        for (i, out) in per_demo.chunks_mut(m).enumerate() {
            let motors = self.store.motors(i);
            let q: Vec<f64> = self
                .demo_cells(i)
                .chunks(cr)
                .map(|sample| sample.iter().sum())
                .collect();
            add_commands(&q, motors, m, 0, out);
        }
        self.combine_commands(per_demo.chunks(m), command);
        Ok(())
    }

    /// Stage 4 alone (SPEC §7 step 4, §4): move mass forward in time.
    pub fn predict(&mut self) {
        let setup = &*self.setup;
        let run = |block: &mut Block| block.predict_all(setup);
        match &self.pool {
            Some(pool) => pool.for_each_mut(&mut self.blocks, run),
            None => self.blocks.iter_mut().for_each(run),
        }
    }

    /// p(I = i) for every demonstration, as of the last observation.
    pub fn trajectory_probabilities(&self) -> &[f64] {
        &self.mass
    }

    /// p(τ | I = demo), one value per sample of that demonstration (its C_r cells summed);
    /// all zeros for a demonstration without mass.
    pub fn time_distribution(&self, demo: usize) -> Result<Vec<f64>> {
        let cells = self.cells(demo).ok_or_else(|| {
            Error::invalid(format!(
                "demonstration {demo} does not exist (the replay has {})",
                self.demo_count()
            ))
        })?;
        let mass: f64 = cells.iter().sum();
        let per_sample = cells
            .chunks(self.setup.params.oversampling)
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

    /// L_demo, the number of samples of one demonstration, if it exists.
    pub fn demo_length(&self, demo: usize) -> Option<usize> {
        self.store.demos.get(demo).map(|d| d.samples)
    }

    /// Latent cells a step computes: those of the samples that can hold mass. Every other
    /// cell is exactly 0 and is skipped (mass only moves forward, by at most W − 1 cells a
    /// step, and a zero stays zero whatever the likelihood).
    pub fn live_cells(&self) -> usize {
        let cr = self.setup.params.oversampling;
        let samples: usize = self
            .blocks
            .iter()
            .flat_map(|b| &b.band)
            .map(|(lo, hi)| hi.saturating_sub(*lo))
            .sum();
        samples * cr
    }

    /// Number of latent cells, Σ_i L_i · C_r.
    pub fn cell_count(&self) -> usize {
        self.blocks.iter().map(|b| b.cells.len()).sum()
    }

    /// The most likely demonstration and, in it, the most likely sample.
    pub fn most_likely(&self) -> (usize, usize) {
        let demo = argmax(self.mass.iter().copied());
        let sample = argmax(
            self.demo_cells(demo)
                .chunks(self.setup.params.oversampling)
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

    /// s_t of the last observation, nats (SPEC §15); 0 before any and after a reset.
    pub fn surprise(&self) -> f64 {
        self.surprise
    }

    /// ln p(Z_t | Z_0 … Z_{t−1}) = −s_t: the natural log of the total that the last
    /// observation's update divided the state by (SPEC §7 step 1), the density of that
    /// observation (in normalised sensor units, SPEC §2) under the model given the ones
    /// before; the score's name for the surprise (SPEC §14.2, §15). 0 before the first
    /// step, after a reset and after an observation where no reading weighs. A failed
    /// step leaves it unchanged.
    pub fn log_evidence(&self) -> f64 {
        0.0 - self.surprise
    }

    /// Whether the lost detector finds the replay lost (SPEC §16); always false without
    /// a `lost_threshold`.
    pub fn lost(&self) -> bool {
        self.detector.lost()
    }

    /// The detector's statistic S_t: the mean surprise of the last `lost_window` steps
    /// with readings (fewer before the window fills; 0 before any), nats (SPEC §16).
    pub fn lost_statistic(&self) -> f64 {
        self.detector.statistic()
    }

    /// Whether the detector's window is full, so that it can find the replay lost.
    pub fn lost_window_full(&self) -> bool {
        self.detector.full()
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
        &self.setup.params
    }

    /// The time window in use (SPEC §4).
    pub fn window(&self) -> &TimeWindow {
        &self.setup.window
    }

    /// Bytes of tracking state and step buffers (the demonstrations are shared).
    pub fn state_bytes(&self) -> usize {
        fn held<T>(list: &Vec<T>) -> usize {
            list.capacity() * std::mem::size_of::<T>()
        }
        let blocks: usize = self.blocks.iter().map(Block::bytes).sum();
        blocks
            + held(&self.blocks)
            + held(&self.locate)
            + held(&self.mass)
            + held(&self.transferred)
            + held(&self.reading)
    }

    fn check_command(&self, len: usize) -> Result<(), Fault> {
        if len != self.motor_count() {
            return Err(Fault::Command { len });
        }
        Ok(())
    }

    fn demo_cells(&self, i: usize) -> &[f64] {
        let (b, j) = self.locate[i];
        let block = &self.blocks[b];
        &block.cells[block.cell_start[j]..block.cell_start[j + 1]]
    }

    /// Reads and checks one observation into `self.reading` (clamped, None = missing).
    fn read(&mut self, observation: &[f64]) -> Result<(), Fault> {
        if observation.len() != self.sensor_count() {
            return Err(Fault::Observation {
                len: observation.len(),
            });
        }
        let channels = &self.setup.sensor_channels;
        for (sensor, &value) in observation.iter().enumerate() {
            if value.is_infinite() {
                return Err(Fault::Infinite { sensor, value });
            }
        }
        for ((slot, &z), channel) in self.reading.iter_mut().zip(observation).zip(channels) {
            *slot = (!z.is_nan()).then(|| channel.clamp(z));
        }
        Ok(())
    }

    /// SPEC §7 step 1 (and step 4 when `then_predict`), with the end test and the
    /// per-demonstration commands of steps 2–3 computed in the same pass over the cells.
    fn update(&mut self, observation: &[f64], then_predict: bool) -> Result<(), Fault> {
        self.read(observation)?;
        let setup = &*self.setup;
        let store = &*self.store;
        let reading = &self.reading;
        // Pass 1 (reads the cells): likelihoods and Σ_c p · like per demonstration.
        let observe = |block: &mut Block| block.observe(store, setup, reading);
        match &self.pool {
            Some(pool) => pool.for_each_mut(&mut self.blocks, observe),
            None => self.blocks.iter_mut().for_each(observe),
        }
        // Demonstration i contributes (T·m)_i · Σ_c (p / m_i) · like (SPEC §5, §7.1): its
        // mass after the jump times the expected likelihood under its time distribution.
        // Each term is a scaled number: mantissa · 2^exponent, exponent = reference + k.
        tally(Work::Demo, self.locate.len());
        transition(setup.params.theta_i, &self.mass, &mut self.transferred);
        let term = |i: usize, b: &Block, j: usize| {
            let (m, t) = (self.mass[i], self.transferred[i]);
            let value = if m > 0.0 { t * (b.sum[j] / m) } else { 0.0 };
            let (mantissa, k) = libm::frexp(value);
            (mantissa, b.reference[j] + k as i64)
        };
        let mut top: Option<i64> = None;
        for (i, &(b, j)) in self.locate.iter().enumerate() {
            let (mantissa, e) = term(i, &self.blocks[b], j);
            if mantissa > 0.0 && mantissa.is_finite() {
                top = top.max(Some(e));
            } else if mantissa != 0.0 {
                return Err(self.degenerate(Degenerate::Likelihood { demo: i, mantissa }));
            }
        }
        let Some(top) = top else {
            return Err(self.degenerate(Degenerate::AllZero));
        };
        // Σ of mantissas in [0.5, 1) scaled by 2^(e − top) ≤ 1: between 0.5 and N. A zero
        // term adds nothing: its exponent (that of a demonstration without mass, say) may
        // lie above top, where 2^(e − top) is not a number to multiply by.
        let scaled = |(mantissa, e): (f64, i64)| match mantissa {
            0.0 => 0.0,
            _ => mantissa * pow2_nonpositive(e - top),
        };
        let mut total = 0.0;
        for (i, &(b, j)) in self.locate.iter().enumerate() {
            total += scaled(term(i, &self.blocks[b], j));
        }
        if !(total.is_finite() && total > 0.0) {
            return Err(self.degenerate(Degenerate::Total(total)));
        }
        // Nothing has changed so far; from here on the step succeeds.
        // Cells of demonstration i are multiplied by like · (T·m)_i / (m_i · total) · 2^(ref − top),
        // kept as two factors that cannot overflow.
        let (total_mantissa, total_k) = libm::frexp(total);
        for (i, &(b, j)) in self.locate.iter().enumerate() {
            let target = scaled(term(i, &self.blocks[b], j)) / total;
            let block = &mut self.blocks[b];
            block.target[j] = target;
            let (m, t) = (self.mass[i], self.transferred[i]);
            block.factor[j] = if m > 0.0 && t > 0.0 {
                let ((tm, tk), (mm, mk)) = (libm::frexp(t), libm::frexp(m));
                let d = tk as i64 - mk as i64 - total_k as i64 + block.reference[j] - top;
                split_power(tm / (mm * total_mantissa), d)
            } else {
                (0.0, 1.0)
            };
        }
        // Pass 2 (reads and writes the cells): normalise, sums for steps 2–3, predict.
        let normalise = |block: &mut Block| block.normalise(store, setup, then_predict);
        match &self.pool {
            Some(pool) => pool.for_each_mut(&mut self.blocks, normalise),
            None => self.blocks.iter_mut().for_each(normalise),
        }
        let mut p_end = 0.0;
        for (i, &(b, j)) in self.locate.iter().enumerate() {
            self.mass[i] = self.blocks[b].mass[j];
            p_end += self.blocks[b].end[j];
        }
        self.p_end = p_end.min(1.0); // a probability, also after rounding
        self.steps += 1;
        // SPEC §15: the normaliser is total · 2^top; a step where no reading weighs is a
        // pure time update and carries no evidence: s_t = 0, the detector untouched.
        let weighs = self
            .reading
            .iter()
            .zip(&setup.sensors)
            .any(|(z, sensor)| z.is_some() && sensor.weight != 0.0);
        self.surprise = if weighs {
            -(total.ln() + top as f64 * std::f64::consts::LN_2)
        } else {
            0.0
        };
        if weighs {
            self.detector.update(self.surprise);
        }
        Ok(())
    }

    fn degenerate(&self, why: Degenerate) -> Fault {
        Fault::Degenerate {
            step: self.steps,
            why,
        }
    }

    /// The command of the last observation (SPEC §7 step 3, `command_mode`).
    fn mix_command(&self, command: &mut [f64]) {
        let m = self.motor_count();
        let per_demo = self.blocks.iter().flat_map(|b| b.command.chunks(m));
        self.combine_commands(per_demo, command);
    }

    fn combine_commands<'a>(&self, per_demo: impl Iterator<Item = &'a [f64]>, command: &mut [f64]) {
        self.blend(per_demo, command);
        // A convex combination of recorded commands; rounding must not take it outside.
        let range = self.store.motor_min.iter().zip(&self.store.motor_max);
        for (u, (&lo, &hi)) in command.iter_mut().zip(range) {
            *u = u.clamp(lo, hi);
        }
    }

    fn blend<'a>(&self, mut per_demo: impl Iterator<Item = &'a [f64]>, command: &mut [f64]) {
        command.fill(0.0);
        match self.setup.params.command_mode {
            CommandMode::Mean => {
                tally(Work::Command, self.demo_count() * command.len());
                for demo in per_demo {
                    command.iter_mut().zip(demo).for_each(|(u, d)| *u += d);
                }
            }
            CommandMode::MostLikely => {
                let best = argmax(self.mass.iter().copied());
                let mass = self.mass[best];
                if let Some(demo) = per_demo.nth(best) {
                    if mass > 0.0 {
                        command
                            .iter_mut()
                            .zip(demo)
                            .for_each(|(u, d)| *u = d / mass);
                    }
                }
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::{Channel, Demonstration, Params};

    /// A model whose demonstrations wander over the sensors' ranges, and readings that
    /// follow none of them closely.
    fn wandering(params: Params) -> (Model, Vec<Vec<f64>>) {
        let channels = vec![
            Channel::sensor("a", -1.0, 1.0, 0.1),
            Channel::sensor("b", 0.0, 5.0, 0.4),
            Channel::sensor("c", -2.0, 2.0, 0.05),
            Channel::motor("u", -1.0, 1.0),
        ];
        let mut model = Model::new(channels, params).unwrap();
        for d in 0..5 {
            let rows = 40 + 7 * d;
            let sensors = (0..rows)
                .map(|t| {
                    let x = t as f64 * (0.11 + 0.03 * d as f64);
                    // a repeated value now and then: a degenerate segment
                    let a = if t % 9 == 4 { 0.25 } else { x.sin() };
                    vec![
                        a,
                        2.5 + 2.0 * (0.7 * x).cos(),
                        1.5 * (1.3 * x + d as f64).sin(),
                    ]
                })
                .collect();
            let motors = (0..rows).map(|t| vec![(t as f64 * 0.05).sin()]).collect();
            model.add_demo(Demonstration::new(sensors, motors)).unwrap();
        }
        let readings = (0..90)
            .map(|t| {
                let x = t as f64 * 0.13;
                let b = if t % 11 == 3 {
                    f64::NAN
                } else {
                    2.5 + 2.0 * (0.6 * x).cos()
                };
                vec![(1.1 * x).sin(), b, 1.4 * (1.2 * x).sin()]
            })
            .collect();
        (model, readings)
    }

    #[test]
    fn plain_likelihoods_give_the_bits_of_the_scaled_form() {
        for cauchy in [false, true] {
            let params = Params {
                observation_model: if cauchy {
                    crate::params::ObservationModel::Cauchy
                } else {
                    crate::params::ObservationModel::Gaussian
                },
                ..Params::default()
            };
            let (model, readings) = wandering(params);
            let mut plain = model.replay().unwrap();
            assert!(
                plain.setup.plain.is_some(),
                "default parameters take the plain form"
            );
            let mut scaled = plain.clone();
            let mut setup = (*scaled.setup).clone();
            setup.plain = None;
            scaled.setup = Arc::new(setup);
            // bounds no factor meets: every demonstration falls back to the scaled form
            // after its first sensor, having multiplied part of its likelihoods
            let mut fallback = plain.clone();
            let mut setup = (*fallback.setup).clone();
            setup.plain = Some(vec![(2.0, 1.0); setup.sensors.len()]);
            fallback.setup = Arc::new(setup);
            for (t, obs) in readings.iter().enumerate() {
                let (a, b) = (plain.step(obs).unwrap(), scaled.step(obs).unwrap());
                let c = fallback.step(obs).unwrap();
                assert_eq!(c.p_end.to_bits(), b.p_end.to_bits(), "step {t}");
                assert_eq!(c.command[0].to_bits(), b.command[0].to_bits(), "step {t}");
                assert_eq!(a.p_end.to_bits(), b.p_end.to_bits(), "step {t}");
                assert_eq!(a.command[0].to_bits(), b.command[0].to_bits(), "step {t}");
                for i in 0..plain.demo_count() {
                    let (x, y) = (plain.cells(i).unwrap(), scaled.cells(i).unwrap());
                    assert!(
                        x.iter().zip(y).all(|(x, y)| x.to_bits() == y.to_bits()),
                        "step {t}"
                    );
                    let w = fallback.cells(i).unwrap();
                    assert!(
                        w.iter().zip(y).all(|(w, y)| w.to_bits() == y.to_bits()),
                        "step {t}"
                    );
                }
            }
        }
    }

    #[test]
    fn the_plain_likelihoods_computed_again_stay_within_the_fallback_term() {
        use crate::tally::{take, Work};
        let (model, readings) = wandering(Params::default());
        let cost = model.step_cost().unwrap();
        let term = |name: &str| cost.term(name).unwrap().count;
        let mut replay = model.replay().unwrap();
        // bounds no factor meets: every demonstration falls back after its first sensor
        let mut setup = (*replay.setup).clone();
        setup.plain = Some(vec![(2.0, 1.0); setup.sensors.len()]);
        replay.setup = Arc::new(setup);
        replay.lose_track();
        take();
        replay.step(&[0.1, 2.0, -0.5]).unwrap();
        let got = take();
        assert!(got[Work::Erf as usize] > term("erf"), "the fallback ran");
        assert!(got[Work::Erf as usize] <= term("erf") + term("fallback"));
        assert!(got[Work::Scaled as usize] <= term("fallback"));
        let _ = readings;
    }

    #[test]
    fn prefetching_changes_no_bit_and_only_large_sets_prefetch() {
        // A small set does not prefetch; forced to, on one and two threads, it gives the
        // same bits (the requests read nothing into the state), through bands that grow,
        // shrink and reach the demonstrations' ends.
        for threads in [1, 2] {
            let (model, readings) = wandering(Params {
                threads,
                ..Params::default()
            });
            let mut plain = model.replay().unwrap();
            assert!(!plain.setup.prefetch, "a small set does not prefetch");
            let mut ahead = plain.clone();
            let mut setup = (*ahead.setup).clone();
            setup.prefetch = true;
            ahead.setup = Arc::new(setup);
            for (t, obs) in readings.iter().enumerate() {
                let (a, b) = (plain.step(obs).unwrap(), ahead.step(obs).unwrap());
                assert_eq!(a.p_end.to_bits(), b.p_end.to_bits(), "step {t}");
                assert_eq!(a.command[0].to_bits(), b.command[0].to_bits(), "step {t}");
                for i in 0..plain.demo_count() {
                    let (x, y) = (plain.cells(i).unwrap(), ahead.cells(i).unwrap());
                    assert!(x.iter().zip(y).all(|(x, y)| x.to_bits() == y.to_bits()));
                }
            }
        }
        // 240,000 samples × (1 sensor + 1 motor + 3 cells) × 8 bytes > PREFETCH_ABOVE
        let channels = vec![
            Channel::sensor("a", -1.0, 1.0, 0.1),
            Channel::motor("u", -1.0, 1.0),
        ];
        let mut model = Model::new(channels, Params::default()).unwrap();
        for d in 0..2 {
            let rows = 120_000;
            let sensors = (0..rows)
                .map(|t| vec![(t as f64 * 0.01 + d as f64).sin()])
                .collect();
            let motors = (0..rows).map(|t| vec![(t as f64 * 0.02).cos()]).collect();
            model.add_demo(Demonstration::new(sensors, motors)).unwrap();
        }
        let mut large = model.replay().unwrap();
        assert!(
            large.setup.prefetch,
            "a set above PREFETCH_ABOVE prefetches"
        );
        for t in 0..20 {
            let step = large.step(&[(t as f64 * 0.01).sin()]).unwrap();
            assert!(step.p_end.is_finite() && step.command[0].is_finite());
        }
    }
}

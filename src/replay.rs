//! The tracker (SPEC §3, §7): the posterior p(I = i, τ = c) over every latent cell of
//! every demonstration, updated once per sampling period.
//!
//! The demonstrations are split into a few contiguous *blocks* that own their cells
//! and step buffers, so that the blocks can be updated in parallel without sharing
//! anything; every sum over demonstrations is then taken in demonstration order, so
//! the results do not depend on the number of threads.

use crate::channel::Channel;
use crate::demonstration::DemoStore;
use crate::error::{Error, ErrorKind, Result};
use crate::jump::transition;
use crate::model::Model;
use crate::observation::{pow2_nonpositive, Buffers, SensorModel};
use crate::params::{CommandMode, Params};
use crate::window::TimeWindow;
use crate::workers::Workers;
use std::ops::Range;
use std::sync::Arc;

/// Below this ratio of Σ p·like to the demonstration's mass, its likelihoods are
/// rescaled against the samples that carry mass (see `Block::observe`).
const RESCALE_RATIO: f64 = 1e-270;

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

/// The constants a step needs, shared by every block.
#[derive(Clone, Debug)]
struct Setup {
    params: Params,
    sensor_channels: Vec<Channel>,
    sensors: Vec<SensorModel>,
    window: TimeWindow,
    /// Bounds of every sensor's factor when likelihoods can be multiplied in plain
    /// arithmetic (see [`plain_bounds`]); `None` when they need the scaled form.
    plain: Option<Vec<(f64, f64)>>,
    /// Whether a step asks for the next demonstration's data ahead (see [`PREFETCH_ABOVE`]).
    prefetch: bool,
}

/// Bytes a step may read (recorded values, commands and cells) above which it asks for
/// the next demonstration's data ahead of use. Below, the data stays in the caches
/// between steps and the requests only cost time (2 % of a 120×300×7 step).
const PREFETCH_ABOVE: usize = 8 << 20;

/// Consecutive demonstrations with their cells and step buffers.
#[derive(Clone, Debug)]
struct Block {
    /// Demonstrations of this block (indices into the store).
    demos: Range<usize>,
    /// p(i, c) of these demonstrations, one after the other.
    cells: Vec<f64>,
    /// Start of each demonstration in `cells`, plus the end.
    cell_start: Vec<usize>,
    /// like(t) / 2^reference_i of every sample of these demonstrations.
    relative: Vec<f64>,
    /// Start of each demonstration in `relative`, plus the end.
    sample_start: Vec<usize>,
    /// Samples [lo, hi) of each demonstration outside which every cell is exactly 0
    /// (SPEC §4: mass only moves forward, at most W − 1 cells a step). Zero cells stay
    /// zero whatever the likelihood, so the steps skip them: exact, and most of the
    /// cells of a replay that is tracking well.
    band: Vec<(usize, usize)>,
    /// Degenerate segments of each (demonstration, sensor), flattened.
    degenerate: Vec<u32>,
    degenerate_start: Vec<usize>,
    // Per demonstration, results of the last pass.
    /// Σ_c p · like / 2^reference (the unnormalised mass, scaled).
    sum: Vec<f64>,
    /// The power of two that `sum` and `relative` are relative to.
    reference: Vec<i64>,
    /// Factor applied to the cells of each demonstration (jump / total, scaled).
    factor: Vec<(f64, f64)>,
    /// The mass each demonstration must have after the update.
    target: Vec<f64>,
    /// Σ_c p after normalisation, mass in the end samples, and Σ_c p · v.
    mass: Vec<f64>,
    end: Vec<f64>,
    command: Vec<f64>,
    // Scratch of one demonstration.
    values: Vec<f64>,
    segments: Vec<f64>,
    mantissa: Vec<f64>,
    exponent: Vec<i64>,
    predicted: Vec<f64>,
}

// Made here rather than in `model.rs`, so that the model does not depend on its replay.
impl Model {
    /// A new replay of this model's current demonstrations (fails without
    /// demonstrations, and beyond the model's [`Limits`](crate::Limits):
    /// `max_latent_cells`, `max_step_work`).
    pub fn replay(&self) -> Result<Replay> {
        Replay::new(self)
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
    /// ln of the last observation's normaliser (see [`Replay::log_evidence`]).
    log_evidence: f64,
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
        // Parameters may have changed since the demonstrations were loaded: the caps are
        // checked on what this replay would allocate and compute.
        model
            .limits()
            .check_replay(store.total_samples, params.oversampling, window.len())?;
        let sensor_channels: Vec<Channel> = model.sensor_channels().into_iter().cloned().collect();
        let sensors: Vec<SensorModel> = sensor_channels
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
        let threads = match params.threads {
            0 => std::thread::available_parallelism().map_or(1, |n| n.get()),
            t => t,
        };
        let pool = if threads > 1 {
            let pool = Workers::new(threads)
                .map_err(|e| Error::invalid(format!("parameter 'threads' = {threads}: {e}")))?;
            Some(Arc::new(pool))
        } else {
            None
        };
        let blocks = split_blocks(&store, threads)
            .into_iter()
            .map(|demos| Block::new(&store, demos, &sensors, params.oversampling))
            .collect::<Result<Vec<_>>>()?;
        let mut locate = Vec::with_capacity(n);
        for (b, block) in blocks.iter().enumerate() {
            locate.extend((0..block.demos.len()).map(|i| (b, i)));
        }
        let prefetch = (store.total_samples)
            .saturating_mul(store.sensor_count + store.motor_count + params.oversampling)
            .saturating_mul(std::mem::size_of::<f64>())
            > PREFETCH_ABOVE;
        let mut replay = Replay {
            reading: vec![None; store.sensor_count],
            store,
            setup: Arc::new(Setup {
                params,
                sensor_channels,
                plain: plain_bounds(&sensors),
                sensors,
                window,
                prefetch,
            }),
            pool,
            blocks,
            locate,
            mass: vec![0.0; n],
            transferred: vec![0.0; n],
            p_end: 0.0,
            finished: false,
            steps: 0,
            log_evidence: 0.0,
        };
        replay.reset();
        Ok(replay)
    }

    /// Back to the initial state: 1/N on cell 0 of every demonstration, step count 0.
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
        self.log_evidence = 0.0;
        self.p_end = self.end_test().p_end;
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
        })
    }

    /// Stage 1 alone (SPEC §7 step 1): multiply every cell by jump_i · like_i(c / C_r)
    /// and normalise. On error (bad observation, degenerate posterior) nothing changes.
    pub fn observe(&mut self, observation: &[f64]) -> Result<()> {
        self.update(observation, false)
            .map_err(|fault| self.fault_error(fault))
    }

    /// The error of a failed step.
    pub(crate) fn fault_error(&self, fault: Fault) -> Error {
        Error::new(fault.kind(), self.describe(StepFault(fault)).to_string())
    }

    /// The message of a failed step, formatted without allocating.
    pub fn describe(&self, fault: StepFault) -> impl std::fmt::Display + '_ {
        FaultText {
            fault: fault.0,
            replay: self,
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

    /// ln p(Z_t | Z_0 … Z_{t−1}): the natural log of the total that the last
    /// observation's update divided the state by (SPEC §7 step 1), the density of that
    /// observation (in normalised sensor units, SPEC §2) under the model given the ones
    /// before. 0 before the first step and after an observation with every reading
    /// missing; −ln of it is the step's surprise (SPEC §14.2). A failed step leaves it
    /// unchanged.
    pub fn log_evidence(&self) -> f64 {
        self.log_evidence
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
        &self.setup.params
    }

    /// The time window in use (SPEC §4).
    pub fn window(&self) -> &TimeWindow {
        &self.setup.window
    }

    /// Bytes of tracking state and step buffers (the demonstrations are shared).
    pub fn state_bytes(&self) -> usize {
        let f = std::mem::size_of::<f64>();
        let blocks: usize = self.blocks.iter().map(Block::bytes).sum();
        blocks + (self.mass.len() + self.transferred.len()) * f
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
        // Σ of mantissas in [0.5, 1) scaled by 2^(e − top) ≤ 1: between 0.5 and N.
        let mut total = 0.0;
        for (i, &(b, j)) in self.locate.iter().enumerate() {
            let (mantissa, e) = term(i, &self.blocks[b], j);
            total += mantissa * pow2_nonpositive(e - top);
        }
        if !(total.is_finite() && total > 0.0) {
            return Err(self.degenerate(Degenerate::Total(total)));
        }
        // Nothing has changed so far; from here on the step succeeds.
        // The normaliser of SPEC §7 step 1 is total · 2^top.
        self.log_evidence = total.ln() + top as f64 * std::f64::consts::LN_2;
        // Cells of demonstration i are multiplied by like · (T·m)_i / (m_i · total) · 2^(ref − top),
        // kept as two factors that cannot overflow.
        let (total_mantissa, total_k) = libm::frexp(total);
        for (i, &(b, j)) in self.locate.iter().enumerate() {
            let (mantissa, e) = term(i, &self.blocks[b], j);
            let block = &mut self.blocks[b];
            block.target[j] = mantissa * pow2_nonpositive(e - top) / total;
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

/// `len` copies of `value`, or an error if the memory cannot be had.
fn filled<T: Clone>(len: usize, value: T) -> Result<Vec<T>> {
    let mut out = Vec::new();
    out.try_reserve_exact(len).map_err(|_| {
        Error::invalid(format!(
            "cannot allocate {len} values of {} bytes for the replay's state; lower \
             'oversampling' or use fewer demonstrations",
            std::mem::size_of::<T>()
        ))
    })?;
    out.resize(len, value);
    Ok(out)
}

/// Why a step failed, as plain values: describing it ([`Replay::describe`]) needs no
/// heap, so that a failed step can report itself without allocating.
#[derive(Clone, Copy, Debug, PartialEq)]
pub(crate) enum Fault {
    /// The command buffer has room for `len` values, not n_m.
    Command { len: usize },
    /// The observation has `len` values, not n_s.
    Observation { len: usize },
    /// Observation `sensor` is ±∞.
    Infinite { sensor: usize, value: f64 },
    /// The posterior cannot be normalised at step `step`.
    Degenerate { step: u64, why: Degenerate },
}

/// A failed [`Replay::try_step_into`]: its [`ErrorKind`], and its message through
/// [`Replay::describe`], both without the heap.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct StepFault(Fault);

impl StepFault {
    /// The kind of error.
    pub fn kind(self) -> ErrorKind {
        self.0.kind()
    }
}

/// What made the posterior degenerate.
#[derive(Clone, Copy, Debug, PartialEq)]
pub(crate) enum Degenerate {
    Likelihood { demo: usize, mantissa: f64 },
    AllZero,
    Total(f64),
}

impl Fault {
    pub(crate) fn kind(self) -> ErrorKind {
        match self {
            Fault::Command { .. } | Fault::Observation { .. } => ErrorKind::SizeMismatch,
            Fault::Infinite { .. } => ErrorKind::InvalidArgument,
            Fault::Degenerate { .. } => ErrorKind::Degenerate,
        }
    }
}

struct FaultText<'a> {
    fault: Fault,
    replay: &'a Replay,
}

impl std::fmt::Display for FaultText<'_> {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        let replay = self.replay;
        match self.fault {
            Fault::Command { len } => write!(
                f,
                "command has room for {len} values, the model has {} motor channels",
                replay.motor_count()
            ),
            Fault::Observation { len } => write!(
                f,
                "observation has {len} values, the model has {} sensor channels",
                replay.sensor_count()
            ),
            Fault::Infinite { sensor, value } => write!(
                f,
                "observation[{sensor}] (sensor '{}') is {value}; use NaN for a missing reading",
                replay.setup.sensor_channels[sensor].name
            ),
            Fault::Degenerate { step, why } => {
                write!(f, "degenerate posterior at step {step}: ")?;
                match why {
                    Degenerate::Likelihood { demo, mantissa } => {
                        write!(f, "demonstration {demo} has likelihood {mantissa:?}")?
                    }
                    Degenerate::AllZero => f.write_str("every state has likelihood 0")?,
                    Degenerate::Total(total) => write!(f, "posterior total is {total:?}")?,
                }
                f.write_str("; the observation matches no possible state, the state is unchanged")
            }
        }
    }
}

/// Splits the demonstrations into contiguous blocks of about equal size: one block for
/// one thread, four per thread otherwise (so uneven blocks still share out well).
fn split_blocks(store: &DemoStore, threads: usize) -> Vec<Range<usize>> {
    let n = store.demos.len();
    let count = if threads <= 1 {
        1
    } else {
        (threads * 16).min(n)
    };
    let total = store.total_samples.max(1);
    let mut blocks = Vec::with_capacity(count);
    let mut start = 0;
    let mut samples = 0;
    for (i, demo) in store.demos.iter().enumerate() {
        samples += demo.samples;
        let target = total * (blocks.len() + 1) / count;
        if (samples >= target && blocks.len() + 1 < count) || i + 1 == n {
            blocks.push(start..i + 1);
            start = i + 1;
        }
    }
    blocks
}

impl Block {
    /// The block of `demos`; an allocation that fails is an error, not an abort.
    fn new(
        store: &DemoStore,
        demos: Range<usize>,
        sensors: &[SensorModel],
        cr: usize,
    ) -> Result<Block> {
        let count = demos.len();
        let mut cell_start = vec![0];
        let mut sample_start = vec![0];
        let mut degenerate = Vec::new();
        let mut degenerate_start = vec![0];
        let mut longest = 0;
        for i in demos.clone() {
            let samples = store.demos[i].samples;
            longest = longest.max(samples);
            cell_start.push(cell_start.last().unwrap() + samples * cr);
            sample_start.push(sample_start.last().unwrap() + samples);
            for (k, sensor) in sensors.iter().enumerate() {
                degenerate.extend(sensor.degenerate_segments(store.sensor(i, k)));
                degenerate_start.push(degenerate.len());
            }
        }
        let m = store.motor_count;
        let (cells, samples) = (*cell_start.last().unwrap(), *sample_start.last().unwrap());
        Ok(Block {
            cells: filled(cells, 0.0)?,
            relative: filled(samples, 0.0)?,
            cell_start,
            sample_start,
            band: vec![(0, 1); count],
            degenerate,
            degenerate_start,
            sum: vec![0.0; count],
            reference: vec![0; count],
            factor: vec![(0.0, 1.0); count],
            target: vec![0.0; count],
            mass: vec![0.0; count],
            end: vec![0.0; count],
            command: vec![0.0; count * m],
            values: vec![0.0; longest],
            segments: vec![0.0; longest],
            mantissa: vec![0.0; longest],
            exponent: vec![0; longest],
            predicted: filled(longest.saturating_mul(cr), 0.0)?,
            demos,
        })
    }

    fn bytes(&self) -> usize {
        let f = std::mem::size_of::<f64>();
        (self.cells.len() + self.relative.len() + self.values.len() + self.segments.len()) * f
            + (self.mantissa.len() + self.exponent.len() + self.predicted.len()) * f
            + (self.sum.len() * 8 + self.command.len()) * f
            + self.degenerate.len() * 4
    }

    /// Pass 1 for every demonstration of the block: like_i(t) (SPEC §6) relative to a
    /// power of two into `relative`, and Σ_c p(i, c) · like_i(c / C_r) into `sum`.
    fn observe(&mut self, store: &DemoStore, setup: &Setup, reading: &[Option<f64>]) {
        #[inline(always)]
        fn run<const FUSED: bool>(
            b: &mut Block,
            store: &DemoStore,
            setup: &Setup,
            reading: &[Option<f64>],
        ) {
            b.observe_with::<FUSED>(store, setup, reading)
        }
        crate::special::with_simd!(run;
            b: &mut Block = self,
            store: &DemoStore = store,
            setup: &Setup = setup,
            reading: &[Option<f64>] = reading)
    }

    #[inline(always)]
    fn observe_with<const FUSED: bool>(
        &mut self,
        store: &DemoStore,
        setup: &Setup,
        reading: &[Option<f64>],
    ) {
        let cr = setup.params.oversampling;
        for j in 0..self.demos.len() {
            let i = self.demos.start + j;
            if setup.prefetch && j + 1 < self.demos.len() {
                self.prefetch(store, j + 1, cr);
            }
            let (lo, hi) = self.band[j];
            if lo >= hi {
                (self.sum[j], self.reference[j]) = (0.0, 0); // no mass: nothing to weigh
                continue;
            }
            // like(t) for t in the band; the samples on either side bound its segments.
            let samples = store.demos[i].samples;
            let (from, to) = (lo.saturating_sub(1), (hi + 1).min(samples));
            if let Some(bounds) = &setup.plain {
                if self.observe_plain::<FUSED>(j, store, setup, reading, bounds) {
                    continue;
                }
            }
            let (mantissa, exponent) = (
                &mut self.mantissa[..to - from],
                &mut self.exponent[..to - from],
            );
            mantissa.fill(1.0);
            exponent.fill(0);
            let degenerate = (&self.degenerate[..], &self.degenerate_start[..]);
            for (_, sensor, z, recorded, degenerate) in
                observed_sensors(setup, store, reading, degenerate, (i, j), (from, to))
            {
                let buffers = Buffers {
                    factors: &mut self.values,
                    segments: &mut self.segments,
                    mantissa,
                    exponent,
                };
                sensor.multiply_with::<FUSED>(recorded, z, degenerate, from, buffers);
            }
            let (mantissa, exponent) = (
                &mantissa[lo - from..hi - from],
                &exponent[lo - from..hi - from],
            );
            let start = self.cell_start[j];
            let cells = &self.cells[start + lo * cr..start + hi * cr];
            let start = self.sample_start[j];
            let relative = &mut self.relative[start + lo..start + hi];
            // Relative to the likeliest sample: it gets a value in [1, 2).
            let best = max_exponent_of_all(mantissa, exponent);
            let (mut sum, mass) = scale_and_sum(mantissa, exponent, best, relative, cells, cr);
            // (as a ratio: RESCALE_RATIO · mass underflows to 0 for a tiny mass)
            if mass > 0.0 && sum / mass < RESCALE_RATIO {
                // The likeliest samples carry no mass: scale against those that do.
                let with_mass = |t: usize| cells[t * cr..(t + 1) * cr].iter().any(|&p| p > 0.0);
                let best = max_exponent(mantissa, exponent, with_mass);
                sum = scale_and_sum(mantissa, exponent, best, relative, cells, cr).0;
                self.reference[j] = best;
            } else {
                self.reference[j] = best;
            }
            self.sum[j] = sum;
        }
    }

    /// Asks for the start of the data that observing demonstration `j` reads (each
    /// sensor's recorded values in its band, and its cells), so that the memory's
    /// latency is not paid at the start of every run: large sets do not fit in cache.
    #[inline(always)]
    fn prefetch(&self, store: &DemoStore, j: usize, cr: usize) {
        let (lo, hi) = self.band[j];
        if lo >= hi {
            return;
        }
        let i = self.demos.start + j;
        let (from, to) = (lo.saturating_sub(1), (hi + 1).min(store.demos[i].samples));
        for k in 0..store.sensor_count {
            let run = &store.sensor(i, k)[from..to];
            // every 64-byte line of the run
            (0..run.len())
                .step_by(8)
                .for_each(|t| prefetch_line(&run[t]));
        }
        let cells = &self.cells[self.cell_start[j] + lo * cr..self.cell_start[j] + hi * cr];
        (0..cells.len())
            .step_by(8)
            .for_each(|c| prefetch_line(&cells[c]));
    }

    /// Asks for what weighing demonstration `j` reads: its cells (with the cells the
    /// prediction can reach), likelihoods and recorded commands in its band.
    #[inline(always)]
    fn prefetch_weighing(&self, store: &DemoStore, j: usize, cr: usize) {
        let (lo, hi) = self.band[j];
        if lo >= hi {
            return;
        }
        let i = self.demos.start + j;
        let m = store.motor_count;
        let cells = &self.cells[self.cell_start[j] + lo * cr..self.cell_start[j + 1]];
        let cells = &cells[..cells.len().min((hi - lo) * cr + 8)];
        let relative = &self.relative[self.sample_start[j] + lo..self.sample_start[j] + hi];
        let motors = &store.motors(i)[lo * m..hi * m];
        for run in [cells, relative, motors] {
            (0..run.len())
                .step_by(8)
                .for_each(|t| prefetch_line(&run[t]));
        }
    }

    /// [`Block::observe_with`] for demonstration `j` of the block with likelihoods in
    /// plain arithmetic (every factor within `bounds`, so every product is a normal
    /// number); the same results as the scaled form. Returns false, having changed
    /// nothing that the scaled form does not overwrite, if a factor fell outside.
    #[inline(always)]
    fn observe_plain<const FUSED: bool>(
        &mut self,
        j: usize,
        store: &DemoStore,
        setup: &Setup,
        reading: &[Option<f64>],
        bounds: &[(f64, f64)],
    ) -> bool {
        let cr = setup.params.oversampling;
        let i = self.demos.start + j;
        let (lo, hi) = self.band[j];
        let samples = store.demos[i].samples;
        let (from, to) = (lo.saturating_sub(1), (hi + 1).min(samples));
        let like = &mut self.mantissa[..to - from];
        like.fill(1.0);
        let degenerate = (&self.degenerate[..], &self.degenerate_start[..]);
        for (k, sensor, z, recorded, degenerate) in
            observed_sensors(setup, store, reading, degenerate, (i, j), (from, to))
        {
            let inside = sensor.multiply_plain::<FUSED>(
                recorded,
                z,
                degenerate,
                from,
                bounds[k],
                &mut self.values,
                &mut self.segments,
                like,
            );
            if !inside {
                return false;
            }
        }
        let like = &like[lo - from..hi - from];
        let start = self.cell_start[j];
        let cells = &self.cells[start + lo * cr..start + hi * cr];
        let start = self.sample_start[j];
        let relative = &mut self.relative[start + lo..start + hi];
        // Relative to the likeliest sample: it gets a value in [1, 2).
        let best = exponent_of_largest_of_all(like);
        let (mut sum, mass) = scale_and_sum_plain(like, best, relative, cells, cr);
        let mut reference = best;
        if mass > 0.0 && sum / mass < RESCALE_RATIO {
            // The likeliest samples carry no mass: scale against those that do.
            let with_mass = |t: usize| cells[t * cr..(t + 1) * cr].iter().any(|&p| p > 0.0);
            reference = exponent_of_largest(like, with_mass);
            sum = scale_and_sum_plain(like, reference, relative, cells, cr).0;
        }
        self.reference[j] = reference;
        self.sum[j] = sum;
        true
    }

    /// Pass 2: p ← p · like · factor for every cell; mass, end mass and Σ p·v per
    /// demonstration (SPEC §7 steps 1–3); then the prediction (step 4) if asked.
    fn normalise(&mut self, store: &DemoStore, setup: &Setup, then_predict: bool) {
        // FUSED is unused here: the pass has no multiply-adds to fuse, only wider vectors.
        #[inline(always)]
        fn run<const FUSED: bool>(
            b: &mut Block,
            store: &DemoStore,
            setup: &Setup,
            then_predict: bool,
        ) {
            b.normalise_with(store, setup, then_predict)
        }
        crate::special::with_simd!(run;
            b: &mut Block = self,
            store: &DemoStore = store,
            setup: &Setup = setup,
            then_predict: bool = then_predict)
    }

    #[inline(always)]
    fn normalise_with(&mut self, store: &DemoStore, setup: &Setup, then_predict: bool) {
        let params = &setup.params;
        let cr = params.oversampling;
        let m = store.motor_count;
        for j in 0..self.demos.len() {
            if setup.prefetch && j + 1 < self.demos.len() {
                self.prefetch_weighing(store, j + 1, cr);
            }
            let i = self.demos.start + j;
            let samples = store.demos[i].samples;
            let command = &mut self.command[j * m..(j + 1) * m];
            command.fill(0.0);
            let (lo, hi) = self.band[j];
            let all = &mut self.cells[self.cell_start[j]..self.cell_start[j + 1]];
            let cells = &mut all[lo * cr..hi * cr];
            let relative = &self.relative[self.sample_start[j] + lo..self.sample_start[j] + hi];
            let (first, second) = self.factor[j];
            let end_from = samples - params.end_steps.min(samples);
            // q_t, the mass of each sample after the update
            let q = &mut self.values[..hi - lo];
            match cr {
                // the common oversamplings with a known count of cells per sample
                1 => weigh_cells(cells, relative, first, second, 1, q),
                2 => weigh_cells(cells, relative, first, second, 2, q),
                3 => weigh_cells(cells, relative, first, second, 3, q),
                4 => weigh_cells(cells, relative, first, second, 4, q),
                _ => weigh_cells(cells, relative, first, second, cr, q),
            }
            let mut mass = sum4(q);
            let mut end = sum4(&q[end_from.clamp(lo, hi) - lo..]);
            add_commands(q, &store.motors(i)[lo * m..hi * m], m, lo, command);
            // The band shrinks to the samples that still have mass.
            let lowest = q
                .iter()
                .position(|&q| q > 0.0)
                .map_or(usize::MAX, |t| lo + t);
            let highest = q.iter().rposition(|&q| q > 0.0).map_or(0, |t| lo + t + 1);
            let target = self.target[j];
            if (mass - target).abs() > 1e-13 * target && mass > 0.0 {
                // Cells that were subnormal carry few significant bits: their scaled sum can
                // miss the mass they must have by more than rounding. Rescale (rare).
                let fix = target / mass;
                cells.iter_mut().for_each(|p| *p *= fix);
                command.iter_mut().for_each(|u| *u *= fix);
                (mass, end) = (target, end * fix);
            }
            self.mass[j] = mass;
            self.end[j] = end;
            self.band[j] = if lowest < highest {
                (lowest, highest)
            } else {
                (0, 0)
            };
            if then_predict {
                predict_band(
                    &setup.window,
                    all,
                    &mut self.band[j],
                    &mut self.predicted,
                    cr,
                );
            }
        }
    }

    fn predict_all(&mut self, setup: &Setup) {
        let cr = setup.params.oversampling;
        for j in 0..self.demos.len() {
            let cells = &mut self.cells[self.cell_start[j]..self.cell_start[j + 1]];
            predict_band(
                &setup.window,
                cells,
                &mut self.band[j],
                &mut self.predicted,
                cr,
            );
        }
    }
}

/// SPEC §4 on the cells of one demonstration whose mass lies in the samples `band`,
/// which then grows by the W − 1 cells the mass can move.
fn predict_band(
    window: &TimeWindow,
    cells: &mut [f64],
    band: &mut (usize, usize),
    scratch: &mut [f64],
    cr: usize,
) {
    let (lo, hi) = *band;
    if lo >= hi {
        return;
    }
    // No mass reaches beyond cell hi·C_r − 1 + (W − 1): predicting on the cells up to
    // there (or to the end, where mass piles up) is predicting on all of them.
    let to = (hi * cr + window.len() - 1).min(cells.len());
    window.predict(&mut cells[lo * cr..to], scratch);
    band.1 = to.div_ceil(cr);
}

/// mantissa · 2^d as two factors whose product is the value and neither of which
/// overflows (for |mantissa| < 4 and d up to 2046).
fn split_power(mantissa: f64, d: i64) -> (f64, f64) {
    if d <= 0 {
        (mantissa * pow2_nonpositive(d), 1.0)
    } else {
        let up = |k: i64| 1.0 / pow2_nonpositive(-k);
        let first = d.min(1000);
        (mantissa * up(first), up((d - first).min(1023)))
    }
}

/// [`max_exponent`] of every sample, as one vector loop.
fn max_exponent_of_all(mantissa: &[f64], exponent: &[i64]) -> i64 {
    let best = mantissa
        .iter()
        .zip(exponent)
        .fold(i64::MIN, |best, (&m, &e)| {
            best.max(if m > 0.0 { e } else { i64::MIN })
        });
    if best == i64::MIN {
        0
    } else {
        best
    }
}

/// The largest exponent among non-zero likelihoods of the samples `keep` accepts.
fn max_exponent(mantissa: &[f64], exponent: &[i64], keep: impl Fn(usize) -> bool) -> i64 {
    let mut best = i64::MIN;
    for (t, (&m, &e)) in mantissa.iter().zip(exponent).enumerate() {
        if m > 0.0 && e > best && keep(t) {
            best = e;
        }
    }
    if best == i64::MIN {
        0
    } else {
        best
    }
}

/// relative[t] = mantissa[t] · 2^(exponent[t] − reference); returns Σ_c p · relative
/// and Σ_c p, summed in one pass over the cells.
fn scale_and_sum(
    mantissa: &[f64],
    exponent: &[i64],
    reference: i64,
    relative: &mut [f64],
    cells: &[f64],
    cr: usize,
) -> (f64, f64) {
    for ((r, &m), &e) in relative.iter_mut().zip(mantissa).zip(exponent) {
        *r = m * pow2_nonpositive((e - reference).min(0));
    }
    weighted_sums(relative, cells, cr)
}

/// (Σ_t relative[t] · q_t, Σ_t q_t) with q_t the sum of sample t's `cr` cells, in four
/// interleaved partial sums (so the additions do not wait on one another), combined in
/// a fixed order.
#[inline(always)]
fn weighted_sums(relative: &[f64], cells: &[f64], cr: usize) -> (f64, f64) {
    #[inline(always)]
    fn sums(relative: &[f64], cells: &[f64], cr: usize) -> (f64, f64) {
        let (mut sum, mut mass) = ([0.0; 4], [0.0; 4]);
        let mut fours = relative.chunks_exact(4).zip(cells.chunks_exact(4 * cr));
        for (r, c) in &mut fours {
            for l in 0..4 {
                let q: f64 = c[l * cr..(l + 1) * cr].iter().sum();
                sum[l] += r[l] * q;
                mass[l] += q;
            }
        }
        let done = relative.len() / 4 * 4;
        for (&r, sample) in relative[done..]
            .iter()
            .zip(cells[done * cr..].chunks_exact(cr))
        {
            let q: f64 = sample.iter().sum();
            sum[0] += r * q;
            mass[0] += q;
        }
        let total = |v: [f64; 4]| (v[0] + v[1]) + (v[2] + v[3]);
        (total(sum), total(mass))
    }
    match cr {
        1 => sums(relative, cells, 1),
        2 => sums(relative, cells, 2),
        3 => sums(relative, cells, 3),
        4 => sums(relative, cells, 4),
        _ => sums(relative, cells, cr),
    }
}

/// out[u] += Σ_t q_t · v_t[u] (SPEC §7 step 3) over the samples `first ..` of `q`,
/// whose motor rows are `motors` (m values each): four samples at a time, in groups
/// aligned on multiples of four, samples outside the range counting as 0. Any range
/// that covers every sample with mass therefore gives the same bits (the fused step and
/// [`Replay::command_into`] agree exactly).
fn add_commands(q: &[f64], motors: &[f64], m: usize, first: usize, out: &mut [f64]) {
    let n = q.len();
    // samples before the first multiple of four: the end of a group
    let head = ((4 - first % 4) % 4).min(n);
    if head > 0 {
        add_partial_group(&q[..head], &motors[..head * m], m, first % 4, out);
    }
    let body = (n - head) / 4 * 4;
    let (q_body, v_body) = (&q[head..head + body], &motors[head * m..(head + body) * m]);
    for (q, v) in q_body.chunks_exact(4).zip(v_body.chunks_exact(4 * m)) {
        for (u, o) in out.iter_mut().enumerate() {
            *o += (q[0] * v[u] + q[1] * v[m + u]) + (q[2] * v[2 * m + u] + q[3] * v[3 * m + u]);
        }
    }
    if head + body < n {
        add_partial_group(&q[head + body..], &motors[(head + body) * m..], m, 0, out);
    }
}

/// [`add_commands`] for the samples of one group of four that lie in the range: they
/// are its lanes `lane ..`, the others count as 0.
fn add_partial_group(q: &[f64], motors: &[f64], m: usize, lane: usize, out: &mut [f64]) {
    let term = |l: usize, u: usize| {
        if (lane..lane + q.len()).contains(&l) {
            q[l - lane] * motors[(l - lane) * m + u]
        } else {
            0.0
        }
    };
    for (u, o) in out.iter_mut().enumerate() {
        *o += (term(0, u) + term(1, u)) + (term(2, u) + term(3, u));
    }
}

/// Σ of `values` in four interleaved partial sums, combined in a fixed order.
#[inline(always)]
fn sum4(values: &[f64]) -> f64 {
    let mut s = [0.0; 4];
    let mut fours = values.chunks_exact(4);
    for v in &mut fours {
        for l in 0..4 {
            s[l] += v[l];
        }
    }
    for &v in fours.remainder() {
        s[0] += v;
    }
    (s[0] + s[1]) + (s[2] + s[3])
}

/// Per-sensor factor bounds if the likelihood, a product of one factor per sensor with
/// a reading, stays within [2^−1000, 2^1000] whatever the readings (and weights are 0
/// or 1): then it is multiplied in plain arithmetic, with the same bits as the scaled
/// form (scaling by a power of two is exact).
fn plain_bounds(sensors: &[SensorModel]) -> Option<Vec<(f64, f64)>> {
    let used = sensors.iter().filter(|s| s.weight != 0.0);
    if used.clone().any(|s| s.weight != 1.0) {
        return None;
    }
    let bounds: Vec<(f64, f64)> = sensors.iter().map(SensorModel::factor_bounds).collect();
    let (mut ln_lo, mut ln_hi) = (0.0, 0.0);
    for (sensor, &(lo, hi)) in sensors.iter().zip(&bounds) {
        if sensor.weight != 0.0 {
            // any subset of the sensors may have a reading
            ln_lo += lo.min(1.0).ln();
            ln_hi += hi.max(1.0).ln();
        }
    }
    // each factor within the range the scaled form multiplies directly, too
    let direct = bounds.iter().all(|&(lo, hi)| lo >= 1e-300 && hi <= 1e300);
    let limit = 1000.0 * std::f64::consts::LN_2;
    (direct && ln_lo > -limit && ln_hi < limit).then_some(bounds)
}

/// [`exponent_of_largest`] of every sample: four running maxima (one vector), so that
/// the comparisons do not wait on one another; the maximum is exact, whatever the order.
fn exponent_of_largest_of_all(like: &[f64]) -> i64 {
    let mut largest = [0.0f64; 4];
    let mut fours = like.chunks_exact(4);
    for l in &mut fours {
        for (m, &l) in largest.iter_mut().zip(l) {
            *m = if l > *m { l } else { *m };
        }
    }
    for (m, &l) in largest.iter_mut().zip(fours.remainder()) {
        *m = if l > *m { l } else { *m };
    }
    exponent_of_largest(&largest, |_| true)
}

/// The power of two of the largest of the positive normal values `like[t]` whose
/// sample `keep` accepts (0 if it accepts none).
fn exponent_of_largest(like: &[f64], keep: impl Fn(usize) -> bool) -> i64 {
    let mut largest = 0.0;
    for (t, &l) in like.iter().enumerate() {
        if l > largest && keep(t) {
            largest = l;
        }
    }
    if largest > 0.0 {
        ((largest.to_bits() >> 52) & 0x7ff) as i64 - 1023
    } else {
        0
    }
}

/// relative[t] = like[t] · 2^(−reference) (one rounding, as in [`scale_and_sum`]);
/// returns Σ_c p · relative and Σ_c p.
fn scale_and_sum_plain(
    like: &[f64],
    reference: i64,
    relative: &mut [f64],
    cells: &[f64],
    cr: usize,
) -> (f64, f64) {
    // |reference| ≤ 1000: 2^(−reference) is a normal number
    let scale = f64::from_bits(((1023 - reference) as u64) << 52);
    for (r, &l) in relative.iter_mut().zip(like) {
        *r = l * scale;
    }
    weighted_sums(relative, cells, cr)
}

/// p ← p · (like · first) · second for every cell of the samples of `cells` (`cr` cells
/// each), and q_t = Σ of the sample's cells after, into `q`. Inlined with a constant `cr`
/// where the caller has one, so the cells of a sample are one unrolled step.
#[inline(always)]
fn weigh_cells(
    cells: &mut [f64],
    relative: &[f64],
    first: f64,
    second: f64,
    cr: usize,
    q: &mut [f64],
) {
    for ((sample, &like), q) in cells.chunks_exact_mut(cr).zip(relative).zip(q) {
        let scale = like * first;
        let mut sum = 0.0;
        for p in sample.iter_mut() {
            *p = *p * scale * second;
            sum += *p;
        }
        *q = sum;
    }
}

/// The degenerate segments t → t + 1 of (demonstration, sensor) `d` of a block that lie
/// inside the run of samples `from..to` (from ≤ t and t + 1 < to).
/// The sensors that weigh on the likelihood of samples `from..to` of demonstration `i`
/// (the block's `j`-th): each one's index, model, live reading, recorded values in the run and
/// degenerate segments in it (`degenerate` and its per-sensor starts). A missing reading
/// or a weight of 0 contributes no factor, so those sensors are left out.
fn observed_sensors<'a>(
    setup: &'a Setup,
    store: &'a DemoStore,
    reading: &'a [Option<f64>],
    (degenerate, starts): (&'a [u32], &'a [usize]),
    (i, j): (usize, usize),
    (from, to): (usize, usize),
) -> impl Iterator<Item = (usize, &'a SensorModel, f64, &'a [f64], &'a [u32])> + 'a {
    let ns = setup.sensors.len();
    setup
        .sensors
        .iter()
        .enumerate()
        .filter_map(move |(k, sensor)| {
            let z = reading[k].filter(|_| sensor.weight != 0.0)?;
            let recorded = &store.sensor(i, k)[from..to];
            let degenerate = degenerate_in(degenerate, starts, j * ns + k, from, to);
            Some((k, sensor, z, recorded, degenerate))
        })
}

fn degenerate_in<'a>(
    degenerate: &'a [u32],
    start: &[usize],
    d: usize,
    from: usize,
    to: usize,
) -> &'a [u32] {
    let all = &degenerate[start[d]..start[d + 1]];
    let a = all.partition_point(|&t| (t as usize) < from);
    let b = all.partition_point(|&t| (t as usize) + 1 < to);
    &all[a..b]
}

/// Asks the processor to bring the 64-byte line holding `value` into cache (a hint: it
/// reads nothing and cannot fault; nothing on other processors).
#[inline(always)]
fn prefetch_line(value: &f64) {
    #[cfg(target_arch = "x86_64")]
    // SAFETY: `_mm_prefetch` is SSE, in every x86-64 processor; a prefetch has no effect
    // on memory or on the program's results.
    unsafe {
        use std::arch::x86_64::{_mm_prefetch, _MM_HINT_T0};
        _mm_prefetch::<_MM_HINT_T0>((value as *const f64).cast());
    }
    #[cfg(not(target_arch = "x86_64"))]
    let _ = value;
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

    #[test]
    fn parameters_that_can_leave_the_range_of_f64_take_the_scaled_form() {
        let sensor = |alpha: f64, epsilon: f64, weight: f64| SensorModel {
            model: crate::params::ObservationModel::Gaussian,
            sigma: 0.1,
            scale: 1.0,
            alpha,
            epsilon,
            range: 2.0,
            weight,
        };
        assert!(plain_bounds(&vec![sensor(0.01, 1e-150, 1.0); 8]).is_some());
        assert!(plain_bounds(&[sensor(0.01, 1e-150, 0.0), sensor(0.01, 1e-150, 1.0)]).is_some());
        // α = 0: a factor can be as small as ε
        assert!(plain_bounds(&vec![sensor(0.0, 1e-150, 1.0); 3]).is_none());
        // a weight other than 0 or 1
        assert!(plain_bounds(&[sensor(0.01, 1e-150, 0.5)]).is_none());
        // many sensors whose smallest factors multiply below 2^−1000
        assert!(plain_bounds(&vec![sensor(1e-30, 0.0, 1.0); 12]).is_none());
    }
}

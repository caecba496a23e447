//! Leave-one-out replays (SPEC §14.1): for each demonstration d, a model of the other
//! demonstrations replays d's recorded sensor rows in order, open loop, and every step
//! is shown to a [`FoldVisitor`] beside what d recorded. The tuner's score
//! ([`crate::tune`]) is made from these steps; so can any per-step statistic of how
//! well the others explain a demonstration (the surprise −ln p(Z_t | Z_<t), say).
//!
//! The folds are independent: they run on `threads` threads, each fold on one of them
//! from start to end, and the visitors come back in demonstration order, so what they
//! hold does not depend on the thread count.
//!
//! ```
//! use btr::leave_one_out::{FoldVisitor, HeldOutStep, LeaveOneOut};
//! use btr::{Channel, Demonstration, Model, Params};
//! let mut model = Model::new(
//!     vec![Channel::sensor("d", 0.0, 1.0, 0.1), Channel::motor("v", 0.0, 1.0)],
//!     Params::default(),
//! )?;
//! for speed in [1.0, 0.9, 1.1] {
//!     let rows: Vec<f64> = (0..20).map(|t| (t as f64 * 0.05 * speed).min(1.0)).collect();
//!     model.add_demo(Demonstration::new(
//!         rows.iter().map(|&x| vec![x]).collect(),
//!         rows.iter().map(|&x| vec![1.0 - x]).collect(),
//!     ))?;
//! }
//! /// The largest command error of a fold.
//! #[derive(Default)]
//! struct Worst(f64);
//! impl FoldVisitor for Worst {
//!     fn step(&mut self, step: &HeldOutStep<'_>) {
//!         self.0 = self.0.max((step.command[0] - step.recorded[0]).abs());
//!     }
//! }
//! let folds = LeaveOneOut::new(&model)?;
//! let worst = folds.run(model.params(), &model.sigmas(), 2, |_| Worst::default())?;
//! assert_eq!(worst.len(), 3);
//! assert!(worst.iter().all(|w| w.0 < 0.5));
//! # Ok::<(), btr::Error>(())
//! ```

use crate::error::{Error, ErrorKind, Result};
use crate::model::Model;
use crate::params::Params;
use crate::replay::Replay;
use std::sync::atomic::{AtomicBool, AtomicUsize, Ordering};
use std::sync::Mutex;
use std::time::Instant;

/// One step of a held-out replay, after the replay has taken it.
#[derive(Clone, Copy, Debug)]
pub struct HeldOutStep<'a> {
    /// d, the held-out demonstration (its index in the whole model).
    pub demo: usize,
    /// t, the step (d's sample t was observed).
    pub step: usize,
    /// L_d, the samples of d.
    pub samples: usize,
    /// d's sensor row t (raw units, clamped to the channels' ranges), the observation.
    pub observation: &'a [f64],
    /// d's motor row t, what the demonstrator sent.
    pub recorded: &'a [f64],
    /// U_t, the replay's command (raw motor units).
    pub command: &'a [f64],
    /// p_end after the step.
    pub p_end: f64,
    /// The replay's end test (SPEC §7 step 2).
    pub finished: bool,
    /// ln p(Z_t | Z_<t) under the other demonstrations ([`Replay::log_evidence`]);
    /// `None` when the observation matched no state (a degenerate step): the step was
    /// then taken as a pure time update, every reading missing.
    pub log_evidence: Option<f64>,
    /// The replay after the step (p(I), p(τ | I), …); its demonstration i is the i-th
    /// of the model without d.
    pub replay: &'a Replay,
}

/// What a fold's steps are shown to: one visitor per fold, made for it, given every
/// step of that fold in order.
pub trait FoldVisitor: Send {
    /// Called after each step of the held-out replay.
    fn step(&mut self, step: &HeldOutStep<'_>);
}

/// The leave-one-out folds of a model: its demonstrations, each held out in turn.
#[derive(Clone, Debug)]
pub struct LeaveOneOut {
    model: Model,
}

impl LeaveOneOut {
    /// The folds of `model`'s demonstrations; a model with fewer than 2 has none to
    /// make (an [`ErrorKind::NoDemonstrations`] error).
    pub fn new(model: &Model) -> Result<Self> {
        let n = model.demo_count();
        if n < 2 {
            return Err(Error::new(
                ErrorKind::NoDemonstrations,
                format!(
                    "leaving one demonstration out needs at least 2 demonstrations, the model \
                     has {n}: every demonstration is replayed by a model of the others"
                ),
            ));
        }
        Ok(LeaveOneOut {
            model: model.clone(),
        })
    }

    /// N, the number of folds.
    pub fn demo_count(&self) -> usize {
        self.model.demo_count()
    }

    /// The model the folds are taken from.
    pub fn model(&self) -> &Model {
        &self.model
    }

    /// Replays every fold with `params` and the sensors' σ `sigmas` (raw units, one
    /// per sensor channel), on `threads` threads (0: one per core; each replay runs on
    /// one thread, whatever `params.threads` says). `visitor(d)` makes fold d's
    /// visitor; they come back in demonstration order. An error (invalid parameters, a
    /// replay beyond the model's limits) names the fold.
    pub fn run<V: FoldVisitor>(
        &self,
        params: &Params,
        sigmas: &[f64],
        threads: usize,
        visitor: impl Fn(usize) -> V + Sync,
    ) -> Result<Vec<V>> {
        let all: Vec<usize> = (0..self.demo_count()).collect();
        Ok(self
            .run_folds(&all, params, sigmas, threads, None, visitor)?
            .expect("without a deadline every fold runs"))
    }

    /// [`LeaveOneOut::run`] on the folds `demos` alone (held-out demonstrations, each
    /// at most once), given up (`Ok(None)`) once `deadline` has passed: a fold that has
    /// started runs to its end, no other starts. The visitors come back in the order of
    /// `demos`.
    pub fn run_folds<V: FoldVisitor>(
        &self,
        demos: &[usize],
        params: &Params,
        sigmas: &[f64],
        threads: usize,
        deadline: Option<Instant>,
        visitor: impl Fn(usize) -> V + Sync,
    ) -> Result<Option<Vec<V>>> {
        let all = self.demo_count();
        if let Some(&d) = demos.iter().find(|&&d| d >= all) {
            return Err(Error::invalid(format!(
                "fold {d} does not exist: the model has {all} demonstrations"
            )));
        }
        let mut probe = self.model.clone();
        probe.set_sigmas(sigmas)?;
        let mut params = params.clone();
        params.threads = 1;
        probe.set_params(params.clone())?;
        let n = demos.len();
        if n == 0 {
            return Ok(Some(Vec::new()));
        }
        let threads = match threads {
            0 => std::thread::available_parallelism().map_or(1, |t| t.get()),
            t => t,
        }
        .clamp(1, n);
        let next = AtomicUsize::new(0);
        let stop = AtomicBool::new(false);
        let done: Mutex<Vec<Option<Result<V>>>> = Mutex::new((0..n).map(|_| None).collect());
        let work = || loop {
            if stop.load(Ordering::Relaxed) {
                return;
            }
            if deadline.is_some_and(|d| Instant::now() >= d) {
                stop.store(true, Ordering::Relaxed);
                return;
            }
            let j = next.fetch_add(1, Ordering::Relaxed);
            if j >= n {
                return;
            }
            let d = demos[j];
            let result = self.fold(d, &params, sigmas, visitor(d));
            if result.is_err() {
                stop.store(true, Ordering::Relaxed);
            }
            done.lock().unwrap_or_else(|e| e.into_inner())[j] = Some(result);
        };
        if threads == 1 {
            work();
        } else {
            std::thread::scope(|scope| {
                for _ in 1..threads {
                    scope.spawn(work);
                }
                work();
            });
        }
        let done = done.into_inner().unwrap_or_else(|e| e.into_inner());
        // The first error in the order of `demos`, whichever thread met it first.
        let mut visitors = Vec::with_capacity(n);
        for slot in done {
            match slot {
                Some(Ok(v)) => visitors.push(v),
                Some(Err(e)) => return Err(e),
                None => {}
            }
        }
        Ok((visitors.len() == n).then_some(visitors))
    }

    /// Fold `d`: the model without d replays d's sensor rows, each step shown to `visitor`.
    fn fold<V: FoldVisitor>(
        &self,
        d: usize,
        params: &Params,
        sigmas: &[f64],
        mut visitor: V,
    ) -> Result<V> {
        let in_fold = |e: Error| e.context(format!("fold {d} (demonstration {d} held out)"));
        let others = self.model.leave_out(d, params.clone(), sigmas);
        let mut replay = others.replay().map_err(in_fold)?;
        let store = self.model.store();
        let samples = store.demos[d].samples;
        let (n_s, n_m) = (store.sensor_count, store.motor_count);
        let motors = store.motors(d);
        let mut observation = vec![0.0; n_s];
        let missing = vec![f64::NAN; n_s];
        let mut command = vec![0.0; n_m];
        for t in 0..samples {
            for (k, z) in observation.iter_mut().enumerate() {
                *z = store.sensor(d, k)[t];
            }
            let (status, log_evidence) = match replay.step_into(&observation, &mut command) {
                Ok(status) => (status, Some(replay.log_evidence())),
                Err(e) if e.kind() == ErrorKind::Degenerate => (
                    replay.step_into(&missing, &mut command).map_err(in_fold)?,
                    None,
                ),
                Err(e) => return Err(in_fold(e)),
            };
            visitor.step(&HeldOutStep {
                demo: d,
                step: t,
                samples,
                observation: &observation,
                recorded: &motors[t * n_m..(t + 1) * n_m],
                command: &command,
                p_end: status.p_end,
                finished: status.finished,
                log_evidence,
                replay: &replay,
            });
        }
        Ok(visitor)
    }
}

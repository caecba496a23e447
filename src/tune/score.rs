//! The leave-one-out score (SPEC §14.2): how far the commands of each demonstration's
//! replay by the others are from the commands it recorded.

use crate::error::Result;
use crate::leave_one_out::{FoldVisitor, HeldOutStep, LeaveOneOut};
use crate::model::Model;
use crate::params::Params;
use std::time::Instant;

/// The score of a demo set's parameters (SPEC §14.2): lower is better.
#[derive(Clone, Debug, PartialEq)]
pub struct Score {
    /// The mean over the folds of their loss: the command error, a share of each
    /// motor's range, in [0, 1].
    pub value: f64,
    /// The mean over the folds of the mean surprise per reading, −ln p(Z_t | Z_<t) / n_s
    /// (nats, normalised sensor units; steps that matched no state left out). Not part
    /// of the score: shown beside it.
    pub surprise: f64,
    /// Steps of all folds whose observation matched no state (taken as time updates).
    pub degenerate_steps: usize,
    /// Every fold's parts, in the order they were scored (demonstration order for
    /// [`score`]).
    pub folds: Vec<FoldScore>,
}

/// The score's parts for one held-out demonstration d.
#[derive(Clone, Debug, PartialEq)]
pub struct FoldScore {
    /// d.
    pub demo: usize,
    /// L_d.
    pub samples: usize,
    /// The fold's loss: the mean over its steps of e_t, the mean over the motors of
    /// |U_t − v_t| / (max − min); in [0, 1].
    pub loss: f64,
    /// The mean surprise per reading over the steps that matched some state.
    pub surprise: f64,
    /// The first step the replay said `finished`, if any (d ends at step L_d − 1).
    pub finished_at: Option<usize>,
    /// Steps whose observation matched no state.
    pub degenerate_steps: usize,
}

impl Score {
    /// The score made of these folds' parts.
    pub(crate) fn of(folds: Vec<FoldScore>) -> Score {
        let n = folds.len().max(1) as f64;
        Score {
            value: folds.iter().map(|f| f.loss).sum::<f64>() / n,
            surprise: folds.iter().map(|f| f.surprise).sum::<f64>() / n,
            degenerate_steps: folds.iter().map(|f| f.degenerate_steps).sum(),
            folds,
        }
    }
}

/// The score of `model`'s demonstrations with its own parameters and σ, folds on
/// `threads` threads (0: one per core; the result is the same for every count).
pub fn score(model: &Model, threads: usize) -> Result<Score> {
    super::check_scorable(model)?;
    let folds = LeaveOneOut::new(model)?;
    let all: Vec<usize> = (0..folds.demo_count()).collect();
    Ok(
        of_batch(&folds, &all, model.params(), &model.sigmas(), threads, None)?
            .expect("without a deadline every fold runs"),
    )
}

/// The score of the folds `batch` alone, with `params` and `sigmas`; `None` if
/// `deadline` passed first.
pub(crate) fn of_batch(
    folds: &LeaveOneOut,
    batch: &[usize],
    params: &Params,
    sigmas: &[f64],
    threads: usize,
    deadline: Option<Instant>,
) -> Result<Option<Score>> {
    let ranges: Vec<f64> = folds
        .model()
        .motor_channels()
        .iter()
        .map(|c| c.max - c.min)
        .collect();
    let sensors = folds.model().sensor_count() as f64;
    let tallies = folds.run_folds(batch, params, sigmas, threads, deadline, |d| Tally {
        ranges: &ranges,
        sensors,
        error: 0.0,
        surprise: 0.0,
        fold: FoldScore {
            demo: d,
            samples: 0,
            loss: 0.0,
            surprise: 0.0,
            finished_at: None,
            degenerate_steps: 0,
        },
    })?;
    Ok(tallies.map(|tallies| Score::of(tallies.into_iter().map(Tally::finish).collect())))
}

/// Sums one fold's steps.
struct Tally<'a> {
    ranges: &'a [f64],
    sensors: f64,
    /// Σ_t e_t and Σ_t surprise.
    error: f64,
    surprise: f64,
    fold: FoldScore,
}

impl FoldVisitor for Tally<'_> {
    fn step(&mut self, step: &HeldOutStep<'_>) {
        self.fold.samples = step.samples;
        // e_t (SPEC §14.2)
        let e: f64 = step
            .command
            .iter()
            .zip(step.recorded)
            .zip(self.ranges)
            .map(|((u, v), range)| (u - v).abs() / range)
            .sum::<f64>()
            / self.ranges.len() as f64;
        self.error += e;
        match step.log_evidence {
            Some(ln_z) => self.surprise += -ln_z / self.sensors,
            None => self.fold.degenerate_steps += 1,
        }
        if step.finished && self.fold.finished_at.is_none() {
            self.fold.finished_at = Some(step.step);
        }
    }
}

impl Tally<'_> {
    fn finish(self) -> FoldScore {
        let mut f = self.fold;
        f.loss = self.error / f.samples.max(1) as f64;
        let observed = f.samples - f.degenerate_steps;
        f.surprise = if observed > 0 {
            self.surprise / observed as f64
        } else {
            0.0
        };
        f
    }
}

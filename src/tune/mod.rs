//! Parameters from the demonstrations alone (SPEC §14): [`score()`] says how well the
//! demonstrations replay each other with the model's parameters (leave one out, open
//! loop); [`tune`] searches θ_τ, θ_I, α and the sensors' σ for the best score.
//!
//! Options and results are plain values, so that other languages can hold them.
//!
//! ```
//! use btr::tune::{tune, TuneOptions};
//! use btr::{Channel, Demonstration, Model, Params};
//! let mut model = Model::new(
//!     vec![Channel::sensor("d", 0.0, 1.0, 0.1), Channel::motor("v", 0.0, 1.0)],
//!     Params::default(),
//! )?;
//! for speed in [1.0, 0.8, 1.2, 0.9] {
//!     let x: Vec<f64> = (0..30).map(|t| (t as f64 * 0.04 * speed).min(1.0)).collect();
//!     model.add_demo(Demonstration::new(
//!         x.iter().map(|&x| vec![x]).collect(),
//!         x.iter().map(|&x| vec![1.0 - x]).collect(),
//!     ))?;
//! }
//! let options = TuneOptions { max_evaluations: 20.0, ..TuneOptions::default() };
//! let tuned = tune(&model, &options)?;
//! assert!(tuned.best.value <= tuned.start.value);
//! assert!(tuned.evaluations <= 20.0);
//! tuned.apply(&mut model)?; // the chosen parameters and σ
//! # Ok::<(), btr::Error>(())
//! ```

pub mod score;
mod search;
mod space;

pub use score::{score, FoldScore, Score};
pub use search::Stop;
pub use space::{ALPHA_BOUNDS, SIGMA_BOUNDS, THETA_I_BOUNDS, THETA_TAU_BOUNDS};

use crate::error::{Error, Result};
use crate::leave_one_out::LeaveOneOut;
use crate::model::Model;
use crate::params::Params;
use space::{Dimension, Knob, Point};
use std::time::{Duration, Instant};

/// The default budget for a demo set of `n` demonstrations, in evaluations: 100 points
/// on the first stage's batch of folds (`first_stage_folds`), and at least 16
/// evaluations: 100 evaluations up to 16 demonstrations, 16 from 100 on.
pub fn default_evaluations(n: usize) -> f64 {
    let n = n.max(1);
    (100.0 * first_stage_folds(n) as f64 / n as f64).max(16.0)
}

/// What [`tune`] searches and for how long.
#[derive(Clone, Debug, PartialEq)]
pub struct TuneOptions {
    /// Most evaluations of the score, the start's included. One evaluation replays
    /// every fold once: a point scored on k of the N folds costs k/N. 0: the default
    /// for the demo set ([`default_evaluations`]); +∞: no cap.
    pub max_evaluations: f64,
    /// Most seconds; a point whose folds are not all done when they pass is dropped.
    /// 0 or +∞: no cap. With neither cap the search runs until its steps are below
    /// their smallest.
    pub max_seconds: f64,
    /// The parameters to tune, by name: `theta_tau`, `theta_i`, `alpha`, `sigma`
    /// (every σ), `sigma.NAME` (the sensors of group NAME, or the sensor NAME without a
    /// group). Empty: all of them.
    pub only: Vec<String>,
    /// Draws the order in which the search tries the parameters.
    pub seed: u64,
    /// Threads for the folds (0: one per core); the result is the same for every count.
    pub threads: usize,
}

impl Default for TuneOptions {
    fn default() -> Self {
        TuneOptions {
            max_evaluations: 0.0,
            max_seconds: 0.0,
            only: Vec::new(),
            seed: 0,
            threads: 0,
        }
    }
}

/// Which bound a chosen value sits on.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Bound {
    /// The lower bound (or 0, for θ_I and α).
    Lower,
    /// The upper bound.
    Upper,
}

/// One tuned parameter: start, chosen value and bounds. For a σ dimension the values
/// are the σ of its first sensor (raw units); its other sensors scale alike.
#[derive(Clone, Debug, PartialEq)]
pub struct Tuned {
    /// `theta_tau`, `theta_i`, `alpha` or `sigma.NAME`.
    pub name: String,
    /// The sensors a σ dimension sets (indices among the sensor channels); empty otherwise.
    pub sensors: Vec<usize>,
    /// The value in the model given.
    pub start: f64,
    /// The value chosen.
    pub chosen: f64,
    /// The bounds searched (the lowest value above 0 for θ_I and α, which also reach 0).
    pub lower: f64,
    /// The upper bound searched.
    pub upper: f64,
    /// Whether the chosen value is on a bound: a wider range might have scored better.
    pub at_bound: Option<Bound>,
}

/// How far [`tune_with_progress`] has gone.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Progress {
    /// Evaluations spent (fold replays / N), the start's included.
    pub evaluations: f64,
    /// The cap on evaluations (the default for the demo set if the options left it
    /// at 0; +∞: none).
    pub max_evaluations: f64,
    /// Seconds since the start.
    pub seconds: f64,
    /// The cap on seconds (+∞: none).
    pub max_seconds: f64,
    /// The start's score.
    pub start: f64,
    /// The best score so far.
    pub best: f64,
}

/// A point the search scored, in the order scored.
#[derive(Clone, Debug, PartialEq)]
pub struct Tried {
    /// Evaluations spent once it was scored (the start's included).
    pub evaluations: f64,
    /// The folds it was scored on: a first stage's batch, or all N.
    pub folds: usize,
    /// Its score on those folds.
    pub value: f64,
    /// θ_τ, θ_I and α of the point.
    pub theta_tau: f64,
    /// θ_I.
    pub theta_i: f64,
    /// α.
    pub alpha: f64,
    /// σ of every sensor channel (raw units).
    pub sigmas: Vec<f64>,
}

/// What [`tune`] found.
#[derive(Clone, Debug, PartialEq)]
pub struct Tuning {
    /// The score with the model's parameters.
    pub start: Score,
    /// The score with the chosen ones: never higher than `start`.
    pub best: Score,
    /// The chosen parameters (the model's, θ_τ, θ_I and α replaced).
    pub params: Params,
    /// The chosen σ, one per sensor channel (raw units).
    pub sigmas: Vec<f64>,
    /// One row per tuned parameter.
    pub tuned: Vec<Tuned>,
    /// Evaluations spent (fold replays / N), the start's included.
    pub evaluations: f64,
    /// Seconds the tuning took.
    pub seconds: f64,
    /// Why the search ended.
    pub stop: Stop,
    /// Every point scored, the start first (on every fold).
    pub tried: Vec<Tried>,
}

impl Tuning {
    /// Puts the chosen parameters and σ into `model` (on error nothing changes).
    pub fn apply(&self, model: &mut Model) -> Result<()> {
        let mut next = model.clone();
        next.set_params(self.params.clone())?;
        next.set_sigmas(&self.sigmas)?;
        *model = next;
        Ok(())
    }
}

/// [`tune_with_progress`] without progress reports.
pub fn tune(model: &Model, options: &TuneOptions) -> Result<Tuning> {
    tune_with_progress(model, options, &mut |_| {})
}

/// The folds in the order the search takes them: van der Corput's order over the
/// demonstrations (0, N/2, N/4, 3N/4, …), so that its first k are spread evenly across
/// the file, which often lists the demonstrations of one condition together.
pub(crate) fn spread_order(n: usize) -> Vec<usize> {
    let bits = usize::BITS - n.saturating_sub(1).leading_zeros();
    let reversed = |i: usize| match bits {
        0 => 0,
        _ => i.reverse_bits() >> (usize::BITS - bits),
    };
    (0..1usize << bits)
        .map(reversed)
        .filter(|&i| i < n)
        .collect()
}

/// The folds the first stage scores points on: k = max(16, ⌈N/8⌉) of them (all of
/// them for N ≤ 16).
pub(crate) fn first_stage_folds(n: usize) -> usize {
    n.div_ceil(8).max(16).min(n)
}

/// Share of the budget the first stage may spend.
const FIRST_STAGE_SHARE: f64 = 0.7;

/// Searches θ_τ, θ_I, α and σ (those `options.only` names) for the lowest
/// [`score()`], starting from `model`'s own (SPEC §14.3); `progress` hears of every
/// point scored. Deterministic for a seed, whatever the thread count, except that
/// `max_seconds` may end it earlier.
pub fn tune_with_progress(
    model: &Model,
    options: &TuneOptions,
    progress: &mut dyn FnMut(&Progress),
) -> Result<Tuning> {
    let started = Instant::now();
    for (name, value, zero) in [
        ("max_evaluations", options.max_evaluations, "the default"),
        ("max_seconds", options.max_seconds, "no cap"),
    ] {
        if value.is_nan() || value < 0.0 {
            return Err(Error::invalid(format!(
                "{name} = {} is invalid: must be a number >= 0 (0: {zero}, inf: no cap)",
                crate::format::shown(value)
            )));
        }
    }
    score::check_scorable(model)?;
    let dims = space::dimensions(model, &options.only)?;
    let folds = LeaveOneOut::new(model)?;
    let n = folds.demo_count();
    let params = model.params().clone();
    let sigmas = model.sigmas();
    let all: Vec<usize> = (0..n).collect();
    let start_score = score::of_batch(&folds, &all, &params, &sigmas, options.threads, None)?
        .expect("without a deadline every fold runs");
    let max_evaluations = match options.max_evaluations {
        0.0 => default_evaluations(n),
        x => x,
    };
    let max_seconds = match options.max_seconds {
        0.0 => f64::INFINITY,
        x => x,
    };
    let cap = |share: f64| {
        let evaluations = max_evaluations
            .is_finite()
            .then_some(max_evaluations * share);
        // (a cap too far to be a time is no cap)
        let deadline = Duration::try_from_secs_f64(max_seconds * share)
            .ok()
            .and_then(|d| started.checked_add(d));
        (evaluations, deadline)
    };
    let start_value = start_score.value;
    let mut report = |spent: f64, best: f64| {
        progress(&Progress {
            evaluations: spent,
            max_evaluations,
            seconds: started.elapsed().as_secs_f64(),
            max_seconds,
            start: start_value,
            best,
        })
    };
    report(1.0, start_value);
    let start = space::start(&dims, &params);
    let mut spent = 1.0;
    let mut tried = vec![Tried {
        evaluations: 1.0,
        folds: n,
        value: start_value,
        theta_tau: params.theta_tau,
        theta_i: params.theta_i,
        alpha: params.alpha,
        sigmas: sigmas.clone(),
    }];
    let shared = Shared {
        folds: &folds,
        dims: &dims,
        start: &start,
        params: &params,
        sigmas: &sigmas,
        threads: options.threads,
    };
    // Stage 1: the search on the first folds of the spread order.
    let batch = first_stage_folds(n);
    let mut candidate = (start.clone(), start_score.clone());
    let mut stop = Stop::Converged;
    if batch < n && !dims.is_empty() {
        let subset: Vec<usize> = spread_order(n).into_iter().take(batch).collect();
        let (max_spent, deadline) = cap(FIRST_STAGE_SHARE);
        let mut objective = Objective {
            shared: &shared,
            batch: &subset,
            max_spent,
            deadline,
            spent: &mut spent,
            tried: &mut tried,
            best: Score::of(
                subset
                    .iter()
                    .map(|&d| start_score.folds[d].clone())
                    .collect(),
            ),
            scores: Vec::new(),
            last: None,
            report: &mut report,
        };
        let first = losses(&objective.best);
        let found = search::compass(
            &dims,
            start.clone(),
            first,
            options.seed,
            None,
            true,
            &mut objective,
        )?;
        stop = found.stop;
        if found.point != start {
            // The stage's best on every fold, if the budget allows.
            let (max_spent, deadline) = cap(1.0);
            let mut objective = Objective {
                shared: &shared,
                batch: &all,
                max_spent,
                deadline,
                spent: &mut spent,
                tried: &mut tried,
                best: start_score.clone(),
                scores: Vec::new(),
                last: None,
                report: &mut report,
            };
            match search::Objective::losses(&mut objective, &found.point)? {
                Ok(all) if search::improves(&all, &losses(&start_score)) => {
                    candidate = (found.point, objective.last.clone().expect("just scored"))
                }
                Ok(_) => {}
                Err(why) => stop = why,
            }
        }
    }
    // Stage 2: the search on every fold, from the best so far (after a first stage,
    // with steps four times the smallest; without one, after the coarse scan), as
    // long as the budget lasts.
    if !dims.is_empty() {
        let (max_spent, deadline) = cap(1.0);
        let steps = (batch < n).then(|| dims.iter().map(|d| 4.0 * d.last_step).collect());
        let mut objective = Objective {
            shared: &shared,
            batch: &all,
            max_spent,
            deadline,
            spent: &mut spent,
            tried: &mut tried,
            best: candidate.1.clone(),
            scores: Vec::new(),
            last: None,
            report: &mut report,
        };
        let found = search::compass(
            &dims,
            candidate.0.clone(),
            losses(&candidate.1),
            options.seed ^ 0x5eed,
            steps,
            batch == n,
            &mut objective,
        )?;
        stop = found.stop;
        if found.point != candidate.0 {
            let score = objective
                .scored(&found.point)
                .expect("the search's best was scored");
            candidate = (found.point, score);
        }
    }
    let (point, best) = candidate;
    let (chosen_params, chosen_sigmas) = space::apply(&dims, &point, &start, &params, &sigmas);
    let tuned = dims
        .iter()
        .zip(&point)
        .map(|(d, &x)| row(d, x, &params, &sigmas, &chosen_params, &chosen_sigmas))
        .collect();
    Ok(Tuning {
        start: start_score,
        best,
        params: chosen_params,
        sigmas: chosen_sigmas,
        tuned,
        evaluations: spent,
        seconds: started.elapsed().as_secs_f64(),
        stop,
        tried,
    })
}

/// The table row of dimension `d`, chosen at log10 value `x`.
fn row(
    d: &Dimension,
    x: f64,
    params: &Params,
    sigmas: &[f64],
    chosen_params: &Params,
    chosen_sigmas: &[f64],
) -> Tuned {
    let value = |p: &Params, s: &[f64]| match &d.knob {
        Knob::ThetaTau => p.theta_tau,
        Knob::ThetaI => p.theta_i,
        Knob::Alpha => p.alpha,
        Knob::Sigma(sensors) => s[sensors[0]],
    };
    let first = match &d.knob {
        Knob::Sigma(sensors) => sigmas[sensors[0]],
        _ => 1.0,
    };
    // A bound widened to hold the start is the start's value.
    let start = value(params, sigmas);
    let x0 = space::start(std::slice::from_ref(d), params)[0];
    let bound = |x: f64| if x == x0 { start } else { d.value(x, first) };
    let (lower, upper) = (bound(d.lower), bound(d.upper));
    let at_bound = if x == f64::NEG_INFINITY || x <= d.lower {
        Some(Bound::Lower)
    } else if x >= d.upper {
        Some(Bound::Upper)
    } else {
        None
    };
    Tuned {
        name: d.name.clone(),
        sensors: match &d.knob {
            Knob::Sigma(sensors) => sensors.clone(),
            _ => Vec::new(),
        },
        start,
        chosen: value(chosen_params, chosen_sigmas),
        lower,
        upper,
        at_bound,
    }
}

/// The fold losses of a score, in its folds' order.
fn losses(score: &Score) -> Vec<f64> {
    score.folds.iter().map(|f| f.loss).collect()
}

/// The score of a point on a batch of folds within the budget, keeping every point's
/// score (the search takes its best point by the fold losses).
/// What every stage's objective scores with: the folds, the coordinates, the start.
struct Shared<'a> {
    folds: &'a LeaveOneOut,
    dims: &'a [Dimension],
    start: &'a [f64],
    params: &'a Params,
    sigmas: &'a [f64],
    threads: usize,
}

struct Objective<'a> {
    shared: &'a Shared<'a>,
    /// The folds scored.
    batch: &'a [usize],
    /// Most evaluations (fold replays / N) spent in all, if capped.
    max_spent: Option<f64>,
    deadline: Option<Instant>,
    /// Evaluations spent so far (fold replays / N), and the points scored.
    spent: &'a mut f64,
    tried: &'a mut Vec<Tried>,
    /// The score of the search's best point on this batch, for the progress reports.
    best: Score,
    /// Every point scored on this batch, with its score.
    scores: Vec<(Point, Score)>,
    /// The last point's score.
    last: Option<Score>,
    report: &'a mut dyn FnMut(f64, f64),
}

impl Objective<'_> {
    /// The score of a point scored on this batch.
    fn scored(&self, point: &Point) -> Option<Score> {
        self.scores
            .iter()
            .find(|(p, _)| p == point)
            .map(|(_, s)| s.clone())
    }
}

impl search::Objective for Objective<'_> {
    fn losses(&mut self, point: &Point) -> Result<Result<Vec<f64>, Stop>> {
        let cost = self.batch.len() as f64 / self.shared.folds.demo_count() as f64;
        // (a rounding margin: 10 batches of 1/10 are one evaluation)
        if self
            .max_spent
            .is_some_and(|max| *self.spent + cost > max + 1e-9)
        {
            return Ok(Err(Stop::Evaluations));
        }
        let shared = self.shared;
        let (params, sigmas) = space::apply(
            shared.dims,
            point,
            shared.start,
            shared.params,
            shared.sigmas,
        );
        let Some(score) = score::of_batch(
            shared.folds,
            self.batch,
            &params,
            &sigmas,
            shared.threads,
            self.deadline,
        )?
        else {
            return Ok(Err(Stop::Seconds));
        };
        *self.spent += cost;
        self.tried.push(Tried {
            evaluations: *self.spent,
            folds: self.batch.len(),
            value: score.value,
            theta_tau: params.theta_tau,
            theta_i: params.theta_i,
            alpha: params.alpha,
            sigmas: sigmas.clone(),
        });
        (self.report)(*self.spent, self.best.value);
        self.scores.push((point.clone(), score.clone()));
        self.last = Some(score.clone());
        Ok(Ok(losses(&score)))
    }

    fn taken(&mut self, point: &Point) {
        if let Some(score) = self.scored(point) {
            self.best = score;
        }
    }
}

//! `btr_model_score` and `btr_model_tune`: the leave-one-out score of a model's
//! parameters and the search that chooses θ_τ, θ_I, α and the sensors' σ from the
//! demonstrations alone (SPEC §14), over plain option and result structs.

use super::model::btr_model;
use super::{arg, arg_mut, btr_status, export, fail, text, Failed, BTR_OK};
use btr::error::ErrorKind;
use btr::tune::{self, Stop, TuneOptions};
use std::ffi::c_char;

/// Why `btr_model_tune` ended, in `btr_tune_result.stop`.
pub type btr_tune_stop = i32;
/// The search converged: every step below its smallest (SPEC §14.3).
pub const BTR_TUNE_CONVERGED: btr_tune_stop = 0;
/// The budget of evaluations was spent.
pub const BTR_TUNE_EVALUATIONS: btr_tune_stop = 1;
/// The budget of seconds was spent.
pub const BTR_TUNE_SECONDS: btr_tune_stop = 2;

/// What `btr_model_tune` searches and for how long. Fill it with
/// `btr_tune_options_default`, then change what you need.
#[repr(C)]
#[derive(Clone, Copy, Debug)]
pub struct btr_tune_options {
    /// Most evaluations to spend (one evaluation replays every demonstration against
    /// the others once); 0: the default for the demo set's size (SPEC §14.3); INFINITY:
    /// no cap.
    pub max_evaluations: f64,
    /// Most seconds to spend; 0 or INFINITY: no cap. A search stopped by time depends
    /// on the machine; one stopped by evaluations does not.
    pub max_seconds: f64,
    /// The coordinates to move, comma-separated ("theta_tau,alpha", "sigma", or a
    /// group's "sigma.NAME"); NULL or "": all of them. Borrowed for the call only.
    pub only: *const c_char,
    /// Seed of the search's order (the same seed, the same result).
    pub seed: u64,
    /// Folds replayed at once; 0: every core. The result does not depend on it.
    pub threads: usize,
}

/// The score of a set of parameters (SPEC §14.2): lower is better.
#[repr(C)]
#[derive(Clone, Copy, Debug, Default)]
pub struct btr_score {
    /// S: the mean over the demonstrations of their fold's mean command error, each
    /// motor's error a share of its range (in [0, 1]).
    pub value: f64,
    /// The mean over the folds of the mean surprise per reading, −ln Z_t / n_s.
    pub surprise: f64,
    /// Steps of every fold that matched no state and became time updates.
    pub degenerate_steps: usize,
    /// The folds scored: the number of demonstrations.
    pub folds: usize,
}

/// What `btr_model_tune` did. The chosen parameters are in the model itself (read them
/// with `btr_model_get_param` and `btr_model_sensor_sigma`).
#[repr(C)]
#[derive(Clone, Copy, Debug, Default)]
pub struct btr_tune_result {
    /// The score of the model's parameters before the call.
    pub start: btr_score,
    /// The score of the chosen ones (never above `start.value`).
    pub chosen: btr_score,
    /// Evaluations spent, the start's included.
    pub evaluations: f64,
    /// Points of the search scored, the start included.
    pub points: usize,
    /// Seconds the search took.
    pub seconds: f64,
    /// Why it ended: `BTR_TUNE_CONVERGED`, `BTR_TUNE_EVALUATIONS` or `BTR_TUNE_SECONDS`.
    pub stop: btr_tune_stop,
}

fn c_score(score: &tune::Score) -> btr_score {
    btr_score {
        value: score.value,
        surprise: score.surprise,
        degenerate_steps: score.degenerate_steps,
        folds: score.folds.len(),
    }
}

/// Writes the default options into `*options`: the default budget, no time cap, every
/// coordinate, seed 0, every core.
#[export]
#[no_mangle]
pub unsafe extern "C" fn btr_tune_options_default(options: *mut btr_tune_options) -> btr_status {
    let options = arg_mut(options, "options")?;
    let d = TuneOptions::default();
    *options = btr_tune_options {
        max_evaluations: d.max_evaluations,
        max_seconds: d.max_seconds,
        only: std::ptr::null(),
        seed: d.seed,
        threads: d.threads,
    };
    Ok(BTR_OK)
}

/// The leave-one-out score of the model's parameters (SPEC §14.2) into `*score`, on
/// `threads` threads (0: every core; the score does not depend on it). A demo set that
/// cannot be scored (fewer than two demonstrations, no motor channel, a demonstration
/// shorter than the time window) is `BTR_ERROR_INVALID_ARGUMENT` or
/// `BTR_ERROR_NO_DEMONSTRATIONS` naming why; `*score` is written only on success.
#[export]
#[no_mangle]
pub unsafe extern "C" fn btr_model_score(
    model: *const btr_model,
    threads: usize,
    score: *mut btr_score,
) -> btr_status {
    let model = arg(model, "model")?;
    let score = arg_mut(score, "score")?;
    *score = c_score(&tune::score(&model.model, threads)?);
    Ok(BTR_OK)
}

/// The options as the library takes them, `only` split at its commas.
unsafe fn rust_options(options: &btr_tune_options) -> Result<TuneOptions, Failed> {
    let only = if options.only.is_null() {
        Vec::new()
    } else {
        text(options.only, "options.only")?
            .split(',')
            .map(str::trim)
            .filter(|s| !s.is_empty())
            .map(String::from)
            .collect()
    };
    Ok(TuneOptions {
        max_evaluations: options.max_evaluations,
        max_seconds: options.max_seconds,
        only,
        seed: options.seed,
        threads: options.threads,
    })
}

/// Chooses θ_τ, θ_I, α and the sensors' σ of `model` from its demonstrations alone
/// (SPEC §14: each demonstration replayed by a model of the others, a compass search on
/// log scales within the documented bounds, from the model's own parameters) and sets
/// them in `model`; `*result` says what was done. `options` NULL: the defaults. The
/// chosen parameters never score worse than the start. Replays made before keep their
/// parameters. On failure (bad options, a demo set that cannot be scored) the model and
/// `*result` are unchanged. The call blocks for the budget: run it off a control loop.
#[export]
#[no_mangle]
pub unsafe extern "C" fn btr_model_tune(
    model: *mut btr_model,
    options: *const btr_tune_options,
    result: *mut btr_tune_result,
) -> btr_status {
    let model = arg_mut(model, "model")?;
    let result = arg_mut(result, "result")?;
    let options = match options.as_ref() {
        Some(o) => rust_options(o)?,
        None => TuneOptions::default(),
    };
    let tuning = tune::tune(&model.model, &options)?;
    // Applied to a copy first, so that a failure leaves the model as it was.
    let mut tuned = model.model.clone();
    tuning.apply(&mut tuned)?;
    model.model = tuned;
    *result = btr_tune_result {
        start: c_score(&tuning.start),
        chosen: c_score(&tuning.best),
        evaluations: tuning.evaluations,
        points: tuning.tried.len(),
        seconds: tuning.seconds,
        stop: match tuning.stop {
            Stop::Converged => BTR_TUNE_CONVERGED,
            Stop::Evaluations => BTR_TUNE_EVALUATIONS,
            Stop::Seconds => BTR_TUNE_SECONDS,
        },
    };
    Ok(BTR_OK)
}

/// Writes σ of sensor channel `index` (raw units, SPEC §2) into `*sigma`. An index past
/// the sensors is `BTR_ERROR_INVALID_ARGUMENT`, and `*sigma` is not written.
#[export]
#[no_mangle]
pub unsafe extern "C" fn btr_model_sensor_sigma(
    model: *const btr_model,
    index: usize,
    sigma: *mut f64,
) -> btr_status {
    let model = arg(model, "model")?;
    let sigma = arg_mut(sigma, "sigma")?;
    let sigmas = model.model.sigmas();
    *sigma = *sigmas.get(index).ok_or_else(|| {
        fail(
            ErrorKind::InvalidArgument,
            format_args!(
                "sensor index {index} is past the end: there are {} sensors",
                sigmas.len()
            ),
        )
    })?;
    Ok(BTR_OK)
}

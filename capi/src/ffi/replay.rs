//! `btr_replay_*`: stepping a replay from C.

use super::model::btr_model;
use super::{arg, arg_mut, as_is, btr_status, export, fail, values, values_mut};
use super::{BTR_FINISHED, BTR_OK};
use btr::error::ErrorKind;
use btr::replay::Replay;
use std::ffi::c_int;

/// One replay's tracking state. Create with `btr_replay_new`, free with
/// `btr_replay_free`. It holds its own reference to the demonstrations.
pub struct btr_replay {
    replay: Replay,
}

/// A new replay of `model`'s current demonstrations, at the initial state. It does not
/// borrow the model: the model may be changed or freed afterwards. `*out` is written
/// only on success; free it with `btr_replay_free`.
#[export]
#[no_mangle]
pub unsafe extern "C" fn btr_replay_new(
    model: *const btr_model,
    out: *mut *mut btr_replay,
) -> btr_status {
    let model = arg(model, "model")?;
    let out = arg_mut(out, "out")?;
    let replay = Replay::new(&model.model).map_err(as_is)?;
    *out = Box::into_raw(Box::new(btr_replay { replay }));
    Ok(BTR_OK)
}

/// One step (SPEC §7). `observation` holds `sensors` raw values (NaN = missing reading;
/// ±inf is an error); `command` receives `motors` values. `sensors` and `motors` must
/// equal the model's counts. Returns `BTR_OK` or `BTR_FINISHED`, writing the command in
/// both cases; on error nothing is written and the state is unchanged.
/// Allocates no memory on success.
#[export]
#[no_mangle]
pub unsafe extern "C" fn btr_replay_step(
    replay: *mut btr_replay,
    observation: *const f64,
    sensors: usize,
    command: *mut f64,
    motors: usize,
) -> btr_status {
    let r = arg_mut(replay, "replay")?;
    let (ns, nm) = (r.replay.sensor_count(), r.replay.motor_count());
    if sensors != ns || motors != nm {
        return Err(fail(
            ErrorKind::SizeMismatch,
            format_args!("got {sensors} sensors and {motors} motors, the model has {ns} and {nm}"),
        ));
    }
    let observation = values(observation, sensors, "observation")?;
    let command = values_mut(command, motors, "command")?;
    // Failures are described into the preallocated message: no allocation either way.
    match r.replay.try_step_into(observation, command) {
        Ok(status) if status.finished => Ok(BTR_FINISHED),
        Ok(_) => Ok(BTR_OK),
        Err(fault) => Err(fail(
            fault.kind(),
            format_args!("{}", r.replay.describe(fault)),
        )),
    }
}

/// 1 if the last step found the replay finished, else 0 (also for NULL).
#[export]
#[no_mangle]
pub unsafe extern "C" fn btr_replay_finished(replay: *const btr_replay) -> c_int {
    Some(c_int::from(replay.as_ref()?.replay.finished()))
}

/// End probability p_end of the last step (of the initial state before any; NaN for NULL).
#[export]
#[no_mangle]
pub unsafe extern "C" fn btr_replay_end_probability(replay: *const btr_replay) -> f64 {
    Some(replay.as_ref()?.replay.end_probability())
}

/// Surprise s_t of the last step, nats (SPEC §15): −ln p(Z_t | Z_1…Z_{t−1},
/// demonstrations); 0 before any step, after a reset and for a step without readings;
/// NaN for NULL.
#[export]
#[no_mangle]
pub unsafe extern "C" fn btr_replay_surprise(replay: *const btr_replay) -> f64 {
    Some(replay.as_ref()?.replay.surprise())
}

/// 1 if the lost detector finds the replay lost (SPEC §16), else 0 (always 0 without a
/// `lost_threshold`; 0 for NULL).
#[export]
#[no_mangle]
pub unsafe extern "C" fn btr_replay_lost(replay: *const btr_replay) -> c_int {
    Some(c_int::from(replay.as_ref()?.replay.lost()))
}

/// The detector's statistic S_t, nats (SPEC §16): the mean surprise of the last
/// `lost_window` steps with readings (fewer before the window fills, 0 before any);
/// NaN for NULL.
#[export]
#[no_mangle]
pub unsafe extern "C" fn btr_replay_lost_statistic(replay: *const btr_replay) -> f64 {
    Some(replay.as_ref()?.replay.lost_statistic())
}

/// Number of demonstrations this replay tracks (0 for NULL).
#[export]
#[no_mangle]
pub unsafe extern "C" fn btr_replay_demo_count(replay: *const btr_replay) -> usize {
    Some(replay.as_ref()?.replay.demo_count())
}

/// Number of sensor values a step takes (0 for NULL).
#[export]
#[no_mangle]
pub unsafe extern "C" fn btr_replay_sensor_count(replay: *const btr_replay) -> usize {
    Some(replay.as_ref()?.replay.sensor_count())
}

/// Number of command values a step writes (0 for NULL).
#[export]
#[no_mangle]
pub unsafe extern "C" fn btr_replay_motor_count(replay: *const btr_replay) -> usize {
    Some(replay.as_ref()?.replay.motor_count())
}

/// Number of samples of demonstration `demo` in this replay (0 if out of range or NULL).
#[export]
#[no_mangle]
pub unsafe extern "C" fn btr_replay_demo_length(replay: *const btr_replay, demo: usize) -> usize {
    replay.as_ref()?.replay.demo_length(demo)
}

/// Steps taken since creation or the last reset (0 for NULL).
#[export]
#[no_mangle]
pub unsafe extern "C" fn btr_replay_step_count(replay: *const btr_replay) -> u64 {
    Some(replay.as_ref()?.replay.step_count())
}

/// Writes p(I = i) for every demonstration into `out`; `n` must equal
/// `btr_replay_demo_count`.
#[export]
#[no_mangle]
pub unsafe extern "C" fn btr_replay_trajectory_probabilities(
    replay: *const btr_replay,
    out: *mut f64,
    n: usize,
) -> btr_status {
    let r = arg(replay, "replay")?;
    let p = r.replay.trajectory_probabilities();
    if n != p.len() {
        return Err(fail(
            ErrorKind::SizeMismatch,
            format_args!("n is {n}, the replay has {} demonstrations", p.len()),
        ));
    }
    values_mut(out, n, "out")?.copy_from_slice(p);
    Ok(BTR_OK)
}

/// Writes p(τ | I = demo), one value per sample of that demonstration, into `out`;
/// `n` must equal `btr_replay_demo_length(replay, demo)`. All zeros for a demonstration
/// without mass.
#[export]
#[no_mangle]
pub unsafe extern "C" fn btr_replay_time_distribution(
    replay: *const btr_replay,
    demo: usize,
    out: *mut f64,
    n: usize,
) -> btr_status {
    let r = arg(replay, "replay")?;
    let p = r.replay.time_distribution(demo)?;
    if n != p.len() {
        return Err(fail(
            ErrorKind::SizeMismatch,
            format_args!("n is {n}, demonstration {demo} has {} samples", p.len()),
        ));
    }
    values_mut(out, n, "out")?.copy_from_slice(&p);
    Ok(BTR_OK)
}

/// Writes the most likely demonstration and, in it, the most likely sample.
#[export]
#[no_mangle]
pub unsafe extern "C" fn btr_replay_most_likely(
    replay: *const btr_replay,
    demo: *mut usize,
    sample: *mut usize,
) -> btr_status {
    let r = arg(replay, "replay")?;
    let demo = arg_mut(demo, "demo")?;
    let sample = arg_mut(sample, "sample")?;
    (*demo, *sample) = r.replay.most_likely();
    Ok(BTR_OK)
}

/// Back to the initial state (SPEC §3), step count 0.
#[export]
#[no_mangle]
pub unsafe extern "C" fn btr_replay_reset(replay: *mut btr_replay) -> btr_status {
    arg_mut(replay, "replay")?.replay.reset();
    Ok(BTR_OK)
}

/// Frees a replay. NULL is a no-op.
#[export]
#[no_mangle]
pub unsafe extern "C" fn btr_replay_free(replay: *mut btr_replay) {
    if !replay.is_null() {
        drop(Box::from_raw(replay));
    }
    Some(())
}

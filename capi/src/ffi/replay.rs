//! `btr_replay_*`: stepping a replay from C.

use super::model::btr_model;
use super::{btr_status, fail, fail_with, ffi_status, null, values, BTR_FINISHED, BTR_OK};
use btr::error::{Error, ErrorKind};
use btr::replay::Replay;

/// One replay's tracking state. Create with `btr_replay_new`, free with
/// `btr_replay_free`. It holds its own reference to the demonstrations.
pub struct btr_replay {
    replay: Replay,
}

/// A new replay of `model`'s current demonstrations, at the initial state. It does not
/// borrow the model: the model may be changed or freed afterwards. `*out` is written
/// only on success; free it with `btr_replay_free`.
#[no_mangle]
pub unsafe extern "C" fn btr_replay_new(
    model: *const btr_model,
    out: *mut *mut btr_replay,
) -> btr_status {
    ffi_status!("btr_replay_new", {
        let Some(model) = model.as_ref() else {
            return null("btr_replay_new", "model");
        };
        if out.is_null() {
            return null("btr_replay_new", "out");
        }
        match Replay::new(&model.model) {
            Ok(replay) => {
                *out = Box::into_raw(Box::new(btr_replay { replay }));
                BTR_OK
            }
            Err(e) => fail(&e),
        }
    })
}

/// One step (SPEC §7). `observation` holds `sensors` raw values (NaN = missing reading;
/// ±inf is an error); `command` receives `motors` values. `sensors` and `motors` must
/// equal the model's counts. Returns `BTR_OK` or `BTR_FINISHED`, writing the command in
/// both cases; on error nothing is written and the state is unchanged.
/// Allocates no memory on success.
#[no_mangle]
pub unsafe extern "C" fn btr_replay_step(
    replay: *mut btr_replay,
    observation: *const f64,
    sensors: usize,
    command: *mut f64,
    motors: usize,
) -> btr_status {
    ffi_status!("btr_replay_step", {
        const F: &str = "btr_replay_step";
        let Some(r) = replay.as_mut() else {
            return null(F, "replay");
        };
        let (ns, nm) = (r.replay.sensor_count(), r.replay.motor_count());
        if sensors != ns || motors != nm {
            return fail_with(
                ErrorKind::SizeMismatch,
                format_args!(
                    "{F}: got {sensors} sensors and {motors} motors, the model has {ns} and {nm}"
                ),
            );
        }
        let observation = match values(observation, sensors, F, "observation") {
            Ok(v) => v,
            Err(status) => return status,
        };
        if command.is_null() {
            return null(F, "command");
        }
        let command = std::slice::from_raw_parts_mut(command, motors);
        // Failures are described into the preallocated message: no allocation either way.
        match r.replay.try_step_into(observation, command) {
            Ok(status) if status.finished => BTR_FINISHED,
            Ok(_) => BTR_OK,
            Err(fault) => fail_with(
                fault.kind(),
                format_args!("{F}: {}", r.replay.describe(fault)),
            ),
        }
    })
}

/// 1 if the last step found the replay finished, else 0 (also for NULL).
#[no_mangle]
pub unsafe extern "C" fn btr_replay_finished(replay: *const btr_replay) -> std::ffi::c_int {
    super::boundary("btr_replay_finished", 0, || {
        replay
            .as_ref()
            .map_or(0, |r| std::ffi::c_int::from(r.replay.finished()))
    })
}

/// End probability p_end of the last step (of the initial state before any; NaN for NULL).
#[no_mangle]
pub unsafe extern "C" fn btr_replay_end_probability(replay: *const btr_replay) -> f64 {
    super::boundary("btr_replay_end_probability", f64::NAN, || {
        replay
            .as_ref()
            .map_or(f64::NAN, |r| r.replay.end_probability())
    })
}

/// Number of demonstrations this replay tracks (0 for NULL).
#[no_mangle]
pub unsafe extern "C" fn btr_replay_demo_count(replay: *const btr_replay) -> usize {
    super::boundary("btr_replay_demo_count", 0, || {
        replay.as_ref().map_or(0, |r| r.replay.demo_count())
    })
}

/// Number of sensor values a step takes (0 for NULL).
#[no_mangle]
pub unsafe extern "C" fn btr_replay_sensor_count(replay: *const btr_replay) -> usize {
    super::boundary("btr_replay_sensor_count", 0, || {
        replay.as_ref().map_or(0, |r| r.replay.sensor_count())
    })
}

/// Number of command values a step writes (0 for NULL).
#[no_mangle]
pub unsafe extern "C" fn btr_replay_motor_count(replay: *const btr_replay) -> usize {
    super::boundary("btr_replay_motor_count", 0, || {
        replay.as_ref().map_or(0, |r| r.replay.motor_count())
    })
}

/// Number of samples of demonstration `demo` in this replay (0 if out of range or NULL).
#[no_mangle]
pub unsafe extern "C" fn btr_replay_demo_length(replay: *const btr_replay, demo: usize) -> usize {
    super::boundary("btr_replay_demo_length", 0, || {
        replay
            .as_ref()
            .and_then(|r| {
                r.replay
                    .cells(demo)
                    .map(|c| c.len() / r.replay.params().oversampling)
            })
            .unwrap_or(0)
    })
}

/// Steps taken since creation or the last reset (0 for NULL).
#[no_mangle]
pub unsafe extern "C" fn btr_replay_step_count(replay: *const btr_replay) -> u64 {
    super::boundary("btr_replay_step_count", 0, || {
        replay.as_ref().map_or(0, |r| r.replay.step_count())
    })
}

/// Writes p(I = i) for every demonstration into `out`; `n` must equal
/// `btr_replay_demo_count`.
#[no_mangle]
pub unsafe extern "C" fn btr_replay_trajectory_probabilities(
    replay: *const btr_replay,
    out: *mut f64,
    n: usize,
) -> btr_status {
    ffi_status!("btr_replay_trajectory_probabilities", {
        const F: &str = "btr_replay_trajectory_probabilities";
        let Some(r) = replay.as_ref() else {
            return null(F, "replay");
        };
        let p = r.replay.trajectory_probabilities();
        if n != p.len() {
            return fail(&Error::size(format!(
                "{F}: n is {n}, the replay has {} demonstrations",
                p.len()
            )));
        }
        if out.is_null() {
            return null(F, "out");
        }
        std::slice::from_raw_parts_mut(out, n).copy_from_slice(p);
        BTR_OK
    })
}

/// Writes p(τ | I = demo), one value per sample of that demonstration, into `out`;
/// `n` must equal `btr_replay_demo_length(replay, demo)`. All zeros for a demonstration
/// without mass.
#[no_mangle]
pub unsafe extern "C" fn btr_replay_time_distribution(
    replay: *const btr_replay,
    demo: usize,
    out: *mut f64,
    n: usize,
) -> btr_status {
    ffi_status!("btr_replay_time_distribution", {
        const F: &str = "btr_replay_time_distribution";
        let Some(r) = replay.as_ref() else {
            return null(F, "replay");
        };
        let p = match r.replay.time_distribution(demo) {
            Ok(p) => p,
            Err(e) => return fail(&e.context(F)),
        };
        if n != p.len() {
            return fail(&Error::size(format!(
                "{F}: n is {n}, demonstration {demo} has {} samples",
                p.len()
            )));
        }
        if out.is_null() {
            return null(F, "out");
        }
        std::slice::from_raw_parts_mut(out, n).copy_from_slice(&p);
        BTR_OK
    })
}

/// Writes the most likely demonstration and, in it, the most likely sample.
#[no_mangle]
pub unsafe extern "C" fn btr_replay_most_likely(
    replay: *const btr_replay,
    demo: *mut usize,
    sample: *mut usize,
) -> btr_status {
    ffi_status!("btr_replay_most_likely", {
        const F: &str = "btr_replay_most_likely";
        let Some(r) = replay.as_ref() else {
            return null(F, "replay");
        };
        if demo.is_null() {
            return null(F, "demo");
        }
        if sample.is_null() {
            return null(F, "sample");
        }
        let (d, s) = r.replay.most_likely();
        *demo = d;
        *sample = s;
        BTR_OK
    })
}

/// Back to the initial state (SPEC §3), step count 0.
#[no_mangle]
pub unsafe extern "C" fn btr_replay_reset(replay: *mut btr_replay) -> btr_status {
    ffi_status!("btr_replay_reset", {
        let Some(r) = replay.as_mut() else {
            return null("btr_replay_reset", "replay");
        };
        r.replay.reset();
        BTR_OK
    })
}

/// Frees a replay. NULL is a no-op.
#[no_mangle]
pub unsafe extern "C" fn btr_replay_free(replay: *mut btr_replay) {
    super::boundary("btr_replay_free", (), || {
        if !replay.is_null() {
            drop(Box::from_raw(replay));
        }
    })
}

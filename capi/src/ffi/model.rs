//! `btr_model_*`: building and querying a model from C.

use super::{arg, arg_mut, as_is, btr_status, export, fail, items, text, values, Failed, BTR_OK};
use btr::channel::Channel;
use btr::error::ErrorKind;
use btr::model::Model;
use btr::params::{ParamValue, Params};
use std::ffi::{c_char, CString};
use std::path::Path;

/// Demonstrations, channels and parameters. Create with `btr_model_from_file`,
/// `btr_model_from_json` or `btr_model_new`; free with `btr_model_free`.
pub struct btr_model {
    pub(crate) model: Model,
    sensor_names: Vec<CString>,
    motor_names: Vec<CString>,
}

impl btr_model {
    /// A new C object owning `model`, for the caller to free with `btr_model_free`.
    fn into_raw(model: Model) -> *mut btr_model {
        let names = |list: Vec<&str>| {
            list.into_iter()
                .map(|n| CString::new(n.replace('\0', " ")).unwrap_or_default())
                .collect()
        };
        Box::into_raw(Box::new(btr_model {
            sensor_names: names(model.sensor_names()),
            motor_names: names(model.motor_names()),
            model,
        }))
    }
}

/// Kind of a channel in `btr_channel`.
pub type btr_channel_kind = i32;
/// A sensor channel (read at replay).
pub const BTR_CHANNEL_SENSOR: btr_channel_kind = 0;
/// A motor channel (commanded at replay).
pub const BTR_CHANNEL_MOTOR: btr_channel_kind = 1;

/// One channel description for `btr_model_new` (SPEC §2). `sigma` and `weight` are
/// read for sensors only; `weight` 1 is the usual value.
#[repr(C)]
pub struct btr_channel {
    /// Name, NUL-terminated UTF-8; copied by the library.
    pub name: *const c_char,
    /// `BTR_CHANNEL_SENSOR` or `BTR_CHANNEL_MOTOR`.
    pub kind: btr_channel_kind,
    /// Lower end of the range.
    pub min: f64,
    /// Upper end of the range.
    pub max: f64,
    /// Noise scale σ in raw units (> 0, sensors).
    pub sigma: f64,
    /// Likelihood exponent (≥ 0, sensors).
    pub weight: f64,
}

/// Loads a demo-set file (SPEC §9). On success `*out` owns a new model (free it with
/// `btr_model_free`); on failure `*out` is not written.
#[export]
#[no_mangle]
pub unsafe extern "C" fn btr_model_from_file(
    path: *const c_char,
    out: *mut *mut btr_model,
) -> btr_status {
    let out = arg_mut(out, "out")?;
    let path = text(path, "path")?;
    let model = Model::from_file(Path::new(path)).map_err(as_is)?;
    *out = btr_model::into_raw(model);
    Ok(BTR_OK)
}

/// Loads a demo-set file as `btr_model_from_file` does, with its `{"file": …}`
/// demonstrations confined to the demo-set file's folder: an entry is read only if it
/// is a relative path reaching its file through real folders beneath that folder (no
/// symbolic link followed, no `..` above the folder); any other is refused with
/// `BTR_ERROR_IO`. The folder is opened once and every file opened relative to it, so
/// no link swapped in while the set loads is followed. For programs that load a demo
/// set named by someone else (a robot's configuration): the file cannot make them read
/// other files on the machine (a hard link made inside the folder is a file of the
/// folder: no path check can tell it apart).
#[export]
#[no_mangle]
pub unsafe extern "C" fn btr_model_from_file_confined(
    path: *const c_char,
    out: *mut *mut btr_model,
) -> btr_status {
    let out = arg_mut(out, "out")?;
    let path = text(path, "path")?;
    let limits = btr::Limits {
        confine_files: true,
        ..btr::Limits::default()
    };
    let model = btr::model::load_file_with_limits(Path::new(path), &limits).map_err(as_is)?;
    *out = btr_model::into_raw(model);
    Ok(BTR_OK)
}

/// Parses a demo-set document of `len` bytes (UTF-8, no terminator needed).
/// `{"file": …}` demonstrations resolve relative to the current directory.
#[export]
#[no_mangle]
pub unsafe extern "C" fn btr_model_from_json(
    json: *const c_char,
    len: usize,
    out: *mut *mut btr_model,
) -> btr_status {
    let out = arg_mut(out, "out")?;
    let bytes = items(json.cast::<u8>(), len, "json")?;
    let text = std::str::from_utf8(bytes).map_err(|_| {
        fail(
            ErrorKind::Parse,
            format_args!("the document is not valid UTF-8"),
        )
    })?;
    let model = Model::from_json(text).map_err(as_is)?;
    *out = btr_model::into_raw(model);
    Ok(BTR_OK)
}

/// A model without demonstrations from `count` channel descriptions (at most
/// `max_channels` = 1024) and the SPEC §8 default parameters (change them with
/// `btr_model_set_param*`).
#[export]
#[no_mangle]
pub unsafe extern "C" fn btr_model_new(
    channels: *const btr_channel,
    count: usize,
    out: *mut *mut btr_model,
) -> btr_status {
    let out = arg_mut(out, "out")?;
    let max = btr::Limits::default().max_channels;
    if count > max {
        return Err(fail(
            ErrorKind::InvalidArgument,
            format_args!("count = {count} channels, more than the limit max_channels = {max}"),
        ));
    }
    let channels = items(channels, count, "channels")?;
    let mut list = Vec::with_capacity(count);
    for (index, c) in channels.iter().enumerate() {
        let name = text(c.name, format_args!("channels[{index}].name"))?;
        list.push(match c.kind {
            BTR_CHANNEL_SENSOR => {
                Channel::sensor(name, c.min, c.max, c.sigma).with_weight(c.weight)
            }
            BTR_CHANNEL_MOTOR => Channel::motor(name, c.min, c.max),
            other => {
                return Err(fail(
                    ErrorKind::InvalidArgument,
                    format_args!("channels[{index}] ('{name}'): unknown kind {other}"),
                ))
            }
        });
    }
    *out = btr_model::into_raw(Model::new(list, Params::default())?);
    Ok(BTR_OK)
}

/// Sets parameter `name` of `model` to `value` (checked first: on error nothing changes).
unsafe fn set_param(
    model: *mut btr_model,
    name: *const c_char,
    value: ParamValue,
) -> Result<btr_status, Failed> {
    let model = arg_mut(model, "model")?;
    let name = text(name, "name")?;
    let mut params = model.model.params().clone();
    params.set(name, value)?;
    model.model.set_params(params)?;
    Ok(BTR_OK)
}

/// Sets a numeric SPEC §8 parameter by name ("theta_tau", "oversampling", …; integer
/// parameters need an integral value). Replays made before keep their parameters.
/// Unknown names and invalid values fail and change nothing. NaN removes an optional
/// parameter (`lost_threshold`: no calibration); for the others it is invalid.
#[export]
#[no_mangle]
pub unsafe extern "C" fn btr_model_set_param(
    model: *mut btr_model,
    name: *const c_char,
    value: f64,
) -> btr_status {
    set_param(model, name, ParamValue::Number(value))
}

/// Sets a text SPEC §8 parameter by name: "normalization" ("range"/"none"),
/// "observation_model" ("gaussian"/"cauchy"), "command_mode" ("mean"/"most_likely").
#[export]
#[no_mangle]
pub unsafe extern "C" fn btr_model_set_param_string(
    model: *mut btr_model,
    name: *const c_char,
    value: *const c_char,
) -> btr_status {
    let value = text(value, "value")?;
    set_param(model, name, ParamValue::Text(value))
}

/// Reads a numeric SPEC §8 parameter by name into `*value`: NaN for an optional one
/// left unset (`lost_threshold` without a calibration).
#[export]
#[no_mangle]
pub unsafe extern "C" fn btr_model_get_param(
    model: *const btr_model,
    name: *const c_char,
    value: *mut f64,
) -> btr_status {
    let model = arg(model, "model")?;
    let value = arg_mut(value, "value")?;
    let name = text(name, "name")?;
    *value = match model.model.params().get(name)? {
        ParamValue::Number(x) => x,
        ParamValue::Integer(n) => n as f64,
        // an optional parameter left unset, as a missing reading is
        ParamValue::None => f64::NAN,
        ParamValue::Text(_) => {
            return Err(fail(
                ErrorKind::InvalidArgument,
                format_args!("parameter '{name}' is not a number (it is set as a string)"),
            ))
        }
    };
    Ok(BTR_OK)
}

/// Calibrates the lost detector of `model` from its demonstrations alone (SPEC §17):
/// each is replayed by a model of the others, and `lost_threshold` is set to the level
/// that the share `lost_level` of such runs would cross plus the closed-loop allowance
/// (`lost_margin` nats per unit of sensor weight), with the model's `lost_window` and
/// `lost_hysteresis`; the threshold is also written into `*threshold`. `threads`
/// replay the folds (0: one per core, at most 256; the result is the same for every
/// count). It replays every demonstration once against the others: it takes as long
/// as that, not a step's time. Fewer than 2 demonstrations, or fewer than 2 long enough
/// to fill the detector's window, is `BTR_ERROR_NO_DEMONSTRATIONS`; on any error
/// nothing changes and `*threshold` is not written. Replays made before keep their
/// parameters.
#[export]
#[no_mangle]
pub unsafe extern "C" fn btr_model_calibrate(
    model: *mut btr_model,
    threads: usize,
    threshold: *mut f64,
) -> btr_status {
    let model = arg_mut(model, "model")?;
    let threshold = arg_mut(threshold, "threshold")?;
    let found = btr::calibration::calibrate(&model.model, threads)?;
    found.apply(&mut model.model)?;
    *threshold = found.threshold;
    Ok(BTR_OK)
}

/// Adds a demonstration of `samples` samples: `sensors` is `samples × sensor_count`
/// and `motors` `samples × motor_count` values, row-major, raw units; both are copied.
/// Replays made before keep the demonstrations they had. On error nothing changes:
/// beyond the default caps (`max_demos`, `max_samples_per_demo`, `max_total_samples`,
/// `max_model_bytes`) or when its memory cannot be had, `BTR_ERROR_INVALID_ARGUMENT` naming the cap or
/// what could not be allocated.
#[export]
#[no_mangle]
pub unsafe extern "C" fn btr_model_add_demo(
    model: *mut btr_model,
    sensors: *const f64,
    motors: *const f64,
    samples: usize,
) -> btr_status {
    let model = arg_mut(model, "model")?;
    // The caps first: a count beyond them is refused before the arrays are looked at.
    model.model.check_new_demo(samples)?;
    let (ns, nm) = (model.model.sensor_count(), model.model.motor_count());
    let sensors = values(sensors, samples.saturating_mul(ns), "sensors")?;
    let motors = values(motors, samples.saturating_mul(nm), "motors")?;
    model.model.add_demo_row_major(sensors, motors, samples)?;
    Ok(BTR_OK)
}

/// Number of sensor channels n_s (0 for NULL).
#[export]
#[no_mangle]
pub unsafe extern "C" fn btr_model_sensor_count(model: *const btr_model) -> usize {
    Some(model.as_ref()?.model.sensor_count())
}

/// Number of motor channels n_m (0 for NULL).
#[export]
#[no_mangle]
pub unsafe extern "C" fn btr_model_motor_count(model: *const btr_model) -> usize {
    Some(model.as_ref()?.model.motor_count())
}

/// Number of demonstrations N (0 for NULL).
#[export]
#[no_mangle]
pub unsafe extern "C" fn btr_model_demo_count(model: *const btr_model) -> usize {
    Some(model.as_ref()?.model.demo_count())
}

/// Number of samples of demonstration `demo` (0 if it does not exist or for NULL).
#[export]
#[no_mangle]
pub unsafe extern "C" fn btr_model_demo_length(model: *const btr_model, demo: usize) -> usize {
    model.as_ref()?.model.demo_length(demo)
}

/// Name of sensor channel `index`, NUL-terminated; owned by the model and valid until
/// it is freed. NULL if `index` is out of range or `model` is NULL.
#[export]
#[no_mangle]
pub unsafe extern "C" fn btr_model_sensor_name(
    model: *const btr_model,
    index: usize,
) -> *const c_char {
    Some(model.as_ref()?.sensor_names.get(index)?.as_ptr())
}

/// Writes the weight of sensor channel `index` (SPEC §2: the exponent on its
/// likelihood, 0 = the sensor is ignored) into `*weight`. An index past the sensors is
/// `BTR_ERROR_INVALID_ARGUMENT`, and `*weight` is not written.
#[export]
#[no_mangle]
pub unsafe extern "C" fn btr_model_sensor_weight(
    model: *const btr_model,
    index: usize,
    weight: *mut f64,
) -> btr_status {
    let model = arg(model, "model")?;
    let weight = arg_mut(weight, "weight")?;
    let channels = model.model.sensor_channels();
    let channel = channels.get(index).ok_or_else(|| {
        fail(
            ErrorKind::InvalidArgument,
            format_args!(
                "sensor channel {index} does not exist (the model has {})",
                channels.len()
            ),
        )
    })?;
    *weight = channel.weight;
    Ok(BTR_OK)
}

/// Name of motor channel `index` (as `btr_model_sensor_name`).
#[export]
#[no_mangle]
pub unsafe extern "C" fn btr_model_motor_name(
    model: *const btr_model,
    index: usize,
) -> *const c_char {
    Some(model.as_ref()?.motor_names.get(index)?.as_ptr())
}

/// Frees a model. Replays made from it stay valid. NULL is a no-op.
#[export]
#[no_mangle]
pub unsafe extern "C" fn btr_model_free(model: *mut btr_model) {
    if !model.is_null() {
        drop(Box::from_raw(model));
    }
    Some(())
}

//! `btr_model_*`: building and querying a model from C.

use super::{btr_status, fail, ffi_status, null, text, values, BTR_OK};
use btr::channel::Channel;
use btr::demonstration::Demonstration;
use btr::error::{Error, ErrorKind};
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
    fn wrap(model: Model) -> Box<btr_model> {
        let names = |list: Vec<&str>| {
            list.into_iter()
                .map(|n| CString::new(n.replace('\0', " ")).unwrap_or_default())
                .collect()
        };
        Box::new(btr_model {
            sensor_names: names(model.sensor_names()),
            motor_names: names(model.motor_names()),
            model,
        })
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

unsafe fn store(out: *mut *mut btr_model, model: Model) -> btr_status {
    *out = Box::into_raw(btr_model::wrap(model));
    BTR_OK
}

/// Loads a demo-set file (SPEC §9). On success `*out` owns a new model (free it with
/// `btr_model_free`); on failure `*out` is not written.
#[no_mangle]
pub unsafe extern "C" fn btr_model_from_file(
    path: *const c_char,
    out: *mut *mut btr_model,
) -> btr_status {
    ffi_status!("btr_model_from_file", {
        if out.is_null() {
            return null("btr_model_from_file", "out");
        }
        let path = match text(path, "btr_model_from_file", "path") {
            Ok(p) => p,
            Err(status) => return status,
        };
        match Model::from_file(Path::new(path)) {
            Ok(model) => store(out, model),
            Err(e) => fail(&e),
        }
    })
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
#[no_mangle]
pub unsafe extern "C" fn btr_model_from_file_confined(
    path: *const c_char,
    out: *mut *mut btr_model,
) -> btr_status {
    ffi_status!("btr_model_from_file_confined", {
        const F: &str = "btr_model_from_file_confined";
        if out.is_null() {
            return null(F, "out");
        }
        let path = match text(path, F, "path") {
            Ok(p) => p,
            Err(status) => return status,
        };
        let limits = btr::Limits {
            confine_files: true,
            ..btr::Limits::default()
        };
        match btr::model::load_file_with_limits(Path::new(path), &limits) {
            Ok(model) => store(out, model),
            Err(e) => fail(&e),
        }
    })
}

/// Parses a demo-set document of `len` bytes (UTF-8, no terminator needed).
/// `{"file": …}` demonstrations resolve relative to the current directory.
#[no_mangle]
pub unsafe extern "C" fn btr_model_from_json(
    json: *const c_char,
    len: usize,
    out: *mut *mut btr_model,
) -> btr_status {
    ffi_status!("btr_model_from_json", {
        if out.is_null() {
            return null("btr_model_from_json", "out");
        }
        if json.is_null() {
            return null("btr_model_from_json", "json");
        }
        let bytes = std::slice::from_raw_parts(json.cast::<u8>(), len);
        let Ok(text) = std::str::from_utf8(bytes) else {
            return fail(&Error::parse(
                "btr_model_from_json: the document is not valid UTF-8",
            ));
        };
        match Model::from_json(text) {
            Ok(model) => store(out, model),
            Err(e) => fail(&e),
        }
    })
}

/// A model without demonstrations from `count` channel descriptions and the SPEC §8
/// default parameters (change them with `btr_model_set_param*`).
#[no_mangle]
pub unsafe extern "C" fn btr_model_new(
    channels: *const btr_channel,
    count: usize,
    out: *mut *mut btr_model,
) -> btr_status {
    ffi_status!("btr_model_new", {
        const F: &str = "btr_model_new";
        if out.is_null() {
            return null(F, "out");
        }
        if channels.is_null() {
            return null(F, "channels");
        }
        let mut list = Vec::with_capacity(count);
        for (index, c) in std::slice::from_raw_parts(channels, count)
            .iter()
            .enumerate()
        {
            let name = match text(c.name, F, &format!("channels[{index}].name")) {
                Ok(n) => n,
                Err(status) => return status,
            };
            let channel = match c.kind {
                BTR_CHANNEL_SENSOR => {
                    Channel::sensor(name, c.min, c.max, c.sigma).with_weight(c.weight)
                }
                BTR_CHANNEL_MOTOR => Channel::motor(name, c.min, c.max),
                other => {
                    return fail(&Error::invalid(format!(
                        "{F}: channels[{index}] ('{name}'): unknown kind {other}"
                    )))
                }
            };
            list.push(channel);
        }
        match Model::new(list, Params::default()) {
            Ok(model) => store(out, model),
            Err(e) => fail(&e.context(F)),
        }
    })
}

unsafe fn set_param(
    function: &str,
    model: *mut btr_model,
    name: *const c_char,
    value: ParamValue,
) -> btr_status {
    let Some(model) = model.as_mut() else {
        return null(function, "model");
    };
    let name = match text(name, function, "name") {
        Ok(n) => n,
        Err(status) => return status,
    };
    let mut params = model.model.params().clone();
    if let Err(e) = params.set(name, value) {
        return fail(&e.context(function));
    }
    match model.model.set_params(params) {
        Ok(()) => BTR_OK,
        Err(e) => fail(&e.context(function)),
    }
}

/// Sets a numeric SPEC §8 parameter by name ("theta_tau", "oversampling", …; integer
/// parameters need an integral value). Replays made before keep their parameters.
/// Unknown names and invalid values fail and change nothing.
#[no_mangle]
pub unsafe extern "C" fn btr_model_set_param(
    model: *mut btr_model,
    name: *const c_char,
    value: f64,
) -> btr_status {
    ffi_status!("btr_model_set_param", {
        set_param(
            "btr_model_set_param",
            model,
            name,
            ParamValue::Number(value),
        )
    })
}

/// Sets a text SPEC §8 parameter by name: "normalization" ("range"/"none"),
/// "observation_model" ("gaussian"/"cauchy"), "command_mode" ("mean"/"most_likely").
#[no_mangle]
pub unsafe extern "C" fn btr_model_set_param_string(
    model: *mut btr_model,
    name: *const c_char,
    value: *const c_char,
) -> btr_status {
    ffi_status!("btr_model_set_param_string", {
        let value = match text(value, "btr_model_set_param_string", "value") {
            Ok(v) => v,
            Err(status) => return status,
        };
        set_param(
            "btr_model_set_param_string",
            model,
            name,
            ParamValue::Text(value),
        )
    })
}

/// Reads a numeric SPEC §8 parameter by name into `*value`.
#[no_mangle]
pub unsafe extern "C" fn btr_model_get_param(
    model: *const btr_model,
    name: *const c_char,
    value: *mut f64,
) -> btr_status {
    ffi_status!("btr_model_get_param", {
        const F: &str = "btr_model_get_param";
        let Some(model) = model.as_ref() else {
            return null(F, "model");
        };
        if value.is_null() {
            return null(F, "value");
        }
        let name = match text(name, F, "name") {
            Ok(n) => n,
            Err(status) => return status,
        };
        match model.model.params().get(name) {
            Ok(ParamValue::Number(x)) => {
                *value = x;
                BTR_OK
            }
            Ok(ParamValue::Integer(n)) => {
                *value = n as f64;
                BTR_OK
            }
            Ok(ParamValue::Text(_)) => fail(&Error::new(
                ErrorKind::InvalidArgument,
                format!("{F}: parameter '{name}' is not a number (it is set as a string)"),
            )),
            Err(e) => fail(&e.context(F)),
        }
    })
}

/// Adds a demonstration of `samples` samples: `sensors` is `samples × sensor_count`
/// and `motors` `samples × motor_count` values, row-major, raw units; both are copied.
/// Replays made before keep the demonstrations they had. On error nothing changes.
#[no_mangle]
pub unsafe extern "C" fn btr_model_add_demo(
    model: *mut btr_model,
    sensors: *const f64,
    motors: *const f64,
    samples: usize,
) -> btr_status {
    ffi_status!("btr_model_add_demo", {
        const F: &str = "btr_model_add_demo";
        let Some(model) = model.as_mut() else {
            return null(F, "model");
        };
        let (ns, nm) = (model.model.sensor_count(), model.model.motor_count());
        let (Some(ls), Some(lm)) = (samples.checked_mul(ns), samples.checked_mul(nm)) else {
            return fail(&Error::invalid(format!(
                "{F}: {samples} samples is too many"
            )));
        };
        let sensors = match values(sensors, ls, F, "sensors") {
            Ok(v) => v,
            Err(status) => return status,
        };
        let motors = match values(motors, lm, F, "motors") {
            Ok(v) => v,
            Err(status) => return status,
        };
        let demo = match Demonstration::from_row_major(sensors, motors, samples, ns, nm) {
            Ok(d) => d,
            Err(e) => return fail(&e.context(F)),
        };
        match model.model.add_demo(demo) {
            Ok(()) => BTR_OK,
            Err(e) => fail(&e.context(F)),
        }
    })
}

/// Number of sensor channels n_s (0 for NULL).
#[no_mangle]
pub unsafe extern "C" fn btr_model_sensor_count(model: *const btr_model) -> usize {
    super::boundary("btr_model_sensor_count", 0, || {
        model.as_ref().map_or(0, |m| m.model.sensor_count())
    })
}

/// Number of motor channels n_m (0 for NULL).
#[no_mangle]
pub unsafe extern "C" fn btr_model_motor_count(model: *const btr_model) -> usize {
    super::boundary("btr_model_motor_count", 0, || {
        model.as_ref().map_or(0, |m| m.model.motor_count())
    })
}

/// Number of demonstrations N (0 for NULL).
#[no_mangle]
pub unsafe extern "C" fn btr_model_demo_count(model: *const btr_model) -> usize {
    super::boundary("btr_model_demo_count", 0, || {
        model.as_ref().map_or(0, |m| m.model.demo_count())
    })
}

/// Number of samples of demonstration `demo` (0 if it does not exist or for NULL).
#[no_mangle]
pub unsafe extern "C" fn btr_model_demo_length(model: *const btr_model, demo: usize) -> usize {
    super::boundary("btr_model_demo_length", 0, || {
        model
            .as_ref()
            .and_then(|m| m.model.demo_lengths().get(demo).copied())
            .unwrap_or(0)
    })
}

/// Name of sensor channel `index`, NUL-terminated; owned by the model and valid until
/// it is freed. NULL if `index` is out of range or `model` is NULL.
#[no_mangle]
pub unsafe extern "C" fn btr_model_sensor_name(
    model: *const btr_model,
    index: usize,
) -> *const c_char {
    super::boundary("btr_model_sensor_name", std::ptr::null(), || {
        model
            .as_ref()
            .and_then(|m| m.sensor_names.get(index))
            .map_or(std::ptr::null(), |n| n.as_ptr())
    })
}

/// Name of motor channel `index` (as `btr_model_sensor_name`).
#[no_mangle]
pub unsafe extern "C" fn btr_model_motor_name(
    model: *const btr_model,
    index: usize,
) -> *const c_char {
    super::boundary("btr_model_motor_name", std::ptr::null(), || {
        model
            .as_ref()
            .and_then(|m| m.motor_names.get(index))
            .map_or(std::ptr::null(), |n| n.as_ptr())
    })
}

/// Frees a model. Replays made from it stay valid. NULL is a no-op.
#[no_mangle]
pub unsafe extern "C" fn btr_model_free(model: *mut btr_model) {
    super::boundary("btr_model_free", (), || {
        if !model.is_null() {
            drop(Box::from_raw(model));
        }
    })
}

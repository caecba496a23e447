//! Every way a C call can fail, pinned: each export is called with every combination
//! of NULL pointer arguments and with every bad value it checks, and the transcript of
//! what it answered (status, this thread's last-error message, whether it wrote an
//! out-parameter or changed its object) must equal `failures.txt` beside this file.
//! A change of a status, of a message or of which argument is named first shows as a
//! diff of that file. Refresh it with `BTR_UPDATE_FAILURES=1 cargo test -p btr-capi
//! --test failures` when a message is meant to change.

use btr_capi::*;
use std::ffi::{c_char, CStr, CString};
use std::fmt::Write as _;
use std::path::{Path, PathBuf};
use std::ptr::{null, null_mut};

/// The repository, as the paths given to the calls spell it.
fn repository() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("..")
}

fn last_error() -> String {
    unsafe { CStr::from_ptr(btr_last_error()) }
        .to_string_lossy()
        .into_owned()
}

/// The lines of the transcript, with the machine's folders replaced by names.
struct Transcript {
    text: String,
    folders: Vec<(String, &'static str)>,
}

/// The message of the library's own error for the same input (its loaders, channels,
/// parameters and limits word their errors, tested where they are made): the
/// transcript shows it as `{library}`, and pins only what the C layer adds around it.
fn library<T>(result: btr::Result<T>) -> Option<String> {
    result.err().map(|e| e.message().to_string())
}

impl Transcript {
    fn line(&mut self, call: &str, answer: impl std::fmt::Display) {
        let mut line = format!("{call} -> {answer}");
        for (folder, name) in &self.folders {
            line = line.replace(folder.as_str(), name);
        }
        writeln!(self.text, "{line}").unwrap();
    }

    /// A call returning a status: the status, and the message when it failed. The last
    /// error is cleared first (by a call known to fail) so that a message shown is this
    /// call's.
    fn status(&mut self, call: &str, status: btr_status, note: &str) {
        self.status_of(call, status, note, None)
    }

    /// [`Transcript::status`] of a call whose message holds the library's `library`.
    fn status_of(&mut self, call: &str, status: btr_status, note: &str, library: Option<String>) {
        let name = unsafe { CStr::from_ptr(btr_status_string(status)) };
        let name = name.to_str().unwrap();
        let answer = if status < 0 {
            let mut message = last_error();
            if let Some(library) = library.filter(|l| message.contains(l.as_str())) {
                message = message.replace(&library, "{library}");
            }
            format!("{status} ({name}) {message:?}{note}")
        } else {
            format!("{status} ({name}){note}")
        };
        self.line(call, answer);
    }
}

/// Leaves a known message as the last error, so that a call which fails without
/// recording one would show it.
fn clear_last_error() {
    unsafe { btr_replay_reset(null_mut()) };
}

/// The name of argument `k` in `names`, `NULL` when `mask` has bit k.
fn arguments(names: &[&str], mask: u32) -> String {
    names
        .iter()
        .enumerate()
        .map(|(k, n)| {
            if mask & (1 << k) != 0 {
                format!("{n}=NULL")
            } else {
                n.to_string()
            }
        })
        .collect::<Vec<_>>()
        .join(", ")
}

/// Whether `mask` has bit `k`: that argument is passed as NULL.
fn is_null(mask: u32, k: usize) -> bool {
    mask & (1 << k) != 0
}

fn pointer<T>(mask: u32, k: usize, value: *const T) -> *const T {
    if is_null(mask, k) {
        null()
    } else {
        value
    }
}

fn pointer_mut<T>(mask: u32, k: usize, value: *mut T) -> *mut T {
    if is_null(mask, k) {
        null_mut()
    } else {
        value
    }
}

/// A model of two sensors and one motor with two demonstrations of four samples.
fn small_model() -> *mut btr_model {
    let channels = [
        btr_channel {
            name: c"left".as_ptr(),
            kind: BTR_CHANNEL_SENSOR,
            min: 0.0,
            max: 1.0,
            sigma: 0.1,
            weight: 1.0,
        },
        btr_channel {
            name: c"right".as_ptr(),
            kind: BTR_CHANNEL_SENSOR,
            min: 0.0,
            max: 1.0,
            sigma: 0.1,
            weight: 1.0,
        },
        btr_channel {
            name: c"speed".as_ptr(),
            kind: BTR_CHANNEL_MOTOR,
            min: -1.0,
            max: 1.0,
            sigma: 0.0,
            weight: 1.0,
        },
    ];
    let mut model = null_mut();
    unsafe {
        assert_eq!(btr_model_new(channels.as_ptr(), 3, &mut model), BTR_OK);
        let sensors = [0.1, 0.9, 0.2, 0.8, 0.3, 0.7, 0.4, 0.6];
        let motors = [1.0, 0.5, 0.0, -0.5];
        assert_eq!(
            btr_model_add_demo(model, sensors.as_ptr(), motors.as_ptr(), 4),
            BTR_OK
        );
        let sensors = [0.9, 0.1, 0.8, 0.2, 0.7, 0.3, 0.6, 0.4];
        let motors = [-1.0, -0.5, 0.0, 0.5];
        assert_eq!(
            btr_model_add_demo(model, sensors.as_ptr(), motors.as_ptr(), 4),
            BTR_OK
        );
    }
    model
}

/// A model of [`small_model`]'s channels and default parameters made in Rust, with
/// demonstrations as long as those of `model`.
fn rust_copy(model: *const btr_model) -> btr::Model {
    let channels = vec![
        btr::Channel::sensor("left", 0.0, 1.0, 0.1),
        btr::Channel::sensor("right", 0.0, 1.0, 0.1),
        btr::Channel::motor("speed", -1.0, 1.0),
    ];
    let mut copy = btr::Model::new(channels, btr::Params::default()).unwrap();
    for i in 0..unsafe { btr_model_demo_count(model) } {
        // their lengths, not their values, are in the errors of adding one more and of
        // making a replay too large
        let samples = unsafe { btr_model_demo_length(model, i) };
        let demo = btr::Demonstration::new(vec![vec![0.5, 0.5]; samples], vec![vec![0.0]; samples]);
        copy.add_demo(demo).unwrap();
    }
    copy
}

/// A model with the same channels and no demonstrations.
fn empty_model() -> *mut btr_model {
    let json = r#"{"channels": [
        {"name": "left", "kind": "sensor", "min": 0, "max": 1, "sigma": 0.1},
        {"name": "speed", "kind": "motor", "min": -1, "max": 1}], "demos": []}"#;
    let mut model = null_mut();
    let status = unsafe { btr_model_from_json(json.as_ptr().cast(), json.len(), &mut model) };
    assert_eq!(status, BTR_OK, "{}", last_error());
    model
}

/// A sentinel for out-parameters: a failed call must leave it.
fn sentinel<T>() -> *mut T {
    std::ptr::NonNull::<T>::dangling().as_ptr()
}

fn loading(t: &mut Transcript, dir: &Path) {
    let golden = CString::new(
        repository()
            .join("tests/golden/case-2.json")
            .to_str()
            .unwrap(),
    )
    .unwrap();
    let missing = CString::new(dir.join("missing.json").to_str().unwrap()).unwrap();
    let not_json = CString::new(
        repository()
            .join("tests/golden/README.md")
            .to_str()
            .unwrap(),
    )
    .unwrap();
    // a demo set whose CSV demonstration lies outside its folder
    let inner = dir.join("inner");
    std::fs::create_dir_all(&inner).unwrap();
    std::fs::write(dir.join("outside.csv"), "left,speed\n0.1,1\n0.2,0.5\n").unwrap();
    std::fs::write(
        inner.join("set.json"),
        r#"{"channels": [
            {"name": "left", "kind": "sensor", "min": 0, "max": 1, "sigma": 0.1},
            {"name": "speed", "kind": "motor", "min": -1, "max": 1}],
          "demos": [{"file": "../outside.csv"}]}"#,
    )
    .unwrap();
    let escaping = CString::new(inner.join("set.json").to_str().unwrap()).unwrap();
    let not_utf8: &[u8] = b"/tmp/\xff.json\0";
    type Load = unsafe extern "C" fn(*const c_char, *mut *mut btr_model) -> btr_status;
    let confined = btr::Limits {
        confine_files: true,
        ..btr::Limits::default()
    };
    let loaders: [(&str, Load, btr::Limits); 2] = [
        (
            "btr_model_from_file",
            btr_model_from_file,
            btr::Limits::default(),
        ),
        (
            "btr_model_from_file_confined",
            btr_model_from_file_confined,
            confined,
        ),
    ];
    for (name, load, limits) in loaders {
        for mask in 0..4 {
            let mut out = sentinel();
            clear_last_error();
            let status = unsafe {
                load(
                    pointer(mask, 0, golden.as_ptr()),
                    pointer_mut(mask, 1, &mut out),
                )
            };
            let note = written(out, status);
            t.status(
                &format!("{name}({})", arguments(&["path", "out"], mask)),
                status,
                &note,
            );
        }
        for (what, path) in [
            ("missing file", missing.as_ptr()),
            ("not JSON", not_json.as_ptr()),
            ("CSV outside the folder", escaping.as_ptr()),
            ("path not UTF-8", not_utf8.as_ptr().cast()),
        ] {
            let mut out = sentinel();
            clear_last_error();
            let status = unsafe { load(path, &mut out) };
            let note = written(out, status);
            let text = unsafe { CStr::from_ptr(path) }.to_str().ok();
            let library = text
                .and_then(|p| library(btr::model::load_file_with_limits(Path::new(p), &limits)));
            t.status_of(&format!("{name}({what})"), status, &note, library);
        }
    }
    let json = br#"{"channels": [{"name": "a", "kind": "sensor", "min": 0, "max": 1, "sigma": 0.1}, {"name": "v", "kind": "motor", "min": 0, "max": 1}], "demos": [{"sensors": [[0], [1]], "motors": [[0], [1]]}]}"#;
    for mask in 0..4 {
        let mut out = sentinel();
        clear_last_error();
        let status = unsafe {
            btr_model_from_json(
                pointer(mask, 0, json.as_ptr().cast()),
                json.len(),
                pointer_mut(mask, 1, &mut out),
            )
        };
        let note = written(out, status);
        t.status(
            &format!("btr_model_from_json({})", arguments(&["json", "out"], mask)),
            status,
            &note,
        );
    }
    // a length no memory holds: refused before the bytes are read
    for len in [isize::MAX as usize + 1, usize::MAX] {
        let mut out = sentinel();
        clear_last_error();
        let status = unsafe { btr_model_from_json(json.as_ptr().cast(), len, &mut out) };
        let note = written(out, status);
        t.status(&format!("btr_model_from_json(len={len})"), status, &note);
    }
    for (what, text) in [
        ("not UTF-8", &b"{\"channels\": \xff}"[..]),
        ("not JSON", b"{\"channels\": ["),
        ("no channels", b"{}"),
        ("unknown key", b"{\"chanels\": []}"),
        ("empty", b""),
    ] {
        let mut out = sentinel();
        clear_last_error();
        let status = unsafe { btr_model_from_json(text.as_ptr().cast(), text.len(), &mut out) };
        let note = written(out, status);
        let library = std::str::from_utf8(text)
            .ok()
            .and_then(|text| library(btr::Model::from_json(text)));
        t.status_of(
            &format!("btr_model_from_json({what})"),
            status,
            &note,
            library,
        );
    }
}

/// " (out written)" after a failure that wrote `out`, " (out set)" after a success that
/// did, " (out untouched)" otherwise; frees what a success made.
fn written(out: *mut btr_model, status: btr_status) -> String {
    if out == sentinel() {
        " (out untouched)".into()
    } else if status < 0 {
        " (out written)".into()
    } else {
        unsafe { btr_model_free(out) };
        " (out set)".into()
    }
}

/// The channels as the Rust API takes them, if their names and kinds can be read.
fn rust_channels(channels: &[btr_channel]) -> Option<Vec<btr::Channel>> {
    channels
        .iter()
        .map(|c| {
            if c.name.is_null() {
                return None;
            }
            let name = unsafe { CStr::from_ptr(c.name) }.to_str().ok()?;
            match c.kind {
                BTR_CHANNEL_SENSOR => {
                    Some(btr::Channel::sensor(name, c.min, c.max, c.sigma).with_weight(c.weight))
                }
                BTR_CHANNEL_MOTOR => Some(btr::Channel::motor(name, c.min, c.max)),
                _ => None,
            }
        })
        .collect()
}

fn building(t: &mut Transcript) {
    let channel = |name: *const c_char, kind, min, max, sigma, weight| btr_channel {
        name,
        kind,
        min,
        max,
        sigma,
        weight,
    };
    let sensor = || channel(c"a".as_ptr(), BTR_CHANNEL_SENSOR, 0.0, 1.0, 0.1, 1.0);
    let motor = || channel(c"v".as_ptr(), BTR_CHANNEL_MOTOR, 0.0, 1.0, 0.0, 0.0);
    let good = [sensor(), motor()];
    for mask in 0..4 {
        let mut out = sentinel();
        clear_last_error();
        let status = unsafe {
            btr_model_new(
                pointer(mask, 0, good.as_ptr()),
                2,
                pointer_mut(mask, 1, &mut out),
            )
        };
        let note = written(out, status);
        t.status(
            &format!("btr_model_new({})", arguments(&["channels", "out"], mask)),
            status,
            &note,
        );
    }
    // counts beyond max_channels, up to those whose byte size overflows: refused before
    // the array is read
    for count in [1025, usize::MAX / 40 + 1, usize::MAX / 2, usize::MAX] {
        let mut out = sentinel();
        clear_last_error();
        let status = unsafe { btr_model_new(good.as_ptr(), count, &mut out) };
        let note = written(out, status);
        t.status(&format!("btr_model_new(count={count})"), status, &note);
    }
    let not_utf8: &[u8] = b"\xff\0";
    let cases: Vec<(&str, Vec<btr_channel>)> = vec![
        ("no channels", vec![]),
        (
            "channels[1].name NULL",
            vec![
                sensor(),
                channel(null(), BTR_CHANNEL_MOTOR, 0.0, 1.0, 0.0, 0.0),
            ],
        ),
        (
            "channels[0].name not UTF-8",
            vec![
                channel(
                    not_utf8.as_ptr().cast(),
                    BTR_CHANNEL_SENSOR,
                    0.0,
                    1.0,
                    0.1,
                    1.0,
                ),
                motor(),
            ],
        ),
        (
            "unknown kind",
            vec![sensor(), channel(c"v".as_ptr(), 7, 0.0, 1.0, 0.0, 0.0)],
        ),
        (
            "sigma 0",
            vec![
                channel(c"a".as_ptr(), BTR_CHANNEL_SENSOR, 0.0, 1.0, 0.0, 1.0),
                motor(),
            ],
        ),
        (
            "duplicate name",
            vec![
                sensor(),
                channel(c"a".as_ptr(), BTR_CHANNEL_MOTOR, 0.0, 1.0, 0.0, 0.0),
            ],
        ),
        ("no motor", vec![sensor()]),
        (
            "min above max",
            vec![
                sensor(),
                channel(c"v".as_ptr(), BTR_CHANNEL_MOTOR, 1.0, 0.0, 0.0, 0.0),
            ],
        ),
        (
            "negative weight",
            vec![
                channel(c"a".as_ptr(), BTR_CHANNEL_SENSOR, 0.0, 1.0, 0.1, -1.0),
                motor(),
            ],
        ),
    ];
    for (what, channels) in cases {
        let mut out = sentinel();
        clear_last_error();
        let status = unsafe { btr_model_new(channels.as_ptr(), channels.len(), &mut out) };
        let note = written(out, status);
        let library = rust_channels(&channels)
            .and_then(|list| library(btr::Model::new(list, btr::Params::default())));
        t.status_of(&format!("btr_model_new({what})"), status, &note, library);
    }
}

/// The model's parameters, to show that a failed call left them as they were.
fn params(model: *const btr_model) -> String {
    let names = [
        c"theta_tau",
        c"theta_i",
        c"alpha",
        c"oversampling",
        c"window_cut",
        c"end_steps",
        c"end_probability",
        c"obs_epsilon",
        c"threads",
    ];
    names
        .iter()
        .map(|name| {
            let mut value = f64::NAN;
            unsafe { btr_model_get_param(model, name.as_ptr(), &mut value) };
            format!("{value}")
        })
        .collect::<Vec<_>>()
        .join(" ")
}

/// The library's error for setting `name` to `value` on a model with the default
/// parameters, as `btr_model_set_param*` do.
fn set_in_library(name: *const c_char, value: btr::params::ParamValue) -> Option<String> {
    let name = unsafe { CStr::from_ptr(name) }.to_str().ok()?;
    let channels = vec![
        btr::Channel::sensor("left", 0.0, 1.0, 0.1),
        btr::Channel::motor("speed", -1.0, 1.0),
    ];
    let mut model = btr::Model::new(channels, btr::Params::default()).unwrap();
    let mut params = model.params().clone();
    library(
        params
            .set(name, value)
            .and_then(|()| model.set_params(params)),
    )
}

fn parameters(t: &mut Transcript) {
    use btr::params::ParamValue;
    let model = small_model();
    let before = params(model);
    let unchanged = |model| {
        if params(model) == before {
            ""
        } else {
            " (parameters changed)"
        }
    };
    for mask in 0..4 {
        clear_last_error();
        let status = unsafe {
            btr_model_set_param(
                pointer_mut(mask, 0, model),
                pointer(mask, 1, c"theta_tau".as_ptr()),
                f64::NAN,
            )
        };
        t.status_of(
            &format!(
                "btr_model_set_param({}, value=NaN)",
                arguments(&["model", "name"], mask)
            ),
            status,
            unchanged(model),
            set_in_library(c"theta_tau".as_ptr(), ParamValue::Number(f64::NAN)),
        );
    }
    let not_utf8: &[u8] = b"\xfftheta\0";
    for (what, name, value) in [
        ("theta_tau = -1", c"theta_tau".as_ptr(), -1.0),
        ("oversampling = 2.5", c"oversampling".as_ptr(), 2.5),
        ("oversampling = 0", c"oversampling".as_ptr(), 0.0),
        ("threads = 1e9", c"threads".as_ptr(), 1e9),
        ("end_probability = 2", c"end_probability".as_ptr(), 2.0),
        ("theta_I = 1", c"theta_I".as_ptr(), 1.0),
        ("no_such_parameter = 1", c"no_such_parameter".as_ptr(), 1.0),
        ("normalization = 1", c"normalization".as_ptr(), 1.0),
        ("name not UTF-8", not_utf8.as_ptr().cast(), 1.0),
        ("alpha = inf", c"alpha".as_ptr(), f64::INFINITY),
        (
            "lost_threshold = inf",
            c"lost_threshold".as_ptr(),
            f64::INFINITY,
        ),
        ("lost_window = 0", c"lost_window".as_ptr(), 0.0),
        ("lost_level = 1", c"lost_level".as_ptr(), 1.0),
        ("lost_margin = -1", c"lost_margin".as_ptr(), -1.0),
        (
            "lost_hysteresis = NaN",
            c"lost_hysteresis".as_ptr(),
            f64::NAN,
        ),
    ] {
        clear_last_error();
        let status = unsafe { btr_model_set_param(model, name, value) };
        t.status_of(
            &format!("btr_model_set_param({what})"),
            status,
            unchanged(model),
            set_in_library(name, ParamValue::Number(value)),
        );
    }
    for mask in 0..8 {
        clear_last_error();
        let status = unsafe {
            btr_model_set_param_string(
                pointer_mut(mask, 0, model),
                pointer(mask, 1, c"normalization".as_ptr()),
                pointer(mask, 2, c"nothing".as_ptr()),
            )
        };
        t.status(
            &format!(
                "btr_model_set_param_string({}) nothing",
                arguments(&["model", "name", "value"], mask)
            ),
            status,
            unchanged(model),
        );
    }
    for (what, name, value) in [
        (
            "observation_model = laplace",
            c"observation_model",
            c"laplace",
        ),
        ("command_mode = median", c"command_mode", c"median"),
        (
            "observation_modle = cauchy",
            c"observation_modle",
            c"cauchy",
        ),
        ("theta_tau = fast", c"theta_tau", c"fast"),
        ("oversampling = 3", c"oversampling", c"3"),
    ] {
        clear_last_error();
        let status = unsafe { btr_model_set_param_string(model, name.as_ptr(), value.as_ptr()) };
        let library = value
            .to_str()
            .ok()
            .and_then(|value| set_in_library(name.as_ptr(), ParamValue::Text(value)));
        t.status_of(
            &format!("btr_model_set_param_string({what})"),
            status,
            unchanged(model),
            library,
        );
    }
    let not_utf8: &[u8] = b"gauss\xff\0";
    clear_last_error();
    let status = unsafe {
        btr_model_set_param_string(
            model,
            c"observation_model".as_ptr(),
            not_utf8.as_ptr().cast(),
        )
    };
    t.status(
        "btr_model_set_param_string(value not UTF-8)",
        status,
        unchanged(model),
    );
    for mask in 0..8 {
        let mut value = -123.0;
        clear_last_error();
        let status = unsafe {
            btr_model_get_param(
                pointer(mask, 0, model),
                pointer(mask, 1, c"theta_tau".as_ptr()),
                pointer_mut(mask, 2, &mut value),
            )
        };
        t.status(
            &format!(
                "btr_model_get_param({})",
                arguments(&["model", "name", "value"], mask)
            ),
            status,
            &format!(" value {value}"),
        );
    }
    for name in [
        c"normalization",
        c"observation_model",
        c"command_mode",
        c"thetatau",
        c"oversampling",
    ] {
        let mut value = -123.0;
        clear_last_error();
        let status = unsafe { btr_model_get_param(model, name.as_ptr(), &mut value) };
        let name = name.to_str().unwrap();
        t.status_of(
            &format!("btr_model_get_param({name})"),
            status,
            &format!(" value {value}"),
            library(btr::Params::default().get(name)),
        );
    }
    unsafe { btr_model_free(model) };
}

fn demonstrations(t: &mut Transcript) {
    let model = small_model();
    let count = || unsafe { btr_model_demo_count(model) };
    let unchanged = |before: usize| {
        if count() == before {
            String::new()
        } else {
            format!(" ({} demonstrations)", count())
        }
    };
    let sensors = [0.1, 0.9, 0.2, 0.8, 0.3, 0.7];
    let motors = [1.0, 0.5, 0.0];
    for mask in 0..8 {
        let before = count();
        clear_last_error();
        let status = unsafe {
            btr_model_add_demo(
                pointer_mut(mask, 0, model),
                pointer(mask, 1, sensors.as_ptr()),
                pointer(mask, 2, motors.as_ptr()),
                3,
            )
        };
        let note = unchanged(before);
        t.status(
            &format!(
                "btr_model_add_demo({}, samples=3)",
                arguments(&["model", "sensors", "motors"], mask)
            ),
            status,
            &note,
        );
    }
    let nan_row = [0.1, f64::NAN, 0.2, 0.8];
    let inf_motor = [f64::INFINITY, 0.0];
    for (what, sensors, motors, samples) in [
        ("samples=0, NULL arrays", null(), null(), 0),
        ("samples=1", sensors.as_ptr(), motors.as_ptr(), 1),
        (
            "samples=usize::MAX",
            sensors.as_ptr(),
            motors.as_ptr(),
            usize::MAX,
        ),
        (
            "samples=usize::MAX/2",
            sensors.as_ptr(),
            motors.as_ptr(),
            usize::MAX / 2,
        ),
        (
            "samples=1000001",
            sensors.as_ptr(),
            motors.as_ptr(),
            1_000_001,
        ),
        ("NaN sensor", nan_row.as_ptr(), motors.as_ptr(), 2),
        ("inf motor", sensors.as_ptr(), inf_motor.as_ptr(), 2),
    ] {
        let before = count();
        clear_last_error();
        let status = unsafe { btr_model_add_demo(model, sensors, motors, samples) };
        let note = unchanged(before);
        // the same demonstration added in Rust to a model of as many demonstrations
        let library = (samples < 4).then(|| {
            let values = |p: *const f64, n: usize| {
                if n == 0 {
                    &[][..]
                } else {
                    unsafe { std::slice::from_raw_parts(p, n) }
                }
            };
            let (sensors, motors) = (values(sensors, 2 * samples), values(motors, samples));
            let mut model = rust_copy(model);
            library(
                btr::Demonstration::from_row_major(sensors, motors, samples, 2, 1)
                    .and_then(|demo| model.add_demo(demo)),
            )
        });
        t.status_of(
            &format!("btr_model_add_demo({what})"),
            status,
            &note,
            library.flatten(),
        );
    }
    unsafe { btr_model_free(model) };
}

/// The queries that answer with a value: what they give for NULL and out of range.
fn queries(t: &mut Transcript) {
    let model = small_model();
    let name = |p: *const c_char| {
        if p.is_null() {
            "NULL".to_string()
        } else {
            format!("{:?}", unsafe { CStr::from_ptr(p) })
        }
    };
    unsafe {
        for (what, m) in [("NULL", null()), ("model", model.cast_const())] {
            t.line(
                &format!("btr_model_sensor_count({what})"),
                btr_model_sensor_count(m),
            );
            t.line(
                &format!("btr_model_motor_count({what})"),
                btr_model_motor_count(m),
            );
            t.line(
                &format!("btr_model_demo_count({what})"),
                btr_model_demo_count(m),
            );
            for index in [0, 1, 2, usize::MAX] {
                t.line(
                    &format!("btr_model_demo_length({what}, {index})"),
                    btr_model_demo_length(m, index),
                );
                t.line(
                    &format!("btr_model_sensor_name({what}, {index})"),
                    name(btr_model_sensor_name(m, index)),
                );
                t.line(
                    &format!("btr_model_motor_name({what}, {index})"),
                    name(btr_model_motor_name(m, index)),
                );
            }
        }
        for mask in 0..4 {
            for index in [0, 1, 2, usize::MAX] {
                let mut weight = -123.0;
                clear_last_error();
                let status = btr_model_sensor_weight(
                    pointer(mask, 0, model.cast_const()),
                    index,
                    pointer_mut(mask, 1, &mut weight),
                );
                let model_arg = if is_null(mask, 0) {
                    "model=NULL"
                } else {
                    "model"
                };
                let weight_arg = if is_null(mask, 1) {
                    "weight=NULL"
                } else {
                    "weight"
                };
                t.status(
                    &format!("btr_model_sensor_weight({model_arg}, {index}, {weight_arg})"),
                    status,
                    &format!(" weight {weight}"),
                );
            }
        }
        btr_model_free(null_mut());
        t.line("btr_model_free(NULL)", "nothing");
        let mut replay = null_mut();
        assert_eq!(btr_replay_new(model, &mut replay), BTR_OK);
        for (what, r) in [("NULL", null()), ("replay", replay.cast_const())] {
            t.line(
                &format!("btr_replay_finished({what})"),
                btr_replay_finished(r),
            );
            t.line(
                &format!("btr_replay_end_probability({what})"),
                btr_replay_end_probability(r),
            );
            t.line(
                &format!("btr_replay_surprise({what})"),
                btr_replay_surprise(r),
            );
            t.line(&format!("btr_replay_lost({what})"), btr_replay_lost(r));
            t.line(
                &format!("btr_replay_lost_statistic({what})"),
                btr_replay_lost_statistic(r),
            );
            t.line(
                &format!("btr_replay_demo_count({what})"),
                btr_replay_demo_count(r),
            );
            t.line(
                &format!("btr_replay_sensor_count({what})"),
                btr_replay_sensor_count(r),
            );
            t.line(
                &format!("btr_replay_motor_count({what})"),
                btr_replay_motor_count(r),
            );
            t.line(
                &format!("btr_replay_step_count({what})"),
                btr_replay_step_count(r),
            );
            for index in [0, 1, 2, usize::MAX] {
                t.line(
                    &format!("btr_replay_demo_length({what}, {index})"),
                    btr_replay_demo_length(r, index),
                );
            }
        }
        btr_replay_free(null_mut());
        t.line("btr_replay_free(NULL)", "nothing");
        btr_replay_free(replay);
        btr_model_free(model);
        for status in -10..=2 {
            t.line(
                &format!("btr_status_string({status})"),
                name(btr_status_string(status)),
            );
        }
        t.line(
            "btr_version()",
            name(btr_version()) == format!("{:?}", env!("CARGO_PKG_VERSION")),
        );
        let count = btr_param_count();
        t.line("btr_param_count()", count);
        for index in (0..=count).chain([usize::MAX]) {
            t.line(
                &format!("btr_param_name({index})"),
                name(btr_param_name(index)),
            );
            for mask in 0..2 {
                let mut kind: btr_param_type = -100;
                clear_last_error();
                let status = btr_param_kind(index, pointer_mut(mask, 0, &mut kind));
                let note = if kind == -100 {
                    String::new()
                } else {
                    format!(" (kind {kind})")
                };
                t.status(
                    &format!("btr_param_kind({index}, {})", arguments(&["kind"], mask)),
                    status,
                    &note,
                );
            }
        }
    }
}

fn replays(t: &mut Transcript) {
    let model = small_model();
    let empty = empty_model();
    for mask in 0..4 {
        let mut out = sentinel();
        clear_last_error();
        let status =
            unsafe { btr_replay_new(pointer(mask, 0, model), pointer_mut(mask, 1, &mut out)) };
        let note = if out == sentinel() {
            " (out untouched)"
        } else {
            unsafe { btr_replay_free(out) };
            " (out set)"
        };
        t.status(
            &format!("btr_replay_new({})", arguments(&["model", "out"], mask)),
            status,
            note,
        );
    }
    let mut out = sentinel();
    clear_last_error();
    let status = unsafe { btr_replay_new(empty, &mut out) };
    assert_eq!(out, sentinel());
    t.status("btr_replay_new(no demonstrations)", status, "");
    // beyond max_step_work, then beyond max_latent_cells (with a long demonstration)
    for extra in [0, 2000] {
        let big = small_model();
        unsafe {
            assert_eq!(
                btr_model_set_param(big, c"oversampling".as_ptr(), 1e5),
                BTR_OK
            );
            if extra > 0 {
                let sensors = vec![0.5; 2 * extra];
                let motors = vec![0.0; extra];
                let status = btr_model_add_demo(big, sensors.as_ptr(), motors.as_ptr(), extra);
                assert_eq!(status, BTR_OK);
            }
        }
        let mut out = sentinel();
        clear_last_error();
        let status = unsafe { btr_replay_new(big, &mut out) };
        assert_eq!(out, sentinel());
        let mut copy = rust_copy(big);
        let params = btr::Params {
            oversampling: 100_000,
            ..btr::Params::default()
        };
        copy.set_params(params).unwrap();
        t.status_of(
            &format!(
                "btr_replay_new(oversampling = 100000, {} samples)",
                8 + extra
            ),
            status,
            "",
            library(copy.replay()),
        );
        unsafe { btr_model_free(big) };
    }
    let mut replay = null_mut();
    unsafe { assert_eq!(btr_replay_new(model, &mut replay), BTR_OK) };
    let state = |replay: *const btr_replay| {
        let mut p = [f64::NAN; 2];
        unsafe { btr_replay_trajectory_probabilities(replay, p.as_mut_ptr(), 2) };
        format!(
            "step {} p {:?}",
            unsafe { btr_replay_step_count(replay) },
            p
        )
    };
    // one step, so that a failure's "state unchanged" is not the initial state
    let mut command = [0.0];
    unsafe {
        assert!(btr_replay_step(replay, [0.15, 0.85].as_ptr(), 2, command.as_mut_ptr(), 1) >= 0)
    };
    let before = state(replay);
    let note = |replay, command: f64| {
        let mut note = String::new();
        if state(replay) != before {
            note.push_str(" (state changed)");
        }
        if command != -7.0 {
            note.push_str(&format!(" (command {command})"));
        }
        note
    };
    let observation = [0.2, 0.8];
    for mask in 0..8 {
        let mut command = [-7.0];
        clear_last_error();
        let status = unsafe {
            btr_replay_step(
                pointer_mut(mask, 0, replay),
                pointer(mask, 1, observation.as_ptr()),
                2,
                pointer_mut(mask, 2, command.as_mut_ptr()),
                1,
            )
        };
        let note = if status >= 0 {
            unsafe { btr_replay_reset(replay) };
            unsafe { btr_replay_step(replay, [0.15, 0.85].as_ptr(), 2, [0.0].as_mut_ptr(), 1) };
            " (stepped)".to_string()
        } else {
            note(replay, command[0])
        };
        t.status(
            &format!(
                "btr_replay_step({}, sensors=2, motors=1)",
                arguments(&["replay", "observation", "command"], mask)
            ),
            status,
            &note,
        );
    }
    let inf = [f64::INFINITY, 0.5];
    let minus_inf = [0.5, f64::NEG_INFINITY];
    for (what, observation, sensors, motors) in [
        ("sensors=1", observation.as_ptr(), 1, 1),
        ("sensors=3", observation.as_ptr(), 3, 1),
        ("motors=0", observation.as_ptr(), 2, 0),
        ("motors=2", observation.as_ptr(), 2, 2),
        ("sensors=0, motors=0, NULL observation", null(), 0, 0),
        ("observation[0] = inf", inf.as_ptr(), 2, 1),
        ("observation[1] = -inf", minus_inf.as_ptr(), 2, 1),
    ] {
        let mut command = [-7.0, -7.0];
        clear_last_error();
        let status =
            unsafe { btr_replay_step(replay, observation, sensors, command.as_mut_ptr(), motors) };
        let note = note(replay, command[0]);
        t.status(&format!("btr_replay_step({what})"), status, &note);
    }
    for mask in 0..4 {
        let mut p = [-7.0; 2];
        clear_last_error();
        let status = unsafe {
            btr_replay_trajectory_probabilities(
                pointer(mask, 0, replay),
                pointer_mut(mask, 1, p.as_mut_ptr()),
                2,
            )
        };
        let note = if status < 0 {
            format!(" out {p:?}")
        } else {
            String::new()
        };
        t.status(
            &format!(
                "btr_replay_trajectory_probabilities({}, n=2)",
                arguments(&["replay", "out"], mask)
            ),
            status,
            &note,
        );
    }
    for n in [0, 1, 3] {
        let mut p = [-7.0; 3];
        clear_last_error();
        let status = unsafe { btr_replay_trajectory_probabilities(replay, p.as_mut_ptr(), n) };
        t.status(
            &format!("btr_replay_trajectory_probabilities(n={n})"),
            status,
            &format!(" out {p:?}"),
        );
    }
    for mask in 0..4 {
        let mut p = [-7.0; 4];
        clear_last_error();
        let status = unsafe {
            btr_replay_time_distribution(
                pointer(mask, 0, replay),
                1,
                pointer_mut(mask, 1, p.as_mut_ptr()),
                4,
            )
        };
        let note = if status < 0 {
            format!(" out {p:?}")
        } else {
            String::new()
        };
        t.status(
            &format!(
                "btr_replay_time_distribution({}, demo=1, n=4)",
                arguments(&["replay", "out"], mask)
            ),
            status,
            &note,
        );
    }
    for (demo, n) in [(2, 4), (usize::MAX, 4), (0, 3), (0, 5), (1, 0)] {
        let mut p = [-7.0; 5];
        clear_last_error();
        let status = unsafe { btr_replay_time_distribution(replay, demo, p.as_mut_ptr(), n) };
        t.status(
            &format!("btr_replay_time_distribution(demo={demo}, n={n})"),
            status,
            &format!(" out {p:?}"),
        );
    }
    for mask in 0..8 {
        let (mut demo, mut sample) = (77, 77);
        clear_last_error();
        let status = unsafe {
            btr_replay_most_likely(
                pointer(mask, 0, replay),
                pointer_mut(mask, 1, &mut demo),
                pointer_mut(mask, 2, &mut sample),
            )
        };
        t.status(
            &format!(
                "btr_replay_most_likely({})",
                arguments(&["replay", "demo", "sample"], mask)
            ),
            status,
            &format!(" demo {demo} sample {sample}"),
        );
    }
    degenerate(t);
    clear_last_error();
    let status = unsafe { btr_replay_reset(null_mut()) };
    t.status("btr_replay_reset(replay=NULL)", status, "");
    let status = unsafe { btr_replay_reset(replay) };
    t.status(
        "btr_replay_reset(replay)",
        status,
        &format!(" {}", state(replay)),
    );
    unsafe {
        btr_replay_free(replay);
        btr_model_free(model);
        btr_model_free(empty);
    }
}

/// A step whose every likelihood underflows to 0: a sensor of weight 1e300 whose σ is
/// the whole range, α = ε = 0 (as in tests/alloc.rs).
fn degenerate(t: &mut Transcript) {
    let channels = [
        btr_channel {
            name: c"lidar".as_ptr(),
            kind: BTR_CHANNEL_SENSOR,
            min: 0.0,
            max: 1.0,
            sigma: 1.0,
            weight: 1e300,
        },
        btr_channel {
            name: c"speed".as_ptr(),
            kind: BTR_CHANNEL_MOTOR,
            min: -1.0,
            max: 1.0,
            sigma: 0.0,
            weight: 0.0,
        },
    ];
    let (mut model, mut replay) = (null_mut(), null_mut());
    unsafe {
        assert_eq!(btr_model_new(channels.as_ptr(), 2, &mut model), BTR_OK);
        for (name, value) in [(c"alpha", 0.0), (c"obs_epsilon", 0.0)] {
            assert_eq!(btr_model_set_param(model, name.as_ptr(), value), BTR_OK);
        }
        let sensors: Vec<f64> = (0..10).map(|t| 0.09 * t as f64).collect();
        let motors = [0.5; 10];
        let status = btr_model_add_demo(model, sensors.as_ptr(), motors.as_ptr(), 10);
        assert_eq!(status, BTR_OK);
        assert_eq!(btr_replay_new(model, &mut replay), BTR_OK);
        let mut command = [-7.0];
        clear_last_error();
        let status = btr_replay_step(replay, [0.5].as_ptr(), 1, command.as_mut_ptr(), 1);
        t.status(
            "btr_replay_step(every likelihood 0)",
            status,
            &format!(
                " command {} step {}",
                command[0],
                btr_replay_step_count(replay)
            ),
        );
        btr_replay_free(replay);
        btr_model_free(model);
    }
}

/// `btr_model_calibrate`: NULLs, too few demonstrations, too short to fill the window,
/// too many threads; the threshold written and set only on success.
fn calibrating(t: &mut Transcript) {
    let threshold_of = |model: *const btr_model| {
        let mut h = -123.0;
        unsafe { btr_model_get_param(model, c"lost_threshold".as_ptr(), &mut h) };
        h
    };
    let model = small_model();
    unsafe { btr_model_set_param(model, c"lost_window".as_ptr(), 2.0) };
    for mask in 0..4 {
        let mut h = -123.0;
        unsafe { btr_model_set_param(model, c"lost_threshold".as_ptr(), f64::NAN) };
        clear_last_error();
        let status = unsafe {
            btr_model_calibrate(pointer_mut(mask, 0, model), 1, pointer_mut(mask, 1, &mut h))
        };
        t.status(
            &format!(
                "btr_model_calibrate({}, threads=1)",
                arguments(&["model", "threshold"], mask)
            ),
            status,
            &format!(" threshold {h}, lost_threshold {}", threshold_of(model)),
        );
    }
    let short = small_model(); // 4 samples, a window of 5
    let empty = empty_model();
    let one = empty_model();
    let row = [0.5, 0.0, 0.5, 0.0, 0.5, 0.0];
    unsafe { btr_model_add_demo(one, row.as_ptr(), row.as_ptr(), 3) };
    for (what, m, threads) in [
        ("window longer than the demonstrations", short, 1),
        ("no demonstrations", empty, 1),
        ("one demonstration", one, 1),
        ("threads=257", model, 257),
    ] {
        let mut h = -123.0;
        clear_last_error();
        let status = unsafe { btr_model_calibrate(m, threads, &mut h) };
        t.status(
            &format!("btr_model_calibrate({what})"),
            status,
            &format!(" threshold {h}, lost_threshold {}", threshold_of(m)),
        );
    }
    for m in [model, short, empty, one] {
        unsafe { btr_model_free(m) };
    }
}

/// A model of [`small_model`]'s channels with three demonstrations of 40 samples along
/// one path at three speeds: one that can be scored and tuned.
fn scorable_model() -> *mut btr_model {
    let model = empty_model_of_small_channels();
    for speed in [0.9, 1.0, 1.1] {
        let (mut sensors, mut motors) = (Vec::new(), Vec::new());
        for t in 0..40 {
            let s = t as f64 * speed / 40.0 * std::f64::consts::TAU;
            sensors.extend([0.5 + 0.4 * s.sin(), 0.5 + 0.4 * s.cos()]);
            motors.push((1.5 * s).sin());
        }
        let status =
            unsafe { btr_model_add_demo(model, sensors.as_ptr(), motors.as_ptr(), motors.len()) };
        assert_eq!(status, BTR_OK, "{}", last_error());
    }
    model
}

/// [`small_model`]'s channels without demonstrations.
fn empty_model_of_small_channels() -> *mut btr_model {
    let json = r#"{"channels": [
        {"name": "left", "kind": "sensor", "min": 0, "max": 1, "sigma": 0.1},
        {"name": "right", "kind": "sensor", "min": 0, "max": 1, "sigma": 0.1},
        {"name": "speed", "kind": "motor", "min": -1, "max": 1}], "demos": []}"#;
    let mut model = null_mut();
    let status = unsafe { btr_model_from_json(json.as_ptr().cast(), json.len(), &mut model) };
    assert_eq!(status, BTR_OK, "{}", last_error());
    model
}

/// The model's parameters and σ, to show that a failed call left them as they were.
fn params_and_sigmas(model: *const btr_model) -> String {
    let sigmas: Vec<String> = (0..unsafe { btr_model_sensor_count(model) })
        .map(|k| {
            let mut sigma = f64::NAN;
            unsafe { btr_model_sensor_sigma(model, k, &mut sigma) };
            format!("{sigma}")
        })
        .collect();
    format!("{} σ {}", params(model), sigmas.join(" "))
}

fn tuning(t: &mut Transcript) {
    unsafe {
        for mask in 0..2 {
            let mut options: btr_tune_options = std::mem::zeroed();
            options.seed = 77;
            clear_last_error();
            let status = btr_tune_options_default(pointer_mut(mask, 0, &mut options));
            let note = if options.seed == 77 {
                " (options untouched)".to_string()
            } else {
                format!(
                    " (max_evaluations {} max_seconds {} only NULL {} seed {} threads {})",
                    options.max_evaluations,
                    options.max_seconds,
                    options.only.is_null(),
                    options.seed,
                    options.threads
                )
            };
            t.status(
                &format!(
                    "btr_tune_options_default({})",
                    arguments(&["options"], mask)
                ),
                status,
                &note,
            );
        }
        // the score: every NULL, then demo sets that cannot be scored
        let model = scorable_model();
        let one = empty_model_of_small_channels();
        let samples = [0.2, 0.8, 0.3, 0.7, 0.4, 0.6, 0.5, 0.5, 0.6, 0.4];
        let motors = [0.0, 0.1, 0.2, 0.3, 0.4];
        assert_eq!(
            btr_model_add_demo(one, samples.as_ptr(), motors.as_ptr(), 5),
            BTR_OK
        );
        let none = empty_model_of_small_channels();
        let short = small_model();
        for mask in 0..4 {
            let mut score = btr_score {
                value: -1.0,
                ..Default::default()
            };
            clear_last_error();
            let status = btr_model_score(
                pointer(mask, 0, model.cast_const()),
                1,
                pointer_mut(mask, 1, &mut score),
            );
            let note = if score.value == -1.0 {
                " (score untouched)".to_string()
            } else {
                format!(" (folds {})", score.folds)
            };
            t.status(
                &format!(
                    "btr_model_score({}, 1, {})",
                    arguments(&["model"], mask & 1),
                    arguments(&["score"], mask >> 1)
                ),
                status,
                &note,
            );
        }
        for (what, m) in [
            ("one demonstration", one),
            ("no demonstration", none),
            ("demonstrations of 4 samples", short),
        ] {
            let mut score = btr_score {
                value: -1.0,
                ..Default::default()
            };
            clear_last_error();
            let status = btr_model_score(m, 0, &mut score);
            let note = if score.value == -1.0 {
                " (score untouched)"
            } else {
                " (score written)"
            };
            t.status(&format!("btr_model_score({what})"), status, note);
        }
        // the tuner: every NULL, then bad options; a failure changes neither the model
        // nor the result
        let before = params_and_sigmas(model);
        let mut defaults: btr_tune_options = std::mem::zeroed();
        assert_eq!(btr_tune_options_default(&mut defaults), BTR_OK);
        for mask in 1..4 {
            let mut result = btr_tune_result {
                evaluations: -1.0,
                ..Default::default()
            };
            clear_last_error();
            let status = btr_model_tune(
                pointer_mut(mask, 0, model),
                &defaults,
                pointer_mut(mask, 1, &mut result),
            );
            let unchanged = params_and_sigmas(model) == before && result.evaluations == -1.0;
            t.status(
                &format!(
                    "btr_model_tune({}, options, {})",
                    arguments(&["model"], mask & 1),
                    arguments(&["result"], mask >> 1)
                ),
                status,
                if unchanged {
                    " (model and result unchanged)"
                } else {
                    " (CHANGED)"
                },
            );
        }
        let bad_utf8 = [0xffu8, 0];
        let options = |f: &dyn Fn(&mut btr_tune_options)| {
            let mut o = defaults;
            f(&mut o);
            o
        };
        let cases: [(&str, btr_tune_options); 6] = [
            ("max_evaluations -1", options(&|o| o.max_evaluations = -1.0)),
            (
                "max_evaluations NaN",
                options(&|o| o.max_evaluations = f64::NAN),
            ),
            ("max_seconds -1", options(&|o| o.max_seconds = -1.0)),
            (
                "only \"theta_tua\"",
                options(&|o| o.only = c"theta_tua".as_ptr()),
            ),
            (
                "only \"alpha,sigma.lfet\"",
                options(&|o| o.only = c"alpha,sigma.lfet".as_ptr()),
            ),
            (
                "only not UTF-8",
                options(&|o| o.only = bad_utf8.as_ptr().cast()),
            ),
        ];
        for (what, o) in cases {
            let mut result = btr_tune_result {
                evaluations: -1.0,
                ..Default::default()
            };
            clear_last_error();
            let status = btr_model_tune(model, &o, &mut result);
            let unchanged = params_and_sigmas(model) == before && result.evaluations == -1.0;
            t.status(
                &format!("btr_model_tune({what})"),
                status,
                if unchanged {
                    " (model and result unchanged)"
                } else {
                    " (CHANGED)"
                },
            );
        }
        for (what, m) in [
            ("one demonstration", one),
            ("no demonstration", none),
            ("demonstrations of 4 samples", short),
        ] {
            let was = params_and_sigmas(m);
            let mut result = btr_tune_result {
                evaluations: -1.0,
                ..Default::default()
            };
            clear_last_error();
            let status = btr_model_tune(m, null(), &mut result);
            let unchanged = params_and_sigmas(m) == was && result.evaluations == -1.0;
            t.status(
                &format!("btr_model_tune({what})"),
                status,
                if unchanged {
                    " (model and result unchanged)"
                } else {
                    " (CHANGED)"
                },
            );
        }
        // a budget of one evaluation: the start, scored
        let mut result = btr_tune_result::default();
        let o = options(&|o| o.max_evaluations = 1.0);
        let status = btr_model_tune(model, &o, &mut result);
        t.status(
            "btr_model_tune(max_evaluations 1)",
            status,
            &format!(
                " (evaluations {} points {} stop {} chosen = start {}; parameters unchanged {})",
                result.evaluations,
                result.points,
                result.stop,
                result.chosen.value == result.start.value,
                params_and_sigmas(model) == before
            ),
        );
        // options NULL: the defaults
        let fresh = scorable_model();
        let mut result = btr_tune_result::default();
        let status = btr_model_tune(fresh, null(), &mut result);
        t.status(
            "btr_model_tune(model, options=NULL, result)",
            status,
            &format!(
                " (points {} chosen ≤ start {}; parameters changed {})",
                result.points,
                result.chosen.value <= result.start.value,
                params_and_sigmas(fresh) != before
            ),
        );
        btr_model_free(fresh);
        for mask in 0..4 {
            for index in [0, 1, 2, usize::MAX] {
                let mut sigma = -1.0;
                clear_last_error();
                let status = btr_model_sensor_sigma(
                    pointer(mask, 0, model.cast_const()),
                    index,
                    pointer_mut(mask, 1, &mut sigma),
                );
                let note = if sigma == -1.0 {
                    " (sigma untouched)".to_string()
                } else {
                    format!(" (sigma {sigma})")
                };
                t.status(
                    &format!(
                        "btr_model_sensor_sigma({}, {index}, {})",
                        arguments(&["model"], mask & 1),
                        arguments(&["sigma"], mask >> 1)
                    ),
                    status,
                    &note,
                );
            }
        }
        for m in [model, one, none, short] {
            btr_model_free(m);
        }
    }
}

#[test]
fn every_failure_answers_as_the_transcript_says() {
    let dir = tempfile::tempdir().unwrap();
    let root = repository().canonicalize().unwrap();
    let mut t = Transcript {
        text: String::new(),
        folders: vec![
            (dir.path().to_str().unwrap().to_string(), "<tmp>"),
            (repository().to_str().unwrap().to_string(), "<root>"),
            (root.to_str().unwrap().to_string(), "<root>"),
        ],
    };
    loading(&mut t, dir.path());
    building(&mut t);
    parameters(&mut t);
    demonstrations(&mut t);
    queries(&mut t);
    replays(&mut t);
    tuning(&mut t);
    calibrating(&mut t);
    let path = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("tests/failures.txt");
    if std::env::var_os("BTR_UPDATE_FAILURES").is_some() {
        std::fs::write(&path, &t.text).unwrap();
    }
    let pinned = std::fs::read_to_string(&path).unwrap_or_default();
    if pinned != t.text {
        let first = pinned
            .lines()
            .zip(t.text.lines())
            .position(|(a, b)| a != b)
            .unwrap_or(pinned.lines().count().min(t.text.lines().count()));
        panic!(
            "the C interface answers differently from capi/tests/failures.txt, first at line {}:\n  \
             pinned: {}\n  now:    {}",
            first + 1,
            pinned.lines().nth(first).unwrap_or("(end)"),
            t.text.lines().nth(first).unwrap_or("(end)")
        );
    }
}

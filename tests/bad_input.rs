//! Every loader rejection of SPEC §9 and every invalid parameter of SPEC §8: the error has
//! the right kind and its message names the place (file, line, column, field, parameter).

use btr::{Channel, Demonstration, Error, ErrorKind, Model, Params};
use serde_json::{json, Value};
use std::path::{Path, PathBuf};
use tempfile::TempDir;

/// A valid demo set: sensors `front` and `side`, motor `speed`, one inline demonstration.
fn demo_set() -> Value {
    json!({
        "channels": [
            {"name": "front", "kind": "sensor", "min": 0.0, "max": 5.0, "sigma": 0.2},
            {"name": "side", "kind": "sensor", "min": 0.0, "max": 2.0, "sigma": 0.1},
            {"name": "speed", "kind": "motor", "min": -1.0, "max": 1.0}
        ],
        "params": {"theta_tau": 0.3},
        "demos": [
            {"name": "run-1", "sensors": [[4.0, 1.0], [3.5, 1.1], [3.0, 1.2]],
             "motors": [[0.5], [0.5], [0.4]]}
        ]
    })
}

const GOOD_CSV: &str = "t,front,side,speed\n0.0,4.0,1.0,0.5\n0.1,3.6,1.0,0.5\n0.2,3.1,1.1,0.4\n";

struct Files {
    dir: TempDir,
}

impl Files {
    fn new() -> Self {
        Files {
            dir: tempfile::tempdir().unwrap(),
        }
    }

    fn write(&self, name: &str, text: &str) -> PathBuf {
        let path = self.dir.path().join(name);
        if let Some(parent) = path.parent() {
            std::fs::create_dir_all(parent).unwrap();
        }
        std::fs::write(&path, text).unwrap();
        path
    }

    /// Writes `set` as demos.json and loads it.
    fn load(&self, set: &Value) -> btr::Result<Model> {
        let path = self.write("demos.json", &serde_json::to_string_pretty(set).unwrap());
        Model::from_file(path)
    }

    /// Loads `set`, which must fail.
    fn error(&self, set: &Value) -> Error {
        match self.load(set) {
            Ok(_) => panic!("accepted: {set}"),
            Err(error) => error,
        }
    }
}

/// Asserts the kind and that the message contains every one of `parts`.
fn assert_error(error: &Error, kind: ErrorKind, parts: &[&str]) {
    assert_eq!(error.kind(), kind, "{error}");
    for part in parts {
        assert!(
            error.message().contains(part),
            "message does not name '{part}': {error}"
        );
    }
}

/// `set` with its first demonstration replaced by a reference to `file`.
fn with_csv_demo(file: &str) -> Value {
    let mut set = demo_set();
    set["demos"] = json!([{"file": file}]);
    set
}

// ---------------------------------------------------------------- the valid set

#[test]
fn the_reference_set_loads() {
    let files = Files::new();
    let model = files.load(&demo_set()).unwrap();
    assert_eq!(
        (
            model.sensor_count(),
            model.motor_count(),
            model.demo_count()
        ),
        (2, 1, 1)
    );
    files.write("good.csv", GOOD_CSV);
    let model = files.load(&with_csv_demo("good.csv")).unwrap();
    assert_eq!(model.demo_lengths(), [3]);
    // The timestamp column `t` is ignored; the demonstration is named after its file.
    let demo = model.demonstration(0).unwrap();
    assert_eq!(demo.sensors[1], [3.6, 1.0]);
    assert_eq!(demo.name.as_deref(), Some("good"));
}

// ---------------------------------------------------------------- demonstrations

#[test]
fn fewer_than_two_samples_inline() {
    let files = Files::new();
    let mut set = demo_set();
    set["demos"][0]["sensors"] = json!([[4.0, 1.0]]);
    set["demos"][0]["motors"] = json!([[0.5]]);
    let error = files.error(&set);
    assert_error(
        &error,
        ErrorKind::InvalidArgument,
        &["demos.json", "demos[0]", "run-1", "at least 2 samples", "1"],
    );
    set["demos"][0]["sensors"] = json!([]);
    set["demos"][0]["motors"] = json!([]);
    assert_error(
        &files.error(&set),
        ErrorKind::InvalidArgument,
        &["demos[0]", "0"],
    );
}

#[test]
fn fewer_than_two_samples_in_csv() {
    let files = Files::new();
    files.write("one.csv", "front,side,speed\n4.0,1.0,0.5\n");
    files.write("none.csv", "front,side,speed\n");
    for (file, count) in [("one.csv", "1"), ("none.csv", "0")] {
        let error = files.error(&with_csv_demo(file));
        assert_error(
            &error,
            ErrorKind::InvalidArgument,
            &["demos.json", "demos[0]", file, "at least 2 samples", count],
        );
    }
}

#[test]
fn rows_of_the_wrong_width_inline() {
    let files = Files::new();
    let mut set = demo_set();
    set["demos"][0]["sensors"][1] = json!([3.5]);
    assert_error(
        &files.error(&set),
        ErrorKind::SizeMismatch,
        &[
            "demos.json",
            "demos[0]",
            "sample 1",
            "1 sensor values, expected 2",
        ],
    );
    let mut set = demo_set();
    set["demos"][0]["motors"][2] = json!([0.4, 0.1]);
    assert_error(
        &files.error(&set),
        ErrorKind::SizeMismatch,
        &["demos[0]", "sample 2", "2 motor values, expected 1"],
    );
    let mut set = demo_set();
    set["demos"][0]["motors"] = json!([[0.5], [0.5]]);
    assert_error(
        &files.error(&set),
        ErrorKind::SizeMismatch,
        &["demos[0]", "3 sensor rows but 2 motor rows"],
    );
}

#[test]
fn rows_of_the_wrong_width_in_csv() {
    let files = Files::new();
    files.write(
        "short-row.csv",
        "front,side,speed\n4.0,1.0,0.5\n3.5,1.1\n3.0,1.2,0.4\n",
    );
    files.write(
        "long-row.csv",
        "front,side,speed\n4.0,1.0,0.5\n3.5,1.1,0.5\n3.0,1.2,0.4,9\n",
    );
    for (file, line, fields) in [
        ("short-row.csv", "line 3", "2 fields"),
        ("long-row.csv", "line 4", "4 fields"),
    ] {
        assert_error(
            &files.error(&with_csv_demo(file)),
            ErrorKind::Parse,
            &["demos.json", file, line, fields, "the header has 3"],
        );
    }
}

#[test]
fn values_that_are_not_finite_numbers_in_csv() {
    let files = Files::new();
    for (text, what) in [
        ("nan", "not a finite number"),
        ("NaN", "not a finite number"),
        ("inf", "not a finite number"),
        ("-inf", "not a finite number"),
        ("1e400", "not a finite number"),
        ("fast", "not a number"),
        ("", "not a number"),
    ] {
        let file = "values.csv";
        files.write(
            file,
            &format!("front,side,speed\n4.0,1.0,0.5\n3.5,1.1,0.5\n3.0,1.2,{text}\n"),
        );
        let error = files.error(&with_csv_demo(file));
        assert_error(
            &error,
            ErrorKind::Parse,
            &[
                "demos.json",
                file,
                "line 4",
                "column 'speed'",
                &format!("'{text}'"),
                what,
            ],
        );
    }
}

#[test]
fn values_that_are_not_finite_numbers_in_json() {
    let files = Files::new();
    let text = serde_json::to_string_pretty(&demo_set())
        .unwrap()
        .replace("3.5,", "1e400,");
    let path = files.write("demos.json", &text);
    let line = text.lines().position(|l| l.contains("1e400")).unwrap() + 1;
    let error = Model::from_file(&path).unwrap_err();
    assert_error(
        &error,
        ErrorKind::Parse,
        &["demos.json", &format!("line {line}"), "column", "demos[0]"],
    );
    // Also in a channel range and in a parameter.
    for (from, to) in [("5.0", "1e999"), ("0.3", "-1e400")] {
        let text = serde_json::to_string_pretty(&demo_set())
            .unwrap()
            .replacen(from, to, 1);
        let path = files.write("demos.json", &text);
        let line = text.lines().position(|l| l.contains(to)).unwrap() + 1;
        let error = Model::from_file(&path).unwrap_err();
        assert_error(
            &error,
            ErrorKind::Parse,
            &["demos.json", &format!("line {line}")],
        );
    }
}

#[test]
fn a_channel_without_its_csv_column() {
    let files = Files::new();
    files.write("no-side.csv", "t,front,speed\n0,4.0,0.5\n1,3.5,0.5\n");
    assert_error(
        &files.error(&with_csv_demo("no-side.csv")),
        ErrorKind::Parse,
        &["demos.json", "no-side.csv", "no column 'side'"],
    );
    files.write("no-speed.csv", "front,side\n4.0,1.0\n3.5,1.1\n");
    assert_error(
        &files.error(&with_csv_demo("no-speed.csv")),
        ErrorKind::Parse,
        &["no-speed.csv", "no column 'speed'"],
    );
}

#[test]
fn a_missing_csv_file() {
    let files = Files::new();
    assert_error(
        &files.error(&with_csv_demo("runs/absent.csv")),
        ErrorKind::Io,
        &["demos.json", "demos[0]", "absent.csv", "cannot read"],
    );
}

#[test]
fn a_missing_demo_set_file() {
    let files = Files::new();
    let error = Model::from_file(files.dir.path().join("nowhere.json")).unwrap_err();
    assert_error(&error, ErrorKind::Io, &["nowhere.json", "cannot read"]);
}

#[test]
fn a_demo_entry_of_unknown_shape() {
    let files = Files::new();
    let mut set = demo_set();
    set["demos"] = json!([{"name": "half", "sensors": [[1.0, 1.0], [2.0, 1.0]]}]);
    assert_error(
        &files.error(&set),
        ErrorKind::Parse,
        &["demos.json", "demos[0]"],
    );
}

#[test]
fn csv_paths_resolve_relative_to_the_demo_set_file() {
    let files = Files::new();
    files.write("robot/runs/first.csv", GOOD_CSV);
    let mut set = with_csv_demo("runs/first.csv");
    set["demos"] = json!([{"file": "runs/first.csv"}, {"file": "../common.csv"}]);
    files.write("common.csv", GOOD_CSV);
    let path = files.write("robot/demos.json", &set.to_string());
    // The current directory of the tests is the package root, where neither file is.
    assert!(!Path::new("runs/first.csv").exists());
    let model = Model::from_file(&path).unwrap();
    assert_eq!(model.demo_lengths(), [3, 3]);
}

// ---------------------------------------------------------------- channels

#[test]
fn malformed_json_names_line_and_column() {
    let files = Files::new();
    let path = files.write(
        "demos.json",
        "{\n  \"channels\": [\n    {\"name\": \"a\",, }\n  ]\n}\n",
    );
    let error = Model::from_file(&path).unwrap_err();
    assert_error(
        &error,
        ErrorKind::Parse,
        &["demos.json", "line 3", "column"],
    );
    let path = files.write("demos.json", "");
    assert_error(
        &Model::from_file(&path).unwrap_err(),
        ErrorKind::Parse,
        &["demos.json"],
    );
    let path = files.write("demos.json", "[1, 2]");
    assert_error(
        &Model::from_file(&path).unwrap_err(),
        ErrorKind::Parse,
        &["demos.json"],
    );
}

#[test]
fn a_channel_missing_a_field_or_of_the_wrong_type() {
    let files = Files::new();
    let mut set = demo_set();
    set["channels"][1].as_object_mut().unwrap().remove("max");
    assert_error(
        &files.error(&set),
        ErrorKind::Parse,
        &["demos.json", "max", "channels[1]"],
    );
    let mut set = demo_set();
    set["channels"][0]["min"] = json!("zero");
    assert_error(
        &files.error(&set),
        ErrorKind::Parse,
        &["channels[0]", "line"],
    );
    let mut set = demo_set();
    set["channels"] = json!({"front": 1});
    assert_error(&files.error(&set), ErrorKind::Parse, &["channels"]);
}

#[test]
fn unknown_kind() {
    let files = Files::new();
    let mut set = demo_set();
    set["channels"][1]["kind"] = json!("actuator");
    assert_error(
        &files.error(&set),
        ErrorKind::Parse,
        &[
            "demos.json",
            "channels[1]",
            "'side'",
            "unknown kind 'actuator'",
        ],
    );
}

#[test]
fn duplicate_channel_names() {
    let files = Files::new();
    let mut set = demo_set();
    set["channels"][2]["name"] = json!("front");
    assert_error(
        &files.error(&set),
        ErrorKind::InvalidArgument,
        &[
            "demos.json",
            "channels[2]",
            "duplicate channel name 'front'",
            "channels[0]",
        ],
    );
}

#[test]
fn no_sensor_or_no_motor_channel() {
    let files = Files::new();
    let mut set = demo_set();
    set["channels"] = json!([{"name": "speed", "kind": "motor", "min": -1.0, "max": 1.0}]);
    set["demos"] = json!([]);
    assert_error(
        &files.error(&set),
        ErrorKind::InvalidArgument,
        &["demos.json", "no sensor channel"],
    );
    set["channels"] =
        json!([{"name": "front", "kind": "sensor", "min": 0.0, "max": 5.0, "sigma": 0.2}]);
    assert_error(
        &files.error(&set),
        ErrorKind::InvalidArgument,
        &["demos.json", "no motor channel"],
    );
    set["channels"] = json!([]);
    assert_error(
        &files.error(&set),
        ErrorKind::InvalidArgument,
        &["no sensor channel"],
    );
}

#[test]
fn sensor_sigma_missing_or_not_positive() {
    let files = Files::new();
    let mut set = demo_set();
    set["channels"][1].as_object_mut().unwrap().remove("sigma");
    assert_error(
        &files.error(&set),
        ErrorKind::InvalidArgument,
        &["demos.json", "channels[1]", "'side'", "needs 'sigma'"],
    );
    for sigma in [json!(0.0), json!(-0.5), Value::Null] {
        let mut set = demo_set();
        set["channels"][0]["sigma"] = sigma.clone();
        let error = files.error(&set);
        assert_error(
            &error,
            ErrorKind::InvalidArgument,
            &["channels[0]", "'front'", "sigma"],
        );
        if let Some(s) = sigma.as_f64() {
            assert!(error.message().contains(&format!("{s}")), "{error}");
        }
    }
}

#[test]
fn min_not_below_max() {
    let files = Files::new();
    for (min, max) in [(2.0, 2.0), (3.0, -1.0)] {
        for index in [0, 2] {
            let mut set = demo_set();
            set["channels"][index]["min"] = json!(min);
            set["channels"][index]["max"] = json!(max);
            let name = set["channels"][index]["name"].as_str().unwrap().to_string();
            assert_error(
                &files.error(&set),
                ErrorKind::InvalidArgument,
                &[
                    "demos.json",
                    &format!("channels[{index}]"),
                    &format!("'{name}'"),
                    "min must be below max",
                    &format!("min = {min}, max = {max}"),
                ],
            );
        }
    }
}

#[test]
fn negative_weight() {
    let files = Files::new();
    let mut set = demo_set();
    set["channels"][1]["weight"] = json!(-0.5);
    assert_error(
        &files.error(&set),
        ErrorKind::InvalidArgument,
        &["demos.json", "channels[1]", "'side'", "weight", "-0.5"],
    );
    // Weight 0 is valid: the sensor is ignored.
    let mut set = demo_set();
    set["channels"][1]["weight"] = json!(0.0);
    assert!(files.load(&set).is_ok());
}

// ---------------------------------------------------------------- parameters

#[test]
fn every_invalid_parameter_is_named_with_its_value() {
    let files = Files::new();
    let cases: Vec<(&str, Value, &str)> = vec![
        ("theta_tau", json!(0.0), "0"),
        ("theta_tau", json!(-0.3), "-0.3"),
        ("theta_tau", json!("0.3"), "\"0.3\""),
        ("theta_tau", Value::Null, "null"),
        ("theta_i", json!(-0.1), "-0.1"),
        ("theta_i", json!(1.5), "1.5"),
        ("theta_i", json!(true), "true"),
        ("alpha", json!(-0.01), "-0.01"),
        ("alpha", json!(1.01), "1.01"),
        ("alpha", json!([0.1]), "[0.1]"),
        ("oversampling", json!(0), "0"),
        ("oversampling", json!(2.5), "2.5"),
        ("oversampling", json!(-3), "-3"),
        ("oversampling", json!("3"), "\"3\""),
        ("window_cut", json!(0.0), "0"),
        ("window_cut", json!(1.0), "1"),
        ("window_cut", json!(1.5), "1.5"),
        ("end_steps", json!(0), "0"),
        ("end_steps", json!(1.5), "1.5"),
        ("end_probability", json!(0.0), "0"),
        ("end_probability", json!(1.2), "1.2"),
        ("end_probability", json!(-0.5), "-0.5"),
        ("obs_epsilon", json!(-0.5), "-0.5"),
        ("obs_epsilon", json!("tiny"), "\"tiny\""),
        ("normalization", json!("minmax"), "\"minmax\""),
        ("normalization", json!(1), "1"),
        ("observation_model", json!("laplace"), "\"laplace\""),
        ("command_mode", json!("median"), "\"median\""),
        ("threads", json!(-1), "-1"),
        ("threads", json!(1.5), "1.5"),
    ];
    for (name, value, shown) in cases {
        let mut set = demo_set();
        set["params"][name] = value.clone();
        let error = files.error(&set);
        assert_error(
            &error,
            ErrorKind::InvalidArgument,
            &[
                "demos.json",
                "params",
                &format!("parameter '{name}'"),
                shown,
            ],
        );
    }
}

#[test]
fn tiny_and_huge_values_are_shown_readably() {
    let files = Files::new();
    let mut set = demo_set();
    set["params"]["obs_epsilon"] = json!(-1e-150);
    assert_error(
        &files.error(&set),
        ErrorKind::InvalidArgument,
        &["obs_epsilon", "-1e-150"],
    );
    let mut set = demo_set();
    set["channels"][0]["sigma"] = json!(-1e-200);
    assert_error(
        &files.error(&set),
        ErrorKind::InvalidArgument,
        &["sigma", "-1e-200"],
    );
    let mut set = demo_set();
    set["channels"][0]["min"] = json!(1e300);
    assert_error(
        &files.error(&set),
        ErrorKind::InvalidArgument,
        &["min = 1e300"],
    );
}

#[test]
fn params_that_are_not_an_object() {
    let files = Files::new();
    let mut set = demo_set();
    set["params"] = json!([0.3]);
    assert_error(
        &files.error(&set),
        ErrorKind::Parse,
        &["demos.json", "params"],
    );
}

#[test]
fn a_time_window_too_long_or_not_finite_names_theta_tau() {
    let files = Files::new();
    for theta in [1e-320, 1e-170] {
        let mut set = demo_set();
        set["params"]["theta_tau"] = json!(theta);
        let error = files.error(&set);
        assert_error(
            &error,
            ErrorKind::InvalidArgument,
            &["demos.json", "theta_tau"],
        );
    }
}

#[test]
fn parameters_built_in_code_are_checked_too() {
    let channels = || {
        vec![
            Channel::sensor("front", 0.0, 5.0, 0.2),
            Channel::motor("speed", -1.0, 1.0),
        ]
    };
    let cases: Vec<(Params, &str, &str)> = vec![
        (
            Params {
                theta_tau: f64::NAN,
                ..Params::default()
            },
            "theta_tau",
            "NaN",
        ),
        (
            Params {
                theta_tau: f64::INFINITY,
                ..Params::default()
            },
            "theta_tau",
            "inf",
        ),
        (
            Params {
                theta_i: f64::NAN,
                ..Params::default()
            },
            "theta_i",
            "NaN",
        ),
        (
            Params {
                alpha: 2.0,
                ..Params::default()
            },
            "alpha",
            "2",
        ),
        (
            Params {
                oversampling: 0,
                ..Params::default()
            },
            "oversampling",
            "0",
        ),
        (
            Params {
                window_cut: f64::NAN,
                ..Params::default()
            },
            "window_cut",
            "NaN",
        ),
        (
            Params {
                end_steps: 0,
                ..Params::default()
            },
            "end_steps",
            "0",
        ),
        (
            Params {
                end_probability: f64::NAN,
                ..Params::default()
            },
            "end_probability",
            "NaN",
        ),
        (
            Params {
                obs_epsilon: f64::INFINITY,
                ..Params::default()
            },
            "obs_epsilon",
            "inf",
        ),
    ];
    let mut model = Model::new(channels(), Params::default()).unwrap();
    for (params, name, shown) in cases {
        let error = Model::new(channels(), params.clone()).unwrap_err();
        assert_error(
            &error,
            ErrorKind::InvalidArgument,
            &[&format!("parameter '{name}'"), shown],
        );
        let error = model.set_params(params).unwrap_err();
        assert_error(&error, ErrorKind::InvalidArgument, &[name]);
        assert_eq!(
            model.params(),
            &Params::default(),
            "unchanged after a rejection"
        );
    }
    // Params::set: unknown names and bad values, leaving the parameters unchanged.
    let mut params = Params::default();
    let error = params.set_json("theta", &json!(0.5)).unwrap_err();
    assert_error(
        &error,
        ErrorKind::InvalidArgument,
        &["unknown parameter 'theta'", "theta_tau"],
    );
    let error = params.set_json("alpha", &json!(3)).unwrap_err();
    assert_error(
        &error,
        ErrorKind::InvalidArgument,
        &["parameter 'alpha' = 3"],
    );
    assert_eq!(params, Params::default());
}

#[test]
fn channels_built_in_code_are_checked_too() {
    let motor = || Channel::motor("speed", -1.0, 1.0);
    for (sensor, parts) in [
        (
            Channel::sensor("front", 0.0, 5.0, 0.0),
            vec!["'front'", "sigma", "0"],
        ),
        (
            Channel::sensor("front", 0.0, 5.0, f64::NAN),
            vec!["'front'", "sigma", "NaN"],
        ),
        (
            Channel::sensor("front", 5.0, 0.0, 0.1),
            vec!["'front'", "min = 5, max = 0"],
        ),
        (
            Channel::sensor("front", 0.0, f64::INFINITY, 0.1),
            vec!["'front'", "finite"],
        ),
        (
            Channel::sensor("front", 0.0, 5.0, 0.1).with_weight(-1.0),
            vec!["'front'", "weight", "-1"],
        ),
        (
            Channel::sensor("front", 0.0, 5.0, 0.1).with_weight(f64::NAN),
            vec!["'front'", "weight"],
        ),
        (Channel::sensor("", 0.0, 5.0, 0.1), vec!["empty name"]),
    ] {
        let error = Model::new(vec![sensor, motor()], Params::default()).unwrap_err();
        let mut parts = parts;
        parts.push("channels[0]");
        assert_error(&error, ErrorKind::InvalidArgument, &parts);
    }
}

#[test]
fn demonstrations_added_in_code_are_checked_and_leave_the_model_unchanged() {
    let mut model = Model::new(
        vec![
            Channel::sensor("front", 0.0, 5.0, 0.2),
            Channel::motor("speed", -1.0, 1.0),
        ],
        Params::default(),
    )
    .unwrap();
    model
        .add_demo(Demonstration::new(vec![vec![1.0]; 3], vec![vec![0.0]; 3]))
        .unwrap();
    let cases: Vec<(Demonstration, ErrorKind, Vec<&str>)> = vec![
        (
            Demonstration::new(vec![vec![1.0]], vec![vec![0.0]]),
            ErrorKind::InvalidArgument,
            vec!["demonstration 1", "at least 2 samples"],
        ),
        (
            Demonstration::new(vec![vec![1.0], vec![1.0, 2.0]], vec![vec![0.0]; 2]),
            ErrorKind::SizeMismatch,
            vec!["demonstration 1", "sample 1", "expected 1"],
        ),
        (
            Demonstration::new(vec![vec![1.0], vec![f64::NAN]], vec![vec![0.0]; 2]),
            ErrorKind::InvalidArgument,
            vec!["demonstration 1", "sample 1", "'front'", "NaN"],
        ),
        (
            Demonstration::new(vec![vec![1.0]; 2], vec![vec![0.0], vec![f64::NEG_INFINITY]]),
            ErrorKind::InvalidArgument,
            vec!["sample 1", "'speed'", "-inf"],
        ),
    ];
    for (demo, kind, parts) in cases {
        let error = model.add_demo(demo).unwrap_err();
        assert_error(&error, kind, &parts);
        assert_eq!(model.demo_count(), 1);
    }
    let error = Demonstration::from_row_major(&[1.0, 2.0, 3.0], &[0.0, 0.0], 2, 1, 1).unwrap_err();
    assert_error(
        &error,
        ErrorKind::SizeMismatch,
        &["2 samples", "2 sensor", "got 3"],
    );
}

// ---------------------------------------------------------------- observation logs

fn read_log(files: &Files, text: &str) -> btr::Result<Vec<Vec<f64>>> {
    let model = files.load(&demo_set()).unwrap();
    let path = files.write("run.csv", text);
    btr::io::csv::read_observations(&path, &model.sensor_names())
}

#[test]
fn observation_log_with_a_bad_number() {
    let files = Files::new();
    for (text, what) in [
        ("near", "not a number"),
        ("inf", "not a finite number"),
        ("nan", "not a finite number"),
    ] {
        let error = read_log(&files, &format!("front,side\n4.0,1.0\n3.0,{text}\n")).unwrap_err();
        assert_error(
            &error,
            ErrorKind::Parse,
            &[
                "run.csv",
                "line 3",
                "column 'side'",
                &format!("'{text}'"),
                what,
            ],
        );
    }
    let error = read_log(&files, "front,side\n4.0,1.0,7\n").unwrap_err();
    assert_error(&error, ErrorKind::Parse, &["run.csv", "line 2", "3 fields"]);
    let error = read_log(&files, "front,rear\n4.0,1.0\n").unwrap_err();
    assert_error(&error, ErrorKind::Parse, &["run.csv", "no column 'side'"]);
    let error = read_log(&files, "").unwrap_err();
    assert_error(&error, ErrorKind::Parse, &["run.csv"]);
}

#[test]
fn observation_log_empty_fields_are_missing_readings() {
    let files = Files::new();
    let log = read_log(&files, "time,side,front\n0.0,1.0,\n0.1,,3.0\n0.2,0.5,2.0\n").unwrap();
    assert_eq!(log.len(), 3);
    assert!(log[0][0].is_nan() && log[0][1] == 1.0);
    assert!(log[1][0] == 3.0 && log[1][1].is_nan());
    assert_eq!(log[2], [2.0, 0.5]);
}

// ---------------------------------------------------------------- accepted inputs

#[test]
fn the_case_file_keys_and_free_text_are_accepted_at_the_top_level() {
    // Unknown keys elsewhere are refused: tests/unknown_keys.rs.
    let files = Files::new();
    let plain = files.load(&demo_set()).unwrap();
    let mut set = demo_set();
    set["name"] = json!("corridor");
    set["description"] = json!("recorded in the lab");
    set["observations"] = json!([[4.0, 1.0], [null, 1.1]]);
    set["expected"] = json!([]);
    let extended = files.load(&set).unwrap();
    assert_eq!(extended.channels(), plain.channels());
    assert_eq!(extended.params(), plain.params());
    assert_eq!(extended.demonstration(0), plain.demonstration(0));
}

#[test]
fn a_demo_set_without_demonstrations_loads_but_cannot_replay() {
    let files = Files::new();
    for demos in [Some(json!([])), None] {
        let mut set = demo_set();
        match demos {
            Some(d) => set["demos"] = d,
            None => {
                set.as_object_mut().unwrap().remove("demos");
            }
        }
        let model = files.load(&set).unwrap();
        assert_eq!(model.demo_count(), 0);
        let error = model.replay().unwrap_err();
        assert_eq!(error.kind(), ErrorKind::NoDemonstrations);
        assert!(error.message().contains("no demonstrations"), "{error}");
    }
}

#[test]
fn values_outside_the_channel_range_are_clamped_not_rejected() {
    let files = Files::new();
    let mut set = demo_set();
    set["demos"][0]["sensors"][0] = json!([9.0, -3.0]);
    set["demos"][0]["motors"][0] = json!([4.0]);
    let model = files.load(&set).unwrap();
    let demo = model.demonstration(0).unwrap();
    assert_eq!(demo.sensors[0], [5.0, 0.0]);
    assert_eq!(demo.motors[0], [1.0]);
}

//! SPEC §9: a key the loader does not know is refused, in every place a typo would
//! silently change behaviour, naming the key, where it is and the closest known key.
//! The same for duplicate CSV columns, and for parameters set by name.

use btr::{Error, ErrorKind, Model, Params};
use serde_json::{json, Value};
use std::path::PathBuf;
use tempfile::TempDir;

/// Sensors `front` and `side`, motor `speed`, one inline and one CSV demonstration.
fn demo_set() -> Value {
    json!({
        "channels": [
            {"name": "front", "kind": "sensor", "min": 0.0, "max": 5.0, "sigma": 0.2},
            {"name": "side", "kind": "sensor", "min": 0.0, "max": 2.0, "sigma": 0.1},
            {"name": "speed", "kind": "motor", "min": -1.0, "max": 1.0}
        ],
        "params": {"theta_i": 1e-6},
        "demos": [
            {"name": "run-1", "sensors": [[4.0, 1.0], [3.5, 1.1], [3.0, 1.2]],
             "motors": [[0.5], [0.5], [0.4]]},
            {"file": "run-2.csv"}
        ]
    })
}

const RUN_2: &str = "t,front,side,speed\n0.0,4.0,1.0,0.5\n0.1,3.6,1.0,0.5\n0.2,3.1,1.1,0.4\n";

struct Files {
    dir: TempDir,
}

impl Files {
    fn new() -> Self {
        let dir = tempfile::tempdir().unwrap();
        std::fs::write(dir.path().join("run-2.csv"), RUN_2).unwrap();
        Files { dir }
    }

    fn write(&self, name: &str, text: &str) -> PathBuf {
        let path = self.dir.path().join(name);
        std::fs::write(&path, text).unwrap();
        path
    }

    fn path(&self, set: &Value) -> PathBuf {
        self.write("demos.json", &serde_json::to_string_pretty(set).unwrap())
    }

    /// Loads `set`, which must fail, and returns the error.
    fn error(&self, set: &Value) -> Error {
        match Model::from_file(self.path(set)) {
            Ok(_) => panic!("accepted: {set}"),
            Err(error) => error,
        }
    }
}

/// `error` is a parse error whose message is exactly `demos.json: {message}`.
fn assert_refused(error: &Error, message: &str) {
    assert_eq!(error.kind(), ErrorKind::Parse, "{error}");
    let text = error.message();
    let (file, rest) = text.split_once(": ").expect("the message names the file");
    assert!(file.ends_with("demos.json"), "{text}");
    assert_eq!(rest, message);
}

#[test]
fn the_demo_set_itself_loads() {
    let files = Files::new();
    let model = Model::from_file(files.path(&demo_set())).unwrap();
    assert_eq!(model.demo_lengths(), [3, 3]);
    assert_eq!(model.params().theta_i, 1e-6);
}

#[test]
fn an_unknown_parameter_names_the_closest_one() {
    let files = Files::new();
    let mut set = demo_set();
    set["params"] = json!({"theta_I": 0.001});
    assert_refused(
        &files.error(&set),
        "params: unknown parameter 'theta_I'; did you mean 'theta_i'?",
    );
    set["params"] = json!({"oversampleing": 2});
    assert_refused(
        &files.error(&set),
        "params: unknown parameter 'oversampleing'; did you mean 'oversampling'?",
    );
    set["params"] = json!({"end_step": 2});
    assert_refused(
        &files.error(&set),
        "params: unknown parameter 'end_step'; did you mean 'end_steps'?",
    );
}

#[test]
fn an_unknown_key_in_a_channel_names_the_channel_and_the_closest_key() {
    let files = Files::new();
    let mut set = demo_set();
    set["channels"][1]["sigam"] = json!(0.1);
    assert_refused(
        &files.error(&set),
        "channels[1] ('side'): unknown key 'sigam'; did you mean 'sigma'?",
    );
    let mut set = demo_set();
    set["channels"][2]["Max"] = json!(2.0);
    assert_refused(
        &files.error(&set),
        "channels[2] ('speed'): unknown key 'Max'; did you mean 'max'?",
    );
}

#[test]
fn a_misspelt_required_channel_key_is_reported_as_the_typo_it_is() {
    let files = Files::new();
    let mut set = demo_set();
    let channel = set["channels"][0].as_object_mut().unwrap();
    let kind = channel.remove("kind").unwrap();
    channel.insert("knid".into(), kind);
    assert_refused(
        &files.error(&set),
        "channels[0] ('front'): unknown key 'knid'; did you mean 'kind'?",
    );
    // Left out, not misspelt: named as missing.
    set["channels"][0].as_object_mut().unwrap().remove("knid");
    assert_refused(
        &files.error(&set),
        "channels[0] ('front'): missing key 'kind'",
    );
}

#[test]
fn an_unknown_key_in_an_inline_demo_names_the_demo_and_the_closest_key() {
    let files = Files::new();
    let mut set = demo_set();
    set["demos"][0]["nmae"] = json!("x");
    assert_refused(
        &files.error(&set),
        "demos[0] ('run-1'): unknown key 'nmae'; did you mean 'name'?",
    );
    // "sensor" for "sensors": the typo is named, not only the missing rows.
    let mut set = demo_set();
    let demo = set["demos"][0].as_object_mut().unwrap();
    let rows = demo.remove("sensors").unwrap();
    demo.insert("sensor".into(), rows);
    assert_refused(
        &files.error(&set),
        "demos[0] ('run-1'): unknown key 'sensor'; did you mean 'sensors'?",
    );
}

#[test]
fn an_unknown_key_in_a_file_demo_names_the_demo_and_the_closest_key() {
    let files = Files::new();
    let mut set = demo_set();
    set["demos"][1]["fiel"] = json!("other.csv");
    assert_refused(
        &files.error(&set),
        "demos[1] (run-2.csv): unknown key 'fiel'; did you mean 'file'?",
    );
    // A file with rows as well is one or the other, not both.
    let mut set = demo_set();
    set["demos"][1]["motors"] = json!([[0.0], [0.0]]);
    let error = files.error(&set);
    assert_eq!(error.kind(), ErrorKind::Parse);
    assert!(error.message().contains("demos[1]"), "{error}");
    assert!(error.message().contains("not both"), "{error}");
}

#[test]
fn a_file_demo_takes_its_name_from_the_entry_or_else_the_file() {
    let files = Files::new();
    let mut set = demo_set();
    let model = Model::from_file(files.path(&set)).unwrap();
    assert_eq!(
        model.demonstration(1).unwrap().name.as_deref(),
        Some("run-2")
    );
    set["demos"][1]["name"] = json!("second");
    let model = Model::from_file(files.path(&set)).unwrap();
    assert_eq!(
        model.demonstration(1).unwrap().name.as_deref(),
        Some("second")
    );
}

#[test]
fn an_unknown_top_level_key_names_the_closest_key() {
    let files = Files::new();
    let mut set = demo_set();
    set["param"] = json!({"theta_i": 0.5});
    assert_refused(
        &files.error(&set),
        "top level: unknown key 'param'; did you mean 'params'?",
    );
    let mut set = demo_set();
    set["Observations"] = json!([]);
    assert_refused(
        &files.error(&set),
        "top level: unknown key 'Observations'; did you mean 'observations'?",
    );
    // "channel" for "channels": the typo is named, not only the missing channels.
    let mut set = demo_set();
    let channels = set.as_object_mut().unwrap().remove("channels").unwrap();
    set["channel"] = channels;
    assert_refused(
        &files.error(&set),
        "top level: unknown key 'channel'; did you mean 'channels'?",
    );
}

#[test]
fn nothing_close_lists_the_known_keys_instead() {
    let files = Files::new();
    let mut set = demo_set();
    set["params"] = json!({"speed": 1});
    assert_refused(
        &files.error(&set),
        "params: unknown parameter 'speed' (known: theta_tau, theta_i, alpha, oversampling, \
         window_cut, end_steps, end_probability, obs_epsilon, normalization, \
         observation_model, command_mode, threads, lost_threshold, lost_window, \
         lost_hysteresis, lost_level, lost_margin)",
    );
    let mut set = demo_set();
    set["channels"][0]["unit"] = json!("m");
    assert_refused(
        &files.error(&set),
        "channels[0] ('front'): unknown key 'unit' (known: name, kind, min, max, sigma, weight, group)",
    );
    let mut set = demo_set();
    set["demos"][0]["operator"] = json!("kim");
    assert_refused(
        &files.error(&set),
        "demos[0] ('run-1'): unknown key 'operator' (known: name, sensors, motors, file)",
    );
    let mut set = demo_set();
    set["version"] = json!(3);
    let error = files.error(&set);
    assert!(error.message().contains("unknown key 'version'"), "{error}");
    assert!(!error.message().contains("did you mean"), "{error}");
}

#[test]
fn the_json_api_refuses_unknown_keys_too() {
    let mut set = demo_set();
    set["demos"] = json!([]);
    set["params"]["alpah"] = json!(0.1);
    let error = Model::from_json(&set.to_string()).unwrap_err();
    assert_eq!(error.kind(), ErrorKind::Parse);
    assert!(
        error
            .message()
            .contains("params: unknown parameter 'alpah'; did you mean 'alpha'?"),
        "{error}"
    );
}

#[test]
fn a_case_file_with_a_typo_is_refused_as_well() {
    let files = Files::new();
    let mut set = demo_set();
    set["observations"] = json!([[4.0, 1.0]]);
    set["channels"][0]["wieght"] = json!(0.5);
    let error = btr::Case::from_file(&files.path(&set)).unwrap_err();
    assert!(
        error.message().contains("did you mean 'weight'?"),
        "{error}"
    );
}

#[test]
fn set_by_name_names_the_closest_parameter() {
    let mut params = Params::default();
    let error = params.set_json("Theta_Tau", &json!(0.5)).unwrap_err();
    assert_eq!(error.kind(), ErrorKind::InvalidArgument);
    assert_eq!(
        error.message(),
        "unknown parameter 'Theta_Tau'; did you mean 'theta_tau'?"
    );
    let error = params.set_json("window", &json!(0.5)).unwrap_err();
    assert!(error.message().contains("(known: theta_tau,"), "{error}");
    assert_eq!(params, Params::default(), "a refused name changes nothing");
}

#[test]
fn a_channel_column_given_twice_is_refused_with_both_positions() {
    let files = Files::new();
    files.write(
        "run-2.csv",
        "t,front,side,speed,front\n0,4,1,0.5,4\n0.1,3.6,1,0.5,3.6\n",
    );
    let error = files.error(&demo_set());
    assert_eq!(error.kind(), ErrorKind::Parse, "{error}");
    let text = error.message();
    for part in ["demos[1]", "run-2.csv", "'front'", "columns 2 and 5"] {
        assert!(text.contains(part), "'{part}' not in: {text}");
    }
    // A column no channel uses may repeat: it is not read.
    files.write(
        "run-2.csv",
        "t,front,t,side,speed\n0,4,0,1,0.5\n0.1,3.6,0.1,1,0.5\n",
    );
    Model::from_file(files.path(&demo_set())).unwrap();
}

#[test]
fn an_observation_log_column_given_twice_is_refused_with_both_positions() {
    let files = Files::new();
    let model = Model::from_file(files.path(&demo_set())).unwrap();
    let log = files.write("log.csv", "side,front,side\n1,4,1\n");
    let error = btr::io::csv::read_observations(&log, &model.sensor_names()).unwrap_err();
    assert_eq!(error.kind(), ErrorKind::Parse, "{error}");
    assert!(error.message().contains("log.csv"), "{error}");
    assert!(
        error
            .message()
            .contains("column 'side' is given twice (columns 1 and 3)"),
        "{error}"
    );
}

#[test]
fn checking_collects_every_problem_in_one_pass() {
    let files = Files::new();
    files.write("bad.csv", "front,side,speed,side\n1,1,0,1\n2,1,0,1\n");
    let mut set = demo_set();
    set["demo"] = json!([]);
    set["channels"][0]["sigam"] = json!(0.1);
    set["channels"][1]["sigma"] = json!(-1.0);
    set["params"] = json!({"theta_I": 0.001, "alpha": 2.0, "theta_tau": 0.4});
    set["demos"][0]["nmae"] = json!("x");
    set["demos"][1] = json!({"file": "bad.csv"});
    let checked = btr::io::demo_set::check_file(&files.path(&set)).unwrap();
    let problems: Vec<String> = checked.problems.iter().map(|e| e.to_string()).collect();
    let expected = [
        "top level: unknown key 'demo'; did you mean 'demos'?",
        "channels[0] ('front'): unknown key 'sigam'; did you mean 'sigma'?",
        "channels[1]: channel 'side': sigma must be a finite number > 0",
        "params: parameter 'alpha' = 2 is invalid",
        "params: unknown parameter 'theta_I'; did you mean 'theta_i'?",
        "demos[0] ('run-1'): unknown key 'nmae'; did you mean 'name'?",
        // The channels make no model, but the demonstrations are checked against them.
        "demos[1]",
    ];
    assert_eq!(problems.len(), expected.len(), "{problems:#?}");
    for (problem, part) in problems.iter().zip(expected) {
        assert!(problem.contains(part), "'{part}' not in: {problem}");
    }
    assert!(problems[6].contains("columns 2 and 4"), "{problems:#?}");
    assert!(checked.demo_set.is_none());

    // With valid channels the demonstrations are checked as well, and the valid
    // parameters are kept.
    set["channels"] = demo_set()["channels"].clone();
    let checked = btr::io::demo_set::check_file(&files.path(&set)).unwrap();
    let problems: Vec<String> = checked.problems.iter().map(|e| e.to_string()).collect();
    assert_eq!(problems.len(), 5, "{problems:#?}");
    assert!(
        problems[4].contains("demos[1]") && problems[4].contains("columns 2 and 4"),
        "{problems:#?}"
    );
    let model = Model::from_demo_set(checked.demo_set.expect("valid channels make a model"))
        .expect("a checked demo set makes a model");
    assert_eq!(model.params().theta_tau, 0.4);
    assert_eq!(model.demo_lengths(), [3]);
}

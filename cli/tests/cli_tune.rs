//! `btr tune` (SPEC §14) and `--param NAME=VALUE` of `btr replay` and `btr check`
//! (SPEC §10), run as a separate process: the tuned file is the input with the chosen
//! parameters and nothing else changed; the table and `--json` say what was chosen;
//! every refusal names its reason and writes nothing.

#[path = "../../tests/common/mod.rs"]
mod common;

use serde_json::{json, Value};
use std::path::{Path, PathBuf};
use std::process::{Command, Output};

fn btr_in(dir: &Path, args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_btr"))
        .args(args)
        .current_dir(dir)
        .output()
        .expect("the btr binary runs")
}

fn btr(args: &[&str]) -> Output {
    btr_in(&common::repository_root(), args)
}

fn stdout(output: &Output) -> String {
    String::from_utf8(output.stdout.clone()).unwrap()
}

fn stderr(output: &Output) -> String {
    String::from_utf8(output.stderr.clone()).unwrap()
}

fn read_json(path: &Path) -> Value {
    serde_json::from_str(&std::fs::read_to_string(path).unwrap()).unwrap()
}

fn corridor() -> PathBuf {
    common::repository_root().join("examples/corridor")
}

fn path_str(path: &Path) -> &str {
    path.to_str().unwrap()
}

/// The corridor tuned into `out` (in the example's folder or elsewhere), with a small
/// budget so that the test is quick.
fn tune_corridor(out: &Path, extra: &[&str]) -> Output {
    let mut args = vec![
        "tune",
        "examples/corridor/demos.json",
        "--out",
        path_str(out),
        "--budget",
        "12",
    ];
    args.extend_from_slice(extra);
    btr(&args)
}

#[test]
fn tune_writes_the_demo_set_with_the_chosen_parameters() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("tuned.json");
    let output = tune_corridor(&out, &["--json"]);
    assert!(output.status.success(), "{}", stderr(&output));
    let report: Value = serde_json::from_str(&stdout(&output)).unwrap();
    let start = read_json(&corridor().join("demos.json"));
    let tuned = read_json(&out);
    // the same channels but σ, the same demonstrations (the CSV files now absolute, as
    // the file moved), the same description; the parameters as reported
    assert_eq!(tuned["description"], start["description"]);
    let names = |v: &Value| -> Vec<Value> {
        v["channels"]
            .as_array()
            .unwrap()
            .iter()
            .map(|c| c["name"].clone())
            .collect()
    };
    assert_eq!(names(&tuned), names(&start));
    let demos = tuned["demos"].as_array().unwrap();
    assert_eq!(demos.len(), 4);
    for (d, s) in demos.iter().zip(start["demos"].as_array().unwrap()) {
        let file = PathBuf::from(d["file"].as_str().unwrap());
        assert!(file.is_absolute(), "{file:?}");
        assert_eq!(
            file,
            corridor()
                .join(s["file"].as_str().unwrap())
                .canonicalize()
                .unwrap()
        );
    }
    for row in report["parameters"].as_array().unwrap() {
        let name = row["name"].as_str().unwrap();
        let chosen = &row["chosen"];
        match name.strip_prefix("sigma.") {
            Some(sensor) => {
                let channel = tuned["channels"]
                    .as_array()
                    .unwrap()
                    .iter()
                    .find(|c| c["name"] == sensor)
                    .unwrap();
                assert_eq!(&channel["sigma"], chosen, "{name}");
            }
            None => assert_eq!(&tuned["params"][name], chosen, "{name}"),
        }
    }
    let (before, after) = (
        &report["score"]["start"]["value"],
        &report["score"]["chosen"]["value"],
    );
    assert!(after.as_f64().unwrap() <= before.as_f64().unwrap());
    assert!(report["evaluations"].as_f64().unwrap() <= 12.0 + 1e-9);
    // the tuned file loads, checks clean and scores what the report says
    let check = btr(&["check", path_str(&out)]);
    assert!(check.status.success(), "{}", stdout(&check));
    let again = btr(&[
        "tune",
        path_str(&out),
        "--out",
        path_str(&dir.path().join("again.json")),
        "--budget",
        "1",
        "--json",
    ]);
    assert!(again.status.success(), "{}", stderr(&again));
    let again: Value = serde_json::from_str(&stdout(&again)).unwrap();
    assert_eq!(&again["score"]["start"]["value"], after);
}

#[test]
fn tune_prints_a_table_of_what_it_chose() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("tuned.json");
    let output = tune_corridor(&out, &[]);
    assert!(output.status.success(), "{}", stderr(&output));
    let text = stdout(&output);
    for expected in [
        "parameter",
        "start",
        "chosen",
        "bound hit",
        "theta_tau",
        "theta_i",
        "alpha",
        "sigma.left",
        "sigma.right",
        "sigma.front",
        "score",
        "evaluations/s",
        "replayed worst by the others",
    ] {
        assert!(text.contains(expected), "no '{expected}' in:\n{text}");
    }
    // the file written, last: after the table and the calibration's lines
    assert_eq!(
        text.lines().last(),
        Some(format!("written: {}", out.display()).as_str()),
        "{text}"
    );
    assert!(text.contains("lost_threshold"), "{text}");
}

/// In the example's own folder the CSV references stay as they were.
#[test]
fn tune_keeps_relative_files_beside_the_input() {
    let dir = tempfile::tempdir().unwrap();
    let example = dir.path().join("corridor");
    std::fs::create_dir(&example).unwrap();
    for entry in std::fs::read_dir(corridor()).unwrap() {
        let path = entry.unwrap().path();
        std::fs::copy(&path, example.join(path.file_name().unwrap())).unwrap();
    }
    let output = btr_in(
        &example,
        &["tune", "demos.json", "--out", "tuned.json", "--budget", "2"],
    );
    assert!(output.status.success(), "{}", stderr(&output));
    let tuned = read_json(&example.join("tuned.json"));
    assert_eq!(tuned["demos"][0]["file"], json!("left-1.csv"));
    // nothing else was left in the folder
    let mut names: Vec<String> = std::fs::read_dir(&example)
        .unwrap()
        .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
        .filter(|n| n.starts_with("tuned"))
        .collect();
    names.sort();
    assert_eq!(names, ["tuned.json"]);
}

/// `--only` moves those parameters alone; `--param` sets the start.
#[test]
fn tune_only_moves_what_it_is_told_from_the_start_it_is_given() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("tuned.json");
    let output = tune_corridor(
        &out,
        &[
            "--only",
            "theta_i,sigma.front",
            "--param",
            "theta_tau=0.25",
            "--json",
        ],
    );
    assert!(output.status.success(), "{}", stderr(&output));
    let report: Value = serde_json::from_str(&stdout(&output)).unwrap();
    let names: Vec<&str> = report["parameters"]
        .as_array()
        .unwrap()
        .iter()
        .map(|r| r["name"].as_str().unwrap())
        .collect();
    assert_eq!(names, ["theta_i", "sigma.front"]);
    let tuned = read_json(&out);
    assert_eq!(tuned["params"]["theta_tau"], json!(0.25));
    assert_eq!(tuned["params"]["alpha"], json!(0.01));
    assert_eq!(tuned["channels"][0]["sigma"], json!(0.15));
}

fn write_set(dir: &Path, name: &str, set: &Value) -> PathBuf {
    let path = dir.join(name);
    std::fs::write(&path, set.to_string()).unwrap();
    path
}

fn demo(len: usize, shift: f64) -> Value {
    let sensors: Vec<Value> = (0..len)
        .map(|t| json!([t as f64 / len as f64 + shift]))
        .collect();
    let motors: Vec<Value> = (0..len)
        .map(|t| json!([1.0 - t as f64 / len as f64]))
        .collect();
    json!({"sensors": sensors, "motors": motors})
}

fn set_of(demos: Vec<Value>) -> Value {
    json!({
        "channels": [
            {"name": "d", "kind": "sensor", "min": 0, "max": 2, "sigma": 0.1},
            {"name": "v", "kind": "motor", "min": 0, "max": 1}
        ],
        "demos": demos,
    })
}

/// Every refusal: a message naming why, a non-zero status, and no file written.
#[test]
fn tune_refuses_what_it_cannot_score_and_writes_nothing() {
    let dir = tempfile::tempdir().unwrap();
    let one = write_set(dir.path(), "one.json", &set_of(vec![demo(30, 0.0)]));
    let short = write_set(
        dir.path(),
        "short.json",
        &set_of(vec![demo(30, 0.0), demo(8, 0.1)]),
    );
    let mut no_motor = set_of(vec![demo(30, 0.0), demo(30, 0.1)]);
    no_motor["channels"] =
        json!([{"name": "d", "kind": "sensor", "min": 0, "max": 2, "sigma": 0.1}]);
    let no_motor = write_set(dir.path(), "no-motor.json", &no_motor);
    let good = write_set(
        dir.path(),
        "good.json",
        &set_of(vec![demo(30, 0.0), demo(30, 0.1)]),
    );
    let out = dir.path().join("out.json");
    let missing = dir.path().join("missing.json");
    let cases: Vec<(Vec<&str>, &str)> = vec![
        (vec![path_str(&one)], "at least 2 are needed"),
        (
            vec![path_str(&short)],
            "has 8 samples, not more than the end window end_steps = 10",
        ),
        (vec![path_str(&no_motor)], "no motor channel"),
        (
            vec![path_str(&good), "--only", "theta_I"],
            "did you mean 'theta_i'",
        ),
        (vec![path_str(&good), "--budget", "0"], "--budget"),
        (vec![path_str(&good), "--budget", "ten"], "--budget"),
        (vec![path_str(&good), "--budget=-3s"], "--budget"),
        (
            vec![path_str(&good), "--param", "theta_tau=-1"],
            "theta_tau",
        ),
        (
            vec![path_str(&good), "--param", "theta_I=0.1"],
            "did you mean 'theta_i'",
        ),
        (vec![path_str(&missing)], "missing.json"),
    ];
    for (args, why) in cases {
        let mut full = vec!["tune"];
        full.extend_from_slice(&args);
        full.extend_from_slice(&["--out", path_str(&out)]);
        let output = btr(&full);
        assert!(!output.status.success(), "{full:?} succeeded");
        assert!(
            stderr(&output).contains(why),
            "{full:?}: {}",
            stderr(&output)
        );
        assert!(!out.exists(), "{full:?} wrote {}", out.display());
    }
    // the input itself as the output, and a folder
    for target in [good.clone(), dir.path().to_path_buf()] {
        let output = btr(&["tune", path_str(&good), "--out", path_str(&target)]);
        assert!(!output.status.success());
        assert!(stderr(&output).contains("--out"), "{}", stderr(&output));
    }
    assert_eq!(read_json(&good), set_of(vec![demo(30, 0.0), demo(30, 0.1)]));
}

/// A budget in seconds alone has no cap on the evaluations: it stops on time.
#[test]
fn tune_with_a_time_budget_stops_in_time() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("tuned.json");
    let started = std::time::Instant::now();
    let output = btr(&[
        "tune",
        "examples/corridor/demos.json",
        "--out",
        path_str(&out),
        "--budget",
        "1s",
        "--json",
    ]);
    assert!(output.status.success(), "{}", stderr(&output));
    assert!(started.elapsed().as_secs_f64() < 30.0);
    let report: Value = serde_json::from_str(&stdout(&output)).unwrap();
    let stop = report["stop"].as_str().unwrap();
    assert!(stop == "seconds" || stop == "converged", "{stop}");
}

// ---------------------------------------------------------------- --param

fn commands(output: &Output) -> Vec<Value> {
    stdout(output)
        .lines()
        .map(|l| serde_json::from_str::<Value>(l).unwrap()["command"].clone())
        .collect()
}

#[test]
fn replay_takes_a_parameter_over_the_files() {
    let log = corridor().join("run-left.csv");
    let plain = btr(&[
        "replay",
        "examples/corridor/demos.json",
        "--observations",
        path_str(&log),
    ]);
    assert!(plain.status.success(), "{}", stderr(&plain));
    let changed = btr(&[
        "replay",
        "examples/corridor/demos.json",
        "--observations",
        path_str(&log),
        "--param",
        "theta_i=0",
        "--param",
        "observation_model=cauchy",
    ]);
    assert!(changed.status.success(), "{}", stderr(&changed));
    assert_ne!(commands(&plain), commands(&changed));
    // the same as the file with those keys written in it
    let dir = tempfile::tempdir().unwrap();
    let mut set = read_json(&corridor().join("demos.json"));
    set["params"]["theta_i"] = json!(0);
    set["params"]["observation_model"] = json!("cauchy");
    for entry in set["demos"].as_array_mut().unwrap() {
        let file = entry["file"].as_str().unwrap().to_string();
        entry["file"] = json!(corridor().join(file).display().to_string());
    }
    let edited = write_set(dir.path(), "edited.json", &set);
    let from_file = btr(&[
        "replay",
        path_str(&edited),
        "--observations",
        path_str(&log),
    ]);
    assert_eq!(commands(&from_file), commands(&changed));
}

#[test]
fn a_bad_parameter_is_refused_as_in_the_file() {
    let log = corridor().join("run-left.csv");
    let cases = [
        (
            "theta_I=0.1",
            "unknown parameter 'theta_I'; did you mean 'theta_i'?",
        ),
        ("theta_tau=0", "parameter 'theta_tau' = 0 is invalid"),
        ("oversampling=2.5", "parameter 'oversampling'"),
        ("observation_model=laplace", "parameter 'observation_model'"),
        ("theta_tau", "expected NAME=VALUE"),
        ("=3", "expected NAME=VALUE"),
    ];
    for (setting, why) in cases {
        let output = btr(&[
            "replay",
            "examples/corridor/demos.json",
            "--observations",
            path_str(&log),
            "--param",
            setting,
        ]);
        assert!(!output.status.success(), "{setting}");
        assert!(
            stderr(&output).contains(why),
            "{setting}: {}",
            stderr(&output)
        );
        assert!(stdout(&output).is_empty(), "{setting}");
        // btr check lists it as a problem
        let output = btr(&["check", "examples/corridor/demos.json", "--param", setting]);
        assert!(!output.status.success(), "check {setting}");
        let text = format!("{}{}", stdout(&output), stderr(&output));
        assert!(text.contains(why), "check {setting}: {text}");
    }
}

#[test]
fn check_shows_the_parameter_given() {
    let output = btr(&[
        "check",
        "examples/corridor/demos.json",
        "--param",
        "oversampling=5",
    ]);
    assert!(output.status.success(), "{}", stdout(&output));
    assert!(
        stdout(&output).contains("oversampling 5"),
        "{}",
        stdout(&output)
    );
    assert!(
        stdout(&output).contains("latent cells: 3235"),
        "{}",
        stdout(&output)
    );
}

//! The `btr` program, run as a separate process: `btr replay` (SPEC §10) on every golden
//! case and on observation logs, `btr check`, errors, `--help`, and the bundled example.

#[path = "../../tests/common/mod.rs"]
mod common;

use common::{close, golden_cases};
use serde_json::{json, Value};
use std::path::{Path, PathBuf};
use std::process::{Command, Output};

fn btr(args: &[&str]) -> Output {
    btr_in(&common::repository_root(), args)
}

fn btr_in(dir: &Path, args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_btr"))
        .args(args)
        .current_dir(dir)
        .output()
        .expect("the btr binary runs")
}

fn stdout(output: &Output) -> String {
    String::from_utf8(output.stdout.clone()).unwrap()
}

fn stderr(output: &Output) -> String {
    String::from_utf8(output.stderr.clone()).unwrap()
}

/// The JSON records of `btr replay`, one per line, each checked for the SPEC §10 keys.
fn records(output: &Output) -> Vec<Value> {
    stdout(output)
        .lines()
        .enumerate()
        .map(|(i, line)| {
            let record: Value = serde_json::from_str(line)
                .unwrap_or_else(|e| panic!("line {i} is not JSON ({e}): {line}"));
            for key in [
                "step",
                "p_trajectory",
                "p_end",
                "finished",
                "command",
                "surprise",
                "lost",
            ] {
                assert!(record.get(key).is_some(), "line {i} has no '{key}': {line}");
            }
            assert_eq!(record["step"], json!(i), "line {i}");
            record
        })
        .collect()
}

fn numbers(value: &Value) -> Vec<f64> {
    value
        .as_array()
        .unwrap()
        .iter()
        .map(|v| v.as_f64().unwrap())
        .collect()
}

fn read_json(path: &Path) -> Value {
    serde_json::from_str(&std::fs::read_to_string(path).unwrap()).unwrap()
}

fn path_str(path: &Path) -> &str {
    path.to_str().unwrap()
}

// ---------------------------------------------------------------- btr replay

#[test]
fn replay_matches_every_golden_case() {
    let cases = golden_cases();
    for path in &cases {
        let name = path.file_name().unwrap().to_string_lossy();
        let output = btr(&["replay", path_str(path)]);
        assert!(output.status.success(), "{name}: {}", stderr(&output));
        let case = read_json(path);
        let expected = case["expected"].as_array().unwrap();
        let got = records(&output);
        assert_eq!(
            got.len(),
            case["observations"].as_array().unwrap().len(),
            "{name}"
        );
        assert_eq!(got.len(), expected.len(), "{name}");
        for (t, (got, want)) in got.iter().zip(expected).enumerate() {
            for key in ["p_trajectory", "command"] {
                let (g, w) = (numbers(&got[key]), numbers(&want[key]));
                assert_eq!(g.len(), w.len(), "{name} step {t} {key}");
                for (k, (g, w)) in g.iter().zip(&w).enumerate() {
                    assert!(
                        close(*g, *w),
                        "{name} step {t} {key}[{k}]: got {g:e}, want {w:e}"
                    );
                }
            }
            let (g, w) = (
                got["p_end"].as_f64().unwrap(),
                want["p_end"].as_f64().unwrap(),
            );
            assert!(close(g, w), "{name} step {t} p_end: got {g:e}, want {w:e}");
            assert_eq!(
                got["finished"], want["finished"],
                "{name} step {t} finished"
            );
        }
    }
    eprintln!("{} golden cases through btr replay", cases.len());
}

/// Each record's "surprise" is the library's (which tests/reference.rs compares with the
/// SPEC §15 transcription) on every golden case, and "lost" is false without a `lost_threshold`; with one that every
/// step crosses, "lost" turns true when the window holds `lost_window` steps whose
/// readings weigh, and stays so.
#[test]
fn replay_records_the_surprise_and_the_detector() {
    let dir = tempfile::tempdir().unwrap();
    for path in golden_cases() {
        let name = path.file_name().unwrap().to_string_lossy();
        let case = btr::Case::from_file(&path).unwrap();
        let mut reference = btr::Replay::new(&case.model).unwrap();
        let got = records(&btr(&["replay", path_str(&path)]));
        for (t, (record, obs)) in got.iter().zip(&case.observations).enumerate() {
            reference.step(obs).unwrap();
            let (g, w) = (record["surprise"].as_f64().unwrap(), reference.surprise());
            assert!(close(g, w), "{name} step {t} surprise: got {g}, want {w}");
            assert_eq!(record["lost"], json!(false), "{name} step {t}");
        }
        // The same case with a threshold below any surprise.
        let mut text = read_json(&path);
        text["params"]["lost_threshold"] = json!(-1e6);
        text["params"]["lost_window"] = json!(3);
        let file = dir.path().join(&*name);
        std::fs::write(&file, text.to_string()).unwrap();
        let got = records(&btr(&["replay", path_str(&file)]));
        let weights: Vec<f64> = case
            .model
            .sensor_channels()
            .iter()
            .map(|c| c.weight)
            .collect();
        let mut with_readings = 0;
        for (t, (record, obs)) in got.iter().zip(&case.observations).enumerate() {
            let weighs = obs
                .iter()
                .zip(&weights)
                .any(|(x, &w)| !x.is_nan() && w != 0.0);
            with_readings += usize::from(weighs);
            let lost = with_readings >= 3;
            assert_eq!(record["lost"], json!(lost), "{name} step {t}");
        }
    }
}

/// The observations of a case file as a CSV log: sensor columns in reverse order after a
/// time column, `null` as an empty field.
fn observation_log(case: &Value) -> String {
    let sensors: Vec<&str> = case["channels"]
        .as_array()
        .unwrap()
        .iter()
        .filter(|c| c["kind"] == "sensor")
        .map(|c| c["name"].as_str().unwrap())
        .collect();
    let mut text = String::from("time");
    for name in sensors.iter().rev() {
        text += &format!(",{name}");
    }
    text.push('\n');
    for (t, row) in case["observations"].as_array().unwrap().iter().enumerate() {
        text += &format!("{:.1}", t as f64 * 0.1);
        for value in row.as_array().unwrap().iter().rev() {
            // `{:?}` prints the shortest text that parses back to the same number.
            match value.as_f64() {
                Some(v) => text += &format!(",{v:?}"),
                None => text.push(','),
            }
        }
        text.push('\n');
    }
    text
}

#[test]
fn replay_of_an_observation_log_equals_the_case_file() {
    let dir = tempfile::tempdir().unwrap();
    let mut with_missing = 0;
    for path in golden_cases() {
        let case = read_json(&path);
        let log = observation_log(&case);
        with_missing += usize::from(log.contains(",,") || log.contains(",\n"));
        let csv = dir.path().join("observations.csv");
        std::fs::write(&csv, log).unwrap();
        let from_case = btr(&["replay", path_str(&path)]);
        let from_log = btr(&["replay", path_str(&path), "--observations", path_str(&csv)]);
        assert!(
            from_log.status.success(),
            "{}: {}",
            path.display(),
            stderr(&from_log)
        );
        assert_eq!(stdout(&from_log), stdout(&from_case), "{}", path.display());
    }
    assert!(with_missing > 0, "some cases have missing readings");
}

#[test]
fn replay_errors_exit_non_zero_with_a_message() {
    let dir = tempfile::tempdir().unwrap();
    let write = |name: &str, text: &str| -> PathBuf {
        let path = dir.path().join(name);
        std::fs::write(&path, text).unwrap();
        path
    };
    let set = json!({
        "channels": [
            {"name": "d", "kind": "sensor", "min": 0.0, "max": 1.0, "sigma": 0.1},
            {"name": "v", "kind": "motor", "min": -1.0, "max": 1.0}
        ],
        "demos": [{"sensors": [[0.1], [0.5], [0.9]], "motors": [[1.0], [0.0], [-1.0]]}],
        "observations": [[0.1], [0.4], [0.2, 0.3], [0.9]]
    });
    let wrong_length = write("wrong-length.json", &set.to_string());
    let mut empty = set.clone();
    empty["demos"] = json!([]);
    let empty = write("empty.json", &empty.to_string());
    let mut single = set.clone();
    single["observations"] = json!([[0.1]]);
    let single = write("single.json", &single.to_string());
    let bad_log = write("bad.csv", "d\n0.1\nnear\n");
    let no_column = write("other.csv", "distance\n0.1\n");
    let infinite_log = write("inf.csv", "d\n0.2\n-inf\n");
    let missing = dir.path().join("absent.json");

    let cases: Vec<(Vec<&str>, Vec<&str>, usize)> = vec![
        // (arguments, what stderr names, records printed before the error)
        (vec!["replay", path_str(&missing)], vec!["absent.json"], 0),
        (
            vec!["replay", path_str(&wrong_length)],
            vec!["step 2", "observation has 2 values"],
            2,
        ),
        (
            vec!["replay", path_str(&empty)],
            vec!["no demonstrations"],
            0,
        ),
        (
            vec![
                "replay",
                path_str(&single),
                "--observations",
                path_str(&bad_log),
            ],
            vec!["bad.csv", "line 3", "'d'", "near"],
            0,
        ),
        (
            vec![
                "replay",
                path_str(&single),
                "--observations",
                path_str(&no_column),
            ],
            vec!["other.csv", "no column 'd'"],
            0,
        ),
        (
            vec![
                "replay",
                path_str(&single),
                "--observations",
                path_str(&infinite_log),
            ],
            vec!["inf.csv", "line 3", "-inf"],
            0,
        ),
        (
            vec![
                "replay",
                path_str(&single),
                "--observations",
                path_str(&missing),
            ],
            vec!["absent.json"],
            0,
        ),
        (vec!["replay"], vec!["Usage"], 0),
        (vec!["replay", "a.json", "--unknown"], vec!["--unknown"], 0),
        (vec!["fly"], vec!["fly"], 0),
        (vec![], vec!["Usage"], 0),
    ];
    for (args, parts, printed) in cases {
        let output = btr(&args);
        assert!(!output.status.success(), "{args:?} succeeded");
        let message = stderr(&output);
        for part in parts {
            assert!(
                message.contains(part),
                "{args:?}: stderr does not name '{part}': {message}"
            );
        }
        assert_eq!(stdout(&output).lines().count(), printed, "{args:?}");
    }
}

// ---------------------------------------------------------------- btr check

#[test]
fn check_summarises_a_good_demo_set() {
    for path in golden_cases().iter().take(6) {
        let output = btr(&["check", path_str(path)]);
        assert!(
            output.status.success(),
            "{}: {}",
            path.display(),
            stdout(&output)
        );
        let text = stdout(&output);
        let model = btr::Model::from_file(path).unwrap();
        let p = model.params();
        let w = btr::TimeWindow::new(p.theta_tau, p.oversampling, p.window_cut).unwrap();
        let cells: usize = model.demo_lengths().iter().sum::<usize>() * p.oversampling;
        for part in [
            format!(
                "{} sensors, {} motors",
                model.sensor_count(),
                model.motor_count()
            ),
            format!("demonstrations: {}", model.demo_count()),
            format!("W = {}", w.len()),
            format!("latent cells: {cells}"),
            "memory:".to_string(),
        ] {
            assert!(
                text.contains(&part),
                "{}: no '{part}' in\n{text}",
                path.display()
            );
        }
        for channel in model.channels() {
            assert!(text.contains(&channel.name), "{}", path.display());
        }
        assert!(!text.contains("problem"), "{text}");
    }
}

#[test]
fn check_lists_every_problem() {
    let dir = tempfile::tempdir().unwrap();
    std::fs::write(dir.path().join("good.csv"), "d,v\n0.1,1\n0.5,0\n0.9,-1\n").unwrap();
    std::fs::write(dir.path().join("broken.csv"), "d,v\n0.1,1\n0.5\n").unwrap();
    let set = json!({
        "channels": [
            {"name": "d", "kind": "sensor", "min": 0.0, "max": 1.0, "sigma": 0.1},
            {"name": "v", "kind": "motor", "min": -1.0, "max": 1.0}
        ],
        "demos": [
            {"file": "broken.csv"},
            {"file": "good.csv"},
            {"name": "short", "sensors": [[0.2]], "motors": [[0.0]]},
            {"file": "absent.csv"}
        ]
    });
    let path = dir.path().join("demos.json");
    std::fs::write(&path, set.to_string()).unwrap();
    let output = btr(&["check", path_str(&path)]);
    assert!(!output.status.success());
    let text = stdout(&output);
    let problems: Vec<&str> = text.lines().filter(|l| l.starts_with("problem:")).collect();
    assert_eq!(problems.len(), 3, "{text}");
    for (problem, parts) in problems.iter().zip([
        ["demos[0]", "broken.csv", "line 3"],
        ["demos[2]", "short", "2 samples"],
        ["demos[3]", "absent.csv", "cannot read"],
    ]) {
        for part in parts {
            assert!(problem.contains(part), "'{part}' not in: {problem}");
        }
    }
    assert!(text.contains("3 problem(s)"), "{text}");
    // The good demonstration is still summarised.
    assert!(text.contains("demonstrations: 1 (3 samples"), "{text}");
}

#[test]
fn check_rejects_what_cannot_be_summarised() {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("demos.json");
    // No demonstrations: a problem (a replay needs one).
    let empty = json!({"channels": [
        {"name": "d", "kind": "sensor", "min": 0.0, "max": 1.0, "sigma": 0.1},
        {"name": "v", "kind": "motor", "min": -1.0, "max": 1.0}
    ]});
    std::fs::write(&path, empty.to_string()).unwrap();
    let output = btr(&["check", path_str(&path)]);
    assert!(!output.status.success());
    assert!(
        stdout(&output).contains("no demonstrations"),
        "{}",
        stdout(&output)
    );
    // A channel error leaves no model to summarise: the problems alone.
    let mut duplicate = empty.clone();
    duplicate["channels"][1]["name"] = json!("d");
    std::fs::write(&path, duplicate.to_string()).unwrap();
    let output = btr(&["check", path_str(&path)]);
    assert!(!output.status.success());
    let text = stdout(&output);
    assert!(
        text.contains("problem: ") && text.contains("duplicate channel name 'd'"),
        "{text}"
    );
    assert!(!text.contains("channels: "), "{text}");
    // JSON that is not a demo set stops everything: a message on stderr.
    std::fs::write(&path, "{\"channels\": [}").unwrap();
    let output = btr(&["check", path_str(&path)]);
    assert!(!output.status.success());
    assert!(
        stderr(&output).contains("demos.json"),
        "{}",
        stderr(&output)
    );
    let output = btr(&["check", path_str(&dir.path().join("absent.json"))]);
    assert!(!output.status.success());
    assert!(stderr(&output).contains("absent.json"));
}

#[test]
fn a_file_that_is_not_a_demo_set_is_named_for_what_it_looks_like() {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("run.csv");
    std::fs::write(&path, "t,d,v\n0,0.1,0.5\n1,0.9,-0.5\n").unwrap();
    for command in ["check", "replay"] {
        let output = btr(&[command, path_str(&path)]);
        assert!(!output.status.success());
        let text = stderr(&output);
        for part in [
            "run.csv: not a demo set",
            "expected a JSON object",
            "'t,d,v'",
            "CSV text",
        ] {
            assert!(text.contains(part), "{command}: no '{part}' in: {text}");
        }
        assert!(!text.contains("expected value at line 1"), "{text}");
    }
}

#[test]
fn check_lists_the_problems_an_unknown_kind_would_hide_and_warns_of_a_swamped_sensor() {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("demos.json");
    let set = json!({"channels": [
        {"name": "d", "kind": "sensr", "min": 0.0, "max": 1.0, "sigma": 0.1},
        {"name": "d", "kind": "motor", "min": -1.0, "max": 1.7e308}
    ], "params": {"alpha": 3}, "demos": [{"sensors": [[0.1]], "motors": [[0.5]]}]});
    std::fs::write(&path, set.to_string()).unwrap();
    let output = btr(&["check", path_str(&path)]);
    assert!(!output.status.success());
    let text = stdout(&output);
    for part in [
        "unknown kind 'sensr'",
        "channels[1]: channel 'd': the range is too wide",
        "duplicate channel name 'd'",
        "parameter 'alpha' = 3",
        "demos[0]: a demonstration needs at least 2 samples",
        "5 problem(s)",
    ] {
        assert!(text.contains(part), "no '{part}' in: {text}");
    }
    // A sensor whose densities, in raw units, are below obs_epsilon: warned of.
    let set = json!({"channels": [
        {"name": "d", "kind": "sensor", "min": 0.0, "max": 1e200, "sigma": 1e190},
        {"name": "v", "kind": "motor", "min": -1.0, "max": 1.0}
    ], "params": {"normalization": "none"},
       "demos": [{"sensors": [[0.0], [1e200]], "motors": [[0.5], [-0.5]]}]});
    std::fs::write(&path, set.to_string()).unwrap();
    let output = btr(&["check", path_str(&path)]);
    let text = stdout(&output);
    assert!(output.status.success(), "{text}");
    assert!(
        text.contains("warning: sensor 'd': its observation density is at most")
            && text.contains("not above obs_epsilon"),
        "{text}"
    );
}

/// The sub-commands `btr --help` lists.
fn sub_commands() -> Vec<String> {
    let output = btr(&["--help"]);
    assert!(output.status.success());
    let text = stdout(&output);
    text.lines()
        .skip_while(|l| !l.starts_with("Commands:"))
        .skip(1)
        .take_while(|l| !l.trim().is_empty())
        .filter_map(|l| l.split_whitespace().next())
        .filter(|name| *name != "help")
        .map(str::to_string)
        .collect()
}

#[test]
fn help_works_for_every_sub_command() {
    let commands = sub_commands();
    for expected in ["replay", "check"] {
        assert!(commands.iter().any(|c| c == expected), "{commands:?}");
    }
    for command in &commands {
        for args in [
            vec![command.as_str(), "--help"],
            vec!["help", command.as_str()],
        ] {
            let output = btr(&args);
            assert!(output.status.success(), "{args:?}: {}", stderr(&output));
            let usage = format!("Usage: btr {command}");
            assert!(
                stdout(&output).contains(&usage),
                "{args:?}: {}",
                stdout(&output)
            );
        }
    }
    let replay = stdout(&btr(&["replay", "--help"]));
    assert!(replay.contains("--observations"), "{replay}");
    assert!(replay.contains("--names"), "{replay}");
    for args in [vec!["--help"], vec!["help"], vec!["-h"]] {
        let output = btr(&args);
        assert!(output.status.success(), "{args:?}");
        assert!(stdout(&output).contains("Usage: btr"), "{args:?}");
    }
    let version = btr(&["--version"]);
    assert!(version.status.success() && stdout(&version).contains(btr::VERSION));
}

// ---------------------------------------------------------------- the bundled example

fn corridor() -> PathBuf {
    common::repository_root().join("examples/corridor")
}

#[test]
fn corridor_example_checks_clean() {
    let output = btr(&["check", "examples/corridor/demos.json"]);
    assert!(output.status.success(), "{}", stdout(&output));
    let text = stdout(&output);
    assert!(text.contains("demonstrations: 4"), "{text}");
    assert!(
        !text.contains("warning") && !text.contains("problem"),
        "{text}"
    );
    assert!(text.trim_end().ends_with("ok"), "{text}");
    // The same from inside the example's folder: CSV paths are relative to demos.json.
    let output = btr_in(&corridor(), &["check", "demos.json"]);
    assert!(output.status.success(), "{}", stderr(&output));
}

#[test]
fn corridor_example_turns_left_and_finishes() {
    let demos = read_json(&corridor().join("demos.json"));
    let left: Vec<bool> = demos["demos"]
        .as_array()
        .unwrap()
        .iter()
        .map(|d| d["file"].as_str().unwrap().starts_with("left"))
        .collect();
    assert!(left.contains(&true) && left.contains(&false));
    let log = std::fs::read_to_string(corridor().join("run-left.csv")).unwrap();
    let steps = log.lines().count() - 1;
    let missing: usize = log
        .lines()
        .map(|l| l.split(',').filter(|f| f.trim().is_empty()).count())
        .sum();
    assert!(missing >= 2, "the log has missing readings");

    let output = btr(&[
        "replay",
        "examples/corridor/demos.json",
        "--observations",
        "examples/corridor/run-left.csv",
    ]);
    assert!(output.status.success(), "{}", stderr(&output));
    let records = records(&output);
    assert_eq!(records.len(), steps);
    let angular: Vec<f64> = records.iter().map(|r| numbers(&r["command"])[1]).collect();
    let p_left: Vec<f64> = records
        .iter()
        .map(|r| {
            let p = numbers(&r["p_trajectory"]);
            p.iter()
                .zip(&left)
                .filter(|(_, &l)| l)
                .map(|(p, _)| p)
                .sum()
        })
        .collect();

    // The robot turns, and every strong turn is to the left (positive angular speed).
    let peak = angular.iter().cloned().fold(f64::NEG_INFINITY, f64::max);
    let trough = angular.iter().cloned().fold(f64::INFINITY, f64::min);
    assert!(peak > 0.5, "no left turn: peak angular speed {peak}");
    assert!(trough > -0.5 * peak, "a right turn: {trough}");
    let turning: Vec<usize> = (0..steps).filter(|&t| angular[t] > 0.5 * peak).collect();
    assert!(
        turning.len() >= 5,
        "turning for {} steps only",
        turning.len()
    );
    // It turns near the end: after the long straight corridor.
    assert!(
        turning[0] > steps / 2,
        "turns at step {} of {steps}",
        turning[0]
    );
    // By then the left demonstrations have taken over, and stay so to the end.
    for (t, p) in p_left.iter().enumerate().skip(turning[0]) {
        assert!(*p > 0.9, "step {t}: p(left) = {p}");
    }
    // It finishes at the end, not before the turn.
    assert_eq!(records[steps - 1]["finished"], json!(true));
    let first_finished = records
        .iter()
        .position(|r| r["finished"] == json!(true))
        .unwrap();
    assert!(
        first_finished > *turning.last().unwrap(),
        "finished at step {first_finished}"
    );
}

#[test]
fn replay_without_observations_says_what_to_add() {
    // The corridor demo set has no `observations`; no log is given.
    let output = btr_in(&corridor(), &["replay", "demos.json"]);
    assert!(!output.status.success());
    assert!(stdout(&output).is_empty(), "{}", stdout(&output));
    let message = stderr(&output);
    for part in [
        "demos.json",
        "no observations",
        "--observations OBS.csv",
        "\"observations\"",
        "3 readings",
    ] {
        assert!(message.contains(part), "'{part}' not in: {message}");
    }
    // An empty list is observations all the same: nothing to print, success.
    let dir = tempfile::tempdir().unwrap();
    let mut case = read_json(&golden_cases()[0]);
    case["observations"] = json!([]);
    case.as_object_mut().unwrap().remove("expected");
    let path = dir.path().join("empty.json");
    std::fs::write(&path, case.to_string()).unwrap();
    let output = btr(&["replay", path_str(&path)]);
    assert!(output.status.success(), "{}", stderr(&output));
    assert!(stdout(&output).is_empty());
}

#[test]
fn replay_names_the_demonstrations_once_when_asked() {
    let output = btr_in(
        &corridor(),
        &[
            "replay",
            "demos.json",
            "--observations",
            "run-left.csv",
            "--names",
        ],
    );
    assert!(output.status.success(), "{}", stderr(&output));
    let text = stdout(&output);
    let (first, rest) = text.split_once('\n').unwrap();
    let names: Value = serde_json::from_str(first).unwrap();
    // CSV demonstrations are named by their file's stem, in the file's order.
    let set = read_json(&corridor().join("demos.json"));
    let stems: Vec<Value> = set["demos"]
        .as_array()
        .unwrap()
        .iter()
        .map(|d| {
            let file = d["file"].as_str().unwrap();
            json!(Path::new(file).file_stem().unwrap().to_str().unwrap())
        })
        .collect();
    assert_eq!(names, json!({ "names": stems }));
    // The records after it are those without --names, one per step.
    let plain = btr_in(
        &corridor(),
        &["replay", "demos.json", "--observations", "run-left.csv"],
    );
    assert_eq!(rest, stdout(&plain));
    assert!(!stdout(&plain).contains("names"));
    for line in rest.lines() {
        let record: Value = serde_json::from_str(line).unwrap();
        assert_eq!(
            record["p_trajectory"].as_array().unwrap().len(),
            stems.len()
        );
    }

    // Inline demonstrations: their `name`, null for one without.
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("case.json");
    let case = json!({
        "channels": [
            {"name": "d", "kind": "sensor", "min": 0.0, "max": 1.0, "sigma": 0.1},
            {"name": "v", "kind": "motor", "min": -1.0, "max": 1.0}
        ],
        "demos": [
            {"name": "up", "sensors": [[0.0], [1.0]], "motors": [[1.0], [0.0]]},
            {"sensors": [[1.0], [0.0]], "motors": [[0.0], [1.0]]}
        ],
        "observations": [[0.2]]
    });
    std::fs::write(&path, case.to_string()).unwrap();
    let output = btr(&["replay", "--names", path_str(&path)]);
    assert!(output.status.success(), "{}", stderr(&output));
    let text = stdout(&output);
    let lines: Vec<&str> = text.lines().collect();
    assert_eq!(lines.len(), 2, "{text}");
    assert_eq!(lines[0], r#"{"names":["up",null]}"#);
}

#[test]
fn check_reports_every_unknown_key_at_once() {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("demos.json");
    let set = json!({
        "channels": [
            {"name": "d", "kind": "sensor", "min": 0.0, "max": 1.0, "sigma": 0.1, "wieght": 1},
            {"name": "v", "kind": "motor", "min": -1.0, "max": 1.0}
        ],
        "params": {"theta_I": 0.001, "thetatau": 0.4},
        "demos": [{"sensors": [[0.0], [1.0]], "motors": [[1.0], [0.0]], "nmae": "x"}],
        "descripton": "typo at the top"
    });
    std::fs::write(&path, set.to_string()).unwrap();
    let output = btr(&["check", path_str(&path)]);
    assert_eq!(output.status.code(), Some(1));
    let text = stdout(&output);
    let problems: Vec<&str> = text.lines().filter(|l| l.starts_with("problem:")).collect();
    let expected = [
        "top level: unknown key 'descripton'; did you mean 'description'?",
        "channels[0] ('d'): unknown key 'wieght'; did you mean 'weight'?",
        "params: unknown parameter 'theta_I'; did you mean 'theta_i'?",
        "params: unknown parameter 'thetatau'; did you mean 'theta_tau'?",
        "demos[0]: unknown key 'nmae'; did you mean 'name'?",
    ];
    assert_eq!(problems.len(), expected.len(), "{text}");
    for (problem, part) in problems.iter().zip(expected) {
        assert!(problem.contains(part), "'{part}' not in: {problem}");
    }
    assert!(text.contains("5 problem(s)"), "{text}");
    assert!(!text.lines().any(|l| l == "ok"), "{text}");
}

/// `btr check`'s count is every problem found, those past the first `MAX_LISTED` of
/// a part (told by one "N more problems, not listed" line) included: unknown keys at
/// the top, in the params and in the demonstrations, in numbers on both sides of the
/// limit and drawn at random.
#[test]
fn check_counts_the_problems_it_does_not_list() {
    const MAX_LISTED: usize = 100;
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("demos.json");
    let mut draw = 0x2545_f491_4f6c_dd1d_u64; // xorshift: sizes up to 3 × MAX_LISTED
    let mut next = || {
        draw ^= draw << 13;
        draw ^= draw >> 7;
        draw ^= draw << 17;
        (draw % (3 * MAX_LISTED as u64)) as usize
    };
    let mut cases = vec![
        [MAX_LISTED, 0, 0],
        [MAX_LISTED + 1, 0, 0],
        [0, 0, MAX_LISTED + 1],
        [1, 250, 99],
    ];
    cases.extend((0..4).map(|_| [next(), next(), next()]));
    for [top, params, demos] in cases {
        let mut set = json!({
            "channels": [
                {"name": "d", "kind": "sensor", "min": 0.0, "max": 1.0, "sigma": 0.1},
                {"name": "v", "kind": "motor", "min": -1.0, "max": 1.0}
            ],
            "params": {},
            "demos": [{"sensors": [[0.0], [1.0]], "motors": [[1.0], [0.0]]}]
        });
        for i in 0..top {
            set[format!("extra{i}")] = json!(i);
        }
        for i in 0..params {
            set["params"][format!("knob{i}")] = json!(i);
        }
        for i in 0..demos {
            let demo =
                json!({"sensors": [[0.0], [1.0]], "motors": [[1.0], [0.0]], format!("note{i}"): i});
            set["demos"].as_array_mut().unwrap().push(demo);
        }
        std::fs::write(&path, set.to_string()).unwrap();
        let output = btr(&["check", path_str(&path)]);
        let text = stdout(&output);
        let total = top + params + demos;
        let lines = text.lines().filter(|l| l.starts_with("problem:")).count();
        let over = [top, params, demos]
            .iter()
            .filter(|&&n| n > MAX_LISTED)
            .count();
        let listed: usize = [top, params, demos]
            .iter()
            .map(|&n| n.min(MAX_LISTED))
            .sum();
        let what = format!("{top} at the top, {params} in params, {demos} in demos");
        if total == 0 {
            assert!(output.status.success(), "{what}: {text}");
            continue;
        }
        assert_eq!(output.status.code(), Some(1), "{what}: {text}");
        assert_eq!(lines, listed + over, "{what}: problem lines\n{text}");
        let tally = text.lines().last().unwrap_or("");
        assert_eq!(tally, format!("{total} problem(s)"), "{what}");
    }
}

//! `btr-sim robot` over its pipe: a bridge in this test answers the events the
//! way a middleware bridge does, with btr in this process standing in for
//! btr_node, and the runs must be those of the in-process recording and
//! evaluation.

use btr_sim::run::{model, parallel, record};
use btr_sim::tasks::{self, Task};
use serde_json::{json, Value};
use std::io::{BufRead, BufReader, Write};
use std::process::{Command, Stdio};

/// Runs `btr-sim robot ARGS`, answering each event with `answer`; returns the
/// events seen and the exit status.
fn session(args: &[&str], mut answer: impl FnMut(&Value) -> Value) -> (Vec<Value>, bool) {
    let mut child = Command::new(env!("CARGO_BIN_EXE_btr-sim"))
        .arg("robot")
        .args(args)
        .stdin(Stdio::piped())
        .stdout(Stdio::piped())
        .spawn()
        .expect("btr-sim starts");
    let mut to_sim = child.stdin.take().unwrap();
    let from_sim = BufReader::new(child.stdout.take().unwrap());
    let mut events = vec![];
    for line in from_sim.lines() {
        let event: Value = serde_json::from_str(&line.unwrap()).expect("an event is JSON");
        let a = answer(&event);
        events.push(event);
        if writeln!(to_sim, "{a}").is_err() {
            break;
        }
    }
    drop(to_sim);
    (events, child.wait().unwrap().success())
}

#[test]
fn recording_over_the_pipe_is_the_in_process_recording() {
    let (events, ok) = session(
        &["record", "--task", "go-to-room", "--demos", "3"],
        |_| json!({"ok": true}),
    );
    assert!(ok);
    let all = record::record(Task::GoToRoom, 1);
    let reference = record::select_even(&all, 3);
    // (readings, teleoperator's commands) of each demonstration
    type Rows = Vec<Vec<f64>>;
    let mut demos: Vec<(Rows, Rows)> = vec![];
    let mut times = vec![];
    for e in &events {
        match e["event"].as_str().unwrap() {
            "demo_start" => demos.push((vec![], vec![])),
            "sample" => {
                let d = demos.last_mut().unwrap();
                d.0.push(serde_json::from_value(e["sensors"].clone()).unwrap());
                d.1.push(serde_json::from_value(e["teleop"].clone()).unwrap());
                times.push(e["time"].as_f64().unwrap());
            }
            _ => {}
        }
    }
    assert_eq!(events[0]["event"], "hello");
    assert_eq!(events.last().unwrap()["event"], "end");
    assert_eq!(demos.len(), 3);
    for (got, want) in demos.iter().zip(&reference) {
        // full precision through the JSON lines
        assert_eq!(got.0, want.episode.sensors);
        let wheels: Vec<Vec<f64>> = want
            .episode
            .commands
            .iter()
            .map(|c| vec![c.left, c.right])
            .collect();
        assert_eq!(got.1, wheels);
    }
    // the simulated clock advances one period per sample
    assert!(times.windows(2).all(|w| (w[1] - w[0] - 0.1).abs() < 1e-9));
}

#[test]
fn a_replay_answered_over_the_pipe_ends_as_in_process() {
    let (task, trials, seed) = (Task::GoToRoom, 6, 5);
    let chosen = record::select_even(&record::record(task, 1), 8);
    let model = model::build_model(&chosen, &model::paper_params()).unwrap();
    let reference =
        parallel::run_trials(&model, &tasks::test_setups(task, trials), seed, None).unwrap();

    let mut replay = model.replay().unwrap();
    let mut command = vec![0.0; 2];
    let (events, ok) = session(
        &[
            "replay",
            "--task",
            "go-to-room",
            "--demos",
            "8",
            "--trials",
            "6",
            "--seed",
            "5",
        ],
        |e| match e["event"].as_str().unwrap() {
            "trial_start" => {
                replay = model.replay().unwrap();
                json!({"ok": true})
            }
            "sensors" => {
                let reading: Vec<f64> = serde_json::from_value(e["sensors"].clone()).unwrap();
                let status = replay.step_into(&reading, &mut command).unwrap();
                if status.finished {
                    json!({"command": [0.0, 0.0], "finished": true})
                } else {
                    json!({"command": command, "finished": false})
                }
            }
            _ => json!({"ok": true}),
        },
    );
    assert!(ok);
    let ends: Vec<&Value> = events
        .iter()
        .filter(|e| e["event"] == "trial_end")
        .collect();
    assert_eq!(ends.len(), trials);
    for (end, want) in ends.iter().zip(&reference) {
        assert_eq!(
            end["outcome"],
            want.outcome.name(),
            "trial {}",
            end["trial"]
        );
        assert_eq!(end["steps"], want.episode.len(), "trial {}", end["trial"]);
        assert_eq!(end["missed"], 0);
    }
}

#[test]
fn missed_periods_keep_the_command_in_force_and_bad_answers_end_the_session() {
    // every other reading unanswered: counted as missed
    let mut n = 0;
    let (events, ok) = session(
        &[
            "replay",
            "--task",
            "look",
            "--trials",
            "1",
            "--time-limit",
            "10",
        ],
        |e| match e["event"].as_str().unwrap() {
            "sensors" => {
                n += 1;
                if n % 2 == 0 {
                    json!({"command": null})
                } else {
                    json!({"command": [1.0, 1.0]})
                }
            }
            _ => json!({"ok": true}),
        },
    );
    assert!(ok);
    let end = events.iter().find(|e| e["event"] == "trial_end").unwrap();
    assert_eq!(end["steps"], 10);
    assert_eq!(end["missed"], 5);

    for bad in [
        json!({"command": [1.0]}),
        json!({"command": "fast"}),
        json!({"error": "the node died"}),
    ] {
        let (_, ok) = session(
            &[
                "replay",
                "--task",
                "look",
                "--trials",
                "1",
                "--time-limit",
                "5",
            ],
            |e| match e["event"].as_str().unwrap() {
                "sensors" => bad.clone(),
                _ => json!({"ok": true}),
            },
        );
        assert!(!ok, "{bad}");
    }
}

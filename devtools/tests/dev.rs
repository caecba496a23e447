//! The `btr-dev` program, run as a separate process: `bench` (its JSON rows, every
//! scenario and thread count), `soak` (a short run passes), and its help.

use serde_json::Value;
use std::process::{Command, Output};

fn btr_dev(args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_btr-dev"))
        .args(args)
        .output()
        .expect("the btr-dev binary runs")
}

fn stdout(output: &Output) -> String {
    String::from_utf8(output.stdout.clone()).unwrap()
}

fn stderr(output: &Output) -> String {
    String::from_utf8(output.stderr.clone()).unwrap()
}

/// `btr-dev bench --json`: one row per (scenario, threads), a whole replay by default, the
/// baseline beside it, no allocation per step; demonstrations unlike each other keep
/// at least as many cells live as a tracking run; a bad scenario is named in the error.
#[test]
fn bench_reports_every_scenario_and_thread_count() {
    let output = btr_dev(&[
        "bench",
        "--sizes",
        "6x40x2",
        "--threads",
        "1,2",
        "--scenario",
        "tracking,lost,unlike",
        "--baseline-steps",
        "2",
        "--json",
    ]);
    assert!(output.status.success(), "{}", stderr(&output));
    let doc: Value = serde_json::from_str(&stdout(&output)).unwrap();
    let rows = doc["results"].as_array().unwrap();
    let seen: Vec<(String, u64)> = rows
        .iter()
        .map(|r| {
            (
                r["scenario"].as_str().unwrap().to_string(),
                r["threads"].as_u64().unwrap(),
            )
        })
        .collect();
    let want: Vec<(String, u64)> = [
        ("tracking", 1),
        ("tracking", 2),
        ("lost", 1),
        ("lost", 2),
        ("unlike", 1),
        ("unlike", 2),
    ]
    .iter()
    .map(|(s, t)| (s.to_string(), *t))
    .collect();
    assert_eq!(seen, want);
    let live = |i: usize| rows[i]["live_cells"].as_f64().unwrap();
    assert!(
        live(4) >= live(0),
        "unlike {} vs tracking {}",
        live(4),
        live(0)
    );
    for r in rows {
        assert_eq!(r["steps"], 40, "a whole replay by default: {r}");
        let live = r["live_cells"].as_f64().unwrap();
        assert!(live > 0.0 && live <= 1.0, "{r}");
        assert!(r["median_ms"].as_f64().unwrap() > 0.0, "{r}");
        assert!(r["tail_median_ms"].as_f64().unwrap() > 0.0, "{r}");
        assert!(r["baseline_median_ms"].as_f64().unwrap() > 0.0, "{r}");
        assert_eq!(r["allocations_per_step"].as_f64().unwrap(), 0.0, "{r}");
    }
    let bad = btr_dev(&["bench", "--sizes", "6x40x2", "--scenario", "lucky"]);
    assert!(!bad.status.success());
    assert!(stderr(&bad).contains("lucky"), "{}", stderr(&bad));
}

/// A short soak passes and reports the steps it took and that none allocated.
#[test]
fn a_short_soak_passes() {
    let output = btr_dev(&[
        "soak",
        "--steps",
        "3000",
        "--demos",
        "3",
        "--samples",
        "200",
        "--json",
    ]);
    assert!(output.status.success(), "{}", stdout(&output));
    let summary: Value = serde_json::from_str(&stdout(&output)).unwrap();
    assert_eq!(summary["steps"], 3000, "{summary}");
    assert_eq!(summary["passed"], true, "{summary}");
    assert_eq!(summary["violations"]["allocating_steps"], 0, "{summary}");
}

#[test]
fn help_names_both_instruments() {
    let output = btr_dev(&["--help"]);
    assert!(output.status.success());
    let text = stdout(&output);
    assert!(text.contains("bench") && text.contains("soak"), "{text}");
}

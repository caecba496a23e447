//! The `btr` program on files that are not plain data (a FIFO as the demo set, as a
//! demonstration file and as the observation log, under `timeout` so that a regression
//! fails instead of hanging), and `btr check` on a configuration too slow for 10 Hz.

use serde_json::{json, Value};
use std::path::Path;
use std::process::{Command, Output};

/// `btr ARGS` in `dir`, killed after 20 s by timeout(1) (status 124).
fn btr_with_timeout(dir: &Path, args: &[&str]) -> Output {
    Command::new("timeout")
        .arg("20")
        .arg(env!("CARGO_BIN_EXE_btr"))
        .args(args)
        .current_dir(dir)
        .output()
        .expect("timeout and btr run")
}

fn mkfifo(path: &Path) {
    let status = Command::new("mkfifo").arg(path).status().unwrap();
    assert!(status.success());
}

fn corridor(oversampling: u64, dir: &Path) -> std::path::PathBuf {
    let example = Path::new(env!("CARGO_MANIFEST_DIR")).join("../examples/corridor");
    let mut set: Value =
        serde_json::from_str(&std::fs::read_to_string(example.join("demos.json")).unwrap())
            .unwrap();
    set["params"]["oversampling"] = json!(oversampling);
    for entry in set["demos"].as_array_mut().unwrap() {
        let file = entry["file"].as_str().unwrap().to_string();
        entry["file"] = json!(example.join(file).display().to_string());
    }
    let path = dir.join("demos.json");
    std::fs::write(&path, set.to_string()).unwrap();
    path
}

#[test]
fn a_fifo_anywhere_is_refused_without_blocking() {
    let dir = tempfile::tempdir().unwrap();
    let fifo = dir.path().join("fifo");
    mkfifo(&fifo);
    // As the demo set, for check and replay.
    for command in ["check", "replay"] {
        let out = btr_with_timeout(dir.path(), &[command, "fifo"]);
        assert_ne!(
            out.status.code(),
            Some(124),
            "btr {command} blocked on a FIFO"
        );
        assert!(!out.status.success());
        let text = String::from_utf8_lossy(&out.stderr);
        assert!(text.contains("FIFO"), "btr {command}: {text}");
    }
    // As a demonstration file.
    let set = json!({"channels": [
        {"name": "a", "kind": "sensor", "min": 0, "max": 1, "sigma": 0.1},
        {"name": "v", "kind": "motor", "min": 0, "max": 1}],
        "demos": [{"file": "fifo"}]});
    std::fs::write(dir.path().join("set.json"), set.to_string()).unwrap();
    let out = btr_with_timeout(dir.path(), &["check", "set.json"]);
    assert_ne!(
        out.status.code(),
        Some(124),
        "btr check blocked on a FIFO demo file"
    );
    assert!(!out.status.success());
    let text =
        String::from_utf8_lossy(&out.stdout).to_string() + &String::from_utf8_lossy(&out.stderr);
    assert!(text.contains("FIFO"), "{text}");
    // As the observation log, and /dev/stdin as the demo set.
    let path = corridor(3, dir.path());
    let out = btr_with_timeout(
        dir.path(),
        &["replay", path.to_str().unwrap(), "--observations", "fifo"],
    );
    assert_ne!(
        out.status.code(),
        Some(124),
        "btr replay blocked on a FIFO log"
    );
    assert!(String::from_utf8_lossy(&out.stderr).contains("FIFO"));
    let out = btr_with_timeout(dir.path(), &["check", "/dev/stdin"]);
    assert_ne!(
        out.status.code(),
        Some(124),
        "btr check blocked on /dev/stdin"
    );
    assert!(!out.status.success());
}

#[test]
fn check_prints_the_step_cost_and_flags_what_cannot_hold_10_hz() {
    let dir = tempfile::tempdir().unwrap();
    let fine = corridor(3, dir.path());
    let out = btr_with_timeout(dir.path(), &["check", fine.to_str().unwrap()]);
    let text = String::from_utf8_lossy(&out.stdout);
    assert!(out.status.success(), "{text}");
    // the library's cost model, printed as it computes it
    let cost = btr::Model::from_file(&fine).unwrap().step_cost().unwrap();
    let estimate = format!(
        "at worst {} ns of work on one core (limit max_step_work = 2000000000)",
        cost.work()
    );
    assert!(text.contains(&estimate), "{text}");
    assert!(text.contains("step cost: about "), "{text}");
    assert!(text.contains(&cost.breakdown()), "{text}");
    assert!(!text.contains("10 Hz"), "{text}");
    // Under max_step_work but far too slow: a warning, still ok.
    let slow = corridor(600, dir.path());
    let out = btr_with_timeout(dir.path(), &["check", slow.to_str().unwrap()]);
    let text = String::from_utf8_lossy(&out.stdout);
    assert!(out.status.success(), "{text}");
    assert!(
        text.contains("warning:") && text.contains("10 Hz"),
        "{text}"
    );
    // Beyond max_step_work: a problem, and btr replay refuses.
    let refused = corridor(3000, dir.path());
    let out = btr_with_timeout(dir.path(), &["check", refused.to_str().unwrap()]);
    let text = String::from_utf8_lossy(&out.stdout);
    assert!(!out.status.success(), "{text}");
    assert!(text.contains("max_step_work = 2000000000"), "{text}");
    let run = Path::new(env!("CARGO_MANIFEST_DIR")).join("../examples/corridor/run-left.csv");
    let out = btr_with_timeout(
        dir.path(),
        &[
            "replay",
            refused.to_str().unwrap(),
            "--observations",
            run.to_str().unwrap(),
        ],
    );
    assert!(!out.status.success());
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert!(stderr.contains("max_step_work"), "{stderr}");
}

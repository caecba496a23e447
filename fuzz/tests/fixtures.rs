//! The fixture folder (`btr-fuzz-PID`, `btr_fuzz::fixtures_dir`) is removed when its
//! process exits, whether its run passed or failed, and a folder left by a process
//! that no longer runs is removed by the next one. Each run is this test binary
//! started again on `child` alone, with a temporary folder of its own.

use std::path::{Path, PathBuf};
use std::process::Command;

/// Run by `fixture_folders_are_removed` only: makes the fixtures, says where, and
/// passes or fails as `BTR_FUZZ_CHILD` says.
#[test]
#[ignore]
fn child() {
    let Ok(outcome) = std::env::var("BTR_FUZZ_CHILD") else {
        return;
    };
    let dir = btr_fuzz::fixtures_dir();
    assert!(dir.join("run.csv").is_file());
    println!("fixtures: {}", dir.display());
    assert_eq!(outcome, "pass", "a failing run");
}

/// Runs `child` in `tmp`; returns whether it passed and the folder it made.
fn run_child(tmp: &Path, outcome: &str) -> (bool, PathBuf) {
    let out = Command::new(std::env::current_exe().unwrap())
        .args([
            "--ignored",
            "--exact",
            "child",
            "--nocapture",
            "--test-threads=1",
        ])
        .env("BTR_FUZZ_CHILD", outcome)
        .env("TMPDIR", tmp)
        .output()
        .unwrap();
    let text = String::from_utf8_lossy(&out.stdout);
    let dir = text
        .split_once("fixtures: ")
        .and_then(|(_, rest)| rest.lines().next())
        .unwrap_or_else(|| panic!("{outcome}: no fixtures line in\n{text}"));
    (out.status.success(), PathBuf::from(dir))
}

/// The id of a process that has ended.
fn ended_pid() -> u32 {
    let mut child = Command::new("true").spawn().unwrap();
    let pid = child.id();
    child.wait().unwrap();
    pid
}

#[test]
fn fixture_folders_are_removed() {
    let tmp = tempfile::tempdir().unwrap();
    for outcome in ["pass", "fail"] {
        let (passed, dir) = run_child(tmp.path(), outcome);
        assert_eq!(passed, outcome == "pass", "{outcome}");
        assert!(dir.starts_with(tmp.path()), "{outcome}: {}", dir.display());
        assert!(!dir.exists(), "{outcome}: {} left behind", dir.display());
    }
    if !Path::new("/proc/self").exists() {
        return; // the sweep of ended processes' folders needs /proc
    }
    let folder = |pid: u32, files: &[&str]| {
        let dir = tmp.path().join(format!("btr-fuzz-{pid}"));
        std::fs::create_dir_all(&dir).unwrap();
        for file in files {
            std::fs::write(dir.join(file), "a\n").unwrap();
        }
        dir
    };
    let stale = folder(ended_pid(), &["run.csv", "short.csv", "bad.csv"]);
    let foreign = folder(ended_pid(), &["run.csv", "notes.txt"]); // not only fixtures: kept
    let live = folder(std::process::id(), &["run.csv"]); // this process runs: kept
    let (passed, dir) = run_child(tmp.path(), "pass");
    assert!(passed && !dir.exists());
    assert!(!stale.exists(), "an ended process's fixtures left behind");
    assert!(
        foreign.exists() && live.exists(),
        "a folder not to remove was removed"
    );
}

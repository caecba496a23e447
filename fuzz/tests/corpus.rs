//! Every committed corpus file through its fuzz target's body, on stable: the inputs
//! the fuzzer found interesting (and any crash it found, once fixed) keep being run.
//! The golden cases (`tests/golden` of the repository) go through the demo-set target
//! as well.

use std::path::{Path, PathBuf};

fn files(dir: &Path) -> Vec<PathBuf> {
    let mut files: Vec<PathBuf> = std::fs::read_dir(dir)
        .unwrap_or_else(|e| panic!("cannot list {}: {e}", dir.display()))
        .map(|entry| entry.unwrap().path())
        .filter(|p| p.is_file())
        .collect();
    files.sort();
    files
}

/// Runs `target` on every file of `corpus/<name>`; returns how many there were.
fn run_corpus(name: &str, target: fn(&[u8])) -> usize {
    let dir = Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("corpus")
        .join(name);
    let files = files(&dir);
    for path in &files {
        let data = std::fs::read(path).unwrap();
        let outcome = std::panic::catch_unwind(|| target(&data));
        assert!(outcome.is_ok(), "{name}: {} fails", path.display());
    }
    files.len()
}

#[test]
fn demo_set_json_corpus() {
    let n = run_corpus("demo_set_json", btr_fuzz::demo_set_json);
    assert!(n >= 10, "only {n} demo-set seeds");
}

#[test]
fn demo_csv_corpus() {
    let n = run_corpus("demo_csv", btr_fuzz::demo_csv);
    assert!(n >= 9, "only {n} CSV seeds");
}

#[test]
fn step_corpus() {
    let n = run_corpus("step", btr_fuzz::step_bytes);
    assert!(n >= 7, "only {n} step seeds");
}

#[test]
fn set_param_replay_corpus() {
    let n = run_corpus("set_param_replay", btr_fuzz::set_param_replay_bytes);
    assert!(n >= 2, "only {n} parameter seeds");
}

#[test]
fn golden_cases_through_the_demo_set_target() {
    let golden = Path::new(env!("CARGO_MANIFEST_DIR")).join("../tests/golden");
    let cases: Vec<PathBuf> = files(&golden)
        .into_iter()
        .filter(|p| p.extension().is_some_and(|e| e == "json"))
        .collect();
    assert!(!cases.is_empty(), "no golden cases in {}", golden.display());
    for case in &cases {
        let data = std::fs::read(case).unwrap();
        btr_fuzz::demo_set_json(&data);
    }
}

//! Helpers of the integration tests: where the golden cases are, and the SPEC §12
//! tolerance (§ numbers refer to docs/SPEC.md).

#![allow(dead_code)]

pub mod fixtures;

use std::path::PathBuf;

/// The top of the repository (the crate running the test may be one of its members).
pub fn repository_root() -> PathBuf {
    let crate_dir = PathBuf::from(env!("CARGO_MANIFEST_DIR"));
    crate_dir
        .ancestors()
        .find(|dir| dir.join("tests/golden").is_dir())
        .unwrap_or_else(|| panic!("no tests/golden above {}", crate_dir.display()))
        .to_path_buf()
}

/// The golden cases' folder: `tests/golden` of the repository.
pub fn golden_dir() -> PathBuf {
    repository_root().join("tests/golden")
}

/// Every golden case file, sorted; panics if there are none.
pub fn golden_cases() -> Vec<PathBuf> {
    let dir = golden_dir();
    let mut cases: Vec<PathBuf> = std::fs::read_dir(&dir)
        .unwrap_or_else(|e| panic!("cannot list golden cases in {}: {e}", dir.display()))
        .map(|entry| entry.unwrap().path())
        .filter(|p| p.extension().is_some_and(|e| e == "json"))
        .collect();
    cases.sort();
    assert!(!cases.is_empty(), "no golden cases in {}", dir.display());
    cases
}

/// SPEC §12: |got − want| ≤ 1e-9 + 1e-6·|want|.
pub fn close(got: f64, want: f64) -> bool {
    (got - want).abs() <= 1e-9 + 1e-6 * want.abs()
}

/// Asserts SPEC §12 closeness of two vectors, naming `what`.
pub fn assert_close(got: &[f64], want: &[f64], what: &str) {
    assert_eq!(got.len(), want.len(), "{what}: length");
    for (k, (g, w)) in got.iter().zip(want).enumerate() {
        assert!(close(*g, *w), "{what}[{k}]: got {g:e}, want {w:e}");
    }
}

/// Everything a user can observe of a replay, bit for bit (for "the state did not change").
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct Snapshot {
    pub probabilities: Vec<u64>,
    pub cells: Vec<Vec<u64>>,
    pub time_distributions: Vec<Vec<u64>>,
    pub p_end: u64,
    pub end_test: (bool, u64),
    pub finished: bool,
    pub steps: u64,
    pub most_likely: (usize, usize),
}

fn bits(values: &[f64]) -> Vec<u64> {
    values.iter().map(|v| v.to_bits()).collect()
}

/// The observable state of `replay`.
pub fn snapshot(replay: &btr::Replay) -> Snapshot {
    let demos = 0..replay.demo_count();
    let status = replay.end_test();
    Snapshot {
        probabilities: bits(replay.trajectory_probabilities()),
        cells: demos
            .clone()
            .map(|i| bits(replay.cells(i).unwrap()))
            .collect(),
        time_distributions: demos
            .map(|i| bits(&replay.time_distribution(i).unwrap()))
            .collect(),
        p_end: replay.end_probability().to_bits(),
        end_test: (status.finished, status.p_end.to_bits()),
        finished: replay.finished(),
        steps: replay.step_count(),
        most_likely: replay.most_likely(),
    }
}

/// Which latent cells carry mass, demonstration by demonstration.
pub fn support(replay: &btr::Replay) -> Vec<Vec<bool>> {
    (0..replay.demo_count())
        .map(|i| replay.cells(i).unwrap().iter().map(|&p| p > 0.0).collect())
        .collect()
}

/// Σ of every latent cell of `replay`.
pub fn total_mass(replay: &btr::Replay) -> f64 {
    (0..replay.demo_count())
        .map(|i| replay.cells(i).unwrap().iter().sum::<f64>())
        .sum()
}

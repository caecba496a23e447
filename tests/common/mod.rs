//! Shared helpers of the integration tests: where the golden cases are, and the
//! SPEC §12 tolerance.

#![allow(dead_code)]

use std::path::PathBuf;

/// The shared folder (SPEC, golden cases): `$BTR_SHARED`, else `../shared` beside the repo.
pub fn shared_dir() -> PathBuf {
    match std::env::var_os("BTR_SHARED") {
        Some(dir) => PathBuf::from(dir),
        None => PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../shared"),
    }
}

/// Every golden case file, sorted; panics if there are none.
pub fn golden_cases() -> Vec<PathBuf> {
    let dir = shared_dir().join("golden");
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

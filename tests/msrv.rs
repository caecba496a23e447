//! The minimum Rust version: every crate of the workspace (and of the separate fuzz
//! workspace) inherits the one `rust-version` of `[workspace.package]`, and no locked
//! dependency declares a newer `rust_version` than it (`cargo metadata`, all platforms).
//! Whether our own code uses newer standard-library items is clippy's
//! `incompatible_msrv` lint (scripts/test.sh); newer language features are caught by
//! neither (README, "Minimum Rust version").

use serde_json::Value;
use std::path::{Path, PathBuf};
use std::process::Command;

/// The workspace's minimum Rust version, as the root package inherits it.
const MSRV: &str = env!("CARGO_PKG_RUST_VERSION");

fn version(text: &str) -> Vec<u64> {
    let mut parts: Vec<u64> = text
        .split('.')
        .map(|p| {
            p.parse()
                .unwrap_or_else(|_| panic!("not a Rust version: {text:?}"))
        })
        .collect();
    parts.resize(3, 0);
    parts
}

fn metadata(manifest: &Path) -> Value {
    let cargo = std::env::var("CARGO").unwrap_or_else(|_| env!("CARGO").to_string());
    let output = Command::new(cargo)
        .args([
            "metadata",
            "--format-version",
            "1",
            "--locked",
            "--manifest-path",
        ])
        .arg(manifest)
        .output()
        .expect("cargo metadata runs");
    assert!(
        output.status.success(),
        "cargo metadata --manifest-path {}: {}",
        manifest.display(),
        String::from_utf8_lossy(&output.stderr)
    );
    serde_json::from_slice(&output.stdout).expect("cargo metadata prints JSON")
}

/// What is wrong with one workspace's metadata against `msrv`.
fn problems(metadata: &Value, msrv: &str) -> Vec<String> {
    let members: Vec<&str> = metadata["workspace_members"]
        .as_array()
        .expect("workspace_members")
        .iter()
        .filter_map(Value::as_str)
        .collect();
    let mut problems = Vec::new();
    for package in metadata["packages"].as_array().expect("packages") {
        let name = package["name"].as_str().unwrap_or("?");
        let at = package["version"].as_str().unwrap_or("?");
        let declared = package["rust_version"].as_str();
        let member = members.contains(&package["id"].as_str().unwrap_or(""));
        if member {
            let manifest = package["manifest_path"].as_str().unwrap_or("?");
            if declared != Some(msrv) {
                problems.push(format!(
                    "{name} ({manifest}): rust-version {declared:?}, the workspace's is {msrv:?}"
                ));
            }
            let text = std::fs::read_to_string(manifest).unwrap_or_default();
            if !text.contains("rust-version.workspace = true") {
                problems.push(format!(
                    "{name} ({manifest}): does not inherit `rust-version.workspace = true`"
                ));
            }
        } else if let Some(declared) = declared {
            if version(declared) > version(msrv) {
                problems.push(format!(
                    "{name} {at} needs Rust {declared}, newer than the workspace's rust-version \
                     {msrv} ([workspace.package] in Cargo.toml): raise it, or lock an older {name}"
                ));
            }
        }
    }
    problems
}

fn root() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
}

#[test]
fn no_locked_dependency_needs_a_newer_rust_than_the_workspace() {
    let mut all = Vec::new();
    for manifest in ["Cargo.toml", "fuzz/Cargo.toml"] {
        let metadata = metadata(&root().join(manifest));
        assert!(
            metadata["packages"]
                .as_array()
                .is_some_and(|p| p.len() > 10),
            "{manifest}: cargo metadata listed no dependencies"
        );
        all.extend(problems(&metadata, MSRV));
    }
    assert!(
        all.is_empty(),
        "minimum Rust version:\n  {}",
        all.join("\n  ")
    );
}

#[test]
fn the_check_reports_a_dependency_newer_than_the_msrv_and_a_member_that_differs() {
    let metadata: Value = serde_json::json!({
        "workspace_members": ["path+file:///w#app@0.1.0"],
        "packages": [
            {"id": "path+file:///w#app@0.1.0", "name": "app", "version": "0.1.0",
             "rust_version": "1.80", "manifest_path": "/nonexistent/Cargo.toml"},
            {"id": "registry#old@1.0.0", "name": "old", "version": "1.0.0", "rust_version": "1.89.0"},
            {"id": "registry#new@2.0.0", "name": "new", "version": "2.0.0", "rust_version": "1.90"},
            {"id": "registry#none@1.0.0", "name": "none", "version": "1.0.0", "rust_version": null},
        ],
    });
    let problems = problems(&metadata, "1.89");
    assert_eq!(problems.len(), 3, "{problems:#?}");
    assert!(problems[0].starts_with("app (/nonexistent/Cargo.toml): rust-version Some(\"1.80\")"));
    assert!(problems[1].contains("does not inherit"));
    assert!(problems[2].starts_with("new 2.0.0 needs Rust 1.90, newer than"));
}

//! Helpers shared by the simulator's integration tests: running the binary,
//! reading its JSON and checking the pictures it writes.

#![allow(dead_code)] // each test file uses its own part

use std::path::Path;
use std::process::{Command, Output};

/// Runs `btr-sim` with `args`.
pub fn btr_sim(args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_btr-sim"))
        .args(args)
        .output()
        .unwrap()
}

/// Runs `btr-sim` with `args`, requires success and returns its one JSON object.
pub fn btr_sim_json(args: &[&str]) -> serde_json::Value {
    let out = btr_sim(args);
    assert!(
        out.status.success(),
        "btr-sim {args:?}: {}",
        String::from_utf8_lossy(&out.stderr)
    );
    serde_json::from_slice(&out.stdout).expect("one JSON object")
}

/// The values of a JSON object; anything else fails the test.
fn object_values(object: &serde_json::Value) -> impl Iterator<Item = &serde_json::Value> {
    object
        .as_object()
        .unwrap_or_else(|| panic!("not an object: {object}"))
        .values()
}

/// The sum of a JSON object's values, which must all be counts.
pub fn sum_counts(object: &serde_json::Value) -> u64 {
    object_values(object)
        .map(|c| c.as_u64().unwrap_or_else(|| panic!("not a count: {c}")))
        .sum()
}

/// The sum of a JSON object's values, which must all be numbers (fractions).
pub fn sum_fractions(object: &serde_json::Value) -> f64 {
    object_values(object)
        .map(|c| c.as_f64().unwrap_or_else(|| panic!("not a number: {c}")))
        .sum()
}

/// Decodes a PNG file fully and returns its size; a blank picture fails.
pub fn png_size(path: &Path) -> (u32, u32) {
    let file = std::fs::File::open(path).unwrap_or_else(|e| panic!("{}: {e}", path.display()));
    let mut reader = png::Decoder::new(std::io::BufReader::new(file))
        .read_info()
        .expect("a PNG header");
    let mut buf = vec![0; reader.output_buffer_size()];
    let info = reader.next_frame(&mut buf).expect("PNG image data");
    assert!(
        buf.iter().any(|&b| b != buf[0]),
        "{}: a blank picture",
        path.display()
    );
    (info.width, info.height)
}

/// Parses an SVG file (its root must be `svg`).
pub fn svg_document(text: &str) -> roxmltree::Document<'_> {
    let doc = roxmltree::Document::parse(text).expect("well-formed XML");
    assert_eq!(doc.root_element().tag_name().name(), "svg");
    doc
}

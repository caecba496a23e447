//! The README's Rust example is `examples/readme.rs`, which `cargo test` builds:
//! the block in the README must be that file, word for word.

#[test]
fn readme_rust_block_is_the_compiled_example() {
    let root = env!("CARGO_MANIFEST_DIR");
    let readme = std::fs::read_to_string(format!("{root}/README.md")).unwrap();
    let example = std::fs::read_to_string(format!("{root}/examples/readme.rs")).unwrap();
    let blocks: Vec<&str> = readme
        .split("```rust\n")
        .skip(1)
        .map(|rest| rest.split("```").next().unwrap_or(""))
        .collect();
    assert_eq!(blocks.len(), 1, "README.md should have one Rust block");
    assert_eq!(
        blocks[0], example,
        "README.md's Rust block differs from examples/readme.rs"
    );
}

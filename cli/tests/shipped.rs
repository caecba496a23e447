//! The `btr` that `cargo install --path cli` gives is the user's command, not a test
//! tool: it does not depend on the test kit (in its normal dependencies), links none
//! of it, installs no global allocator of its own (the system one serves it), and has
//! no `bench` or `soak` (those are `btr-dev`'s, devtools/).

use std::path::Path;
use std::process::Command;

#[test]
fn the_shipped_command_does_not_depend_on_the_test_kit() {
    let root = Path::new(env!("CARGO_MANIFEST_DIR")).join("..");
    let tree = |package: &str| {
        let output = Command::new(env!("CARGO"))
            .args([
                "tree",
                "--locked",
                "--offline",
                "-e",
                "normal",
                "--prefix",
                "none",
            ])
            .args(["-p", package])
            .current_dir(&root)
            .output()
            .expect("cargo tree runs");
        assert!(
            output.status.success(),
            "{}",
            String::from_utf8_lossy(&output.stderr)
        );
        String::from_utf8(output.stdout).unwrap()
    };
    let shipped = tree("btr-cli");
    assert!(shipped.lines().any(|l| l.starts_with("btr v")), "{shipped}");
    assert!(!shipped.contains("btr-testkit"), "{shipped}");
    assert!(!shipped.contains("unstable-internals"), "{shipped}");
    // control: the development binary does depend on it
    assert!(tree("btr-dev").contains("btr-testkit"));
}

#[test]
fn the_shipped_binary_links_no_test_kit_and_no_allocator_of_its_own() {
    let binary = std::fs::read(env!("CARGO_BIN_EXE_btr")).unwrap();
    let has = |needle: &[u8]| binary.windows(needle.len()).any(|w| w == needle);
    // control: the scan finds the symbols of the command's own modules
    assert!(
        has(b"8commands5check"),
        "the scan finds the binary's own functions"
    );
    assert!(!has(b"btr_testkit"), "the test kit is linked into btr");
    assert!(
        !has(b"CountingAllocator"),
        "a counting allocator is linked into btr"
    );
    let sources = Path::new(env!("CARGO_MANIFEST_DIR")).join("src");
    let mut stack = vec![sources];
    while let Some(dir) = stack.pop() {
        for entry in std::fs::read_dir(dir).unwrap() {
            let path = entry.unwrap().path();
            if path.is_dir() {
                stack.push(path);
            } else {
                let text = std::fs::read_to_string(&path).unwrap();
                assert!(
                    !text.contains("global_allocator"),
                    "{} sets a global allocator",
                    path.display()
                );
            }
        }
    }
}

#[test]
fn bench_and_soak_are_not_commands_of_btr() {
    for command in ["bench", "soak"] {
        let output = Command::new(env!("CARGO_BIN_EXE_btr"))
            .args([command, "--help"])
            .output()
            .unwrap();
        assert!(!output.status.success(), "btr {command} exists");
    }
}

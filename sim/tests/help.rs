//! `btr-sim --help` and every sub-command's `--help` answer with their usage.

mod common;

use common::btr_sim;

#[test]
fn help_works_for_the_program_and_every_sub_command() {
    let out = btr_sim(&["--help"]);
    assert!(out.status.success());
    let text = String::from_utf8(out.stdout).unwrap();
    assert!(text.contains("Usage: btr-sim"), "{text}");
    let commands: Vec<String> = text
        .lines()
        .skip_while(|l| !l.starts_with("Commands:"))
        .skip(1)
        .take_while(|l| !l.trim().is_empty())
        .filter_map(|l| l.split_whitespace().next().map(str::to_string))
        .filter(|c| c != "help")
        .collect();
    for expected in [
        "demo",
        "eval",
        "traces",
        "record",
        "sweep",
        "compare",
        "posterior",
    ] {
        assert!(commands.iter().any(|c| c == expected), "{commands:?}");
    }
    for command in &commands {
        let out = btr_sim(&[command, "--help"]);
        assert!(out.status.success(), "{command} --help");
        let text = String::from_utf8(out.stdout).unwrap();
        assert!(
            text.contains(&format!("Usage: btr-sim {command}")),
            "{command}: {text}"
        );
    }
}

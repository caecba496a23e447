//! Every function of `include/btr.h` is used by the C++ wrapper
//! `bindings/cpp/include/btr/btr.hpp`, or is listed with its reason in
//! `bindings/cpp/not-wrapped.txt`. The functions are read from the header, so a new C
//! function fails this test until it is wrapped or listed.

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

fn repository() -> PathBuf {
    // capi/ is one folder below the repository root.
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
        .parent()
        .expect("capi/ has a parent")
        .to_path_buf()
}

fn read(path: &Path) -> String {
    std::fs::read_to_string(path).unwrap_or_else(|e| panic!("{}: {e}", path.display()))
}

/// The C or C++ source without comments, string and character literals (each replaced
/// by a space), so only code is left.
fn code_of(source: &str) -> String {
    let mut code = String::with_capacity(source.len());
    let mut chars = source.chars().peekable();
    while let Some(c) = chars.next() {
        match (c, chars.peek()) {
            ('/', Some('*')) => {
                chars.next();
                let mut last = ' ';
                for c in chars.by_ref() {
                    if last == '*' && c == '/' {
                        break;
                    }
                    last = c;
                }
                code.push(' ');
            }
            ('/', Some('/')) => {
                for c in chars.by_ref() {
                    if c == '\n' {
                        code.push('\n');
                        break;
                    }
                }
            }
            ('"' | '\'', _) => {
                let quote = c;
                while let Some(c) = chars.next() {
                    if c == '\\' {
                        chars.next();
                    } else if c == quote {
                        break;
                    }
                }
                code.push(' ');
            }
            _ => code.push(c),
        }
    }
    code
}

/// The identifiers of `code` that start with `btr_`, each with whether a `(` follows.
fn btr_identifiers(code: &str) -> Vec<(String, bool)> {
    let bytes = code.as_bytes();
    let word = |b: u8| b.is_ascii_alphanumeric() || b == b'_';
    let mut found = Vec::new();
    let mut i = 0;
    while i < bytes.len() {
        if word(bytes[i]) && (i == 0 || !word(bytes[i - 1])) {
            let start = i;
            while i < bytes.len() && word(bytes[i]) {
                i += 1;
            }
            let name = &code[start..i];
            if name.starts_with("btr_") {
                let rest = code[i..].trim_start();
                found.push((name.to_string(), rest.starts_with('(')));
            }
        } else {
            i += 1;
        }
    }
    found
}

/// The functions btr.h declares: `btr_` names followed by an argument list.
fn header_functions(header: &str) -> Vec<String> {
    let mut functions: Vec<String> = btr_identifiers(&code_of(header))
        .into_iter()
        .filter(|(_, call)| *call)
        .map(|(name, _)| name)
        .collect();
    functions.sort();
    functions.dedup();
    functions
}

/// The `btr_` names the wrapper's code mentions (calls, or a function taken by address).
fn wrapped(wrapper: &str) -> Vec<String> {
    btr_identifiers(&code_of(wrapper))
        .into_iter()
        .map(|(name, _)| name)
        .collect()
}

/// `name reason…` lines of not-wrapped.txt (`#` starts a comment line).
fn not_wrapped(list: &str) -> Result<BTreeMap<String, String>, String> {
    let mut entries = BTreeMap::new();
    for (number, line) in list.lines().enumerate() {
        let line = line.trim();
        if line.is_empty() || line.starts_with('#') {
            continue;
        }
        let (name, reason) = line.split_once(char::is_whitespace).unwrap_or((line, ""));
        if reason.trim().is_empty() {
            return Err(format!("line {}: `{name}` has no reason", number + 1));
        }
        if entries
            .insert(name.to_string(), reason.trim().to_string())
            .is_some()
        {
            return Err(format!("line {}: `{name}` is listed twice", number + 1));
        }
    }
    Ok(entries)
}

/// What is wrong between the header, the wrapper and the list (empty when all agree).
fn problems(header: &str, wrapper: &str, list: &str) -> Vec<String> {
    let functions = header_functions(header);
    let used = wrapped(wrapper);
    let listed = match not_wrapped(list) {
        Ok(listed) => listed,
        Err(e) => return vec![format!("bindings/cpp/not-wrapped.txt, {e}")],
    };
    let mut problems = Vec::new();
    for function in &functions {
        let is_used = used.contains(function);
        match (is_used, listed.contains_key(function)) {
            (false, false) => problems.push(format!(
                "{function}: declared in btr.h, not used by btr.hpp (wrap it, or list it in \
                 bindings/cpp/not-wrapped.txt with the reason)"
            )),
            (true, true) => problems.push(format!(
                "{function}: wrapped by btr.hpp but listed in not-wrapped.txt"
            )),
            _ => {}
        }
    }
    for name in listed.keys() {
        if !functions.contains(name) {
            problems.push(format!(
                "{name}: listed in not-wrapped.txt, not declared in btr.h"
            ));
        }
    }
    problems
}

fn committed() -> (String, String, String) {
    let root = repository();
    (
        read(&root.join("include/btr.h")),
        read(&root.join("bindings/cpp/include/btr/btr.hpp")),
        read(&root.join("bindings/cpp/not-wrapped.txt")),
    )
}

#[test]
fn every_function_of_the_header_is_wrapped_or_listed() {
    let (header, wrapper, list) = committed();
    let functions = header_functions(&header);
    assert!(
        functions.len() >= 30 && functions.iter().any(|f| f == "btr_replay_step"),
        "btr.h was not read: found {functions:?}"
    );
    let problems = problems(&header, &wrapper, &list);
    assert!(
        problems.is_empty(),
        "btr.hpp and btr.h disagree:\n  {}",
        problems.join("\n  ")
    );
}

#[test]
fn a_new_function_in_the_header_fails_until_wrapped_or_listed() {
    let (header, wrapper, list) = committed();
    let declaration = "void btr_replay_free(struct btr_replay *replay);";
    assert!(header.contains(declaration), "update this test to btr.h");
    let header = header.replacen(
        declaration,
        &format!("{declaration}\n/** btr_comment_only(x) */\ndouble btr_replay_entropy(const struct btr_replay *replay);"),
        1,
    );
    assert_eq!(
        problems(&header, &wrapper, &list),
        [
            "btr_replay_entropy: declared in btr.h, not used by btr.hpp (wrap it, or list it in \
          bindings/cpp/not-wrapped.txt with the reason)"
        ]
    );
    let listed = format!("{list}\nbtr_replay_entropy  not part of the C++ surface yet\n");
    assert!(problems(&header, &wrapper, &listed).is_empty());
    let no_reason = format!("{list}\nbtr_replay_entropy\n");
    assert_eq!(
        problems(&header, &wrapper, &no_reason).len(),
        1,
        "an entry without a reason is refused"
    );
}

#[test]
fn a_call_in_a_comment_or_string_is_not_a_wrapper() {
    let (header, wrapper, list) = committed();
    let call = "btr_model_demo_length(model_, demo)";
    assert!(wrapper.contains(call), "update this test to btr.hpp");
    for replacement in [
        "/* btr_model_demo_length(model_, demo) */ 0",
        "sizeof(\"btr_model_demo_length(model_, demo)\")",
    ] {
        let unwrapped = wrapper.replacen(call, replacement, 1);
        let problems = problems(&header, &unwrapped, &list);
        assert_eq!(problems.len(), 1, "{replacement}: {problems:?}");
        assert!(problems[0].starts_with("btr_model_demo_length: declared in btr.h"));
    }
}

//! The library's files do not import each other in a circle: the graph of `crate::…`
//! paths between the files of `src/` (in `use` items and inline, re-exports of `lib.rs`
//! followed) has no cycle. Run with `--nocapture` to see the graph.

use std::collections::{BTreeMap, BTreeSet};
use std::path::{Path, PathBuf};

/// Module path (`["io", "csv"]`) of every `.rs` file under `dir`, by file.
fn modules(dir: &Path, prefix: &[String], out: &mut BTreeMap<Vec<String>, PathBuf>) {
    for entry in std::fs::read_dir(dir).unwrap() {
        let path = entry.unwrap().path();
        let stem = path.file_stem().unwrap().to_string_lossy().into_owned();
        let mut module = prefix.to_vec();
        if path.is_dir() {
            module.push(stem);
            modules(&path, &module, out);
        } else if path.extension().is_some_and(|e| e == "rs") {
            if !["lib", "main", "mod"].contains(&stem.as_str()) {
                module.push(stem);
            }
            out.insert(module, path);
        }
    }
}

/// The text without `//` comments (doc links are not imports).
fn code(text: &str) -> String {
    text.lines()
        .map(|line| line.find("//").map_or(line, |at| &line[..at]))
        .collect::<Vec<_>>()
        .join("\n")
}

fn is_ident(c: char) -> bool {
    c.is_alphanumeric() || c == '_'
}

/// Every path written after `crate::` (a `{…}` group expanded), as segments.
fn crate_paths(code: &str) -> Vec<Vec<String>> {
    fn path_at(text: &str, prefix: Vec<String>, out: &mut Vec<Vec<String>>) -> usize {
        let mut segments = prefix;
        let mut at = 0;
        loop {
            let rest = &text[at..];
            let trimmed = rest.trim_start();
            at += rest.len() - trimmed.len();
            if let Some(group) = trimmed.strip_prefix('{') {
                at += 1;
                let mut inner = 0;
                loop {
                    inner += path_at(&group[inner..], segments.clone(), out);
                    let after = group[inner..].trim_start();
                    inner = group.len() - after.len();
                    match after.chars().next() {
                        Some(',') => inner += 1,
                        _ => break,
                    }
                }
                let close = group[inner..]
                    .find('}')
                    .map_or(group.len(), |c| inner + c + 1);
                return at + close;
            }
            let len = trimmed.find(|c| !is_ident(c)).unwrap_or(trimmed.len());
            if len == 0 {
                break;
            }
            segments.push(trimmed[..len].to_string());
            at += len;
            match text[at..].strip_prefix("::") {
                Some(_) => at += 2,
                None => break,
            }
        }
        out.push(segments);
        at
    }
    let mut out = Vec::new();
    for (start, _) in code.match_indices("crate::") {
        let before = code[..start].chars().next_back();
        if before.is_some_and(|c| is_ident(c) && c != '$') {
            continue;
        }
        path_at(&code[start + "crate::".len()..], Vec::new(), &mut out);
    }
    out
}

/// The file a path leads to: its longest prefix that is a module, else (a name the
/// crate root re-exports) the module it comes from, else the crate root.
fn resolve(
    path: &[String],
    files: &BTreeMap<Vec<String>, PathBuf>,
    reexports: &BTreeMap<String, Vec<String>>,
) -> Vec<String> {
    let module = (0..=path.len())
        .rev()
        .map(|n| path[..n].to_vec())
        .find(|prefix| files.contains_key(prefix))
        .unwrap_or_default();
    match (
        module.is_empty(),
        path.first().and_then(|n| reexports.get(n)),
    ) {
        (true, Some(source)) => resolve(source, files, reexports),
        _ => module,
    }
}

/// Edges of the file-level import graph of the crate in `dir`, by module path.
fn import_graph(dir: &Path) -> BTreeMap<Vec<String>, BTreeSet<Vec<String>>> {
    let mut files = BTreeMap::new();
    modules(dir, &[], &mut files);
    // `pub use a::b::{C, D};` in the root: C and D come from module a::b.
    let mut reexports = BTreeMap::new();
    let root = code(&std::fs::read_to_string(&files[&Vec::new()]).unwrap());
    for item in root.split(';') {
        let Some(used) = item.trim().strip_prefix("pub use ") else {
            continue;
        };
        let mut paths = Vec::new();
        for path in crate_paths(&format!("crate::{used}")) {
            paths.push(path);
        }
        for path in paths {
            if let Some((name, source)) = path.split_last() {
                let module = resolve(source, &files, &BTreeMap::new());
                reexports.insert(name.clone(), module);
            }
        }
    }
    let mut graph = BTreeMap::new();
    for (module, path) in &files {
        let mut text = code(&std::fs::read_to_string(path).unwrap());
        if module.is_empty() {
            // The root's `pub use` lines are read as paths too.
            text = text.replace("pub use ", "pub use crate::");
        }
        let targets: BTreeSet<Vec<String>> = crate_paths(&text)
            .iter()
            .map(|p| resolve(p, &files, &reexports))
            .filter(|target| target != module)
            .collect();
        graph.insert(module.clone(), targets);
    }
    graph
}

fn name(module: &[String]) -> String {
    if module.is_empty() {
        "crate".to_string()
    } else {
        module.join("::")
    }
}

/// A cycle of `graph`, if it has one.
fn cycle(graph: &BTreeMap<Vec<String>, BTreeSet<Vec<String>>>) -> Option<Vec<Vec<String>>> {
    fn visit(
        node: &Vec<String>,
        graph: &BTreeMap<Vec<String>, BTreeSet<Vec<String>>>,
        done: &mut BTreeSet<Vec<String>>,
        stack: &mut Vec<Vec<String>>,
    ) -> Option<Vec<Vec<String>>> {
        if let Some(at) = stack.iter().position(|n| n == node) {
            let mut found = stack[at..].to_vec();
            found.push(node.clone());
            return Some(found);
        }
        if !done.insert(node.clone()) {
            return None;
        }
        stack.push(node.clone());
        for next in graph.get(node).into_iter().flatten() {
            if let Some(found) = visit(next, graph, done, stack) {
                return Some(found);
            }
        }
        stack.pop();
        None
    }
    let mut done = BTreeSet::new();
    graph
        .keys()
        .find_map(|node| visit(node, graph, &mut done, &mut Vec::new()))
}

#[test]
fn the_library_files_import_each_other_without_a_circle() {
    let graph = import_graph(&Path::new(env!("CARGO_MANIFEST_DIR")).join("src"));
    for (module, targets) in &graph {
        let targets: Vec<String> = targets.iter().map(|t| name(t)).collect();
        println!("{} -> {}", name(module), targets.join(", "));
    }
    // The graph is read: edges known to be there are found.
    let module = |path: &str| path.split("::").map(String::from).collect::<Vec<_>>();
    for (from, to) in [
        ("replay", "model"),
        ("model", "io::demo_set"),
        ("io::demo_set", "io::load"),
        ("io::load", "io::csv"),
        ("io::load", "channel"),
        ("case", "io::case"),
        ("channel", "format"),
    ] {
        assert!(graph[&module(from)].contains(&module(to)), "{from} -> {to}");
    }
    if let Some(found) = cycle(&graph) {
        let names: Vec<String> = found.iter().map(|m| name(m)).collect();
        panic!("import circle: {}", names.join(" -> "));
    }
}

#[test]
fn a_circle_is_found() {
    let module = |path: &str| vec![path.to_string()];
    let mut graph = BTreeMap::new();
    graph.insert(module("a"), BTreeSet::from([module("b")]));
    graph.insert(module("b"), BTreeSet::from([module("c")]));
    graph.insert(module("c"), BTreeSet::from([module("a")]));
    assert_eq!(cycle(&graph).map(|c| c.len()), Some(4));
    graph.insert(module("c"), BTreeSet::new());
    assert_eq!(cycle(&graph), None);
}

#[test]
fn paths_are_read_in_use_groups_and_inline() {
    let paths = crate_paths(
        "use crate::{error::{Error, Result}, io::csv};\nlet x = crate::keys::unknown(a);\n$crate::special::simd()",
    );
    let joined: Vec<String> = paths.iter().map(|p| p.join("::")).collect();
    assert_eq!(
        joined,
        [
            "error::Error",
            "error::Result",
            "io::csv",
            "keys::unknown",
            "special::simd"
        ]
    );
}

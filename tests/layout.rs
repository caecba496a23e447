//! The library's files do not import each other in a circle: the graph of paths between
//! the files of `src/` and of its folders (`crate::…`, `super::…`, `self::…` and a
//! child module's name, in `use` items and inline; re-exports followed to the file that
//! defines the item) has no cycle. Run with `--nocapture` to see the graph.

use std::collections::{BTreeMap, BTreeSet};
use std::path::{Path, PathBuf};

type Module = Vec<String>;

/// Module path (`["io", "csv"]`) of every `.rs` file under `dir`, by file.
fn modules(dir: &Path, prefix: &[String], out: &mut BTreeMap<Module, PathBuf>) {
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

/// The tokens of Rust source that paths are made of; comments, string and character
/// literals and numbers are left out.
#[derive(Clone, Debug, PartialEq)]
enum Token {
    Ident(String),
    /// `::`
    Colons,
    Open,
    Close,
    Punct(char),
}

fn is_ident(c: char) -> bool {
    c.is_alphanumeric() || c == '_'
}

fn tokens(text: &str) -> Vec<Token> {
    let chars: Vec<char> = text.chars().collect();
    let mut out = Vec::new();
    let mut at = 0;
    // the end of a string literal whose opening quote is at `open`, with `hashes` #s
    let string_end = |open: usize, hashes: usize, raw: bool| {
        let mut i = open + 1;
        while i < chars.len() {
            match chars[i] {
                '\\' if !raw => i += 2,
                '"' if chars[i + 1..]
                    .iter()
                    .take(hashes)
                    .filter(|&&c| c == '#')
                    .count()
                    == hashes =>
                {
                    return i + 1 + hashes
                }
                _ => i += 1,
            }
        }
        chars.len()
    };
    while at < chars.len() {
        let c = chars[at];
        let next = chars.get(at + 1).copied();
        if c.is_whitespace() {
            at += 1;
        } else if c == '/' && next == Some('/') {
            while at < chars.len() && chars[at] != '\n' {
                at += 1;
            }
        } else if c == '/' && next == Some('*') {
            let mut depth = 0;
            while at < chars.len() {
                if chars[at] == '/' && chars.get(at + 1) == Some(&'*') {
                    depth += 1;
                    at += 2;
                } else if chars[at] == '*' && chars.get(at + 1) == Some(&'/') {
                    depth -= 1;
                    at += 2;
                    if depth == 0 {
                        break;
                    }
                } else {
                    at += 1;
                }
            }
        } else if c == '"' {
            at = string_end(at, 0, false);
        } else if c == '\'' {
            // a character literal ('a', '\n', '{'), else a lifetime or a label
            if next == Some('\\') {
                at += 2;
                while at < chars.len() && chars[at] != '\'' {
                    at += 1;
                }
                at += 1;
            } else if chars.get(at + 2) == Some(&'\'') {
                at += 3;
            } else {
                at += 1;
            }
        } else if c.is_ascii_digit() {
            while at < chars.len() && (is_ident(chars[at]) || chars[at] == '.') {
                at += 1;
            }
        } else if is_ident(c) {
            let start = at;
            while at < chars.len() && is_ident(chars[at]) {
                at += 1;
            }
            let word: String = chars[start..at].iter().collect();
            // the prefixes of string literals: b"…", r"…", r#"…"#, br"…", c"…"
            let hashes = chars[at..].iter().take_while(|&&c| c == '#').count();
            let quote = chars.get(at + hashes) == Some(&'"');
            match word.as_str() {
                "b" | "c" if quote && hashes == 0 => at = string_end(at, 0, false),
                "r" | "br" | "cr" if quote => at = string_end(at + hashes, hashes, true),
                _ => out.push(Token::Ident(word)),
            }
        } else if c == ':' && next == Some(':') {
            out.push(Token::Colons);
            at += 2;
        } else {
            out.push(match c {
                '{' => Token::Open,
                '}' => Token::Close,
                c => Token::Punct(c),
            });
            at += 1;
        }
    }
    out
}

fn ident(tokens: &[Token], at: usize) -> Option<&str> {
    match tokens.get(at) {
        Some(Token::Ident(word)) => Some(word),
        _ => None,
    }
}

/// A path, and the name it is known by (its last segment, or what follows `as`).
type Named = (Module, Option<String>);

/// The paths of the path (or `use` tree) at `tokens[at..]`, each after `prefix`; returns
/// the index after it.
fn path_at(tokens: &[Token], mut at: usize, prefix: Module, out: &mut Vec<Named>) -> usize {
    let mut segments = prefix;
    loop {
        match tokens.get(at) {
            Some(Token::Open) => {
                at += 1;
                while !matches!(tokens.get(at), Some(Token::Close) | None) {
                    at = path_at(tokens, at, segments.clone(), out);
                    match tokens.get(at) {
                        Some(Token::Punct(',')) => at += 1,
                        _ => break,
                    }
                }
                return at + 1;
            }
            // `use a::{self, b}`: `self` is the prefix itself
            Some(Token::Ident(word)) if word == "self" && !segments.is_empty() => {
                at += 1;
                break;
            }
            Some(Token::Ident(word)) => {
                segments.push(word.clone());
                at += 1;
                if tokens.get(at) == Some(&Token::Colons) {
                    at += 1;
                } else {
                    break;
                }
            }
            Some(Token::Punct('*')) => {
                at += 1;
                break;
            }
            _ => break,
        }
    }
    let mut known_as = segments.last().cloned();
    if ident(tokens, at) == Some("as") {
        known_as = ident(tokens, at + 1).map(String::from);
        at += 2;
    }
    out.push((segments, known_as));
    at
}

/// What one file says: the paths it writes (made absolute) and the names it re-exports
/// (`pub use`), with the path of what each one names.
#[derive(Debug, Default, PartialEq)]
struct FileText {
    paths: Vec<Module>,
    reexports: BTreeMap<String, Module>,
}

/// Reads the file of `module`, `children` being the module's own child modules.
fn read_paths(text: &str, module: &Module, children: &BTreeSet<String>) -> FileText {
    let tokens = tokens(text);
    let mut read = FileText::default();
    // inline modules (`mod tests { … }`) open at a brace depth
    let mut scopes: Vec<(usize, String)> = Vec::new();
    let mut depth = 0;
    let mut at = 0;
    while at < tokens.len() {
        let scope: Module = module
            .iter()
            .cloned()
            .chain(scopes.iter().map(|(_, name)| name.clone()))
            .collect();
        match &tokens[at] {
            Token::Open => depth += 1,
            Token::Close => {
                if scopes.last().is_some_and(|&(d, _)| d == depth) {
                    scopes.pop();
                }
                depth -= 1;
            }
            Token::Ident(word) if word == "mod" => {
                if let (Some(name), Some(Token::Open)) =
                    (ident(&tokens, at + 1), tokens.get(at + 2))
                {
                    scopes.push((depth + 1, name.to_string()));
                    depth += 1;
                    at += 3;
                    continue;
                }
            }
            Token::Ident(word) if tokens.get(at + 1) == Some(&Token::Colons) => {
                let before = at.checked_sub(1).map(|b| &tokens[b]);
                let in_path = matches!(before, Some(Token::Colons | Token::Punct('.')));
                // `pub(in crate::a)` names a visibility, not an item
                let visibility = before == Some(&Token::Ident("in".into()));
                let start = match word.as_str() {
                    _ if in_path || visibility => None,
                    "crate" => Some((Vec::new(), at + 2)),
                    "self" => Some((scope.clone(), at + 2)),
                    "super" => {
                        let mut base = scope.clone();
                        base.pop();
                        let mut from = at + 2;
                        while ident(&tokens, from) == Some("super")
                            && tokens.get(from + 1) == Some(&Token::Colons)
                        {
                            base.pop();
                            from += 2;
                        }
                        Some((base, from))
                    }
                    // a child module by its name, in its parent's own file
                    name if scopes.is_empty() && children.contains(name) => {
                        Some((module.clone(), at))
                    }
                    _ => None,
                };
                if let Some((base, from)) = start {
                    let mut paths = Vec::new();
                    let end = path_at(&tokens, from, base, &mut paths);
                    let public_use = ident(&tokens, at.wrapping_sub(1)) == Some("use")
                        && is_public(&tokens[..at - 1]);
                    for (path, known_as) in paths {
                        if let Some(known_as) = known_as.filter(|_| public_use && scopes.is_empty())
                        {
                            read.reexports.insert(known_as, path.clone());
                        }
                        read.paths.push(path);
                    }
                    at = end;
                    continue;
                }
            }
            _ => {}
        }
        at += 1;
    }
    read
}

/// Whether the tokens before a `use` make it public: `pub` or `pub(…)`.
fn is_public(before: &[Token]) -> bool {
    match before {
        [.., Token::Ident(pub_)] => pub_ == "pub",
        [.., Token::Ident(pub_), Token::Punct('('), _, Token::Punct(')')] => pub_ == "pub",
        _ => false,
    }
}

/// The file a path leads to: its longest prefix that is a module, or, when the next
/// segment is a name that module re-exports, the file that name comes from.
fn resolve(
    path: &[String],
    files: &BTreeMap<Module, PathBuf>,
    reexports: &BTreeMap<Module, BTreeMap<String, Module>>,
) -> Module {
    let mut path = path.to_vec();
    for _ in 0..32 {
        let module = (0..=path.len())
            .rev()
            .map(|n| path[..n].to_vec())
            .find(|prefix| files.contains_key(prefix))
            .unwrap_or_default();
        let source = path
            .get(module.len())
            .and_then(|name| reexports.get(&module)?.get(name));
        match source {
            Some(source) if source[..] != path[..module.len() + 1] => {
                path = source
                    .iter()
                    .chain(&path[module.len() + 1..])
                    .cloned()
                    .collect();
            }
            _ => return module,
        }
    }
    panic!("re-exports in a loop at {}", path.join("::"))
}

/// Edges of the file-level import graph of the crate in `dir`, by module path.
fn import_graph(dir: &Path) -> BTreeMap<Module, BTreeSet<Module>> {
    let mut files = BTreeMap::new();
    modules(dir, &[], &mut files);
    let children = |module: &Module| -> BTreeSet<String> {
        files
            .keys()
            .filter(|m| m.len() == module.len() + 1 && m.starts_with(module))
            .map(|m| m.last().unwrap().clone())
            .collect()
    };
    let read: BTreeMap<Module, FileText> = files
        .iter()
        .map(|(module, path)| {
            let text = std::fs::read_to_string(path).unwrap();
            (module.clone(), read_paths(&text, module, &children(module)))
        })
        .collect();
    let reexports: BTreeMap<Module, BTreeMap<String, Module>> = read
        .iter()
        .map(|(module, text)| (module.clone(), text.reexports.clone()))
        .collect();
    read.iter()
        .map(|(module, text)| {
            let targets = text
                .paths
                .iter()
                .map(|p| resolve(p, &files, &reexports))
                .filter(|target| target != module)
                .collect();
            (module.clone(), targets)
        })
        .collect()
}

fn name(module: &[String]) -> String {
    if module.is_empty() {
        "crate".to_string()
    } else {
        module.join("::")
    }
}

/// A cycle of `graph`, if it has one.
fn cycle(graph: &BTreeMap<Module, BTreeSet<Module>>) -> Option<Vec<Module>> {
    fn visit(
        node: &Module,
        graph: &BTreeMap<Module, BTreeSet<Module>>,
        done: &mut BTreeSet<Module>,
        stack: &mut Vec<Module>,
    ) -> Option<Vec<Module>> {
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

fn module(path: &str) -> Module {
    if path == "crate" {
        return Vec::new();
    }
    path.split("::").map(String::from).collect()
}

#[test]
fn the_library_files_import_each_other_without_a_circle() {
    let graph = import_graph(&Path::new(env!("CARGO_MANIFEST_DIR")).join("src"));
    for (module, targets) in &graph {
        let targets: Vec<String> = targets.iter().map(|t| name(t)).collect();
        println!("{} -> {}", name(module), targets.join(", "));
    }
    // The graph is read: edges known to be there are found, in src/ and in its folders.
    for (from, to) in [
        ("model", "io::demo_set"),
        ("io::demo_set", "io::load"),
        ("io::load", "io::csv"),
        ("io::load", "channel"),
        ("case", "io::case"),
        ("channel", "format"),
        // through the root's and replay/mod.rs's re-exports to the file of `Replay`
        ("crate", "replay::tracker"),
        ("replay", "replay::tracker"),
        ("replay::tracker", "model"),
        ("replay::tracker", "replay::block"),
        ("replay::tracker", "replay::fault"),
        ("replay::block", "replay::kernels"),
        ("replay::block", "replay::setup"),
        ("replay::setup", "model"),
        ("replay::kernels", "observation"),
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
fn paths_are_read_in_use_groups_inline_and_relative() {
    let text = r##"
        use crate::{error::{Error, Result}, io::{self, csv}};
        use super::block::Block;
        use self::inner::Thing;
        pub use kernels::{sum4 as total, *};
        pub(crate) use fault::Fault;
        pub(in crate::replay) fn hidden() {}
        // crate::in_a_comment::X
        /* crate::in_a_block::{comment} */
        let s = "crate::in_a_string"; let r = r#"crate::raw"#; let c = '{';
        let x = crate::keys::unknown(a) + std::io::stdin() + b"super::no";
        $crate::special::simd()
        mod tests {
            use super::*;
            use super::super::model::Model;
        }
        let y = kernels::argmax(v);
    "##;
    let here = module("replay::tracker");
    let children = BTreeSet::from(["kernels".to_string(), "fault".to_string()]);
    let read = read_paths(text, &here, &children);
    let joined: Vec<String> = read.paths.iter().map(|p| name(p)).collect();
    assert_eq!(
        joined,
        [
            "error::Error",
            "error::Result",
            "io",
            "io::csv",
            "replay::block::Block",
            "replay::tracker::inner::Thing",
            "replay::tracker::kernels::sum4",
            "replay::tracker::kernels",
            "replay::tracker::fault::Fault",
            "keys::unknown",
            "special::simd",
            "replay::tracker",
            "replay::model::Model",
            "replay::tracker::kernels::argmax",
        ]
    );
    let reexports: Vec<(&str, String)> = read
        .reexports
        .iter()
        .map(|(n, p)| (n.as_str(), name(p)))
        .collect();
    assert_eq!(
        reexports,
        [
            ("Fault", "replay::tracker::fault::Fault".to_string()),
            ("kernels", "replay::tracker::kernels".to_string()),
            ("total", "replay::tracker::kernels::sum4".to_string()),
        ]
    );
}

/// Writes a crate of `files` (path in `src/`, text) to a new folder and reads its graph.
fn graph_of(files: &[(&str, &str)]) -> BTreeMap<Module, BTreeSet<Module>> {
    let dir = tempfile::tempdir().unwrap();
    for (path, text) in files {
        let path = dir.path().join(path);
        std::fs::create_dir_all(path.parent().unwrap()).unwrap();
        std::fs::write(path, text).unwrap();
    }
    import_graph(dir.path())
}

#[test]
fn a_circle_inside_a_folder_is_found_whatever_the_paths_spell() {
    // a folder whose mod.rs re-exports from its files, files that import each other
    // by `super::`, by `crate::` and through the re-export; every spelling of the
    // closing edge (c back to a) makes a circle a → b → c → a
    let root = ("lib.rs", "pub mod room;\npub use room::A;\n");
    let room = (
        "room/mod.rs",
        "mod a;\nmod b;\nmod c;\npub use a::A;\npub(crate) use c::C;\n",
    );
    let a = ("room/a.rs", "use super::b::B;\npub struct A(B);\n");
    let b = ("room/b.rs", "pub struct B(crate::room::C);\n");
    for closing in [
        "use super::a::A;",
        "use crate::room::a::A;",
        "use crate::room::A;",
        "use crate::A;",
        "use super::{b::B as _, a::{A}};",
        "fn f() -> super::A { todo!() }",
        "pub(in crate::room) fn f(_: crate::room::a::A) {}",
    ] {
        let c_text = format!("pub struct C;\n{closing}\n");
        let graph = graph_of(&[root, room, a, b, ("room/c.rs", &c_text)]);
        let found = cycle(&graph).map(|c| c.iter().map(|m| name(m)).collect::<Vec<_>>());
        assert_eq!(
            found,
            Some(vec![
                "room::a".to_string(),
                "room::b".into(),
                "room::c".into(),
                "room::a".into()
            ]),
            "{closing}: {graph:?}"
        );
    }
    // without the closing edge, and with paths that are no edge (a visibility, an inline
    // test module's `super::*`, comments, strings), no circle
    let c_text = "pub struct C;\npub(in crate::room) fn f() {}\n// use super::a::A;\n\
                  const S: &str = \"crate::room::A\";\n\
                  #[cfg(test)]\nmod tests {\n    use super::*;\n}\n";
    let graph = graph_of(&[root, room, a, b, ("room/c.rs", c_text)]);
    assert_eq!(cycle(&graph), None, "{graph:?}");
    assert!(graph[&module("room::b")].contains(&module("room::c")));
    assert!(graph[&module("crate")].contains(&module("room::a")));
}

//! The pages say only what is there: every repository path that `README.md`, a page of
//! `docs/` or a page of `sim/` names (in backticks, in a code block or as a link)
//! exists, every link's `#anchor` is a heading of its page, and every fenced block of
//! the README is either run by the test suite or marked as not run, with a reason.
//!
//! A README block is preceded by a marker, `<!-- run: FILE -->` or
//! `<!-- not run: REASON -->`. With `run`, FILE holds every command line of the block,
//! in order (word for word, as a line of its own that is not a comment), and FILE is
//! run by the suite: it is `scripts/test.sh`, a script that names, or, for an example
//! `examples/NAME.rs`, one that runs `--example NAME`.

use std::collections::BTreeSet;
use std::path::{Path, PathBuf};

/// Pages the README links to that another change is writing; each must leave this
/// list when it lands (the test fails once the page exists).
const PENDING: [&str; 0] = [];

/// The placeholders the pages write in paths (`traces-TASK.png`), each any name.
const PLACEHOLDERS: [&str; 8] = [
    "CONTROLLER",
    "MIDDLEWARE",
    "PROTOCOL",
    "TARGET",
    "TASK",
    "NAME",
    "FILE",
    "DIR",
];

/// The README stays a front door.
const README_MAX_LINES: usize = 400;

fn root() -> &'static Path {
    Path::new(env!("CARGO_MANIFEST_DIR"))
}

fn read(path: &Path) -> String {
    std::fs::read_to_string(path).unwrap_or_else(|e| panic!("{}: {e}", path.display()))
}

/// The pages checked, relative to the root.
fn pages() -> Vec<PathBuf> {
    let mut pages = vec![PathBuf::from("README.md")];
    for dir in ["docs", "sim"] {
        let mut found: Vec<PathBuf> = std::fs::read_dir(root().join(dir))
            .unwrap()
            .map(|e| e.unwrap().path())
            .filter(|p| p.extension().is_some_and(|e| e == "md"))
            .map(|p| p.strip_prefix(root()).unwrap().to_path_buf())
            .collect();
        found.sort();
        pages.extend(found);
    }
    pages
}

/// A page split into prose lines and fenced blocks.
struct Page {
    /// Lines outside fenced blocks, with their line numbers.
    prose: Vec<(usize, String)>,
    blocks: Vec<Block>,
}

struct Block {
    /// Line number of the opening fence.
    line: usize,
    /// The marker comment on the nearest non-blank line above the fence, if any.
    marker: Option<String>,
    lines: Vec<String>,
}

fn parse(text: &str) -> Page {
    let mut page = Page {
        prose: vec![],
        blocks: vec![],
    };
    let mut open: Option<Block> = None;
    let mut last_nonblank: Option<String> = None;
    for (k, line) in text.lines().enumerate() {
        let number = k + 1;
        let fence = line.trim_start().starts_with("```");
        match (&mut open, fence) {
            (Some(_), true) => page.blocks.push(open.take().unwrap()),
            (Some(block), false) => block.lines.push(line.to_string()),
            (None, true) => {
                let marker = last_nonblank
                    .as_deref()
                    .map(str::trim)
                    .filter(|l| l.starts_with("<!--") && l.ends_with("-->"))
                    .map(|l| l["<!--".len()..l.len() - "-->".len()].trim().to_string());
                open = Some(Block {
                    line: number,
                    marker,
                    lines: vec![],
                });
            }
            (None, false) => page.prose.push((number, line.to_string())),
        }
        if !line.trim().is_empty() && !fence {
            last_nonblank = Some(line.to_string());
        }
    }
    assert!(open.is_none(), "a fenced block is not closed");
    page
}

/// The paragraphs of prose lines (a code span may run over a line's end), each with
/// the number of its first line.
fn paragraphs(prose: &[(usize, String)]) -> Vec<(usize, String)> {
    let mut paragraphs: Vec<(usize, String)> = vec![];
    // the number of the last line of the paragraph being read, 0 after a blank line
    let mut previous = 0;
    for (number, line) in prose {
        if line.trim().is_empty() {
            previous = 0;
            continue;
        }
        match paragraphs.last_mut() {
            Some((_, text)) if previous != 0 && *number == previous + 1 => {
                text.push(' ');
                text.push_str(line);
            }
            _ => paragraphs.push((*number, line.clone())),
        }
        previous = *number;
    }
    paragraphs
}

/// The spans between single backticks of a paragraph.
fn code_spans(text: &str) -> Vec<&str> {
    text.split('`').skip(1).step_by(2).collect()
}

/// The targets of the Markdown links and images of a prose line: `[text](target)`.
fn link_targets(line: &str) -> Vec<String> {
    let mut targets = vec![];
    let mut rest = line;
    while let Some(at) = rest.find("](") {
        let after = &rest[at + 2..];
        match after.find(')') {
            Some(end) => {
                targets.push(after[..end].trim().to_string());
                rest = &after[end..];
            }
            None => break,
        }
    }
    targets
}

/// GitHub's anchor of a heading: lower case, punctuation dropped, spaces to hyphens.
fn slug(heading: &str) -> String {
    heading
        .trim()
        .to_lowercase()
        .chars()
        .filter(|c| c.is_alphanumeric() || *c == ' ' || *c == '-' || *c == '_')
        .map(|c| if c == ' ' { '-' } else { c })
        .collect()
}

/// The anchors of a page's headings (a repeated heading gets -1, -2, …).
fn anchors(text: &str) -> BTreeSet<String> {
    let mut seen = BTreeSet::new();
    for (_, line) in parse(text).prose {
        let Some(heading) = line.strip_prefix('#') else {
            continue;
        };
        let heading = heading.trim_start_matches('#');
        if !heading.starts_with(' ') {
            continue;
        }
        let base = slug(&heading.replace('`', ""));
        let mut anchor = base.clone();
        let mut n = 0;
        while seen.contains(&anchor) {
            n += 1;
            anchor = format!("{base}-{n}");
        }
        seen.insert(anchor);
    }
    seen
}

/// The names a path may start with: the entries of `dir`, less those `.gitignore`
/// names (build output, not the repository's).
fn entries(dir: &Path) -> BTreeSet<String> {
    let ignored: BTreeSet<String> = read(&root().join(".gitignore"))
        .lines()
        .map(|l| l.trim().trim_matches('/').to_string())
        .filter(|l| !l.is_empty() && !l.contains('*') && !l.contains('/'))
        .collect();
    std::fs::read_dir(dir)
        .map(|list| {
            list.map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
                .filter(|name| !ignored.contains(name))
                .collect()
        })
        .unwrap_or_default()
}

/// Whether `name` matches `pattern`, where `*` is any run of characters.
fn matches(pattern: &str, name: &str) -> bool {
    match pattern.split_once('*') {
        None => pattern == name,
        Some((head, tail)) => {
            name.starts_with(head)
                && (0..=name.len() - head.len())
                    .filter(|&k| name.is_char_boundary(head.len() + k))
                    .any(|k| matches(tail, &name[head.len() + k..]))
        }
    }
}

/// Whether the path pattern `parts` (components; `*` wildcards) names something under `dir`.
fn exists(dir: &Path, parts: &[String]) -> bool {
    let Some((first, rest)) = parts.split_first() else {
        return true;
    };
    if first == ".." || first == "." {
        return exists(&dir.join(first), rest);
    }
    if !first.contains('*') {
        let path = dir.join(first);
        return path.exists() && (rest.is_empty() || exists(&path, rest));
    }
    std::fs::read_dir(dir).is_ok_and(|list| {
        list.map(|e| e.unwrap())
            .any(|e| matches(first, &e.file_name().to_string_lossy()) && exists(&e.path(), rest))
    })
}

/// A word of a span or block as a path: quotes and punctuation around it dropped,
/// `$PWD/` and `./` in front dropped, and a placeholder (`TASK` in
/// `traces-TASK.png`, see `PLACEHOLDERS`) made a wildcard. None for what is no path.
fn path_of(word: &str) -> Option<Vec<String>> {
    let word = word
        .trim_matches(|c: char| "`\"'()[]{},;:<>|".contains(c))
        .trim_end_matches('.');
    let word = word
        .strip_prefix("$PWD/")
        .or_else(|| word.strip_prefix("./"))
        .unwrap_or(word);
    if word.is_empty()
        || word.contains("://")
        || word.contains(['{', '}', '$', '~', '=', '&', '\\'])
        || word.starts_with(['-', '/', '#'])
    {
        return None;
    }
    // a placeholder in capitals (`traces-TASK.png`) stands for any name
    let placeholder = |part: &str| -> String {
        let mut out = part.to_string();
        for p in PLACEHOLDERS {
            out = out.replace(p, "*");
        }
        out
    };
    Some(
        word.trim_end_matches('/')
            .split('/')
            .map(placeholder)
            .collect(),
    )
}

/// Checks every path named in `text` (a page in `folder`), adding what is missing.
fn check_named_paths(page: &Path, text: &str, missing: &mut Vec<String>) {
    let folder = root().join(page.parent().unwrap());
    let (here, top) = (entries(&folder), entries(root()));
    let parsed = parse(text);
    let mut words: Vec<(usize, String)> = vec![];
    for (number, paragraph) in paragraphs(&parsed.prose) {
        for span in code_spans(&paragraph) {
            words.extend(span.split_whitespace().map(|w| (number, w.to_string())));
        }
    }
    for block in &parsed.blocks {
        for (k, line) in block.lines.iter().enumerate() {
            words.extend(
                line.split_whitespace()
                    .map(|w| (block.line + 1 + k, w.to_string())),
            );
        }
    }
    for (number, word) in words {
        let Some(parts) = path_of(&word) else {
            continue;
        };
        let first = &parts[0];
        // a name that is in neither folder is no repository path (a user's file)
        let starts_here = here.iter().any(|e| matches(first, e)) || first == "..";
        let starts_at_top = top.iter().any(|e| matches(first, e));
        if !parts.iter().any(|p| p != "*") || !(starts_here || starts_at_top) {
            continue;
        }
        if !(exists(&folder, &parts) || exists(root(), &parts)) {
            missing.push(format!(
                "{}:{number}: `{word}` does not exist",
                page.display()
            ));
        }
    }
}

/// Checks the links of a page: the file exists and its anchor is one of its headings.
fn check_links(page: &Path, text: &str, missing: &mut Vec<String>) {
    let folder = root().join(page.parent().unwrap());
    for (number, line) in parse(text).prose {
        for target in link_targets(&line) {
            if target.contains("://") || target.starts_with("mailto:") {
                continue;
            }
            let (path, anchor) = match target.split_once('#') {
                Some((p, a)) => (p, Some(a)),
                None => (target.as_str(), None),
            };
            let file = if path.is_empty() {
                root().join(page)
            } else {
                folder.join(path)
            };
            let relative = normalise(&file);
            if PENDING.contains(&relative.as_str()) {
                assert!(
                    !file.exists(),
                    "{relative} exists now: take it out of PENDING in tests/docs.rs"
                );
                continue;
            }
            if !file.exists() {
                missing.push(format!(
                    "{}:{number}: link to {target}: no {relative}",
                    page.display()
                ));
                continue;
            }
            if let Some(anchor) = anchor {
                if !file.is_file() || !anchors(&read(&file)).contains(anchor) {
                    missing.push(format!(
                        "{}:{number}: link to {target}: no heading #{anchor} in {relative}",
                        page.display()
                    ));
                }
            }
        }
    }
}

/// `path` relative to the root, `..` resolved.
fn normalise(path: &Path) -> String {
    let mut parts: Vec<String> = vec![];
    for c in path.strip_prefix(root()).unwrap_or(path).components() {
        match c {
            std::path::Component::ParentDir => {
                parts.pop();
            }
            std::path::Component::Normal(p) => parts.push(p.to_string_lossy().into_owned()),
            _ => {}
        }
    }
    parts.join("/")
}

#[test]
fn every_path_and_link_the_pages_name_exists() {
    let mut missing = vec![];
    for page in pages() {
        let text = read(&root().join(&page));
        check_named_paths(&page, &text, &mut missing);
        check_links(&page, &text, &mut missing);
    }
    assert!(missing.is_empty(), "\n{}", missing.join("\n"));
}

/// The scripts the suite runs: `scripts/test.sh` and those it names.
fn suite_scripts() -> Vec<(String, String)> {
    let main = read(&root().join("scripts/test.sh"));
    let mut scripts = vec![("scripts/test.sh".to_string(), main.clone())];
    for word in commands(&main).iter().flat_map(|l| l.split_whitespace()) {
        let script = word.starts_with("scripts/") && word.ends_with(".sh");
        if script && root().join(word).is_file() && !scripts.iter().any(|(name, _)| name == word) {
            scripts.push((word.to_string(), read(&root().join(word))));
        }
    }
    scripts
}

/// The lines of a script or block that are commands: trimmed, neither empty nor comments.
fn commands(text: &str) -> Vec<String> {
    text.lines()
        .map(str::trim)
        .filter(|l| !l.is_empty() && !l.starts_with('#'))
        .map(String::from)
        .collect()
}

/// Whether the suite runs `file`.
fn run_by_suite(file: &str, scripts: &[(String, String)]) -> bool {
    let example = file
        .strip_prefix("examples/")
        .and_then(|f| f.strip_suffix(".rs"))
        .map(|name| format!("--example {name}"));
    scripts.iter().any(|(name, text)| {
        name == file
            || commands(text).iter().any(|line| {
                line.split_whitespace().any(|w| w.trim_matches('"') == file)
                    || example.as_ref().is_some_and(|e| line.contains(e.as_str()))
            })
    })
}

#[test]
fn every_readme_block_is_run_by_the_suite_or_says_why_not() {
    let text = read(&root().join("README.md"));
    let scripts = suite_scripts();
    let mut problems = vec![];
    for block in parse(&text).blocks {
        let at = format!("README.md:{}", block.line);
        let Some(marker) = &block.marker else {
            problems.push(format!(
                "{at}: no <!-- run: FILE --> or <!-- not run: REASON --> above the block"
            ));
            continue;
        };
        if let Some(reason) = marker.strip_prefix("not run") {
            let reason = reason
                .trim_start_matches(" as written")
                .trim_start_matches(':')
                .trim();
            if reason.split_whitespace().count() < 3 {
                problems.push(format!("{at}: 'not run' needs a reason, not '{reason}'"));
            }
            continue;
        }
        let Some(file) = marker.strip_prefix("run:").map(str::trim) else {
            problems.push(format!("{at}: unknown marker '{marker}'"));
            continue;
        };
        let Ok(script) = std::fs::read_to_string(root().join(file)) else {
            problems.push(format!("{at}: {file} does not exist"));
            continue;
        };
        if !run_by_suite(file, &scripts) {
            problems.push(format!("{at}: {file} is not run by scripts/test.sh"));
        }
        // every command line of the block, in order, as a line of the file
        let lines = commands(&script);
        let mut from = 0;
        for wanted in commands(&block.lines.join("\n")) {
            match lines[from..].iter().position(|l| *l == wanted) {
                Some(k) => from += k + 1,
                None => {
                    problems.push(format!(
                        "{at}: {file} does not run, after the block's previous lines: {wanted}"
                    ));
                    break;
                }
            }
        }
    }
    assert!(problems.is_empty(), "\n{}", problems.join("\n"));
}

#[test]
fn the_readme_stays_a_front_door() {
    let lines = read(&root().join("README.md")).lines().count();
    assert!(
        lines < README_MAX_LINES,
        "README.md has {lines} lines: move depth to docs/ (at most {README_MAX_LINES})"
    );
}

#[test]
fn the_checks_catch_what_they_should() {
    // paths: placeholders, wildcards, punctuation, what is not a path
    assert_eq!(
        path_of("`sim/results/traces-TASK.png`,"),
        Some(vec!["sim".into(), "results".into(), "traces-*.png".into()])
    );
    assert_eq!(path_of("$HOME/btr"), None);
    assert_eq!(path_of("--observations"), None);
    assert_eq!(path_of("https://example.org/a"), None);
    assert!(exists(
        root(),
        &path_of("sim/results/traces-TASK.png").unwrap()
    ));
    assert!(!exists(
        root(),
        &path_of("sim/results/traces-TASK.jpg").unwrap()
    ));
    assert!(exists(root(), &path_of("capi/tests/alloc.rs").unwrap()));
    assert!(!exists(root(), &path_of("tests/alloc.rs").unwrap()));
    let mut missing = vec![];
    check_named_paths(
        Path::new("docs/x.md"),
        "See `tests/alloc.rs` and `SPEC.md`, `README.md`, `run-01.csv`.\n```sh\nscripts/nothing.sh\n```\n",
        &mut missing,
    );
    assert_eq!(missing.len(), 2, "{missing:?}");
    // a span over a line's end is one span
    let mut missing = vec![];
    check_named_paths(
        Path::new("README.md"),
        "Run `cargo test\n--test x tests/nothing.rs` and `tests/docs.rs`.\n",
        &mut missing,
    );
    assert_eq!(missing.len(), 1, "{missing:?}");
    let page = parse("a `x\n\ny` b\n");
    assert_eq!(
        paragraphs(&page.prose).len(),
        2,
        "a blank line ends a paragraph"
    );
    // links and anchors
    assert_eq!(
        slug("Over ROS 1 and LCM: the simulated robot"),
        "over-ros-1-and-lcm-the-simulated-robot"
    );
    assert_eq!(
        slug("Comparison with Gaussian processes (paper §5)"),
        "comparison-with-gaussian-processes-paper-5"
    );
    assert_eq!(slug("Today's figures"), "todays-figures");
    let mut missing = vec![];
    check_links(
        Path::new("docs/x.md"),
        "[a](SPEC.md#9-files) [b](SPEC.md#no-such) [c](../nowhere.md) [d](https://x.org/y)\n",
        &mut missing,
    );
    assert_eq!(missing.len(), 2, "{missing:?}");
    // markers
    let page = parse("<!-- run: scripts/x.sh -->\n\n```sh\nls\n```\ntext\n```sh\npwd\n```\n");
    assert_eq!(page.blocks[0].marker.as_deref(), Some("run: scripts/x.sh"));
    assert_eq!(page.blocks[1].marker, None);
    let scripts = vec![(
        "scripts/test.sh".to_string(),
        "part a scripts/a.sh\n# scripts/b.sh\n".to_string(),
    )];
    assert!(run_by_suite("scripts/a.sh", &scripts));
    assert!(
        !run_by_suite("scripts/b.sh", &scripts),
        "a comment does not run a script"
    );
}

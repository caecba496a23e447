//! The demo-set document as a whole (SPEC §9): a strict load stops at the first
//! unknown key in the document's order, a check lists every one (a bounded number,
//! then how many more), a key given twice in `params` is refused as everywhere else, a
//! leading byte-order mark is skipped, a file that is not a demo set is named for what
//! it looks like, and an invalid channel hides none of the other problems.

use btr::io::demo_set::MAX_LISTED;
use btr::{Case, ErrorKind, Model};
use proptest::prelude::*;
use serde_json::{json, Value};
use std::path::{Path, PathBuf};

/// A JSON object written with its keys in the order given (values already JSON).
fn object(entries: &[(String, String)]) -> String {
    let body: Vec<String> = entries
        .iter()
        .map(|(k, v)| format!("{}: {v}", Value::from(k.as_str())))
        .collect();
    format!("{{{}}}", body.join(", "))
}

fn write(dir: &Path, name: &str, text: &str) -> PathBuf {
    let path = dir.join(name);
    std::fs::write(&path, text).unwrap();
    path
}

/// Where an unknown key goes.
#[derive(Clone, Copy, Debug)]
enum Place {
    Top,
    Channel(usize),
    Params,
    Demo(usize),
}

/// A valid document with unknown keys at `places`, each part's keys shuffled by
/// `order`; the expected problems, in the document's order, with their part.
fn document(places: &[(Place, usize)], order: &[usize]) -> (String, Vec<(usize, String)>) {
    let mut turn = order.iter().cycle();
    let mut shuffle = |mut entries: Vec<(String, String)>| {
        let n = entries.len();
        for i in (1..n).rev() {
            entries.swap(i, turn.next().unwrap() % (i + 1));
        }
        entries
    };
    let mut problems = Vec::new();
    let unknown = |place: &dyn Fn(&Place) -> bool| -> Vec<(String, String)> {
        places
            .iter()
            .enumerate()
            .filter(|(_, (p, _))| place(p))
            .map(|(i, (_, value))| (format!("zz{i}"), format!("[{value}, {{\"deep\": [1, 2]}}]")))
            .collect()
    };
    let channel = |index: usize, name: &str, kind: &str| {
        let mut entries = vec![
            ("name".to_string(), Value::from(name).to_string()),
            ("kind".to_string(), Value::from(kind).to_string()),
            ("min".to_string(), "0".to_string()),
            ("max".to_string(), "1".to_string()),
        ];
        if kind == "sensor" {
            entries.push(("sigma".to_string(), "0.1".to_string()));
        }
        entries.extend(unknown(&|p| matches!(p, Place::Channel(i) if *i == index)));
        entries
    };
    let channels = [
        channel(0, "a", "sensor"),
        channel(1, "b", "sensor"),
        channel(2, "v", "motor"),
    ];
    let demo = |index: usize| {
        let mut entries = vec![
            ("name".to_string(), format!("\"run-{index}\"")),
            (
                "sensors".to_string(),
                "[[0.1, 0.2], [0.5, 0.6], [0.9, 1.0]]".to_string(),
            ),
            ("motors".to_string(), "[[0.5], [0], [-0.5]]".to_string()),
        ];
        entries.extend(unknown(&|p| matches!(p, Place::Demo(i) if *i == index)));
        entries
    };
    let mut params = vec![("theta_i".to_string(), "1e-6".to_string())];
    params.extend(unknown(&|p| matches!(p, Place::Params)));
    let mut top = vec![
        ("channels".to_string(), String::new()),
        ("params".to_string(), String::new()),
        ("demos".to_string(), String::new()),
    ];
    top.extend(unknown(&|p| matches!(p, Place::Top)));
    let top = shuffle(top);
    let mut text = Vec::new();
    for (key, value) in top {
        let (value, found): (String, Vec<(usize, String)>) = match key.as_str() {
            "channels" => {
                let mut found = Vec::new();
                let written: Vec<String> = channels
                    .iter()
                    .enumerate()
                    .map(|(i, c)| {
                        let entries = shuffle(c.clone());
                        let name = ["a", "b", "v"][i];
                        for (k, _) in entries.iter().filter(|(k, _)| k.starts_with("zz")) {
                            found.push((1, format!("channels[{i}] ('{name}'): unknown key '{k}'")));
                        }
                        object(&entries)
                    })
                    .collect();
                (format!("[{}]", written.join(", ")), found)
            }
            "params" => {
                let entries = shuffle(params.clone());
                let found = entries
                    .iter()
                    .filter(|(k, _)| k.starts_with("zz"))
                    .map(|(k, _)| (2, format!("params: unknown parameter '{k}'")))
                    .collect();
                (object(&entries), found)
            }
            "demos" => {
                let mut found = Vec::new();
                let written: Vec<String> = (0..2)
                    .map(|i| {
                        let entries = shuffle(demo(i));
                        for (k, _) in entries.iter().filter(|(k, _)| k.starts_with("zz")) {
                            found.push((3, format!("demos[{i}] ('run-{i}'): unknown key '{k}'")));
                        }
                        object(&entries)
                    })
                    .collect();
                (format!("[{}]", written.join(", ")), found)
            }
            _ => (value, vec![(0, format!("top level: unknown key '{key}'"))]),
        };
        problems.extend(found);
        text.push((key, value));
    }
    (object(&text), problems)
}

fn place() -> impl Strategy<Value = (Place, usize)> {
    let place = prop_oneof![
        Just(Place::Top),
        (0usize..3).prop_map(Place::Channel),
        Just(Place::Params),
        (0usize..2).prop_map(Place::Demo),
    ];
    (place, 0usize..1000)
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 400, ..ProptestConfig::default() })]

    /// Unknown keys anywhere, keys in any order: the strict load reports the first in
    /// the document's order (with the entry's name, wherever the name is in the entry),
    /// the check every one, part by part, each part in the document's order.
    #[test]
    fn the_first_bad_key_stops_a_load_and_a_check_lists_every_one(
        places in prop::collection::vec(place(), 0..6),
        order in prop::collection::vec(0usize..100, 1..20),
    ) {
        let dir = tempfile::tempdir().unwrap();
        let (text, problems) = document(&places, &order);
        let path = write(dir.path(), "demos.json", &text);
        match (Model::from_file(&path), problems.first()) {
            (Ok(model), None) => prop_assert_eq!(model.demo_count(), 2),
            (Err(error), Some((_, first))) => {
                prop_assert_eq!(error.kind(), ErrorKind::Parse);
                prop_assert!(error.message().contains(first.as_str()), "{} ≠ {}", error, first);
            }
            (result, expected) => {
                return Err(TestCaseError::fail(format!("{:?} for {:?}: {text}", result.map(|m| m.demo_count()), expected)));
            }
        }
        let checked = btr::model::check_file(&path).unwrap();
        let mut expected = problems.clone();
        expected.sort_by_key(|(part, _)| *part); // stable: document order in each part
        prop_assert_eq!(checked.problems.len(), expected.len(), "{:?}", checked.problems);
        for (problem, (_, message)) in checked.problems.iter().zip(&expected) {
            prop_assert!(problem.message().contains(message.as_str()), "{} ≠ {}", problem, message);
        }
        // Unknown keys refuse nothing else: the model is there, with both demonstrations.
        prop_assert_eq!(checked.model.map(|m| m.demo_count()), Some(2));
    }

    /// Parameters in any order, one of them given twice: refused like a key given twice
    /// anywhere else (the check too); given once each, all set.
    #[test]
    fn a_parameter_given_twice_is_refused(
        picks in prop::collection::vec(0usize..5, 1..5),
        twice in any::<Option<prop::sample::Index>>(),
    ) {
        let names = ["theta_tau", "theta_i", "alpha", "oversampling", "end_steps"];
        let values = ["0.4", "1e-5", "0.02", "2", "4"];
        let mut picks = picks;
        picks.sort_unstable();
        picks.dedup();
        let mut entries: Vec<(String, String)> = picks
            .iter()
            .map(|&i| (names[i].to_string(), values[i].to_string()))
            .collect();
        let duplicated = twice.map(|index| {
            let at = index.index(entries.len());
            let copy = entries[at].clone();
            entries.push(copy.clone());
            copy.0
        });
        let set = format!(
            "{{\"channels\": {}, \"params\": {}, \"demos\": []}}",
            json!([{"name": "a", "kind": "sensor", "min": 0, "max": 1, "sigma": 0.1},
                   {"name": "v", "kind": "motor", "min": 0, "max": 1}]),
            object(&entries)
        );
        let dir = tempfile::tempdir().unwrap();
        let path = write(dir.path(), "demos.json", &set);
        match duplicated {
            Some(name) => {
                for error in [Model::from_file(&path).unwrap_err(), btr::model::check_file(&path).unwrap_err()] {
                    prop_assert_eq!(error.kind(), ErrorKind::Parse);
                    let message = error.message();
                    prop_assert!(message.contains(&format!("duplicate field `{name}`")), "{}", message);
                    prop_assert!(message.contains("line 1 column") && message.contains("(at params"), "{}", message);
                }
            }
            None => {
                let model = Model::from_file(&path).unwrap();
                let params = serde_json::to_value(model.params()).unwrap();
                for &i in &picks {
                    let set: f64 = values[i].parse().unwrap();
                    prop_assert_eq!(params[names[i]].as_f64(), Some(set));
                }
            }
        }
    }
}

#[test]
fn a_hundred_thousand_unknown_keys_are_listed_a_bounded_number_of_times() {
    let dir = tempfile::tempdir().unwrap();
    let keys: Vec<String> = (0..100_000)
        .map(|i| format!("\"key{i}\": [1, [2]]"))
        .collect();
    for (part, text) in [
        (
            "top level",
            format!(
                "{{\"channels\": [{{\"name\": \"a\", \"kind\": \"sensor\", \"min\": 0, \"max\": 1, \"sigma\": 0.1}}, \
                 {{\"name\": \"v\", \"kind\": \"motor\", \"min\": 0, \"max\": 1}}], {}}}",
                keys.join(", ")
            ),
        ),
        (
            "params",
            format!(
                "{{\"channels\": [{{\"name\": \"a\", \"kind\": \"sensor\", \"min\": 0, \"max\": 1, \"sigma\": 0.1}}, \
                 {{\"name\": \"v\", \"kind\": \"motor\", \"min\": 0, \"max\": 1}}], \"params\": {{{}}}}}",
                keys.join(", ")
            ),
        ),
        (
            "channels",
            format!(
                "{{\"channels\": [{{\"name\": \"a\", \"kind\": \"sensor\", \"min\": 0, \"max\": 1, \"sigma\": 0.1, {}}}, \
                 {{\"name\": \"v\", \"kind\": \"motor\", \"min\": 0, \"max\": 1}}]}}",
                keys.join(", ")
            ),
        ),
    ] {
        let path = write(dir.path(), "demos.json", &text);
        let error = Model::from_file(&path).unwrap_err();
        assert!(error.message().contains("'key0'"), "{part}: {error}");
        let checked = btr::model::check_file(&path).unwrap();
        assert!(checked.problems.len() <= MAX_LISTED + 1, "{part}: {}", checked.problems.len());
        assert_eq!(checked.found, 100_000, "{part}: the problems found, those not listed included");
        let last = checked.problems.last().unwrap().message();
        assert!(last.contains("more"), "{part}: {last}");
        assert!(last.contains(&format!("{}", 100_000 - MAX_LISTED)), "{part}: {last}");
    }
}

#[test]
fn a_byte_order_mark_is_skipped() {
    let dir = tempfile::tempdir().unwrap();
    let corridor = Path::new(env!("CARGO_MANIFEST_DIR")).join("examples/corridor");
    let text = std::fs::read_to_string(corridor.join("demos.json")).unwrap();
    let plain = Model::from_file(corridor.join("demos.json")).unwrap();
    for entry in std::fs::read_dir(&corridor).unwrap() {
        let entry = entry.unwrap().path();
        if entry.extension().is_some_and(|e| e == "csv") {
            // The demonstration CSV files with a mark too.
            let csv = std::fs::read(&entry).unwrap();
            let mut marked = b"\xef\xbb\xbf".to_vec();
            marked.extend(csv);
            std::fs::write(dir.path().join(entry.file_name().unwrap()), marked).unwrap();
        }
    }
    let path = write(dir.path(), "demos.json", &format!("\u{feff}{text}"));
    let marked = Model::from_file(&path).unwrap();
    assert_eq!(marked.to_json_string(), plain.to_json_string());
    let from_string = btr::model::load_str(&format!("\u{feff}{text}"), None, dir.path()).unwrap();
    assert_eq!(from_string.to_json_string(), plain.to_json_string());
    assert!(btr::model::check_file(&path).unwrap().problems.is_empty());
}

/// What a file that is not a demo set is said to be.
#[test]
fn a_file_that_is_not_a_demo_set_is_named_for_what_it_looks_like() {
    let dir = tempfile::tempdir().unwrap();
    let cases: [(&[u8], &str); 9] = [
        (b"t,a,v\n0,0.1,0.5\n", "'t,a,v', which looks like CSV text"),
        (
            b"\xef\xbb\xbfa;v\n1;2\n",
            "'a;v', which looks like CSV text",
        ),
        (
            b"\x7fELF\x02\x01\x01\x00\x00\x00",
            "binary data (it starts with the bytes 7f 45 4c 46",
        ),
        (b"", "the file is empty"),
        (b"  \n\t ", "only white space"),
        (b"[{\"channels\": []}]", "which looks like a JSON array"),
        (b"\"channels\"", "which looks like a JSON string"),
        (b"\xff\xfe{\x00\"\x00", "UTF-16"),
        (b"channels: []\n", "'channels: []', which looks like text"),
    ];
    for (bytes, looks) in cases {
        let path = dir.path().join("demos.json");
        std::fs::write(&path, bytes).unwrap();
        let errors = [
            Model::from_file(&path).unwrap_err(),
            btr::model::check_file(&path).unwrap_err(),
            Case::from_file(&path).unwrap_err(),
        ];
        for error in errors {
            assert_eq!(error.kind(), ErrorKind::Parse, "{error}");
            let message = error.message();
            for part in [
                "demos.json: not a demo set",
                "expected a JSON object",
                looks,
            ] {
                assert!(message.contains(part), "no '{part}' in: {message}");
            }
            assert!(!message.contains("expected value"), "{message}");
        }
        if let Ok(text) = std::str::from_utf8(bytes) {
            if !text.starts_with('\u{feff}') {
                let error = Model::from_json(text).unwrap_err();
                assert!(error.message().contains("not a demo set"), "{error}");
            }
        }
    }
}

/// Problems of a demo set that has a channel of unknown kind besides: each other
/// problem is listed too.
#[derive(Clone, Copy, Debug, PartialEq)]
enum Problem {
    DuplicateName,
    BadSigma,
    BadParameter,
    ShortDemo,
    MissingColumn,
    WrongWidth,
}

#[test]
fn an_unknown_kind_hides_no_other_problem() {
    let all = [
        Problem::DuplicateName,
        Problem::BadSigma,
        Problem::BadParameter,
        Problem::ShortDemo,
        Problem::MissingColumn,
        Problem::WrongWidth,
    ];
    let dir = tempfile::tempdir().unwrap();
    std::fs::write(dir.path().join("run.csv"), "a,b,c,v\n1,1,1,0\n2,2,2,0\n").unwrap();
    std::fs::write(dir.path().join("no-c.csv"), "a,b,v\n1,1,0\n2,2,0\n").unwrap();
    // Every subset of the other problems.
    for mask in 0u32..(1 << all.len()) {
        let with: Vec<Problem> = (0..all.len())
            .filter(|i| mask & (1 << i) != 0)
            .map(|i| all[i])
            .collect();
        let has = |p| with.contains(&p);
        let channels = json!([
            {"name": "a", "kind": "sensor", "min": 0, "max": 5, "sigma": if has(Problem::BadSigma) { -1.0 } else { 0.1 }},
            {"name": if has(Problem::DuplicateName) { "a" } else { "b" }, "kind": "sensor", "min": 0, "max": 5, "sigma": 0.1},
            {"name": "c", "kind": "actuator", "min": 0, "max": 5},
            {"name": "v", "kind": "motor", "min": -1, "max": 1}
        ]);
        let inline_rows = if has(Problem::WrongWidth) {
            json!([[1, 1], [2, 2]])
        } else {
            json!([[1, 1, 1], [2, 2, 2]])
        };
        let demos = json!([
            {"sensors": if has(Problem::ShortDemo) { json!([[1, 1, 1]]) } else { inline_rows.clone() },
             "motors": if has(Problem::ShortDemo) { json!([[0]]) } else { json!([[0], [0]]) }},
            {"file": if has(Problem::MissingColumn) { "no-c.csv" } else { "run.csv" }},
            {"sensors": inline_rows, "motors": [[0], [0]]}
        ]);
        let params = if has(Problem::BadParameter) {
            json!({"alpha": 2})
        } else {
            json!({})
        };
        let path = write(
            dir.path(),
            "demos.json",
            &json!({"channels": channels, "params": params, "demos": demos}).to_string(),
        );
        let checked = btr::model::check_file(&path).unwrap();
        let messages: Vec<&str> = checked.problems.iter().map(|e| e.message()).collect();
        let count = |part: &str| messages.iter().filter(|m| m.contains(part)).count();
        assert_eq!(count("unknown kind 'actuator'"), 1, "{messages:#?}");
        let expect = |p: Problem, part: &str, n: usize| {
            assert_eq!(
                count(part),
                if has(p) { n } else { 0 },
                "{p:?} ({part}) in {messages:#?}"
            );
        };
        expect(Problem::DuplicateName, "duplicate channel name 'a'", 1);
        expect(Problem::BadSigma, "sigma must be a finite number > 0", 1);
        expect(Problem::BadParameter, "parameter 'alpha' = 2", 1);
        expect(
            Problem::ShortDemo,
            "demos[0]: a demonstration needs at least 2 samples",
            1,
        );
        expect(Problem::MissingColumn, "no column 'c'", 1);
        // Two of the three inline demonstrations when the first is also too short.
        let width_problems = if has(Problem::ShortDemo) { 1 } else { 2 };
        expect(
            Problem::WrongWidth,
            "2 sensor and 1 motor values a sample, for 4 channels",
            width_problems,
        );
        assert_eq!(
            messages.len(),
            1 + with.len() + usize::from(has(Problem::WrongWidth)) * (width_problems - 1),
            "{messages:#?}"
        );
        assert!(checked.model.is_none());
    }
}

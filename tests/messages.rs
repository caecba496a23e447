//! Every piece of input a message quotes is escaped and short: generated names, kinds,
//! file entries, keys, parameter names and values, CSV headers and fields, paths, with
//! control characters, bidirectional overrides, zero-width spaces, quotes, backslashes
//! and up to 6,000 characters, reach no message raw: a message has no control
//! character and no invisible one, quotes at most 80 characters of each piece, and
//! still says where the problem is.

use btr::{Channel, Demonstration, Model, Params};
use proptest::prelude::*;
use serde_json::{json, Value};
use std::path::Path;

/// Text of hostile characters (and letters), short or long.
fn hostile() -> impl Strategy<Value = String> {
    let c = prop::sample::select(vec![
        '\u{1b}', '\u{7}', '\0', '\n', '\r', '\t', '\u{202e}', '\u{200b}', '\u{feff}', '\u{85}',
        'q', 'q', 'q', 'é', '\'', '"', '\\', '[', '{', ' ',
    ]);
    prop_oneof![
        prop::collection::vec(c.clone(), 1..120),
        prop::collection::vec(c, 5000..6000),
    ]
    .prop_map(|chars| chars.into_iter().collect())
}

/// Characters a message must never hold raw.
fn invisible(c: char) -> bool {
    c.is_control() || matches!(c, '\u{202e}' | '\u{200b}' | '\u{feff}')
}

/// The message is printable, short and names `places`.
fn check(message: &str, places: &[&str], pieces: usize) -> Result<(), TestCaseError> {
    prop_assert!(!message.chars().any(invisible), "{:?}", message);
    // A template of at most 300 characters, and each quoted piece at most 80 (and "…").
    let limit = 300 + pieces * 81;
    let length = message.chars().count();
    prop_assert!(length <= limit, "{length} characters: {message}");
    for place in places {
        prop_assert!(message.contains(place), "no '{}' in: {}", place, message);
    }
    Ok(())
}

fn channels(name: &str, kind: &str) -> Value {
    json!([
        {"name": name, "kind": kind, "min": 0, "max": 1, "sigma": 0.1},
        {"name": "v", "kind": "motor", "min": -1, "max": 1}
    ])
}

fn load(dir: &Path, set: &Value) -> btr::Error {
    let path = dir.join("demos.json");
    std::fs::write(&path, set.to_string()).unwrap();
    match Model::from_file(&path) {
        Ok(_) => panic!("accepted: {set}"),
        Err(error) => error,
    }
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 150, ..ProptestConfig::default() })]

    #[test]
    fn quoted_input_is_escaped_and_short(text in hostile()) {
        let dir = tempfile::tempdir().unwrap();
        let d = dir.path();
        let inline = json!([{"sensors": [[0.5], [0.6]], "motors": [[0], [0]]}]);
        // A channel name, in the channel's own rule and in a duplicate.
        let mut set = json!({"channels": channels(&text, "sensor"), "demos": []});
        set["channels"][0]["max"] = json!(0);
        check(load(d, &set).message(), &["demos.json", "channels[0]", "min must be below max"], 2)?;
        let set = json!({"channels": [
            {"name": text, "kind": "sensor", "min": 0, "max": 1, "sigma": 0.1},
            {"name": text, "kind": "motor", "min": 0, "max": 1}], "demos": []});
        check(load(d, &set).message(), &["channels[1]", "duplicate channel name"], 1)?;
        // A kind.
        let set = json!({"channels": channels("a", &text), "demos": []});
        check(load(d, &set).message(), &["channels[0] ('a')", "unknown kind"], 1)?;
        // A file entry that names nothing, and the path it resolves to.
        let set = json!({"channels": channels("a", "sensor"), "demos": [{"file": text}]});
        check(load(d, &set).message(), &["demos[0]", "cannot read"], 2)?;
        // Keys nobody knows, in every place.
        let mut set = json!({"channels": channels("a", "sensor"), "demos": inline.clone()});
        set[&text] = json!(1);
        check(load(d, &set).message(), &["top level: unknown key"], 1)?;
        let mut set = json!({"channels": channels("a", "sensor"), "demos": inline.clone()});
        set["channels"][0][&text] = json!(1);
        check(load(d, &set).message(), &["channels[0] ('a'): unknown key"], 1)?;
        let mut set = json!({"channels": channels("a", "sensor"), "demos": inline.clone()});
        set["demos"][0][&text] = json!(1);
        set["demos"][0]["name"] = json!(text);
        check(load(d, &set).message(), &["demos[0] ('", "unknown key"], 2)?;
        let set = json!({"channels": channels("a", "sensor"), "params": {text.clone(): 1}});
        check(load(d, &set).message(), &["params: unknown parameter"], 1)?;
        // Parameter values: a string, a string where a number goes, and arrays.
        for value in [json!(text), json!([text, 1, [text]]), json!({"k": text})] {
            for name in ["normalization", "theta_tau", "oversampling"] {
                let set = json!({"channels": channels("a", "sensor"), "params": {name: value}});
                check(load(d, &set).message(), &["params: parameter", name], 1)?;
            }
        }
        // A string where a number goes, outside the parameters.
        let mut set = json!({"channels": channels("a", "sensor"), "demos": []});
        set["channels"][0]["min"] = json!(text);
        check(load(d, &set).message(), &["demos.json", "channels[0].min"], 2)?;
        // CSV: a header without the channel's column, a field that is no number.
        let header = text.replace([',', '"', '\n', '\r'], "q");
        std::fs::write(d.join("run.csv"), format!("{header},v\n0.5,0\n0.6,0\n")).unwrap();
        let set = json!({"channels": channels("a", "sensor"), "demos": [{"file": "run.csv"}]});
        check(load(d, &set).message(), &["run.csv", "no column 'a'"], 2)?;
        let field = header.clone();
        std::fs::write(d.join("run.csv"), format!("a,v\n0.5,0\n\"{field}\",0\n")).unwrap();
        check(load(d, &set).message(), &["run.csv", "line 3", "column 'a'"], 2)?;
        // The path of the demo set itself.
        let path = d.join(text.replace(['/', '\0'], "q"));
        let error = Model::from_file(&path).unwrap_err();
        check(error.message(), &["cannot read"], 1)?;
        // In code: a parameter's name and a value, a channel's name in a demonstration.
        let mut params = Params::default();
        check(params.set(&text, 1.0).unwrap_err().message(), &["unknown parameter"], 1)?;
        check(params.set("normalization", text.as_str()).unwrap_err().message(), &["normalization"], 1)?;
        let mut model = Model::new(
            vec![Channel::sensor(&text, 0.0, 1.0, 0.1), Channel::motor("v", 0.0, 1.0)],
            Params::default(),
        ).unwrap();
        let error = model
            .add_demo(Demonstration::new(vec![vec![0.5], vec![f64::NAN]], vec![vec![0.0]; 2]))
            .unwrap_err();
        check(error.message(), &["demonstration 0", "sample 1"], 1)?;
    }
}

#[test]
fn an_invalid_value_of_millions_of_elements_is_quoted_short() {
    let huge = Value::Array(vec![json!(0.5); 5_000_000]);
    let mut params = Params::default();
    let error = params.set_json("alpha", &huge).unwrap_err();
    assert!(
        error.message().len() < 200,
        "{} bytes",
        error.message().len()
    );
    assert!(
        error.message().contains("parameter 'alpha' = [0.5,0.5,"),
        "{error}"
    );
    assert!(error.message().contains('…'), "{error}");
    // The same read from a file.
    let dir = tempfile::tempdir().unwrap();
    let text = format!(
        "{{\"channels\": {}, \"params\": {{\"alpha\": [{}]}}}}",
        channels("a", "sensor"),
        vec!["0.5"; 5_000_000].join(",")
    );
    let path = dir.path().join("demos.json");
    std::fs::write(&path, text).unwrap();
    let error = Model::from_file(&path).unwrap_err();
    assert!(
        error.message().len() < 300,
        "{} bytes",
        error.message().len()
    );
    assert!(
        error.message().contains("parameter 'alpha' = [0.5, 0.5,"),
        "{error}"
    );
}

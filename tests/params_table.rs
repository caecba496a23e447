//! The parameter table (`btr::params::PARAMETERS`) against `Params` and SPEC §8: every
//! field has a row and every row a field, the defaults are `Params::default()`'s and the
//! SPEC's, every row round-trips through get, set, set_json, validate and JSON, the
//! bounds hold at both ends (generated values at and around each end), and each kind
//! refuses the other kinds' values. No test names a parameter: a row added to the table
//! is tested by all of them as it is.

mod common;

use btr::params::{Bound, Domain, ParamValue, Parameter, Params, PARAMETERS, PARAMETER_NAMES};
use btr::ErrorKind;
use proptest::prelude::*;
use proptest::strategy::Union;
use proptest::test_runner::{RngSeed, TestCaseError};
use serde_json::{json, Value};

/// `cases` cases per property, from a fixed seed unless `PROPTEST_RNG_SEED` is set.
fn config(cases: u32) -> ProptestConfig {
    let mut config = ProptestConfig {
        cases,
        failure_persistence: None,
        ..ProptestConfig::default()
    };
    if std::env::var_os("PROPTEST_RNG_SEED").is_none() {
        config.rng_seed = RngSeed::Fixed(0x7061_7261_6d73);
    }
    config
}

fn field_names() -> Vec<String> {
    match Params::default().to_json_object() {
        Value::Object(fields) => fields.keys().cloned().collect(),
        other => panic!("parameters are not a JSON object: {other}"),
    }
}

/// The value as a demo-set file writes it.
fn as_json(value: ParamValue) -> Value {
    match value {
        ParamValue::Integer(n) => json!(n),
        ParamValue::Number(x) => json!(x),
        ParamValue::Text(text) => json!(text),
    }
}

/// `params` with the field `name` set to `value` without any check (as serde reads it).
fn with_field(params: &Params, name: &str, value: Value) -> Params {
    let mut object = params.to_json_object();
    object[name] = value;
    serde_json::from_value(object).expect("a value of the field's type")
}

/// Whether `x` is inside the row's interval, read from its bounds.
fn inside(low: Bound, high: Bound, x: f64) -> bool {
    let above_low = match low {
        Bound::Open(a) => x > a,
        Bound::Closed(a) => x >= a,
        Bound::Unbounded => true,
    };
    let below_high = match high {
        Bound::Open(b) => x < b,
        Bound::Closed(b) => x <= b,
        Bound::Unbounded => true,
    };
    x.is_finite() && above_low && below_high
}

/// `x` moved by `k` units in the last place.
fn ulps(x: f64, k: i32) -> f64 {
    (0..k.unsigned_abs()).fold(x, |y, _| if k > 0 { y.next_up() } else { y.next_down() })
}

/// A refusal: an invalid-argument error naming the parameter, and `params` as before.
fn refused(
    result: btr::Result<()>,
    name: &str,
    params: &Params,
    before: &Params,
    what: &str,
) -> Result<(), TestCaseError> {
    let Err(error) = result else {
        return Err(TestCaseError::fail(format!("{what} accepted")));
    };
    prop_assert_eq!(
        error.kind(),
        ErrorKind::InvalidArgument,
        "{}: {}",
        what,
        error
    );
    prop_assert!(
        error.message().contains(&format!("parameter '{name}'")),
        "{}: the message does not name the parameter: {}",
        what,
        error
    );
    prop_assert_eq!(
        params,
        before,
        "{}: a refused value changed the parameters",
        what
    );
    Ok(())
}

#[test]
fn every_field_has_a_row_and_every_row_a_field() {
    let mut fields = field_names();
    let mut rows: Vec<String> = PARAMETERS.iter().map(|p| p.name.to_string()).collect();
    assert_eq!(
        PARAMETER_NAMES.to_vec(),
        rows.iter().map(String::as_str).collect::<Vec<_>>(),
        "PARAMETER_NAMES is the table's names in its order"
    );
    fields.sort();
    rows.sort();
    let unique = {
        let mut r = rows.clone();
        r.dedup();
        r
    };
    assert_eq!(rows, unique, "a parameter has two rows");
    assert_eq!(
        fields, rows,
        "the fields of Params and the rows of the table"
    );
    for row in PARAMETERS {
        assert_eq!(btr::params::parameter(row.name).unwrap().name, row.name);
    }
}

#[test]
fn the_defaults_are_those_of_params_default() {
    let defaults = Params::default();
    defaults.validate().expect("the defaults are valid");
    for row in PARAMETERS {
        assert_eq!(
            defaults.get(row.name).unwrap(),
            row.default_value(),
            "default of {}",
            row.name
        );
        let mut params = defaults.clone();
        params.set(row.name, row.default_value()).unwrap();
        assert_eq!(params, defaults, "{} set to its default", row.name);
    }
}

/// The rows of SPEC §8's table: name, symbol, default, valid.
fn spec_rows() -> Vec<[String; 4]> {
    let path = common::repository_root().join("docs/SPEC.md");
    let spec = std::fs::read_to_string(&path).unwrap();
    let section = spec
        .split("\n## ")
        .find(|s| s.starts_with("8. Parameters"))
        .expect("SPEC §8");
    section
        .lines()
        .filter(|line| line.starts_with('|'))
        .skip(2) // the header and the separator
        .map(|line| {
            let cells: Vec<String> = line
                .trim_matches('|')
                .split('|')
                .map(|c| c.trim().to_string())
                .collect();
            cells.try_into().expect("four columns")
        })
        .collect()
}

/// The quoted words of a SPEC cell: `"range" or "none"` → range, none.
fn quoted(cell: &str) -> Vec<&str> {
    cell.split('"').skip(1).step_by(2).collect()
}

#[test]
fn the_table_is_spec_section_8() {
    let spec = spec_rows();
    let names: Vec<&str> = spec.iter().map(|r| r[0].as_str()).collect();
    assert_eq!(
        names,
        PARAMETER_NAMES.to_vec(),
        "the names, in SPEC §8's order"
    );
    for ([name, _, default, valid], row) in spec.iter().zip(PARAMETERS) {
        match row.domain {
            Domain::Real {
                default: d,
                low,
                high,
                ..
            } => {
                assert_eq!(default.parse::<f64>().unwrap(), d, "default of {name}");
                assert!(
                    !valid.contains("integer"),
                    "{name} is an integer in SPEC §8"
                );
                let (spec_low, spec_high) = if let Some(rest) = valid.strip_prefix("> ") {
                    (Bound::Open(number(rest)), Bound::Unbounded)
                } else if let Some(rest) = valid.strip_prefix("≥ ") {
                    (Bound::Closed(number(rest)), Bound::Unbounded)
                } else {
                    let (a, b) = valid[1..valid.len() - 1].split_once(", ").unwrap();
                    let low = match valid.as_bytes()[0] {
                        b'(' => Bound::Open(number(a)),
                        _ => Bound::Closed(number(a)),
                    };
                    let high = match valid.as_bytes()[valid.len() - 1] {
                        b')' => Bound::Open(number(b)),
                        _ => Bound::Closed(number(b)),
                    };
                    (low, high)
                };
                assert_eq!(
                    (low, high),
                    (spec_low, spec_high),
                    "bounds of {name}: {valid}"
                );
                if low == Bound::Unbounded || high == Bound::Unbounded {
                    assert!(valid.contains("finite"), "{name}: {valid}");
                }
            }
            Domain::Integer {
                default: d, least, ..
            } => {
                assert_eq!(default.parse::<usize>().unwrap(), d, "default of {name}");
                let rest = valid.strip_prefix("integer ≥ ").expect("an integer rule");
                assert_eq!(number(rest), least as f64, "least {name}: {valid}");
            }
            Domain::Choice { .. } => {
                let ParamValue::Text(spelling) = row.default_value() else {
                    panic!("{name}: a choice's default is a spelling");
                };
                assert_eq!(quoted(default), [spelling], "default of {name}");
                let choices = row.choices();
                for spelling in quoted(valid) {
                    assert!(choices.contains(&spelling), "{name} takes {spelling:?}");
                }
            }
        }
    }
}

/// The number that starts `text` ("0, finite" → 0).
fn number(text: &str) -> f64 {
    let end = text
        .find(|c: char| !(c.is_ascii_digit() || "+-.e".contains(c)))
        .unwrap_or(text.len());
    text[..end].parse().unwrap()
}

// ---------------------------------------------------------------- generated values

/// A row, by index, of the kinds that `keep` keeps.
fn rows(keep: fn(&Parameter) -> bool) -> impl Strategy<Value = &'static Parameter> {
    let chosen: Vec<&'static Parameter> = PARAMETERS.iter().filter(|p| keep(p)).collect();
    assert!(!chosen.is_empty());
    proptest::sample::select(chosen)
}

fn numeric(p: &Parameter) -> bool {
    !matches!(p.domain, Domain::Choice { .. })
}

/// A value the row takes: inside its interval or at an included end, a whole number in
/// its range, one of its spellings.
fn valid_value(row: &'static Parameter) -> BoxedStrategy<ParamValue<'static>> {
    match row.domain {
        Domain::Real { low, high, .. } => {
            let (a, b) = (end(low, f64::MIN), end(high, f64::MAX));
            let fallback = row.default_value();
            // Across the interval, and a power of ten from each end, where most values of
            // a parameter lie; a value outside (past an open end) becomes the default.
            prop_oneof![
                (0.0..=1.0f64).prop_map(move |u| a * (1.0 - u) + b * u),
                (-300i32..0).prop_map(move |e| a + 10f64.powi(e)),
                (-300i32..0).prop_map(move |e| b - 10f64.powi(e)),
            ]
            .prop_map(move |x| {
                if inside(low, high, x) {
                    ParamValue::Number(x)
                } else {
                    fallback
                }
            })
            .boxed()
        }
        Domain::Integer { least, most, .. } => prop_oneof![
            (least..=most.min(least + 1000)),
            (least..=most.min(1 << 40)),
            Just(most),
        ]
        .prop_map(|n| ParamValue::Integer(n as u64))
        .boxed(),
        Domain::Choice { .. } => proptest::sample::select(row.choices())
            .prop_map(ParamValue::Text)
            .boxed(),
    }
}

fn end(bound: Bound, unbounded: f64) -> f64 {
    match bound {
        Bound::Open(x) | Bound::Closed(x) => x,
        Bound::Unbounded => unbounded,
    }
}

/// Starting parameters: the defaults with one other row set to a valid value.
fn start() -> impl Strategy<Value = Params> {
    rows(|_| true)
        .prop_flat_map(|row| (Just(row), valid_value(row)))
        .prop_map(|(row, value)| {
            let mut params = Params::default();
            params.set(row.name, value).unwrap();
            params
        })
}

/// A number at or around an end of the row's range (a few units in the last place, or a
/// power of ten away), or a whole number around its least and largest values.
fn near_an_end(row: &'static Parameter) -> BoxedStrategy<ParamValue<'static>> {
    let near = |x: f64| {
        prop_oneof![
            (-6i32..=6).prop_map(move |k| ulps(x, k)),
            (-320i32..3, any::<bool>()).prop_map(move |(e, up)| {
                let d = 10f64.powi(e) * x.abs().max(1.0);
                if up {
                    x + d
                } else {
                    x - d
                }
            }),
        ]
        .boxed()
    };
    match row.domain {
        Domain::Real { low, high, .. } => {
            let mut ends = Vec::new();
            for bound in [low, high] {
                if let Bound::Open(x) | Bound::Closed(x) = bound {
                    ends.push(near(x));
                }
            }
            if high == Bound::Unbounded {
                ends.push(near(f64::MAX));
            }
            Union::new(ends).prop_map(ParamValue::Number).boxed()
        }
        Domain::Integer { least, most, .. } => {
            let mut ends = vec![(least.saturating_sub(4)..=least.saturating_add(4)).boxed()];
            ends.push((most.saturating_sub(4)..=most).boxed());
            if most < usize::MAX {
                ends.push((most..=most.saturating_add(4)).boxed());
            }
            Union::new(ends)
                .prop_map(|n| ParamValue::Integer(n as u64))
                .boxed()
        }
        Domain::Choice { .. } => unreachable!("choices have no ends"),
    }
}

/// Whether the row's table entry takes `value`.
fn takes(row: &Parameter, value: ParamValue) -> bool {
    match (row.domain, value) {
        (Domain::Real { low, high, .. }, ParamValue::Number(x)) => inside(low, high, x),
        (Domain::Integer { least, most, .. }, ParamValue::Integer(n)) => {
            (least as u64..=most as u64).contains(&n)
        }
        _ => unreachable!("only numbers near an end"),
    }
}

proptest! {
    #![proptest_config(config(512))]

    /// A valid value set by name reads back the same, changes that field alone, keeps
    /// the parameters valid, and reaches the same parameters through set_json, through
    /// a JSON object of parameters and through serde.
    #[test]
    fn every_row_round_trips(
        (row, value) in rows(|_| true).prop_flat_map(|row| (Just(row), valid_value(row))),
        start in start(),
    ) {
        let mut params = start.clone();
        params.set(row.name, value).map_err(|e| TestCaseError::fail(e.to_string()))?;
        prop_assert_eq!(params.get(row.name).unwrap(), value);
        params.validate().map_err(|e| TestCaseError::fail(e.to_string()))?;
        for other in PARAMETERS.iter().filter(|p| p.name != row.name) {
            prop_assert_eq!(params.get(other.name).unwrap(), start.get(other.name).unwrap());
        }
        let mut from_json = start.clone();
        from_json.set_json(row.name, &as_json(value)).unwrap();
        prop_assert_eq!(&from_json, &params);
        let object = params.to_json_object();
        prop_assert_eq!(&Params::from_json_object(object.as_object().unwrap()).unwrap(), &params);
        prop_assert_eq!(&serde_json::from_value::<Params>(object).unwrap(), &params);
        prop_assert_eq!(&with_field(&start, row.name, as_json(value)), &params);
    }

    /// At and around each end of a numeric row: set, set_json and validate take the value
    /// exactly when the table's bounds do; a refusal names the parameter and changes
    /// nothing.
    #[test]
    fn the_bounds_hold_at_both_ends(
        (row, value) in rows(numeric).prop_flat_map(|row| (Just(row), near_an_end(row))),
        start in start(),
    ) {
        let expected = takes(row, value);
        let mut params = start.clone();
        let result = params.set(row.name, value);
        if expected {
            prop_assert!(result.is_ok(), "{} = {} refused: {:?}", row.name, value, result);
            prop_assert_eq!(params.get(row.name).unwrap(), value);
        } else {
            refused(result, row.name, &params, &start, &format!("set {} = {value}", row.name))?;
        }
        let mut from_json = start.clone();
        let result = from_json.set_json(row.name, &as_json(value));
        prop_assert_eq!(result.is_ok(), expected, "set_json {} = {}: {:?}", row.name, value, result);
        prop_assert_eq!(&from_json, &params);
        // validate on parameters whose field was written around every check (JSON holds
        // finite numbers only; set refuses the others before any bound).
        if !matches!(value, ParamValue::Number(x) if !x.is_finite()) {
            let unchecked = with_field(&start, row.name, as_json(value));
            let result = unchecked.validate();
            if expected {
                prop_assert!(result.is_ok(), "validate {} = {}: {:?}", row.name, value, result);
            } else {
                let what = format!("validate {} = {value}", row.name);
                refused(result, row.name, &unchecked, &unchecked, &what)?;
            }
        }
        // A whole number is the same value to a real row and, below 9e15, to an integer row.
        if let ParamValue::Integer(n) = value {
            if n < 9_000_000_000_000_000 {
                let mut as_number = start.clone();
                let result = as_number.set(row.name, n as f64);
                prop_assert_eq!(result.is_ok(), expected, "{} = {} as a float", row.name, n);
                prop_assert_eq!(&as_number, &params);
            }
        }
    }

    /// Each kind refuses what another kind takes: a real row any text, an integer row
    /// text and numbers that are not whole and non-negative (and floats in a file), a
    /// choice row numbers and words it does not spell; every row refuses non-finite
    /// numbers and JSON that is not a number or a string. A refusal changes nothing.
    #[test]
    fn each_kind_refuses_the_other_kinds_values(
        row in rows(|_| true),
        start in start(),
        text in "\\PC{0,12}",
        x in prop_oneof![any::<f64>(), (-1e6..1e6f64), Just(f64::NAN), Just(f64::INFINITY), Just(f64::NEG_INFINITY)],
        n in any::<u64>(),
    ) {
        let mut wrong: Vec<ParamValue> = Vec::new();
        let mut wrong_json: Vec<Value> = vec![json!(null), json!(true), json!([1]), json!({"x": 1})];
        if !x.is_finite() {
            wrong.push(ParamValue::Number(x));
        }
        match row.domain {
            Domain::Real { .. } => {
                wrong.push(ParamValue::Text(&text));
                wrong_json.push(json!(text));
            }
            Domain::Integer { .. } => {
                wrong.push(ParamValue::Text(&text));
                wrong_json.push(json!(text));
                if x.fract() != 0.0 || x < 0.0 {
                    wrong.push(ParamValue::Number(x));
                }
                wrong_json.push(json!(-1 - (n >> 1) as i64));
                if x.is_finite() {
                    wrong_json.push(json!(x.trunc().abs() + 0.5));
                    wrong_json.push(serde_json::Number::from_f64(x.trunc().abs()).unwrap().into());
                }
            }
            Domain::Choice { .. } => {
                wrong.push(ParamValue::Integer(n));
                wrong.push(ParamValue::Number(x));
                wrong_json.push(json!(n));
                if !row.choices().contains(&text.as_str()) {
                    wrong.push(ParamValue::Text(&text));
                    wrong_json.push(json!(text));
                }
                for spelling in row.choices() {
                    let shouted = spelling.to_uppercase();
                    if shouted != spelling {
                        let mut params = start.clone();
                        let result = params.set(row.name, shouted.as_str());
                        refused(result, row.name, &params, &start, &format!("{} = {shouted}", row.name))?;
                    }
                }
            }
        }
        for value in wrong {
            let mut params = start.clone();
            let result = params.set(row.name, value);
            refused(result, row.name, &params, &start, &format!("set {} = {value}", row.name))?;
        }
        for value in wrong_json {
            let mut params = start.clone();
            let result = params.set_json(row.name, &value);
            refused(result, row.name, &params, &start, &format!("set_json {} = {value}", row.name))?;
        }
    }

    /// A name not in the table is refused by get and set, naming it, and changes nothing.
    #[test]
    fn a_name_outside_the_table_is_refused(name in "[a-zA-Z_ ]{0,20}", start in start()) {
        prop_assume!(!PARAMETER_NAMES.contains(&name.as_str()));
        let error = start.get(&name).unwrap_err();
        prop_assert_eq!(error.kind(), ErrorKind::InvalidArgument);
        prop_assert!(error.message().contains(&format!("unknown parameter '{name}'")), "{}", error);
        let mut params = start.clone();
        let result = params.set(&name, 0.5);
        prop_assert!(result.is_err());
        prop_assert_eq!(params, start);
    }
}

//! The fuzz targets' bodies on generated inputs, on stable: random bytes, valid
//! documents mutated, and models stepped with observations that include ±inf, NaN,
//! huge and subnormal values. Every body panics on a broken promise, so each case
//! passes only when the library answered with a result or a clean error.

use btr_fuzz::{MotorSpec, Num, ParamsSpec, Reading, SampleSpec, SensorSpec, StepInput, StepSpec};
use proptest::prelude::*;
use std::path::Path;

fn config() -> ProptestConfig {
    ProptestConfig {
        cases: 256,
        failure_persistence: None,
        ..ProptestConfig::default()
    }
}

fn seeds(target: &str) -> Vec<Vec<u8>> {
    let dir = Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("corpus")
        .join(target);
    let mut files: Vec<_> = std::fs::read_dir(dir)
        .unwrap()
        .map(|e| e.unwrap().path())
        .collect();
    files.sort();
    files.iter().map(|p| std::fs::read(p).unwrap()).collect()
}

/// Pieces that make documents interesting when spliced in.
const JSON_PIECES: &[&str] = &[
    "null",
    "1e400",
    "-1e400",
    "1e-400",
    "-0",
    "0",
    "3",
    "1.5",
    "18446744073709551616",
    "[]",
    "{}",
    "[[0.5, 0], [0.5, 1]]",
    "\"\"",
    "\"sensor\"",
    "\"motor\"",
    "{\"file\": \"run.csv\"}",
    "{\"file\": \"short.csv\"}",
    "\"oversampling\": 4",
    "\"threads\": 2",
    ",",
    ":",
    "]",
    "}",
    "\"\\u0000\"",
    "\"\u{1F916}\"",
    "true",
];

const CSV_PIECES: &[&str] = &[
    ",", "\n", "\r\n", "\"", "\"\"", "nan", "inf", "-inf", "1e400", "5e-324", "a", "b", "v", "0.5",
    "-0", " ", "\u{feff}", "x",
];

/// One edit of a byte string.
#[derive(Clone, Debug)]
enum Edit {
    Flip(usize, u8),
    Delete(usize, usize),
    Insert(usize, usize),
    Duplicate(usize, usize),
}

fn edits() -> impl Strategy<Value = Vec<Edit>> {
    let edit = prop_oneof![
        (any::<usize>(), any::<u8>()).prop_map(|(i, b)| Edit::Flip(i, b)),
        (any::<usize>(), 1..16usize).prop_map(|(i, n)| Edit::Delete(i, n)),
        (any::<usize>(), any::<usize>()).prop_map(|(i, p)| Edit::Insert(i, p)),
        (any::<usize>(), 1..64usize).prop_map(|(i, n)| Edit::Duplicate(i, n)),
    ];
    prop::collection::vec(edit, 1..6)
}

fn mutate(mut data: Vec<u8>, edits: &[Edit], pieces: &[&str]) -> Vec<u8> {
    for edit in edits {
        let len = data.len().max(1);
        match *edit {
            Edit::Flip(i, b) => {
                if !data.is_empty() {
                    data[i % len] = b;
                }
            }
            Edit::Delete(i, n) => {
                let start = (i % len).min(data.len());
                let end = (start + n).min(data.len());
                data.drain(start..end);
            }
            Edit::Insert(i, p) => {
                let at = (i % len).min(data.len());
                let piece = pieces[p % pieces.len()].as_bytes();
                data.splice(at..at, piece.iter().copied());
            }
            Edit::Duplicate(i, n) => {
                let start = (i % len).min(data.len());
                let end = (start + n).min(data.len());
                let copy = data[start..end].to_vec();
                data.splice(end..end, copy);
            }
        }
    }
    data
}

/// Any f64 with the special values well represented.
fn special_f64() -> impl Strategy<Value = f64> {
    prop_oneof![
        Just(f64::NAN),
        Just(f64::INFINITY),
        Just(f64::NEG_INFINITY),
        Just(f64::MAX),
        Just(f64::MIN),
        Just(1e300),
        Just(-1e300),
        Just(f64::MIN_POSITIVE),
        Just(5e-324),
        Just(-0.0),
        any::<f64>(),
        -1e3..1e3f64,
    ]
}

fn num() -> impl Strategy<Value = Num> {
    prop_oneof![
        15 => any::<u16>().prop_map(Num::Unit),
        1 => special_f64().prop_map(Num::Raw),
    ]
}

fn reading() -> impl Strategy<Value = Reading> {
    prop_oneof![
        4 => any::<u16>().prop_map(Reading::Unit),
        3 => special_f64().prop_map(Reading::Raw),
        1 => Just(Reading::Missing),
        1 => Just(Reading::AtMin),
        1 => Just(Reading::AtMax),
        1 => any::<bool>().prop_map(Reading::Far),
    ]
}

fn sensor() -> impl Strategy<Value = SensorSpec> {
    (num(), num(), num(), num()).prop_map(|(min, width, sigma, weight)| SensorSpec {
        min,
        width,
        sigma,
        weight,
    })
}

fn params() -> impl Strategy<Value = ParamsSpec> {
    (
        (num(), num(), num(), any::<u8>(), num(), any::<u8>()),
        (
            num(),
            num(),
            any::<bool>(),
            any::<bool>(),
            any::<bool>(),
            any::<u8>(),
        ),
    )
        .prop_map(
            |(
                (theta_tau, theta_i, alpha, oversampling, window_cut, end_steps),
                (end_probability, obs_epsilon, raw_units, cauchy, most_likely, threads),
            )| ParamsSpec {
                theta_tau,
                theta_i,
                alpha,
                oversampling,
                window_cut,
                end_steps,
                end_probability,
                obs_epsilon,
                raw_units,
                cauchy,
                most_likely,
                threads,
            },
        )
}

fn sample() -> impl Strategy<Value = SampleSpec> {
    (prop::array::uniform4(num()), prop::array::uniform3(num()))
        .prop_map(|(sensors, motors)| SampleSpec { sensors, motors })
}

fn step_spec() -> impl Strategy<Value = StepSpec> {
    prop_oneof![
        12 => prop::array::uniform4(reading()).prop_map(StepSpec::Step),
        3 => prop::array::uniform4(reading()).prop_map(StepSpec::Staged),
        1 => Just(StepSpec::Reset),
    ]
}

fn step_input() -> impl Strategy<Value = StepInput> {
    (
        prop::collection::vec(sensor(), 1..5),
        prop::collection::vec(
            (num(), num()).prop_map(|(min, width)| MotorSpec { min, width }),
            1..4,
        ),
        params(),
        prop::collection::vec(prop::collection::vec(sample(), 0..30), 0..5),
        prop::collection::vec(step_spec(), 0..64),
    )
        .prop_map(|(sensors, motors, params, demos, steps)| StepInput {
            sensors,
            motors,
            params,
            demos,
            steps,
        })
}

proptest! {
    #![proptest_config(config())]

    #[test]
    fn random_bytes_as_a_demo_set(data in prop::collection::vec(any::<u8>(), 0..512)) {
        btr_fuzz::demo_set_json(&data);
    }

    #[test]
    fn mutated_demo_sets(seed in any::<prop::sample::Index>(), edits in edits()) {
        let seeds = seeds("demo_set_json");
        let data = mutate(seed.get(&seeds).clone(), &edits, JSON_PIECES);
        btr_fuzz::demo_set_json(&data);
    }

    #[test]
    fn random_bytes_as_csv(data in prop::collection::vec(any::<u8>(), 0..256)) {
        btr_fuzz::demo_csv(&data);
    }

    #[test]
    fn mutated_csv(seed in any::<prop::sample::Index>(), edits in edits()) {
        let seeds = seeds("demo_csv");
        let data = mutate(seed.get(&seeds).clone(), &edits, CSV_PIECES);
        btr_fuzz::demo_csv(&data);
    }

    #[test]
    fn random_bytes_as_steps(data in prop::collection::vec(any::<u8>(), 0..2048)) {
        btr_fuzz::step_bytes(&data);
    }

    #[test]
    fn models_stepped_with_any_observation(input in step_input()) {
        btr_fuzz::step(&input);
    }

    #[test]
    fn random_bytes_as_parameter_changes(data in prop::collection::vec(any::<u8>(), 0..256)) {
        btr_fuzz::set_param_replay_bytes(&data);
    }

    #[test]
    fn parameters_changed_then_a_replay(input in param_input()) {
        btr_fuzz::set_param_then_replay(&input);
    }
}

/// Parameter changes that reach the caps: oversampling and theta_tau large, or any value.
fn param_input() -> impl Strategy<Value = btr_fuzz::ParamInput> {
    let change = (
        any::<u8>(),
        any::<u8>(),
        prop_oneof![special_f64(), (1.0..2e6f64), Just(1e5), Just(3000.0),],
    )
        .prop_map(|(name, shape, raw)| btr_fuzz::ParamChange { name, shape, raw });
    let oversampling = (1.0..1e6f64).prop_map(|raw| btr_fuzz::ParamChange {
        name: btr_fuzz::param_change_name("oversampling"),
        shape: 0,
        raw: raw.floor(),
    });
    (
        any::<u16>(),
        any::<u8>(),
        prop::collection::vec(prop_oneof![change, oversampling], 0..6),
    )
        .prop_map(|(samples, demos, changes)| btr_fuzz::ParamInput {
            samples,
            demos,
            changes,
        })
}

//! The caps hold on every path as through the loaders: a model made in code
//! (`Model::with_limits`, `Model::add_demo`, `Model::add_demo_row_major`) accepts a
//! demo set exactly when the loader accepts it under the same limits, both refuse the
//! same demonstration, and each names a cap (`max_channels`, `max_demos`,
//! `max_samples_per_demo`, `max_total_samples`, `max_model_bytes`) that demonstration
//! really passes (the loader meets the caps as the values stream in, so where a
//! demonstration passes two, it may name the other); generated shapes around each cap.
//! A refused demonstration leaves the model as it was.

use btr::model::load_str_with_limits;
use btr::{Channel, Demonstration, Limits, Model, Params};
use proptest::prelude::*;
use serde_json::json;
use std::path::Path;

const CAPS: [&str; 5] = [
    "max_channels",
    "max_demos",
    "max_samples_per_demo",
    "max_total_samples",
    "max_model_bytes",
];

/// The cap an error names, if any.
fn cap_of(error: &btr::Error) -> Option<&'static str> {
    CAPS.iter()
        .copied()
        .find(|cap| error.message().contains(&format!("{cap} =")))
}

fn channels(sensors: usize) -> Vec<Channel> {
    let mut list: Vec<Channel> = (0..sensors)
        .map(|k| Channel::sensor(&format!("s{k}"), 0.0, 1.0, 0.1))
        .collect();
    list.push(Channel::motor("v", -1.0, 1.0));
    list
}

fn rows(samples: usize, width: usize, offset: f64) -> Vec<Vec<f64>> {
    (0..samples)
        .map(|t| vec![(offset + t as f64 * 0.01) % 1.0; width])
        .collect()
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(200))]

    #[test]
    fn a_model_in_code_takes_exactly_what_the_loader_takes(
        max_channels in 1usize..6,
        max_demos in 1usize..5,
        max_samples_per_demo in 2usize..12,
        max_total_samples in 2usize..30,
        sensors in 1usize..6,
        lengths in proptest::collection::vec(2usize..14, 0..6),
        row_major in any::<bool>(),
        max_model_bytes in prop_oneof![Just(u64::MAX), 100u64..2_500],
    ) {
        let limits = Limits {
            max_channels,
            max_demos,
            max_samples_per_demo,
            max_total_samples,
            max_model_bytes,
            ..Limits::default()
        };
        let demos: Vec<serde_json::Value> = lengths
            .iter()
            .enumerate()
            .map(|(i, &len)| {
                json!({"sensors": rows(len, sensors, i as f64 * 0.1), "motors": rows(len, 1, 0.5)})
            })
            .collect();
        let document = json!({"channels": channels(sensors).iter().map(|c| match c.kind {
            btr::ChannelKind::Sensor => json!({"name": c.name, "kind": "sensor", "min": 0, "max": 1, "sigma": 0.1}),
            btr::ChannelKind::Motor => json!({"name": c.name, "kind": "motor", "min": -1, "max": 1}),
        }).collect::<Vec<_>>(), "demos": demos});
        let loaded = load_str_with_limits(&document.to_string(), None, Path::new("."), &limits);
        // the same set in code
        let mut refused_at = None;
        let in_code = (|| {
            let mut model = Model::with_limits(channels(sensors), Params::default(), limits)?;
            for (i, &len) in lengths.iter().enumerate() {
                refused_at = Some(i);
                let (s, m) = (rows(len, sensors, i as f64 * 0.1), rows(len, 1, 0.5));
                let before = model.demo_count();
                let added = if row_major {
                    model.add_demo_row_major(&s.concat(), &m.concat(), len)
                } else {
                    model.add_demo(Demonstration::new(s, m))
                };
                if let Err(error) = added {
                    assert_eq!(model.demo_count(), before, "a refusal changed the model");
                    return Err(error);
                }
            }
            Ok(model)
        })();
        match (&loaded, &in_code) {
            (Ok(a), Ok(b)) => {
                prop_assert_eq!(a.demo_lengths(), b.demo_lengths());
                prop_assert_eq!(a.limits(), b.limits());
            }
            (Err(a), Err(b)) => {
                // What the set really passes: its channels, or demonstration j's caps.
                let names: u64 = channels(sensors).iter().map(|c| c.name.len() as u64).sum();
                let passed: Vec<&str> = if sensors + 1 > max_channels {
                    vec!["max_channels"]
                } else {
                    let j = refused_at.expect("a demonstration was refused");
                    let total: usize = lengths[..=j].iter().sum();
                    let bytes: u64 = names
                        + lengths[..=j]
                            .iter()
                            .map(|&len| Limits::demo_bytes(len, sensors + 1, 0))
                            .sum::<u64>();
                    prop_assert!(
                        a.message().contains(&format!("demos[{j}]")),
                        "the loader refuses demonstration {}: {}", j, a
                    );
                    [
                        (j + 1 > max_demos, "max_demos"),
                        (lengths[j] > max_samples_per_demo, "max_samples_per_demo"),
                        (total > max_total_samples, "max_total_samples"),
                        (bytes > max_model_bytes, "max_model_bytes"),
                    ]
                    .into_iter()
                    .filter_map(|(over, cap)| over.then_some(cap))
                    .collect()
                };
                for error in [a, b] {
                    let cap = cap_of(error);
                    prop_assert!(
                        cap.is_some_and(|cap| passed.contains(&cap)),
                        "{} names {:?}, the set passes {:?} (loader: {} / in code: {})",
                        error, cap, passed, a, b
                    );
                }
                prop_assert_eq!(b.kind(), btr::ErrorKind::InvalidArgument);
            }
            _ => prop_assert!(false, "loader {:?}, in code {:?}", loaded.err(), in_code.err()),
        }
    }
}

#[test]
fn the_default_caps_hold_in_code() {
    let d = Limits::default();
    assert!(Model::new(channels(d.max_channels - 1), Params::default()).is_ok());
    let error = Model::new(channels(d.max_channels), Params::default()).unwrap_err();
    assert_eq!(cap_of(&error), Some("max_channels"), "{error}");
    let mut model = Model::new(channels(1), Params::default()).unwrap();
    let long = |len| Demonstration::new(rows(len, 1, 0.0), rows(len, 1, 0.0));
    let error = model
        .add_demo(long(d.max_samples_per_demo + 1))
        .unwrap_err();
    assert_eq!(cap_of(&error), Some("max_samples_per_demo"), "{error}");
    assert_eq!(model.demo_count(), 0);
    model.add_demo(long(d.max_samples_per_demo)).unwrap();
}

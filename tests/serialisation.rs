//! Serialisation: a model written to JSON and read back replays identically; the mean
//! command stays within the recorded range.

mod common;

use btr::{Channel, CommandMode, Demonstration, Model, Normalization, ObservationModel, Params};
use common::fixtures::three_demo_model;
use common::snapshot;

/// Models covering every parameter, a weighted sensor and clamped values.
fn round_trip_models() -> Vec<Model> {
    let params = [
        Params::default(),
        Params {
            theta_tau: 0.45,
            theta_i: 0.02,
            alpha: 0.0,
            oversampling: 2,
            window_cut: 0.03,
            end_steps: 3,
            end_probability: 0.6,
            obs_epsilon: 0.0,
            normalization: Normalization::None,
            observation_model: ObservationModel::Cauchy,
            command_mode: CommandMode::MostLikely,
            threads: 2,
            lost_threshold: Some(4.5),
            lost_window: 7,
            lost_hysteresis: 0.5,
            lost_level: 0.02,
            lost_margin: 0.75,
        },
    ];
    params
        .into_iter()
        .map(|params| {
            let base = three_demo_model(params);
            let channels: Vec<Channel> = base
                .channels()
                .iter()
                .map(|c| match c.name.as_str() {
                    "bearing" => c.clone().with_weight(0.5),
                    _ => c.clone(),
                })
                .collect();
            let mut model = Model::new(channels, base.params().clone()).unwrap();
            for i in 0..base.demo_count() {
                model.add_demo(base.demonstration(i).unwrap()).unwrap();
            }
            model
                .add_demo(Demonstration::new(
                    vec![vec![9.0, -5.0], vec![-1.0, 5.0], vec![2.0, 0.0]],
                    vec![vec![3.0, -3.0], vec![0.0, 0.0], vec![-3.0, 3.0]],
                ))
                .unwrap();
            model
        })
        .collect()
}

fn round_trip_observation(t: usize) -> [f64; 2] {
    [
        3.6 - 0.22 * t as f64,
        if t % 5 == 4 { f64::NAN } else { 0.3 },
    ]
}

#[test]
fn json_round_trip_replays_identically() {
    for model in round_trip_models() {
        let text = model.to_json_string();
        let back = Model::from_json(&text).unwrap();
        assert_eq!(back.channels(), model.channels());
        assert_eq!(back.params(), model.params());
        assert_eq!(
            back.demonstration(3).unwrap().sensors[0],
            [4.0, -1.0],
            "clamped"
        );
        for i in 0..model.demo_count() {
            assert_eq!(back.demonstration(i), model.demonstration(i), "demo {i}");
        }
        let (mut a, mut b) = (model.replay().unwrap(), back.replay().unwrap());
        for t in 0..14 {
            let obs = round_trip_observation(t);
            assert_eq!(a.step(&obs).unwrap(), b.step(&obs).unwrap(), "step {t}");
        }
        assert_eq!(snapshot(&a), snapshot(&b));
        assert_eq!(
            back.to_json_string(),
            text,
            "a second trip gives the same text"
        );
    }
}

#[test]
fn mean_command_never_leaves_the_recorded_range() {
    // Every recorded speed is the channel maximum: U = Σ p · 1 must not exceed 1.
    let channels = vec![
        Channel::sensor("a", 0.0, 1.0, 0.05),
        Channel::sensor("b", 0.0, 1.0, 0.3),
        Channel::motor("speed", -1.0, 1.0),
    ];
    let mut model = Model::new(channels, Params::default()).unwrap();
    for k in 0..5 {
        let sensors = (0..9)
            .map(|t| vec![((t + k) as f64 * 0.37) % 1.0, (k as f64 * 0.21) % 1.0])
            .collect();
        model
            .add_demo(Demonstration::new(sensors, vec![vec![1.0]; 9]))
            .unwrap();
    }
    let mut replay = model.replay().unwrap();
    for t in 0..30 {
        let step = replay.step(&[(t as f64 * 0.61) % 1.0, 0.4]).unwrap();
        assert!(
            step.command[0] <= 1.0,
            "step {t}: {:e}",
            step.command[0] - 1.0
        );
    }
}

/// A demo-set file read by the loader: `"lost_threshold": null` is no calibration, a
/// number is the threshold, anything else is refused naming the parameter; a sensor's
/// `group` is kept, a motor's refused.
#[test]
fn the_loader_reads_an_optional_threshold_and_a_sensor_group() {
    let dir = tempfile::tempdir().unwrap();
    let load = |params: serde_json::Value, motor_group: bool| {
        let mut motor = serde_json::json!({"name": "v", "kind": "motor", "min": 0, "max": 1});
        if motor_group {
            motor["group"] = serde_json::json!("wheels");
        }
        let set = serde_json::json!({
            "channels": [
                {"name": "a", "kind": "sensor", "min": 0, "max": 1, "sigma": 0.1, "group": "front"},
                {"name": "b", "kind": "sensor", "min": 0, "max": 1, "sigma": 0.1, "group": "front"},
                motor
            ],
            "params": params,
            "demos": [{"sensors": [[0.1, 0.2], [0.3, 0.4]], "motors": [[0.5], [0.6]]}]
        });
        let path = dir.path().join("set.json");
        std::fs::write(&path, set.to_string()).unwrap();
        Model::from_file(&path)
    };
    let model = load(serde_json::json!({"lost_threshold": null}), false).unwrap();
    assert_eq!(model.params().lost_threshold, None);
    let groups: Vec<Option<&str>> = model
        .sensor_channels()
        .iter()
        .map(|c| c.group.as_deref())
        .collect();
    assert_eq!(groups, vec![Some("front"), Some("front")]);
    let model = load(serde_json::json!({"lost_threshold": 2.5}), false).unwrap();
    assert_eq!(model.params().lost_threshold, Some(2.5));
    for bad in [
        serde_json::json!(true),
        serde_json::json!("high"),
        serde_json::json!([1]),
    ] {
        let e = load(serde_json::json!({ "lost_threshold": bad }), false).unwrap_err();
        assert!(e.to_string().contains("lost_threshold"), "{e}");
    }
    let e = load(serde_json::json!({"lost_window": null}), false).unwrap_err();
    assert!(e.to_string().contains("lost_window"), "{e}");
    let e = load(serde_json::json!({}), true).unwrap_err();
    assert!(e.to_string().contains("no group"), "{e}");
}

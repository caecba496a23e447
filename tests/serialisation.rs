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

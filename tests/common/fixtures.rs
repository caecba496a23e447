//! The model of the stage tests (window, observation, jumps, end test, replay API,
//! serialisation) and their helpers.

use btr::{Channel, Demonstration, Model, Params};

/// Two sensors, two motors, three demonstrations of different lengths.
pub fn three_demo_model(params: Params) -> Model {
    let channels = vec![
        Channel::sensor("range", 0.0, 4.0, 0.2),
        Channel::motor("speed", -1.0, 1.0),
        Channel::sensor("bearing", -1.0, 1.0, 0.1),
        Channel::motor("turn", -2.0, 2.0),
    ];
    let mut model = Model::new(channels, params).unwrap();
    for (i, length) in [12usize, 8, 15].into_iter().enumerate() {
        let phase = i as f64;
        let sensors = (0..length)
            .map(|t| {
                let x = t as f64;
                vec![
                    3.5 - 0.2 * x - 0.3 * phase,
                    (0.4 * x + 1.7 * phase).sin() * 0.9,
                ]
            })
            .collect();
        let motors = (0..length)
            .map(|t| {
                let x = t as f64;
                vec![0.8 - 0.05 * x - 0.2 * phase, (0.3 * x + phase).cos() * 1.5]
            })
            .collect();
        model
            .add_demo(Demonstration::new(sensors, motors).with_name(&format!("d{i}")))
            .unwrap();
    }
    model
}

/// The recorded sensor row of demonstration `i` at sample `t`.
pub fn recorded(model: &Model, i: usize, t: usize) -> Vec<f64> {
    model.demonstration(i).unwrap().sensors[t].clone()
}

/// |a − b| within `rel` of the larger magnitude.
pub fn close(a: f64, b: f64, rel: f64) -> bool {
    (a - b).abs() <= rel * a.abs().max(b.abs()) + 1e-300
}

//! SPEC §7, the end test: the mass of the last `end_steps` samples and the end
//! probability, through the public API.

mod common;

use btr::{Channel, Demonstration, Model, Params};
use common::fixtures::{close, recorded, three_demo_model};

#[test]
fn end_test_counts_the_last_end_steps_samples() {
    let params = Params {
        end_steps: 4,
        oversampling: 2,
        ..Params::default()
    };
    let model = three_demo_model(params);
    let mut replay = model.replay().unwrap();
    for t in 0..7 {
        let obs = recorded(&model, 0, t);
        let mut stages = replay.clone();
        let step = replay.step(&obs).unwrap();
        stages.observe(&obs).unwrap();
        let want: f64 = (0..3)
            .map(|i| {
                let cells = stages.cells(i).unwrap();
                cells[cells.len() - 4 * 2..].iter().sum::<f64>()
            })
            .sum();
        assert!(
            close(step.p_end, want, 1e-14),
            "step {t}: {} vs {want}",
            step.p_end
        );
        assert_eq!(step.finished, step.p_end > 0.9);
        assert!(close(stages.end_test().p_end, step.p_end, 1e-14));
    }
}

#[test]
fn end_steps_longer_than_a_demonstration_counts_all_of_it() {
    // end_steps = 10 > 8 samples of demo 1: all its mass is "at the end" from the start.
    let model = three_demo_model(Params {
        end_steps: 10,
        ..Params::default()
    });
    let replay = model.replay().unwrap();
    let status = replay.end_test();
    let want = 1.0 / 3.0; // only demo 1's cell 0 is within its last 10 samples
    assert!(
        close(status.p_end, want, 1e-15),
        "{} vs {want}",
        status.p_end
    );
    // Every demonstration shorter than end_steps: p_end is 1 and the replay is finished.
    let mut replay = three_demo_model(Params {
        end_steps: 20,
        ..Params::default()
    })
    .replay()
    .unwrap();
    let step = replay.step(&[3.0, 0.0]).unwrap();
    assert!((step.p_end - 1.0).abs() < 1e-15);
    assert!(step.finished);
}

#[test]
fn end_probability_one_never_finishes() {
    // SPEC §8 allows C_fp = 1, and finished = p_end > C_fp: p_end is a probability, so
    // such a replay is never finished, even with all the mass at the end.
    let channels = vec![
        Channel::sensor("a", 0.0, 1.0, 0.1),
        Channel::motor("v", 0.0, 1.0),
    ];
    let params = Params {
        end_steps: 50,
        end_probability: 1.0,
        theta_i: 0.3,
        ..Params::default()
    };
    let mut model = Model::new(channels, params).unwrap();
    for k in 0..7 {
        let sensors = (0..5)
            .map(|t| vec![(t as f64 * 0.1 * k as f64 + 0.1) % 1.0])
            .collect();
        model
            .add_demo(Demonstration::new(sensors, vec![vec![0.1]; 5]))
            .unwrap();
    }
    let mut replay = model.replay().unwrap();
    for t in 0..40 {
        let step = replay.step(&[(t as f64 * 0.37) % 1.0]).unwrap();
        assert!(step.p_end <= 1.0, "step {t}: p_end = {:e}", step.p_end);
        assert!(
            !step.finished,
            "step {t}: finished with p_end = {:e}",
            step.p_end
        );
    }
}

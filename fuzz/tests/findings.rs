//! What fuzzing and the soak found outside the loaders, as tests of the behaviour the
//! SPEC and docs/failure-modes.md promise. The ignored one fails today; run it with
//! `cargo test --manifest-path fuzz/Cargo.toml --no-default-features -- --ignored`.

use btr::{Channel, Demonstration, Model, Params};

/// Counts the allocations of each thread (for the last finding).
use btr_testkit::alloc_count;

#[global_allocator]
static ALLOCATOR: alloc_count::CountingAllocator = alloc_count::CountingAllocator;

/// 80 sharp sensors (a lidar's beams, σ = 0.5 % of the range), default parameters,
/// the robot exactly on demonstration A: B's mass falls to about 1e-320 (subnormal),
/// and jump_B = (T·mass)_B / mass_B overflowed in plain arithmetic: every later step
/// failed as degenerate, the replay stuck and the robot sending zero commands for good.
#[test]
fn many_sharp_sensors_do_not_stall_the_replay() {
    let beams = 80;
    let mut channels: Vec<Channel> = (0..beams)
        .map(|k| Channel::sensor(&format!("beam{k}"), 0.0, 1.0, 0.005))
        .collect();
    channels.push(Channel::motor("v", -1.0, 1.0));
    let mut model = Model::new(channels, Params::default()).unwrap();
    for (x, v) in [(0.2, 1.0), (0.8, -1.0)] {
        model
            .add_demo(Demonstration::new(
                vec![vec![x; beams]; 20],
                vec![vec![v]; 20],
            ))
            .unwrap();
    }
    let mut replay = model.replay().unwrap();
    for t in 0..10 {
        let step = replay.step(&vec![0.2; beams]);
        assert!(step.is_ok(), "step {t}: {}", step.unwrap_err());
    }
}

/// A sharp Cauchy sensor (σ = 0.1 % of the range) of weight 80 (valid: SPEC §2 asks
/// weight ≥ 0): its weighted factors span more decades than `f64` has, and a
/// successful step returned a posterior that summed to 1.1e15, where SPEC §7 asks for
/// a degenerate error or a normalised state.
#[test]
fn a_heavy_weight_keeps_the_posterior_normalised() {
    let channels = vec![
        Channel::sensor("x", 0.0, 1.0, 0.001).with_weight(80.0),
        Channel::motor("v", -1.0, 1.0),
    ];
    let params = Params {
        observation_model: btr::ObservationModel::Cauchy,
        ..Params::default()
    };
    let mut model = Model::new(channels, params).unwrap();
    for sensors in [
        vec![0.13, 0.56, 0.59, 0.19, 0.06],
        vec![0.27, 0.95, 0.62, 0.3, 0.09, 0.28],
    ] {
        let n = sensors.len();
        let rows = sensors.into_iter().map(|x| vec![x]).collect();
        model
            .add_demo(Demonstration::new(rows, vec![vec![0.0]; n]))
            .unwrap();
    }
    let mut replay = model.replay().unwrap();
    for z in [0.71, 0.08] {
        if replay.step(&[z]).is_ok() {
            let p = replay.trajectory_probabilities();
            let sum: f64 = p.iter().sum();
            assert!((sum - 1.0).abs() < 1e-12, "after {z}: p = {p:?}");
        }
    }
}

/// The real-time promise (`btr_replay_step` allocates nothing) with worker threads
/// (`threads` = 2). (A general-purpose pool whose job queue allocated a block every
/// 63 jobs made one step in 32 allocate; the replay's own workers hand passes over
/// without allocating.)
#[test]
fn stepping_with_a_worker_pool_allocates_nothing() {
    let params = Params {
        threads: 2,
        ..Params::default()
    };
    let model = btr_testkit::synthetic::model(4, 1000, 3, params, 1).unwrap();
    let observations = btr_testkit::synthetic::observations(1000, 3, 1);
    let mut replay = model.replay().unwrap();
    let mut command = vec![0.0; replay.motor_count()];
    replay.step_into(&observations[0], &mut command).unwrap();
    let before = alloc_count::this_thread();
    for observation in observations.iter().cycle().take(2000) {
        replay.step_into(observation, &mut command).unwrap();
    }
    let allocations = alloc_count::this_thread() - before;
    assert_eq!(allocations, 0, "{allocations} allocations in 2000 steps");
}

/// Two demonstrations that differ only in one sample, 0.30000000000000004 instead of
/// 0.3 (one unit in the last place, as float arithmetic in a recorder easily makes):
/// the SPEC §6 segment density (erf(b) − erf(a)) / (4 (b − a)) over that 5.6e-17-long
/// segment cancels to noise (the degenerate-segment rule applies only below 1e-150),
/// and after three steps the posterior favours one demonstration by 1 %, where the
/// two are the same to 1e-16.
#[test]
#[ignore = "SPEC §6: the erf difference over a segment much shorter than σ cancels (src/observation.rs)"]
fn a_sample_one_unit_in_the_last_place_away_does_not_tilt_the_posterior() {
    let channels = vec![
        Channel::sensor("x", 0.0, 1.0, 0.1),
        Channel::motor("v", -1.0, 1.0),
    ];
    let params = Params {
        oversampling: 1,
        ..Params::default()
    };
    let mut model = Model::new(channels, params).unwrap();
    for (second, v) in [(0.30000000000000004, 1.0), (0.3, -1.0)] {
        let sensors = [0.1, 0.3, second, 0.5].iter().map(|&x| vec![x]).collect();
        model
            .add_demo(Demonstration::new(sensors, vec![vec![v]; 4]))
            .unwrap();
    }
    let mut replay = model.replay().unwrap();
    for z in [0.1, 0.3, 0.31] {
        replay.step(&[z]).unwrap();
    }
    let p = replay.trajectory_probabilities();
    assert!((p[0] - 0.5).abs() < 1e-9, "p = {p:?}");
}

//! Numerical robustness: products of many tiny likelihoods, degenerate steps, and
//! observations the tracker must refuse without changing its state.

mod common;

use btr::observation::{Scaled, SensorModel};
use btr::{Channel, Demonstration, ErrorKind, Model, Normalization, ObservationModel, Params};
use common::{snapshot, total_mass};

const SENSORS: usize = 60;
const HALF: usize = SENSORS / 2;
const SIGMA: f64 = 0.1;
const SAMPLES: usize = 30;

/// Sensors 0..30 tell the two demonstrations apart; sensors 30..60 are recorded alike in
/// both (`far(k, t)`). Demonstration 0 turns left (+1), demonstration 1 right (−1).
fn sixty_sensor_model(model: ObservationModel, far: impl Fn(usize, usize) -> f64) -> Model {
    let mut channels: Vec<Channel> = (0..SENSORS)
        .map(|k| Channel::sensor(&format!("s{k}"), -10.0, 10.0, SIGMA))
        .collect();
    channels.push(Channel::motor("turn", -1.0, 1.0));
    let params = Params {
        alpha: 0.0,
        obs_epsilon: 0.0,
        observation_model: model,
        ..Params::default()
    };
    let mut m = Model::new(channels, params).unwrap();
    for (demo, turn) in [(0, 1.0), (1, -1.0)] {
        let sensors = (0..SAMPLES)
            .map(|t| {
                (0..SENSORS)
                    .map(|k| {
                        if k < HALF {
                            near(demo, k, t)
                        } else {
                            far(k, t)
                        }
                    })
                    .collect()
            })
            .collect();
        m.add_demo(Demonstration::new(sensors, vec![vec![turn]; SAMPLES]))
            .unwrap();
    }
    m
}

/// The informative half: two unrelated patterns within [−0.8, 0.8].
fn near(demo: usize, k: usize, t: usize) -> f64 {
    let (k, t) = (k as f64, t as f64);
    match demo {
        0 => 0.8 * (0.25 * t + k).sin(),
        _ => 0.8 * (0.31 * t + 2.0 * k).cos(),
    }
}

fn varying_far(k: usize, t: usize) -> f64 {
    0.5 * (0.2 * t as f64 + 0.7 * k as f64).sin()
}

fn check_posterior(replay: &btr::Replay, what: &str) {
    let p = replay.trajectory_probabilities();
    assert!(
        p.iter().all(|v| v.is_finite() && *v >= 0.0),
        "{what}: {p:?}"
    );
    assert!((p.iter().sum::<f64>() - 1.0).abs() < 1e-12, "{what}: {p:?}");
    let mass = total_mass(replay);
    assert!((mass - 1.0).abs() < 1e-12, "{what}: cells sum to {mass}");
    for i in 0..replay.demo_count() {
        assert!(
            replay.cells(i).unwrap().iter().all(|v| v.is_finite()),
            "{what}"
        );
    }
}

#[test]
fn half_the_sensors_fifty_sigma_away_leave_the_matching_demonstration_winning() {
    // The authors' code multiplies raw likelihoods: 30 factors of e^−1250 underflow to 0 and
    // the posterior becomes NaN. Here the step succeeds and demonstration 0 wins.
    for model in [ObservationModel::Gaussian, ObservationModel::Cauchy] {
        let m = sixty_sensor_model(model, varying_far);
        let mut replay = m.replay().unwrap();
        for t in 0..SAMPLES {
            // Every far reading is 50σ above the largest recorded value (0.5).
            let obs: Vec<f64> = (0..SENSORS)
                .map(|k| {
                    if k < HALF {
                        near(0, k, t)
                    } else {
                        0.5 + 50.0 * SIGMA
                    }
                })
                .collect();
            let step = replay
                .step(&obs)
                .unwrap_or_else(|e| panic!("{model:?} step {t}: {e}"));
            let what = format!("{model:?} step {t}");
            check_posterior(&replay, &what);
            assert!(
                step.command[0].is_finite() && step.p_end.is_finite(),
                "{what}"
            );
            if t >= 2 {
                let p = replay.trajectory_probabilities();
                assert!(p[0] > 0.999, "{what}: {p:?}");
                assert!(step.command[0] > 0.99, "{what}: {:?}", step.command);
            }
        }
        assert!(replay.finished(), "{model:?}: the run reaches the end");
    }
}

#[test]
fn far_readings_recorded_alike_everywhere_carry_no_information() {
    // Far sensors recorded as a constant: their factor is the same tiny number for every
    // sample (e^−1250 each, far below f64), so the posterior must equal the one with those
    // readings missing.
    let one = SensorModel {
        model: ObservationModel::Gaussian,
        sigma: SIGMA,
        scale: 2.0 / 20.0,
        alpha: 0.0,
        epsilon: 0.0,
        range: 2.0,
        weight: 1.0,
    };
    let mut like = [Scaled::ONE; 2];
    one.apply(&[0.0, 0.0], 50.0 * SIGMA, &mut [0.0; 2], &mut like);
    assert!(
        like[0].mantissa > 0.0 && like[0].relative(0) == 0.0,
        "{like:?}"
    );

    for model in [ObservationModel::Gaussian, ObservationModel::Cauchy] {
        let m = sixty_sensor_model(model, |_, _| 0.0);
        let (mut far, mut missing) = (m.replay().unwrap(), m.replay().unwrap());
        for t in 0..SAMPLES {
            let reading = |k: usize, off: f64| if k < HALF { near(0, k, t) } else { off };
            let far_obs: Vec<f64> = (0..SENSORS)
                .map(|k| reading(k, if k % 2 == 0 { 5.0 } else { -5.0 }))
                .collect();
            let missing_obs: Vec<f64> = (0..SENSORS).map(|k| reading(k, f64::NAN)).collect();
            let a = far.step(&far_obs).unwrap();
            let b = missing.step(&missing_obs).unwrap();
            check_posterior(&far, &format!("{model:?} step {t}"));
            assert!(
                (a.command[0] - b.command[0]).abs() < 1e-12,
                "{model:?} step {t}"
            );
            assert!((a.p_end - b.p_end).abs() < 1e-12, "{model:?} step {t}");
            for i in 0..2 {
                let (x, y) = (far.cells(i).unwrap(), missing.cells(i).unwrap());
                for (c, (x, y)) in x.iter().zip(y).enumerate() {
                    assert!(
                        (x - y).abs() < 1e-12,
                        "{model:?} step {t} demo {i} cell {c}"
                    );
                }
            }
        }
        assert!(far.trajectory_probabilities()[0] > 0.999);
    }
}

#[test]
fn every_reading_an_outlier_still_gives_a_finite_posterior() {
    for model in [ObservationModel::Gaussian, ObservationModel::Cauchy] {
        let m = sixty_sensor_model(model, varying_far);
        let mut replay = m.replay().unwrap();
        for t in 0..SAMPLES {
            let obs: Vec<f64> = (0..SENSORS)
                .map(|k| if (k + t) % 2 == 0 { 9.0 } else { -9.5 })
                .collect();
            let step = replay.step(&obs).unwrap();
            check_posterior(&replay, &format!("{model:?} step {t}"));
            // Inside the recorded commands, up to rounding of the mix.
            assert!(step.command[0].abs() <= 1.0 + 1e-12, "{:?}", step.command);
        }
    }
}

#[test]
fn a_first_reading_that_matches_only_a_later_sample_is_not_degenerate() {
    // Only cell 0 has mass at the start. The reading is 100σ from sample 0 (e^−5000, far
    // below f64) and matches sample 2; the posterior is simply all on cell 0.
    let channels = vec![
        Channel::sensor("probe", 0.0, 1.0, 0.01),
        Channel::motor("v", -1.0, 1.0),
    ];
    let params = Params {
        alpha: 0.0,
        obs_epsilon: 0.0,
        ..Params::default()
    };
    let mut m = Model::new(channels, params).unwrap();
    m.add_demo(Demonstration::new(
        vec![vec![0.0], vec![0.5], vec![1.0]],
        vec![vec![-1.0], vec![0.0], vec![1.0]],
    ))
    .unwrap();
    let mut replay = m.replay().unwrap();
    let step = replay.step(&[1.0]).unwrap();
    assert_eq!(step.command, [-1.0]);
    check_posterior(&replay, "after the step");
}

/// One sharp probe (σ = 1 % of its range), α = ε = 0, raw units: two demonstrations
/// of `samples` constant readings x, each with its constant command v.
fn probe_model(theta_i: f64, samples: usize, demos: [(f64, f64); 2]) -> Model {
    let channels = vec![
        Channel::sensor("probe", 0.0, 1.0, 0.01),
        Channel::motor("v", -1.0, 1.0),
    ];
    let params = Params {
        alpha: 0.0,
        obs_epsilon: 0.0,
        theta_i,
        normalization: Normalization::None,
        ..Params::default()
    };
    let mut m = Model::new(channels, params).unwrap();
    for (x, v) in demos {
        let demo = Demonstration::new(vec![vec![x]; samples], vec![vec![v]; samples]);
        m.add_demo(demo).unwrap();
    }
    m
}

#[test]
fn a_demonstration_with_a_tiny_mass_can_still_receive_jumps() {
    // The first reading is 37.95σ from demonstration 1 (likelihood ratio e^−720): its mass
    // becomes ~1e-313, an ordinary (subnormal) number. The next step's jump must give it
    // (T·mass)_1 ≈ θ_I/(N−1) = 0.5, not overflow.
    let m = probe_model(0.5, 2, [(0.5, 1.0), (0.5 + 0.3795, -1.0)]);
    let mut replay = m.replay().unwrap();
    replay.step(&[0.5]).unwrap();
    let tiny = replay.trajectory_probabilities()[1];
    assert!(
        tiny > 0.0 && tiny < 1e-300,
        "set-up: mass of demo 1 is {tiny:e}"
    );
    replay.step(&[f64::NAN]).unwrap();
    check_posterior(&replay, "after the jump");
    let p = replay.trajectory_probabilities();
    assert!((p[1] - 0.5).abs() < 1e-9, "{p:?}");
}

#[test]
fn a_tiny_demonstration_whose_likeliest_samples_are_empty_keeps_its_jump_share() {
    // Demonstration a ends the first step with a mass of ~2.5e-303, held by samples whose
    // likelihood at the next reading is 1e-300 (ε² with weight 2), while its later,
    // still-empty samples match that reading well. Σ p·like relative to the likeliest
    // sample underflows to 0; the step must weigh a against the samples that hold its
    // mass and give it (T·m)_a = θ_I / (N − 1), as SPEC §5 and §7 say, not drop it.
    let channels = vec![
        Channel::sensor("distance", 0.0, 10.0, 0.1).with_weight(2.0),
        Channel::motor("speed", -1.0, 1.0),
    ];
    let params = Params {
        alpha: 0.0,
        theta_tau: 0.1,
        ..Params::default()
    };
    let mut m = Model::new(channels, params).unwrap();
    let a: Vec<Vec<f64>> = [7.0, 5.0, 4.0, 1.0].iter().map(|&x| vec![x]).collect();
    m.add_demo(Demonstration::new(a, vec![vec![-1.0]; 4]))
        .unwrap();
    m.add_demo(Demonstration::new(vec![vec![10.0]; 2], vec![vec![1.0]; 2]))
        .unwrap();
    let mut replay = m.replay().unwrap();
    replay.step(&[10.0]).unwrap();
    let tiny = replay.trajectory_probabilities()[0];
    assert!(tiny > 0.0 && tiny < 1e-300, "set-up: p(a) = {tiny:e}");
    replay.step(&[2.0]).unwrap();
    let p = replay.trajectory_probabilities();
    assert!((p[0] - 1e-8).abs() < 1e-15, "p(a) after the jump: {p:?}");
    check_posterior(&replay, "after the jump");
    // The next reading matches a only: it takes over, and so does its command.
    let step = replay.step(&[4.0]).unwrap();
    assert!(step.command[0] < -0.999, "{:?}", step.command);
}

#[test]
fn a_step_never_returns_nan_after_a_near_impossible_demonstration_wins() {
    // Reading 1 leaves demonstration 0 with mass e^−730 ≈ 5e-318 (subnormal, not 0).
    // Reading 2 sits on demonstration 0 and 40σ from demonstration 1: the posterior is
    // ≈ 1 on demonstration 0 (5e-318 · 1 against 1 · e^−800).
    let m = probe_model(0.0, 3, [(0.2, 1.0), (0.6, -1.0)]);
    let mut replay = m.replay().unwrap();
    replay.step(&[0.5825]).unwrap();
    let tiny = replay.trajectory_probabilities()[0];
    assert!(
        tiny > 0.0 && tiny < 1e-307,
        "set-up: mass of demo 0 is {tiny:e}"
    );
    let before = snapshot(&replay);
    match replay.step(&[0.2]) {
        Ok(step) => {
            check_posterior(&replay, "after the step");
            assert!(replay.trajectory_probabilities()[0] > 0.99);
            assert!(step.command[0] > 0.99, "{:?}", step.command);
        }
        // SPEC §7 allows a degenerate error here, but then with the state unchanged.
        Err(error) => {
            assert_eq!(error.kind(), ErrorKind::Degenerate);
            assert_eq!(snapshot(&replay), before);
        }
    }
}

#[test]
fn a_demonstration_without_mass_never_makes_the_total_nan() {
    // With θ_I = α = 0 a demonstration that lost all its mass (reading 1 is 70σ from it)
    // stays at 0, and so does its term in the total (SPEC §7 step 1), however unlikely
    // the next reading is under the others: readings swept finely from 25σ to 45σ from
    // demonstration 0 take its term through every power of two from 2^-451 to 2^-1461,
    // 2^-1024 among them (at 37.7σ), where the zero term once became 0 · ∞ = NaN.
    let m = probe_model(0.0, 3, [(0.2, 1.0), (0.9, -1.0)]);
    let mut first = m.replay().unwrap();
    first.step(&[0.2]).unwrap();
    assert_eq!(
        first.trajectory_probabilities()[1],
        0.0,
        "set-up: demo 1 keeps no mass"
    );
    let mut failed = Vec::new();
    for i in 0..=20_000 {
        let z = 0.45 + 0.2 * i as f64 / 20_000.0;
        let mut replay = first.clone();
        match replay.step(&[z]) {
            Ok(step) => {
                check_posterior(&replay, &format!("after reading {z}"));
                assert!(
                    (step.command[0] - 1.0).abs() < 1e-12,
                    "reading {z}: {:?}",
                    step.command
                );
            }
            Err(e) => failed.push((z, e.to_string())),
        }
    }
    assert!(
        failed.is_empty(),
        "{} readings failed, the first: {:?}",
        failed.len(),
        failed.first()
    );
}

// ---------------------------------------------------------------- failed steps

fn small_model(params: Params, weight: f64) -> Model {
    let channels = vec![
        Channel::sensor("lidar", 0.0, 1.0, 1.0).with_weight(weight),
        Channel::sensor("sonar", 0.0, 1.0, 0.1),
        Channel::motor("speed", -1.0, 1.0),
    ];
    let mut m = Model::new(channels, params).unwrap();
    for shift in [0.0, 0.3] {
        let sensors = (0..10)
            .map(|t| {
                vec![
                    0.1 * t as f64 * 0.9 + shift / 3.0,
                    (0.5 * t as f64 + shift).sin().abs(),
                ]
            })
            .collect();
        let motors = (0..10).map(|t| vec![0.5 - 0.1 * t as f64]).collect();
        m.add_demo(Demonstration::new(sensors, motors)).unwrap();
    }
    m
}

#[test]
fn a_degenerate_step_fails_and_leaves_the_state_unchanged() {
    // With α = ε = 0 the Gaussian and Cauchy densities are positive everywhere, so a
    // likelihood is never 0 mathematically; it can only be too small for any number. A
    // weight of 1e300 on a sensor whose factor is below 1 (σ = the whole range) does that:
    // factor^1e300 = e^(−1e300·…) for every sample.
    for model in [ObservationModel::Gaussian, ObservationModel::Cauchy] {
        let params = Params {
            alpha: 0.0,
            obs_epsilon: 0.0,
            observation_model: model,
            normalization: Normalization::None,
            theta_i: 0.01,
            ..Params::default()
        };
        let m = small_model(params, 1e300);
        let mut replay = m.replay().unwrap();
        for t in 0..4 {
            replay.step(&[f64::NAN, 0.2 + 0.1 * t as f64]).unwrap();
        }
        let before = snapshot(&replay);
        let untouched = replay.clone();
        for call in ["step", "observe"] {
            let error = match call {
                "step" => replay.step(&[0.5, 0.4]).unwrap_err(),
                _ => replay.observe(&[0.5, 0.4]).unwrap_err(),
            };
            assert_eq!(
                error.kind(),
                ErrorKind::Degenerate,
                "{model:?} {call}: {error}"
            );
            assert!(
                error.message().contains("degenerate"),
                "{}",
                error.message()
            );
            assert_eq!(snapshot(&replay), before, "{model:?} {call}: state changed");
        }
        // Tracking goes on as if the failed calls never happened.
        let mut other = untouched;
        for t in 0..3 {
            let obs = [f64::NAN, 0.5 + 0.1 * t as f64];
            assert_eq!(replay.step(&obs).unwrap(), other.step(&obs).unwrap());
        }
        assert_eq!(snapshot(&replay), snapshot(&other));
    }
}

#[test]
fn infinite_readings_are_rejected_naming_the_sensor() {
    let m = small_model(Params::default(), 1.0);
    for (index, name) in [(0, "lidar"), (1, "sonar")] {
        for value in [f64::INFINITY, f64::NEG_INFINITY] {
            let mut replay = m.replay().unwrap();
            replay.step(&[0.3, 0.4]).unwrap();
            let before = snapshot(&replay);
            let mut obs = [0.3, 0.5];
            obs[index] = value;
            let error = replay.step(&obs).unwrap_err();
            assert_eq!(error.kind(), ErrorKind::InvalidArgument, "{error}");
            let message = error.message();
            assert!(message.contains(name), "{message}");
            assert!(message.contains("inf"), "{message}");
            assert_eq!(snapshot(&replay), before);
            assert_eq!(
                replay.observe(&obs).unwrap_err().kind(),
                ErrorKind::InvalidArgument
            );
            assert_eq!(snapshot(&replay), before);
        }
    }
    // Even on a sensor that is ignored (weight 0) or together with a missing reading.
    let mut replay = small_model(Params::default(), 0.0).replay().unwrap();
    let error = replay.step(&[f64::INFINITY, f64::NAN]).unwrap_err();
    assert!(error.message().contains("lidar"), "{error}");
}

#[test]
fn wrong_observation_length_is_a_size_mismatch() {
    let m = small_model(Params::default(), 1.0);
    let mut replay = m.replay().unwrap();
    replay.step(&[0.3, 0.4]).unwrap();
    let before = snapshot(&replay);
    for obs in [vec![], vec![0.3], vec![0.3, 0.4, 0.5]] {
        let error = replay.step(&obs).unwrap_err();
        assert_eq!(error.kind(), ErrorKind::SizeMismatch, "{error}");
        assert!(
            error.message().contains(&obs.len().to_string()) && error.message().contains('2'),
            "{error}"
        );
        assert_eq!(
            replay.observe(&obs).unwrap_err().kind(),
            ErrorKind::SizeMismatch
        );
        assert_eq!(snapshot(&replay), before);
    }
}

// ---------------------------------------------------------------- extreme noise scales

/// One sensor with noise scale `sigma` on [0, 1] (raw units), two demonstrations, one
/// recorded closer to the readings than the other.
fn tiny_sigma_model(model: ObservationModel, sigma: f64, epsilon: f64) -> Model {
    let channels = vec![
        Channel::sensor("probe", 0.0, 1.0, sigma),
        Channel::motor("v", -1.0, 1.0),
    ];
    let params = Params {
        alpha: 0.0,
        obs_epsilon: epsilon,
        observation_model: model,
        normalization: Normalization::None,
        ..Params::default()
    };
    let mut m = Model::new(channels, params).unwrap();
    for (values, v) in [([0.5, 0.6, 0.7], 1.0), ([0.8, 0.85, 0.9], -1.0)] {
        m.add_demo(Demonstration::new(
            values.iter().map(|&x| vec![x]).collect(),
            vec![vec![v]; 3],
        ))
        .unwrap();
    }
    m
}

#[test]
fn cauchy_far_tail_with_tiny_sigma_keeps_its_likelihood() {
    // σ = 1e-200: a reading at 0 is 5e199 σ from the first demonstration. The Cauchy
    // density there is about σ/(π·0.25) ≈ 1e-200: small, but an ordinary f64.
    let m = tiny_sigma_model(ObservationModel::Cauchy, 1e-200, 0.0);
    let mut replay = m.replay().unwrap();
    let step = replay.step(&[0.0]).unwrap();
    let p = replay.trajectory_probabilities();
    assert!(p[0] > p[1], "the closer demonstration is likelier: {p:?}");
    assert!(step.command[0] > 0.0);
}

#[test]
fn gaussian_far_tail_with_tiny_sigma_keeps_epsilon() {
    // SPEC §6: ε is added so that a likelihood is never exactly 0. With ε = 1e-320 the
    // factor of every sample is ε (the density itself is e^−1e318), not 0.
    let m = tiny_sigma_model(ObservationModel::Gaussian, 1e-160, 1e-320);
    let mut replay = m.replay().unwrap();
    replay.step(&[0.0]).unwrap();
    let p = replay.trajectory_probabilities();
    assert!(
        (p[0] - 0.5).abs() < 1e-12 && (p[1] - 0.5).abs() < 1e-12,
        "{p:?}"
    );
}

//! `btr::tune` (SPEC §14): the score and the search. Generated demo sets whose best
//! parameters are known are recovered; the result is never worse than the start, stays
//! within the bounds, respects the budget, does not depend on the thread count; every
//! refusal names its reason.

use btr::tune::{self, Bound, Stop, TuneOptions, ALPHA_BOUNDS, THETA_I_BOUNDS, THETA_TAU_BOUNDS};
use btr::{Channel, Demonstration, ErrorKind, Model, Params};
use btr_testkit::synthetic::Rng;
use proptest::prelude::*;
use proptest::test_runner::RngSeed;

/// N(0, 1) from two uniforms (Box–Muller).
fn gauss(rng: &mut Rng) -> f64 {
    let u = rng.uniform().max(1e-300);
    (-2.0 * u.ln()).sqrt() * (std::f64::consts::TAU * rng.uniform()).cos()
}

/// A cue seen at the start decides a turn at the end (the poster and the rooms of the
/// paper's go-to-room task): `per_side` demonstrations turn left after a high cue,
/// `per_side` right after a low one; between, the sensors cannot tell them apart.
fn cue_then_turn(per_side: usize, params: Params, seed: u64) -> Model {
    let channels = vec![
        Channel::sensor("cue", 0.0, 1.0, 0.05),
        Channel::sensor("progress", 0.0, 1.0, 0.05),
        Channel::motor("turn", -1.0, 1.0),
    ];
    let mut model = Model::new(channels, params).unwrap();
    let mut rng = Rng::new(seed);
    for k in 0..2 * per_side {
        let left = k % 2 == 0;
        let samples = 50 + (rng.uniform() * 12.0) as usize;
        let mut sensors = Vec::new();
        let mut motors = Vec::new();
        for t in 0..samples {
            let x = t as f64 / (samples - 1) as f64;
            let cue = if x < 0.2 {
                if left {
                    0.9
                } else {
                    0.1
                }
            } else {
                0.5
            };
            sensors.push(vec![
                cue + 0.01 * gauss(&mut rng),
                x + 0.01 * gauss(&mut rng),
            ]);
            let turn = if x > 0.75 {
                if left {
                    1.0
                } else {
                    -1.0
                }
            } else {
                0.0
            };
            motors.push(vec![turn]);
        }
        model.add_demo(Demonstration::new(sensors, motors)).unwrap();
    }
    model
}

/// `count` noisy runs along one path, each at its own speed: sensors = the path plus
/// Gaussian noise of sd `noise`, command = a function of where on the path the run is.
fn noisy_runs(count: usize, noise: f64, sigma: f64, params: Params, seed: u64) -> Model {
    let channels = vec![
        Channel::sensor("a", -1.5, 1.5, sigma),
        Channel::sensor("b", -1.5, 1.5, sigma),
        Channel::motor("speed", -1.0, 1.0),
    ];
    let mut model = Model::new(channels, params).unwrap();
    let mut rng = Rng::new(seed);
    for _ in 0..count {
        let speed = 0.8 + 0.4 * rng.uniform();
        let samples = (60.0 / speed) as usize;
        let mut sensors = Vec::new();
        let mut motors = Vec::new();
        for t in 0..samples {
            let s = t as f64 * speed / 60.0 * std::f64::consts::TAU;
            sensors.push(vec![
                s.sin() + noise * gauss(&mut rng),
                (2.0 * s).cos() + noise * gauss(&mut rng),
            ]);
            motors.push(vec![(1.5 * s).sin()]);
        }
        model.add_demo(Demonstration::new(sensors, motors)).unwrap();
    }
    model
}

fn options(max_evaluations: f64) -> TuneOptions {
    TuneOptions {
        max_evaluations,
        threads: 2,
        ..TuneOptions::default()
    }
}

fn value(tuning: &tune::Tuning, name: &str) -> f64 {
    tuning.tuned.iter().find(|r| r.name == name).unwrap().chosen
}

/// Forgetting the cue (a large θ_I) turns the wrong way at the end: from θ_I = 0.1, the
/// tuner keeps the memory (θ_I ≤ 1e-4, or 0).
#[test]
fn a_cue_to_remember_brings_theta_i_down() {
    let params = Params {
        theta_i: 0.1,
        ..Params::default()
    };
    let model = cue_then_turn(3, params, 7);
    let tuning = tune::tune(
        &model,
        &TuneOptions {
            only: vec!["theta_i".into()],
            ..options(12.0)
        },
    )
    .unwrap();
    let theta_i = value(&tuning, "theta_i");
    assert!(theta_i <= 1e-4, "theta_i {theta_i}");
    assert!(
        tuning.best.value < 0.5 * tuning.start.value,
        "{} vs {}",
        tuning.best.value,
        tuning.start.value
    );
}

/// Each tuned parameter stays within its bounds (θ_I and α may also be 0), and the
/// table says which bound is hit.
fn check_bounds(tuning: &tune::Tuning) {
    for row in &tuning.tuned {
        let zero = row.name == "theta_i" || row.name == "alpha";
        assert!(
            (row.lower..=row.upper).contains(&row.chosen) || (zero && row.chosen == 0.0),
            "{}: {} outside [{}, {}]",
            row.name,
            row.chosen,
            row.lower,
            row.upper
        );
        match row.at_bound {
            Some(Bound::Lower) => {
                assert!(row.chosen == 0.0 || row.chosen <= row.lower * (1.0 + 1e-9))
            }
            Some(Bound::Upper) => assert!(row.chosen >= row.upper * (1.0 - 1e-9)),
            None => assert!(row.chosen > row.lower && row.chosen < row.upper),
        }
    }
}

/// The model's parameters as a start point.
fn start_params() -> impl Strategy<Value = Params> {
    (
        prop_oneof![0.01..3.0f64, Just(0.3)],
        prop_oneof![Just(0.0), 1e-12..0.9f64],
        prop_oneof![Just(0.0), 1e-7..0.9f64],
    )
        .prop_map(|(theta_tau, theta_i, alpha)| Params {
            theta_tau,
            theta_i,
            alpha,
            ..Params::default()
        })
}

proptest! {
    #![proptest_config({
        let mut config = ProptestConfig { cases: 24, failure_persistence: None, ..ProptestConfig::default() };
        if std::env::var_os("PROPTEST_RNG_SEED").is_none() {
            config.rng_seed = RngSeed::Fixed(0x7475_6e65);
        }
        config
    })]

    /// From any start (inside the bounds or not), on random demo sets: the chosen
    /// parameters score no worse than the start, lie within the bounds, and the budget
    /// of evaluations is kept; the chosen score is the score of the chosen parameters.
    #[test]
    fn never_worse_than_the_start_and_within_the_bounds(
        params in start_params(),
        sigma in 0.002..3.0f64,
        count in 2usize..=5,
        budget in 1.0..8.0f64,
        seed in 0u64..1000,
    ) {
        let model = noisy_runs(count, 0.05, sigma, params, seed);
        let tuning = tune::tune(&model, &TuneOptions { seed, ..options(budget) }).unwrap();
        prop_assert!(tuning.best.value <= tuning.start.value);
        prop_assert!(tuning.evaluations <= budget + 1e-9, "{} > {}", tuning.evaluations, budget);
        check_bounds(&tuning);
        let mut chosen = model.clone();
        tuning.apply(&mut chosen).unwrap();
        let again = tune::score(&chosen, 1).unwrap();
        prop_assert_eq!(again.value, tuning.best.value);
    }
}

/// The result does not depend on the number of threads.
#[test]
fn the_same_for_every_thread_count() {
    let model = noisy_runs(5, 0.05, 0.2, Params::default(), 3);
    let run = |threads| {
        let mut t = tune::tune(
            &model,
            &TuneOptions {
                threads,
                ..options(6.0)
            },
        )
        .unwrap();
        t.seconds = 0.0;
        t
    };
    let one = run(1);
    assert_eq!(run(2), one);
    assert_eq!(run(3), one);
}

/// More than 16 demonstrations: the first stage scores points on a batch of folds, the
/// result is still scored on every fold and no worse than the start.
#[test]
fn a_large_set_is_searched_on_batches_then_on_every_fold() {
    let model = noisy_runs(20, 0.05, 0.3, Params::default(), 11);
    let tuning = tune::tune(&model, &options(4.0)).unwrap();
    assert!(tuning.best.value <= tuning.start.value);
    assert_eq!(tuning.best.folds.len(), 20);
    // batches of 16 of the 20 folds cost 0.8 each
    assert!(tuning.evaluations <= 4.0 + 1e-9);
    let mut chosen = model.clone();
    tuning.apply(&mut chosen).unwrap();
    assert_eq!(tune::score(&chosen, 2).unwrap().value, tuning.best.value);
}

/// A budget in seconds stops the search: it ends within about one evaluation of the
/// cap (the start is always scored; a point under way is dropped at the deadline, but
/// the folds already started finish).
#[test]
fn a_budget_in_seconds_stops_the_search() {
    let model = noisy_runs(6, 0.05, 0.2, Params::default(), 5);
    let started = std::time::Instant::now();
    tune::score(&model, 2).unwrap();
    let one = started.elapsed().as_secs_f64();
    let cap = 4.0 * one;
    let tuning = tune::tune(
        &model,
        &TuneOptions {
            max_evaluations: f64::INFINITY,
            max_seconds: cap,
            ..options(0.0)
        },
    )
    .unwrap();
    assert_eq!(tuning.stop, Stop::Seconds);
    assert!(
        tuning.seconds < cap + 2.0 * one + 0.5,
        "{} s for a cap of {cap} s",
        tuning.seconds
    );
    assert!(tuning.best.value <= tuning.start.value);
}

/// A budget of one evaluation scores the start alone and returns it.
#[test]
fn a_budget_of_one_evaluation_returns_the_start() {
    let model = noisy_runs(3, 0.05, 0.2, Params::default(), 5);
    let tuning = tune::tune(&model, &options(1.0)).unwrap();
    assert_eq!(tuning.stop, Stop::Evaluations);
    assert_eq!(tuning.tried.len(), 1);
    assert_eq!(tuning.best, tuning.start);
    assert_eq!(&tuning.params, model.params());
    assert_eq!(tuning.sigmas, model.sigmas());
}

/// `only` tunes those parameters and leaves every other one as it was.
#[test]
fn only_the_named_parameters_move() {
    let params = Params {
        theta_tau: 1.5,
        theta_i: 0.2,
        alpha: 0.3,
        ..Params::default()
    };
    let model = noisy_runs(4, 0.05, 0.6, params.clone(), 9);
    let tuning = tune::tune(
        &model,
        &TuneOptions {
            only: vec!["alpha".into(), "sigma.a".into()],
            ..options(8.0)
        },
    )
    .unwrap();
    let names: Vec<&str> = tuning.tuned.iter().map(|r| r.name.as_str()).collect();
    assert_eq!(names, ["alpha", "sigma.a"]);
    assert_eq!(tuning.params.theta_tau, params.theta_tau);
    assert_eq!(tuning.params.theta_i, params.theta_i);
    assert_eq!(tuning.sigmas[1], 0.6);
}

/// Sensors of one group share one σ scale.
#[test]
fn a_group_of_sensors_shares_one_sigma() {
    let mut channels = vec![
        Channel::sensor("a", -1.5, 1.5, 0.6).with_group("pair"),
        Channel::sensor("b", -1.5, 1.5, 0.3).with_group("pair"),
        Channel::motor("speed", -1.0, 1.0),
    ];
    let runs = noisy_runs(4, 0.05, 0.6, Params::default(), 9);
    channels[2] = runs.motor_channels()[0].clone();
    let mut model = Model::new(channels, Params::default()).unwrap();
    for i in 0..runs.demo_count() {
        model.add_demo(runs.demonstration(i).unwrap()).unwrap();
    }
    let tuning = tune::tune(&model, &options(8.0)).unwrap();
    let names: Vec<&str> = tuning.tuned.iter().map(|r| r.name.as_str()).collect();
    assert_eq!(names, ["theta_tau", "theta_i", "alpha", "sigma.pair"]);
    let scale = tuning.sigmas[0] / 0.6;
    assert!((tuning.sigmas[1] / 0.3 - scale).abs() < 1e-12 * scale);
}

#[test]
fn what_cannot_be_scored_is_refused_with_its_reason() {
    // one demonstration
    let model = noisy_runs(1, 0.05, 0.2, Params::default(), 1);
    let error = tune::tune(&model, &options(5.0)).unwrap_err();
    assert_eq!(error.kind(), ErrorKind::NoDemonstrations);
    assert!(error.message().contains("at least 2"), "{error}");
    assert!(tune::score(&model, 1).is_err());
    // a demonstration not longer than the end window
    let mut model = noisy_runs(2, 0.05, 0.2, Params::default(), 1);
    model
        .add_demo(
            Demonstration::new(vec![vec![0.0, 0.0]; 10], vec![vec![0.0]; 10]).with_name("short"),
        )
        .unwrap();
    let error = tune::tune(&model, &options(5.0)).unwrap_err();
    assert_eq!(error.kind(), ErrorKind::InvalidArgument);
    assert!(
        error.message().contains("('short') has 10 samples"),
        "{error}"
    );
    assert!(error.message().contains("end_steps = 10"), "{error}");
    // a typo in `only`
    let model = noisy_runs(2, 0.05, 0.2, Params::default(), 1);
    let error = tune::tune(
        &model,
        &TuneOptions {
            only: vec!["theta_I".into()],
            ..options(5.0)
        },
    )
    .unwrap_err();
    assert!(
        error.message().contains("did you mean 'theta_i'"),
        "{error}"
    );
    // a budget that is not a number
    for bad in [f64::NAN, -1.0, f64::NEG_INFINITY] {
        let error = tune::tune(
            &model,
            &TuneOptions {
                max_seconds: bad,
                ..options(5.0)
            },
        )
        .unwrap_err();
        assert!(error.message().contains("max_seconds"), "{error}");
        let error = tune::tune(&model, &options(bad)).unwrap_err();
        assert!(error.message().contains("max_evaluations"), "{error}");
    }
}

/// A demonstration unlike every other (the only one of its kind) keeps the score
/// defined: its fold's loss is finite, at most 1 and the largest; and so when its
/// readings match no state at all (α = 0, no ε, a weight that makes every likelihood
/// 0): those steps are time updates, counted.
#[test]
fn a_demonstration_with_no_other_of_its_kind_keeps_the_score_defined() {
    for weight in [1.0, 1e300] {
        let params = Params {
            alpha: 0.0,
            obs_epsilon: 0.0,
            ..Params::default()
        };
        let runs = noisy_runs(3, 0.01, 0.02, params.clone(), 2);
        let mut channels = runs.channels().to_vec();
        channels[0] = channels[0].clone().with_weight(weight);
        let mut model = Model::new(channels, params).unwrap();
        for i in 0..runs.demo_count() {
            model.add_demo(runs.demonstration(i).unwrap()).unwrap();
        }
        let alone: Vec<Vec<f64>> = (0..40)
            .map(|t| vec![1.4, -1.4 + t as f64 * 0.001])
            .collect();
        model
            .add_demo(Demonstration::new(alone, vec![vec![-1.0]; 40]))
            .unwrap();
        let score = tune::score(&model, 2).unwrap();
        assert!(score.value.is_finite() && score.surprise.is_finite());
        for fold in &score.folds {
            assert!(
                fold.loss.is_finite() && (0.0..=1.0).contains(&fold.loss),
                "{fold:?}"
            );
        }
        let worst = score
            .folds
            .iter()
            .max_by(|a, b| a.loss.total_cmp(&b.loss))
            .unwrap();
        assert_eq!(worst.demo, 3);
        if weight > 1.0 {
            assert_eq!(worst.degenerate_steps, 40);
        }
        // and the search goes on from there
        let tuning = tune::tune(&model, &options(3.0)).unwrap();
        assert!(tuning.best.value <= score.value);
    }
}

/// The table's bounds are the documented ones (SPEC §14.3), widened to hold a start
/// outside them.
#[test]
fn the_bounds_are_the_documented_ones() {
    let model = noisy_runs(2, 0.05, 0.2, Params::default(), 1);
    let tuning = tune::tune(&model, &options(1.0)).unwrap();
    let bounds = |name: &str| {
        let row = tuning.tuned.iter().find(|r| r.name == name).unwrap();
        (row.lower, row.upper)
    };
    assert_eq!(bounds("theta_tau"), THETA_TAU_BOUNDS);
    assert_eq!(bounds("theta_i"), THETA_I_BOUNDS);
    assert_eq!(bounds("alpha"), ALPHA_BOUNDS);
    // σ within [0.001, 1] × the range of 3
    assert_eq!(bounds("sigma.a"), (0.003, 3.0));
    let outside = Params {
        theta_tau: 3.0,
        theta_i: 0.9,
        ..Params::default()
    };
    let model = noisy_runs(2, 0.05, 5.0, outside, 1);
    let tuning = tune::tune(&model, &options(1.0)).unwrap();
    let bounds = |name: &str| {
        let row = tuning.tuned.iter().find(|r| r.name == name).unwrap();
        (row.lower, row.upper)
    };
    assert_eq!(bounds("theta_tau"), (0.02, 3.0));
    assert_eq!(bounds("theta_i"), (1e-14, 0.9));
    assert_eq!(bounds("sigma.a"), (0.003, 5.0));
}

/// Runs along one path, each at speed e^U (U uniform in [−`spread`, `spread`]), with
/// sensor noise of sd `noise`: the command is a function of where on the path the run is.
fn runs_at_speeds(spread: f64, noise: f64, sigma: f64, params: Params) -> Model {
    runs(8, spread, noise, sigma, params, 5)
}

/// `count` runs as [`runs_at_speeds`] makes them, drawn from `seed`.
fn runs(count: usize, spread: f64, noise: f64, sigma: f64, params: Params, seed: u64) -> Model {
    let channels = vec![
        Channel::sensor("a", -1.5, 1.5, sigma).with_group("ab"),
        Channel::sensor("b", -1.5, 1.5, sigma).with_group("ab"),
        Channel::motor("speed", -1.0, 1.0),
    ];
    let mut model = Model::new(channels, params).unwrap();
    let mut rng = Rng::new(seed);
    for _ in 0..count {
        let speed: f64 = (spread * (2.0 * rng.uniform() - 1.0)).exp();
        let samples = (60.0 / speed) as usize;
        let mut sensors = Vec::new();
        let mut motors = Vec::new();
        for t in 0..samples {
            let s = t as f64 * speed / 60.0 * std::f64::consts::TAU;
            sensors.push(vec![
                s.sin() + noise * gauss(&mut rng),
                (2.0 * s).cos() + noise * gauss(&mut rng),
            ]);
            motors.push(vec![(1.5 * s).sin()]);
        }
        model.add_demo(Demonstration::new(sensors, motors)).unwrap();
    }
    model
}

/// Runs that differ only by sensor noise of sd σ_n (the same timing): whether σ starts
/// 4 times too small or 4 times too large, the tuner finds σ between σ_n and 2.5 σ_n (a
/// replayed reading and the recorded one each carry the noise: their difference has sd
/// √2 σ_n), the two within a factor 1.5 of each other.
#[test]
fn a_known_noise_level_is_recovered() {
    for noise in [0.02, 0.2] {
        let chosen: Vec<f64> = [noise / 4.0, 4.0 * noise]
            .iter()
            .map(|&start| {
                let model = runs_at_speeds(0.0, noise, start, Params::default());
                let only = TuneOptions {
                    only: vec!["sigma".into()],
                    ..options(60.0)
                };
                let tuning = tune::tune(&model, &only).unwrap();
                assert_eq!(tuning.sigmas[0], tuning.sigmas[1], "one group, one σ");
                tuning.sigmas[0]
            })
            .collect();
        for &sigma in &chosen {
            assert!(
                (noise..=2.5 * noise).contains(&sigma),
                "noise {noise}: σ {chosen:?}"
            );
        }
        assert!(
            (chosen[0] / chosen[1] - 1.0).abs() < 0.1,
            "noise {noise}: σ {chosen:?}"
        );
    }
}

/// Runs at different speeds: θ_τ, the spread of the time stretch, is recovered from a
/// start far too small and one far too large, and grows with the speeds' spread. With
/// speeds e^U, U uniform in [−s, s], the log of the speed ratio of two runs has sd
/// s·√(2/3); the chosen θ_τ lies within 0.9 and 2 times it (and below 0.05 for one
/// speed). The search stops where the folds no longer tell the points apart, one first
/// step (a factor 2) wide, so the two starts stop within a factor 2 of each other.
#[test]
fn a_known_spread_of_speeds_is_recovered() {
    for spread in [0.0, 0.2, 0.5] {
        let chosen: Vec<f64> = [0.05, 1.0]
            .iter()
            .map(|&start| {
                let params = Params {
                    theta_tau: start,
                    ..Params::default()
                };
                let model = runs_at_speeds(spread, 0.05, 0.07, params);
                let only = TuneOptions {
                    only: vec!["theta_tau".into()],
                    ..options(40.0)
                };
                tune::tune(&model, &only).unwrap().params.theta_tau
            })
            .collect();
        let sd = spread * (2.0f64 / 3.0).sqrt();
        for &theta_tau in &chosen {
            if spread == 0.0 {
                assert!(theta_tau <= 0.05, "one speed: θ_τ {chosen:?}");
            } else {
                assert!(
                    (0.9 * sd..=2.0 * sd).contains(&theta_tau),
                    "spread {spread}: θ_τ {chosen:?}"
                );
            }
        }
        if spread > 0.0 {
            assert!(
                (chosen[0] / chosen[1]).ln().abs() <= 2f64.ln(),
                "spread {spread}: θ_τ {chosen:?}"
            );
        }
    }
}

/// The poor start of the closed-loop study (σ × 4, θ_τ = 1, θ_I = 1e-2, α = 0.2) on
/// generated sets whose good parameters are known (σ near the noise, θ_τ near the
/// speeds' spread, the defaults' θ_I and α): with the default budget the search gets
/// to within 5 % of the good parameters' score.
#[test]
fn a_poor_start_is_recovered_with_the_default_budget() {
    let mut runner = proptest::test_runner::TestRunner::new(ProptestConfig {
        cases: 8,
        max_shrink_iters: 0,
        rng_seed: RngSeed::Fixed(23),
        ..ProptestConfig::default()
    });
    let cases = (0.1f64..0.4, 0.02f64..0.1, 0u64..1000);
    runner
        .run(&cases, |(spread, noise, seed)| {
            let good = Params {
                theta_tau: spread * (2.0f64 / 3.0).sqrt(),
                ..Params::default()
            };
            let poor = Params {
                theta_tau: 1.0,
                theta_i: 1e-2,
                alpha: 0.2,
                ..Params::default()
            };
            let good_score = tune::score(&runs(8, spread, noise, 1.5 * noise, good, seed), 2)
                .unwrap()
                .value;
            let model = runs(8, spread, noise, 6.0 * noise, poor, seed);
            let tuning = tune::tune(&model, &options(0.0)).unwrap();
            prop_assert!(
                tuning.best.value <= 1.05 * good_score,
                "spread {spread}, noise {noise}, seed {seed}: {} from {} against {good_score} ({:?}, σ {})",
                tuning.best.value,
                tuning.start.value,
                tuning.params,
                tuning.sigmas[0]
            );
            Ok(())
        })
        .unwrap();
}

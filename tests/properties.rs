//! Property tests: on arbitrary small models and arbitrary finite observations the
//! tracker keeps a proper posterior, never produces NaN, mixes commands inside the
//! recorded range, treats missing readings as absent, and fails without side effects.

mod common;

use btr::{
    Channel, CommandMode, Demonstration, ErrorKind, Model, Normalization, ObservationModel, Params,
    Replay,
};
use common::{snapshot, support, total_mass};
use proptest::collection::vec;
use proptest::prelude::*;
use proptest::test_runner::{RngSeed, TestCaseError};

#[derive(Clone, Debug)]
struct Sensor {
    min: f64,
    max: f64,
    sigma: f64,
    weight: f64,
}

/// One reading of a generated observation, in units of the channel's range.
#[derive(Clone, Copy, Debug)]
enum Reading {
    /// min + u·(max − min): inside the range, or up to half a range outside.
    Unit(f64),
    /// A missing reading (NaN).
    Missing,
    /// min + f·(max − min) with |f| from 10 to 1e12.
    Far(f64),
    /// A raw value regardless of the range (f64::MAX, tiny, 0, …).
    Raw(f64),
}

#[derive(Clone, Debug)]
struct Setup {
    sensors: Vec<Sensor>,
    motors: Vec<(f64, f64)>,
    params: Params,
    /// Per demonstration, per sample: n_s sensor then n_m motor values in range units.
    demos: Vec<Vec<Vec<f64>>>,
    observations: Vec<Vec<Reading>>,
}

impl Setup {
    fn channels(&self, without: Option<usize>) -> Vec<Channel> {
        let sensors = self
            .sensors
            .iter()
            .enumerate()
            .filter(|(k, _)| Some(*k) != without)
            .map(|(k, s)| {
                Channel::sensor(&format!("s{k}"), s.min, s.max, s.sigma).with_weight(s.weight)
            });
        let motors = self
            .motors
            .iter()
            .enumerate()
            .map(|(m, &(min, max))| Channel::motor(&format!("m{m}"), min, max));
        sensors.chain(motors).collect()
    }

    /// The model, optionally without sensor `without` (its column dropped everywhere).
    fn model_without(&self, without: Option<usize>) -> Model {
        let mut model = Model::new(self.channels(without), self.params.clone()).unwrap();
        let ns = self.sensors.len();
        for rows in &self.demos {
            let sensors = rows
                .iter()
                .map(|row| {
                    (0..ns)
                        .filter(|&k| Some(k) != without)
                        .map(|k| {
                            let s = &self.sensors[k];
                            s.min + row[k] * (s.max - s.min)
                        })
                        .collect()
                })
                .collect();
            let motors = rows
                .iter()
                .map(|row| {
                    self.motors
                        .iter()
                        .enumerate()
                        .map(|(m, &(min, max))| min + row[ns + m] * (max - min))
                        .collect()
                })
                .collect();
            model.add_demo(Demonstration::new(sensors, motors)).unwrap();
        }
        model
    }

    fn model(&self) -> Model {
        self.model_without(None)
    }

    /// Observation `t` in raw units, NaN for a missing reading.
    fn observation(&self, t: usize) -> Vec<f64> {
        self.observations[t]
            .iter()
            .zip(&self.sensors)
            .map(|(reading, s)| match *reading {
                Reading::Unit(u) | Reading::Far(u) => s.min + u * (s.max - s.min),
                Reading::Missing => f64::NAN,
                Reading::Raw(x) => x,
            })
            .collect()
    }
}

/// A value in range units: mostly anywhere around the range, sometimes on a coarse grid
/// (so that consecutive samples repeat and values sit exactly on min and max).
fn unit() -> impl Strategy<Value = f64> {
    prop_oneof![
        4 => -0.5..1.5f64,
        1 => (0..=4u32).prop_map(|k| k as f64 / 4.0),
    ]
}

fn reading() -> impl Strategy<Value = Reading> {
    prop_oneof![
        6 => unit().prop_map(Reading::Unit),
        2 => Just(Reading::Missing),
        1 => prop_oneof![10.0..1e12f64, -1e12..-10.0f64].prop_map(Reading::Far),
        1 => prop_oneof![
            Just(f64::MAX),
            Just(f64::MIN),
            Just(0.0),
            Just(f64::MIN_POSITIVE),
            Just(-1e-300),
        ]
        .prop_map(Reading::Raw),
    ]
}

fn sensor() -> impl Strategy<Value = Sensor> {
    (
        -5.0..5.0f64,
        0.1..10.0f64,
        -2.5..0.3f64,
        prop_oneof![Just(0.0), Just(1.0), 0.0..3.0f64],
    )
        .prop_map(|(min, width, log_sigma, weight)| Sensor {
            min,
            max: min + width,
            sigma: width * 10f64.powf(log_sigma),
            weight,
        })
}

fn motor() -> impl Strategy<Value = (f64, f64)> {
    (-5.0..5.0f64, 0.1..10.0f64).prop_map(|(min, width)| (min, min + width))
}

fn params() -> impl Strategy<Value = Params> {
    let numbers = (
        0.05..2.0f64,
        prop_oneof![Just(0.0), Just(1e-8), 0.0..=1.0f64, Just(1.0)],
        prop_oneof![Just(0.0), 0.0..=1.0f64, Just(1.0)],
        1..=4usize,
        0.005..0.5f64,
        1..=15usize,
        prop_oneof![0.01..=1.0f64, Just(1.0)],
        prop_oneof![Just(0.0), Just(1e-150), Just(1e-30)],
    );
    let choices = (any::<bool>(), any::<bool>(), any::<bool>(), 0..=3usize);
    (numbers, choices).prop_map(
        |(
            (
                theta_tau,
                theta_i,
                alpha,
                oversampling,
                window_cut,
                end_steps,
                end_probability,
                obs_epsilon,
            ),
            (range, gaussian, mean, threads),
        )| Params {
            theta_tau,
            theta_i,
            alpha,
            oversampling,
            window_cut,
            end_steps,
            end_probability,
            obs_epsilon,
            normalization: if range {
                Normalization::Range
            } else {
                Normalization::None
            },
            observation_model: if gaussian {
                ObservationModel::Gaussian
            } else {
                ObservationModel::Cauchy
            },
            command_mode: if mean {
                CommandMode::Mean
            } else {
                CommandMode::MostLikely
            },
            threads,
            // the lost detector's rows change no command (SPEC §16): their defaults
            ..Params::default()
        },
    )
}

/// 1–4 demonstrations of 2–12 samples, 1–4 sensors, 1–3 motors, 1–10 observations.
fn setup_with(sensors: std::ops::RangeInclusive<usize>) -> impl Strategy<Value = Setup> {
    (sensors, 1..=3usize, 1..=4usize)
        .prop_flat_map(|(ns, nm, nd)| {
            (
                vec(sensor(), ns),
                vec(motor(), nm),
                params(),
                vec(vec(vec(unit(), ns + nm), 2..=12), nd),
                vec(vec(reading(), ns), 1..=10),
            )
        })
        .prop_map(|(sensors, motors, params, demos, observations)| Setup {
            sensors,
            motors,
            params,
            demos,
            observations,
        })
}

fn setup() -> impl Strategy<Value = Setup> {
    setup_with(1..=4)
}

/// The range of the recorded (clamped) commands of each motor.
fn recorded_command_range(model: &Model) -> Vec<(f64, f64)> {
    (0..model.motor_count())
        .map(|m| {
            let values = (0..model.demo_count())
                .flat_map(|i| model.demonstration(i).unwrap().motors)
                .map(|row| row[m]);
            values.fold((f64::INFINITY, f64::NEG_INFINITY), |(lo, hi), v| {
                (lo.min(v), hi.max(v))
            })
        })
        .collect()
}

/// Equal within `tolerance`, or the very same number. (The comparisons between two replays
/// check that they agree; whether a value is a proper one is `check_state`'s business.)
fn agree(a: f64, b: f64, tolerance: f64) -> bool {
    a.to_bits() == b.to_bits() || (a - b).abs() <= tolerance
}

/// The invariants of the state after a successful step.
fn check_state(
    replay: &Replay,
    step: &btr::Step,
    commands: &[(f64, f64)],
    params: &Params,
) -> Result<(), TestCaseError> {
    let p = replay.trajectory_probabilities();
    prop_assert!(p.iter().all(|v| v.is_finite() && *v >= 0.0), "p = {p:?}");
    let sum: f64 = p.iter().sum();
    prop_assert!((sum - 1.0).abs() <= 1e-12, "Σ p(I) = {sum}");
    let mass = total_mass(replay);
    prop_assert!((mass - 1.0).abs() <= 1e-12, "Σ cells = {mass}");
    for i in 0..replay.demo_count() {
        let cells = replay.cells(i).unwrap();
        prop_assert!(cells.iter().all(|v| v.is_finite() && *v >= 0.0));
        let tau = replay.time_distribution(i).unwrap();
        prop_assert!(tau.iter().all(|v| v.is_finite()));
    }
    prop_assert!(step.p_end.is_finite() && (0.0..=1.0 + 1e-12).contains(&step.p_end));
    prop_assert_eq!(step.finished, step.p_end > params.end_probability);
    for (m, (&u, &(lo, hi))) in step.command.iter().zip(commands).enumerate() {
        let slack = 1e-12 * lo.abs().max(hi.abs()).max(1.0);
        prop_assert!(
            u.is_finite() && u >= lo - slack && u <= hi + slack,
            "command[{}] = {} outside the recorded [{}, {}]",
            m,
            u,
            lo,
            hi
        );
    }
    Ok(())
}

/// The cells a prediction (SPEC §4) can reach from the cells of `replay` with mass.
fn reachable(replay: &Replay) -> Vec<Vec<bool>> {
    let w = replay.window().weights();
    (0..replay.demo_count())
        .map(|i| {
            let cells = replay.cells(i).unwrap();
            let n = cells.len();
            let mut out = vec![false; n];
            for (c, _) in cells.iter().enumerate().filter(|(_, &p)| p > 0.0) {
                for (j, _) in w.iter().enumerate().filter(|(_, &w)| w > 0.0) {
                    out[(c + j).min(n - 1)] = true;
                }
            }
            out
        })
        .collect()
}

/// `after` has mass only in `possible` cells, and in every cell where `reference` has a
/// mass too large to underflow (≥ 1e-250).
fn check_support(
    possible: &[Vec<bool>],
    reference: &Replay,
    after: &Replay,
) -> Result<(), TestCaseError> {
    for (i, possible) in possible.iter().enumerate() {
        let cells = reference
            .cells(i)
            .unwrap()
            .iter()
            .zip(after.cells(i).unwrap());
        for (c, ((&p, &q), &ok)) in cells.zip(possible).enumerate() {
            prop_assert!(
                ok || q == 0.0,
                "demo {} cell {}: {} became possible",
                i,
                c,
                q
            );
            prop_assert!(
                p < 1e-250 || q > 0.0,
                "demo {} cell {}: {} became impossible",
                i,
                c,
                p
            );
        }
    }
    Ok(())
}

/// `cases` cases per property. The cases come from a fixed seed, so that every run of the
/// suite checks the same inputs; `PROPTEST_RNG_SEED=<n>` (and `PROPTEST_CASES=<n>`) explore
/// others.
fn config(cases: u32) -> ProptestConfig {
    let mut config = ProptestConfig {
        cases,
        failure_persistence: None,
        ..ProptestConfig::default()
    };
    if std::env::var_os("PROPTEST_RNG_SEED").is_none() {
        config.rng_seed = RngSeed::Fixed(0x6274_725f_7072_6f70);
    }
    config
}

/// Two step results are the same, bit for bit.
fn same_step(a: &btr::Result<btr::Step>, b: &btr::Result<btr::Step>) -> Result<(), TestCaseError> {
    match (a, b) {
        (Ok(x), Ok(y)) => {
            let bits = |s: &btr::Step| -> Vec<u64> {
                s.command
                    .iter()
                    .chain([&s.p_end])
                    .map(|v| v.to_bits())
                    .collect()
            };
            prop_assert_eq!(bits(x), bits(y));
            prop_assert_eq!(x.finished, y.finished);
        }
        (Err(x), Err(y)) => prop_assert_eq!(x, y),
        _ => prop_assert!(false, "{:?} vs {:?}", a, b),
    }
    Ok(())
}

proptest! {
    #![proptest_config(config(256))]

    /// After any step: the posterior sums to 1, nothing is NaN, the command is inside the
    /// recorded range, and running the four stages one by one gives the same. A step that
    /// fails (degenerate) leaves the state exactly as it was.
    #[test]
    fn every_step_keeps_a_proper_posterior(setup in setup()) {
        let model = setup.model();
        let commands = recorded_command_range(&model);
        let mut replay = model.replay().unwrap();
        let mut stages = replay.clone();
        let mut command = vec![0.0; model.motor_count()];
        for t in 0..setup.observations.len() {
            let obs = setup.observation(t);
            let before = snapshot(&replay);
            match replay.step(&obs) {
                Ok(step) => {
                    check_state(&replay, &step, &commands, &setup.params)?;
                    stages.observe(&obs).unwrap();
                    let status = stages.end_test();
                    stages.command_into(&mut command).unwrap();
                    stages.predict();
                    prop_assert_eq!(&step.command, &command);
                    prop_assert!((status.p_end - step.p_end).abs() <= 1e-14);
                    prop_assert_eq!(snapshot(&stages).cells, snapshot(&replay).cells);
                }
                Err(error) => {
                    prop_assert_eq!(error.kind(), ErrorKind::Degenerate, "{}", error);
                    prop_assert_eq!(snapshot(&replay), before);
                    prop_assert!(stages.observe(&obs).is_err());
                }
            }
        }
    }

    /// Reading a sensor of weight 0, or not reading it, changes nothing.
    #[test]
    fn a_sensor_of_weight_zero_is_ignored(
        mut setup in setup(),
        pick in any::<usize>(),
        other in vec(reading(), 10),
    ) {
        let k = pick % setup.sensors.len();
        setup.sensors[k].weight = 0.0;
        let mut changed = setup.clone();
        for (t, obs) in changed.observations.iter_mut().enumerate() {
            for (k, reading) in obs.iter_mut().enumerate() {
                if setup.sensors[k].weight == 0.0 {
                    *reading = other[(t + k) % other.len()];
                }
            }
        }
        let model = setup.model();
        let (mut a, mut b) = (model.replay().unwrap(), model.replay().unwrap());
        for t in 0..setup.observations.len() {
            same_step(&a.step(&setup.observation(t)), &b.step(&changed.observation(t)))?;
            prop_assert_eq!(snapshot(&a), snapshot(&b));
        }
    }

    /// An observation with every reading missing is a pure time update: the cells that
    /// may hold mass are exactly those a prediction alone reaches. (Up to underflow: a
    /// subnormal mass scaled by a factor below 1 may round to 0, so cells below 1e-250 may
    /// drop out; none may appear. θ_I = 1 is left out: there a demonstration whose rivals
    /// have no mass loses all of its own, SPEC §5.)
    #[test]
    fn all_missing_leaves_the_support_of_a_prediction(mut setup in setup()) {
        setup.params.theta_i = setup.params.theta_i.min(0.999);
        let model = setup.model();
        let mut replay = model.replay().unwrap();
        let nothing = vec![f64::NAN; model.sensor_count()];
        for t in 0..setup.observations.len() {
            let mut observed = replay.clone();
            match observed.observe(&nothing) {
                Ok(()) => {
                    check_support(&support(&replay), &replay, &observed)?;
                    let mut predicted = replay.clone();
                    predicted.predict();
                    let possible = reachable(&replay);
                    let step = replay.step(&nothing).unwrap();
                    check_support(&possible, &predicted, &replay)?;
                    prop_assert!(step.command.iter().all(|u| u.is_finite()));
                }
                // Only the jump acts here; such failures are pinned by
                // `no_step_fails_on_finite_observations`.
                Err(error) => {
                    prop_assert_eq!(error.kind(), ErrorKind::Degenerate);
                    prop_assert_eq!(snapshot(&observed), snapshot(&replay));
                }
            }
            // Then a real observation, to move on to another state.
            let _ = replay.step(&setup.observation(t));
        }
    }

    /// A sensor that is always missing is as if the model did not have it: same cells
    /// possible, same posterior.
    #[test]
    fn a_missing_sensor_is_as_if_it_did_not_exist(
        mut setup in setup_with(2..=4),
        pick in any::<usize>(),
    ) {
        // Near θ_I = 1 the jump's O(N) formula cancels (see `jumps.rs`,
        // `jump_with_theta_one_keeps_a_small_mass`): rounding differences would be magnified.
        setup.params.theta_i = setup.params.theta_i.min(0.99);
        let k = pick % setup.sensors.len();
        let (full, reduced) = (setup.model(), setup.model_without(Some(k)));
        let (mut a, mut b) = (full.replay().unwrap(), reduced.replay().unwrap());
        for t in 0..setup.observations.len() {
            let mut obs = setup.observation(t);
            obs[k] = f64::NAN;
            let mut fewer = obs.clone();
            fewer.remove(k);
            match (a.step(&obs), b.step(&fewer)) {
                (Ok(x), Ok(y)) => {
                    prop_assert_eq!(support(&a), support(&b), "step {}", t);
                    prop_assert_eq!(x.finished, y.finished);
                    let p_end = (x.p_end, y.p_end);
                    prop_assert!(agree(p_end.0, p_end.1, 1e-12), "step {}: {:?}", t, p_end);
                    for (u, v) in x.command.iter().zip(&y.command) {
                        prop_assert!(agree(*u, *v, 1e-12 * u.abs().max(1.0)), "{} vs {}", u, v);
                    }
                    for i in 0..a.demo_count() {
                        for (p, q) in a.cells(i).unwrap().iter().zip(b.cells(i).unwrap()) {
                            prop_assert!(agree(*p, *q, 1e-12), "step {}: {} vs {}", t, p, q);
                        }
                    }
                }
                (x, y) => prop_assert!(x.is_err() && y.is_err(), "step {}: {:?} vs {:?}", t, x, y),
            }
        }
    }

    /// A rejected observation (wrong length, ±∞) leaves every observable state as it was,
    /// and the replay goes on as if the call never happened.
    #[test]
    fn a_failed_step_changes_nothing(
        setup in setup(),
        at in any::<usize>(),
        position in any::<usize>(),
        kind in 0..4u8,
    ) {
        let model = setup.model();
        let mut replay = model.replay().unwrap();
        let n = setup.observations.len();
        let at = at % n;
        for t in 0..at {
            let _ = replay.step(&setup.observation(t));
        }
        let mut bad = setup.observation(at);
        let index = position % bad.len();
        let expected = match kind {
            0 => { bad.push(0.0); ErrorKind::SizeMismatch }
            1 => { bad.pop(); ErrorKind::SizeMismatch }
            2 => { bad[index] = f64::INFINITY; ErrorKind::InvalidArgument }
            _ => { bad[index] = f64::NEG_INFINITY; ErrorKind::InvalidArgument }
        };
        let before = snapshot(&replay);
        let mut untouched = replay.clone();
        let error = replay.step(&bad).unwrap_err();
        prop_assert_eq!(error.kind(), expected, "{}", error);
        prop_assert_eq!(snapshot(&replay), before.clone());
        prop_assert_eq!(replay.observe(&bad).unwrap_err().kind(), expected);
        prop_assert_eq!(snapshot(&replay), before);
        for t in at..n {
            let obs = setup.observation(t);
            same_step(&replay.step(&obs), &untouched.step(&obs))?;
        }
        prop_assert_eq!(snapshot(&replay), snapshot(&untouched));
    }

    /// SPEC §8: results are identical for every value of `threads`.
    #[test]
    fn threads_do_not_change_results(setup in setup(), threads in 0..=8usize) {
        let mut other = setup.clone();
        other.params.threads = threads;
        let (mut a, mut b) = (setup.model().replay().unwrap(), other.model().replay().unwrap());
        for t in 0..setup.observations.len() {
            let obs = setup.observation(t);
            same_step(&a.step(&obs), &b.step(&obs))?;
        }
        prop_assert_eq!(snapshot(&a), snapshot(&b));
    }

    /// Reset brings any replay back to the state of a new one.
    #[test]
    fn reset_is_a_new_replay(setup in setup()) {
        let model = setup.model();
        let mut replay = model.replay().unwrap();
        for t in 0..setup.observations.len() {
            let _ = replay.step(&setup.observation(t));
        }
        replay.reset();
        prop_assert_eq!(snapshot(&replay), snapshot(&model.replay().unwrap()));
    }

    /// With these parameters (weights ≤ 3, σ ≥ 0.3 % of the range, θ_I < 1) no likelihood is
    /// beyond the scaled representation and every jump is defined, so no step may fail on
    /// finite observations.
    #[test]
    fn no_step_fails_on_finite_observations(mut setup in setup()) {
        // θ_I = 1 may fail honestly: T moves all the mass to demonstrations without any.
        setup.params.theta_i = setup.params.theta_i.min(0.999);
        let model = setup.model();
        let commands = recorded_command_range(&model);
        let mut replay = model.replay().unwrap();
        let nothing = vec![f64::NAN; model.sensor_count()];
        for t in 0..setup.observations.len() {
            let mut pure = replay.clone();
            let step = pure.step(&nothing);
            prop_assert!(step.is_ok(), "step {} with every reading missing: {:?}", t, step);
            let step = replay.step(&setup.observation(t));
            prop_assert!(step.is_ok(), "step {}: {:?}", t, step);
            check_state(&replay, &step.unwrap(), &commands, &setup.params)?;
        }
    }
}

//! The tracker against the straightforward transcription of SPEC §4–§7, §15 and §16
//! (`btr_testkit::reference`), cell by cell, surprise and lost detector, on arbitrary well-conditioned models (α > 0, readings
//! in range, so the plain products of the transcription stay in the range of `f64`).
//!
//! The replays run longer than the demonstrations, so the mass passes through every
//! cell and piles up at the ends: the cells the tracker skips (exactly zero, outside
//! the band that mass can have reached) must be exactly zero in the transcription too.
//! Recorded values repeat now and then, so degenerate segments fall inside, at the
//! edges of and outside the band.

use btr::{Channel, Demonstration, Model, ObservationModel, Params};
use btr_testkit::reference::ReferenceReplay;
use proptest::collection::vec;
use proptest::prelude::*;
use proptest::test_runner::RngSeed;

#[derive(Clone, Debug)]
struct Setup {
    params: Params,
    /// σ of each sensor (range [0, 1]).
    sigmas: Vec<f64>,
    /// Weight of each sensor (SPEC §2).
    weights: Vec<f64>,
    /// Per demonstration, per sample: the sensor values then one motor value, in [0, 1].
    demos: Vec<Vec<Vec<f64>>>,
    /// Per step, per sensor: a reading in [0, 1] or missing.
    observations: Vec<Vec<Option<f64>>>,
}

impl Setup {
    fn model(&self) -> Model {
        let mut channels: Vec<Channel> = self
            .sigmas
            .iter()
            .enumerate()
            .map(|(k, &s)| {
                Channel::sensor(&format!("s{k}"), 0.0, 1.0, s).with_weight(self.weights[k])
            })
            .collect();
        channels.push(Channel::motor("u", 0.0, 1.0));
        let mut model = Model::new(channels, self.params.clone()).unwrap();
        let ns = self.sigmas.len();
        for demo in &self.demos {
            let sensors = demo.iter().map(|row| row[..ns].to_vec()).collect();
            let motors = demo.iter().map(|row| row[ns..].to_vec()).collect();
            model.add_demo(Demonstration::new(sensors, motors)).unwrap();
        }
        model
    }
}

fn setup() -> impl Strategy<Value = Setup> {
    // The detector: no threshold now and then, else one the surprises of these
    // models (−2 to 6 nats a sensor) cross now and then.
    let detector = (
        prop_oneof![1 => Just(None), 3 => (-4.0..8.0f64).prop_map(Some)],
        1usize..=6,
        prop_oneof![Just(0.0), 0.0..3.0f64],
    );
    let params = (
        0.05..1.5f64,
        1usize..=4,
        prop_oneof![Just(0.0), 1e-10..0.2f64],
        1e-3..0.5f64,
        prop::bool::ANY,
        detector,
    )
        .prop_map(
            |(theta_tau, oversampling, theta_i, alpha, cauchy, (threshold, window, hysteresis))| {
                Params {
                    theta_tau,
                    oversampling,
                    theta_i,
                    alpha,
                    observation_model: if cauchy {
                        ObservationModel::Cauchy
                    } else {
                        ObservationModel::Gaussian
                    },
                    lost_threshold: threshold,
                    lost_window: window,
                    lost_hysteresis: hysteresis,
                    ..Params::default()
                }
            },
        );
    let weight = prop_oneof![6 => Just(1.0), 1 => Just(0.0), 1 => Just(0.5), 1 => Just(2.0)];
    (params, 1usize..=3, 1usize..=5)
        .prop_flat_map(move |(params, sensors, demos)| {
            // A value is sometimes the previous sample's: a degenerate segment (SPEC §6).
            let value = prop_oneof![3 => (0.0..1.0f64).prop_map(Some), 1 => Just(None)];
            let row = vec(value, sensors + 1);
            let demo = (2usize..=25)
                .prop_flat_map(move |len| vec(row.clone(), len))
                .prop_map(|rows| {
                    let mut previous: Vec<f64> = rows[0].iter().map(|v| v.unwrap_or(0.5)).collect();
                    rows.iter()
                        .map(|row| {
                            for (p, v) in previous.iter_mut().zip(row) {
                                *p = v.unwrap_or(*p);
                            }
                            previous.clone()
                        })
                        .collect::<Vec<_>>()
                });
            let reading = prop_oneof![9 => (0.0..1.0f64).prop_map(Some), 1 => Just(None)];
            (
                Just(params),
                vec(0.03..0.3f64, sensors),
                vec(weight.clone(), sensors),
                vec(demo, demos),
                vec(vec(reading, sensors), 1..=70),
            )
        })
        .prop_map(|(params, sigmas, weights, demos, observations)| Setup {
            params,
            sigmas,
            weights,
            demos,
            observations,
        })
}

fn close(a: f64, b: f64) -> bool {
    (a - b).abs() <= 1e-9 * a.abs().max(b.abs()) + 1e-300
}

proptest! {
    #![proptest_config({
        let mut config = ProptestConfig { cases: 256, failure_persistence: None, ..ProptestConfig::default() };
        if std::env::var_os("PROPTEST_RNG_SEED").is_none() {
            config.rng_seed = RngSeed::Fixed(0x6f72_6163_6c65);
        }
        config
    })]

    /// Every cell, p(I), p_end, the command, the surprise and the lost detector agree
    /// with the transcription at every step, and a cell is exactly zero in one exactly
    /// when it is in the other.
    #[test]
    fn every_cell_agrees_with_the_transcription(setup in setup()) {
        let model = setup.model();
        let mut replay = model.replay().unwrap();
        let mut baseline = ReferenceReplay::new(&model).unwrap();
        // Once the statistic comes within rounding of a level, the two may part ways.
        let mut on_edge = false;
        for (t, readings) in setup.observations.iter().enumerate() {
            let obs: Vec<f64> = readings.iter().map(|r| r.unwrap_or(f64::NAN)).collect();
            let step = replay.step(&obs).unwrap();
            let (command, p_end) = baseline.step(&obs).unwrap();
            let (s, want) = (step.surprise, baseline.surprise);
            prop_assert!((s - want).abs() <= 1e-9 * want.abs().max(1.0), "step {}: surprise {} vs {}", t, s, want);
            let weighs = readings.iter().zip(&setup.weights).any(|(r, &w)| r.is_some() && w != 0.0);
            if !weighs {
                prop_assert_eq!(s, 0.0, "step {}: no reading weighs", t);
            }
            let (stat, want_stat) = (replay.lost_statistic(), baseline.detector.statistic);
            prop_assert!((stat - want_stat).abs() <= 1e-9 * want_stat.abs().max(1.0), "step {}: statistic {} vs {}", t, stat, want_stat);
            let p = model.params();
            if let Some(h) = p.lost_threshold {
                on_edge |= [h, h - p.lost_hysteresis].iter().any(|l| (want_stat - l).abs() < 1e-6);
            }
            if !on_edge {
                prop_assert_eq!(step.lost, baseline.detector.lost, "step {}: lost", t);
            }
            prop_assert_eq!(step.lost, replay.lost());
            prop_assert!(p.lost_threshold.is_some() || !step.lost, "step {}: lost without a threshold", t);
            prop_assert!(close(step.p_end, p_end), "step {}: p_end {} vs {}", t, step.p_end, p_end);
            prop_assert_eq!(replay.log_evidence(), 0.0 - step.surprise, "step {}: ln of the normaliser", t);
            prop_assert!(close(step.command[0], command[0]), "step {}: command {} vs {}", t, step.command[0], command[0]);
            for (i, (&a, b)) in replay.trajectory_probabilities().iter().zip(baseline.trajectory_probabilities()).enumerate() {
                prop_assert!(close(a, b), "step {}: p(I = {}) {} vs {}", t, i, a, b);
            }
            for (i, want) in baseline.cells.iter().enumerate() {
                let got = replay.cells(i).unwrap();
                for (c, (&a, &b)) in got.iter().zip(want).enumerate() {
                    prop_assert!(close(a, b), "step {}: cell ({}, {}) {:e} vs {:e}", t, i, c, a, b);
                    prop_assert_eq!(a == 0.0, b == 0.0, "step {}: cell ({}, {}) {:e} vs {:e}", t, i, c, a, b);
                }
            }
        }
    }
}

/// `live_cells` counts the cells a step computes: every cell outside them is exactly 0,
/// and a replay starts with C_r cells per demonstration.
#[test]
fn cells_outside_the_live_ones_are_zero() {
    let model = btr_testkit::synthetic::model(5, 60, 3, Params::default(), 2).unwrap();
    let mut replay = model.replay().unwrap();
    assert_eq!(replay.live_cells(), 5 * 3);
    assert_eq!(replay.cell_count(), 5 * 60 * 3);
    for obs in btr_testkit::synthetic::observations(90, 3, 4) {
        replay.step(&obs).unwrap();
        let nonzero: usize = (0..5)
            .map(|i| {
                replay
                    .cells(i)
                    .unwrap()
                    .iter()
                    .filter(|&&p| p != 0.0)
                    .count()
            })
            .sum();
        assert!(
            nonzero <= replay.live_cells(),
            "{nonzero} non-zero cells, {} live",
            replay.live_cells()
        );
        assert!(replay.live_cells() < replay.cell_count());
    }
    replay.reset();
    assert_eq!(replay.live_cells(), 5 * 3);
}

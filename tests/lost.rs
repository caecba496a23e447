//! The surprise (SPEC §15) and the lost detector (SPEC §16) through the Rust API: the
//! detector against its plain reading on generated sequences of surprises, and what a
//! replay's detector does on a failed step, a step without readings, a reset, after
//! `finished`, without a threshold, and when the readings leave every demonstration.

use btr::{LostDetector, Params};
use btr_testkit::reference::ReferenceDetector;
use btr_testkit::synthetic::{following_observations, model, unlike_model, unmatched_observations};
use proptest::collection::vec;
use proptest::prelude::*;
use proptest::test_runner::RngSeed;

fn config(cases: u32, seed: u64) -> ProptestConfig {
    let mut config = ProptestConfig {
        cases,
        failure_persistence: None,
        ..ProptestConfig::default()
    };
    if std::env::var_os("PROPTEST_RNG_SEED").is_none() {
        config.rng_seed = RngSeed::Fixed(seed);
    }
    config
}

/// Detector parameters whose levels are multiples of 1/8, as the surprises below are:
/// every sum is exact, so the two readings must agree bit for bit, also at the levels.
fn detector_params() -> impl Strategy<Value = Params> {
    (
        prop_oneof![1 => Just(None), 4 => (-24i32..40).prop_map(|k| Some(k as f64 / 8.0))],
        prop_oneof![3 => 1usize..=8, 1 => 1usize..=btr::params::MAX_LOST_WINDOW],
        (0i32..24).prop_map(|k| k as f64 / 8.0),
    )
        .prop_map(|(threshold, window, hysteresis)| Params {
            lost_threshold: threshold,
            lost_window: window,
            lost_hysteresis: hysteresis,
            ..Params::default()
        })
}

/// Surprises in runs: stretches near a level, with jumps up and down.
fn surprises() -> impl Strategy<Value = Vec<f64>> {
    vec((-16i32..48, 1usize..30), 1..20).prop_map(|runs| {
        runs.into_iter()
            .flat_map(|(level, len)| {
                (0..len).map(move |t| (level + (t as i32 % 3) - 1) as f64 / 8.0)
            })
            .collect()
    })
}

proptest! {
    #![proptest_config(config(2000, 0x6c6f_7374))]

    /// The detector is SPEC §16 read plainly: the same statistic and the same state at
    /// every step, for every threshold, window and hysteresis, through resets.
    #[test]
    fn the_detector_is_its_plain_reading(params in detector_params(), seq in surprises(), cut in 0usize..200) {
        let mut detector = LostDetector::new(&params);
        let mut plain = ReferenceDetector::new(&params);
        for (t, &s) in seq.iter().enumerate() {
            if t == cut {
                detector.reset();
                plain = ReferenceDetector::new(&params);
                prop_assert!(!detector.lost() && detector.statistic() == 0.0 && !detector.full());
            }
            detector.update(s);
            plain.update(s);
            prop_assert_eq!(detector.statistic(), plain.statistic, "step {}", t);
            prop_assert_eq!(detector.lost(), plain.lost, "step {}", t);
            prop_assert!(params.lost_threshold.is_some() || !detector.lost());
        }
    }

    /// A surprise that is not finite changes nothing.
    #[test]
    fn a_surprise_that_is_not_finite_is_ignored(params in detector_params(), seq in surprises(),
                                                bad in prop_oneof![Just(f64::NAN), Just(f64::INFINITY), Just(f64::NEG_INFINITY)]) {
        let mut detector = LostDetector::new(&params);
        for &s in &seq {
            detector.update(s);
            let before = (detector.statistic(), detector.lost(), detector.full());
            detector.update(bad);
            prop_assert_eq!((detector.statistic(), detector.lost(), detector.full()), before);
        }
    }
}

fn with_threshold(threshold: f64) -> Params {
    Params {
        lost_threshold: Some(threshold),
        lost_window: 5,
        ..Params::default()
    }
}

/// What a replay reports of its detector.
fn detector_state(replay: &btr::Replay) -> (u64, u64, bool, bool) {
    (
        replay.surprise().to_bits(),
        replay.lost_statistic().to_bits(),
        replay.lost(),
        replay.lost_window_full(),
    )
}

#[test]
fn readings_that_leave_every_demonstration_are_found_lost_and_following_ones_are_not() {
    for seed in 0..6 {
        // The threshold: above the largest statistic of a run that follows a demonstration.
        let set = unlike_model(8, 120, 4, Params::default(), seed).unwrap();
        let following = following_observations(&set, 120, seed);
        let mut replay = set.replay().unwrap();
        let mut highest = f64::MIN;
        for obs in &following {
            replay.step(obs).unwrap();
            if replay.lost_window_full() {
                highest = highest.max(replay.lost_statistic());
            }
        }
        let set = unlike_model(8, 120, 4, with_threshold(highest + 0.5), seed).unwrap();
        let mut replay = set.replay().unwrap();
        for obs in &following {
            let step = replay.step(obs).unwrap();
            assert!(!step.lost, "seed {seed}: a following run found lost");
            assert!(step.surprise.is_finite());
        }
        // Then readings drawn anew each step, unlike every demonstration.
        let lost_after = unmatched_observations(30, 4, seed)
            .iter()
            .position(|obs| replay.step(obs).unwrap().lost)
            .unwrap_or_else(|| panic!("seed {seed}: never found lost"));
        assert!(
            lost_after < 5,
            "seed {seed}: lost after {} steps",
            lost_after + 1
        );
        // Back on a demonstration's readings, the statistic falls and the replay tracks.
        replay.reset();
        assert_eq!(detector_state(&replay), (0, 0, false, false));
        for obs in &following {
            assert!(!replay.step(obs).unwrap().lost, "seed {seed}: after reset");
        }
    }
}

#[test]
fn without_a_threshold_a_replay_is_never_lost_and_still_reports_the_surprise() {
    let set = model(4, 80, 3, Params::default(), 3).unwrap();
    let mut replay = set.replay().unwrap();
    for obs in unmatched_observations(100, 3, 1) {
        let step = replay.step(&obs).unwrap();
        assert!(!step.lost && !replay.lost());
        assert!(step.surprise.is_finite() && step.surprise != 0.0);
    }
    assert!(replay.lost_statistic() > 0.0, "unmatched readings surprise");
}

#[test]
fn a_step_without_readings_and_a_failed_step_leave_the_detector_as_it_was() {
    let set = unlike_model(6, 100, 3, with_threshold(0.0), 7).unwrap();
    let mut replay = set.replay().unwrap();
    let unmatched = unmatched_observations(12, 3, 2);
    let mut seen = 0;
    for obs in &unmatched {
        replay.step(obs).unwrap();
        // every reading missing: a pure time update, no evidence (SPEC §15)
        let (_, stat, lost, full) = detector_state(&replay);
        let step = replay.step(&[f64::NAN; 3]).unwrap();
        assert_eq!(step.surprise, 0.0);
        assert_eq!(replay.surprise(), 0.0);
        assert_eq!(
            (
                replay.lost_statistic().to_bits(),
                replay.lost(),
                replay.lost_window_full()
            ),
            (stat, lost, full)
        );
        // a failed step: an infinite reading, a wrong length
        let before = detector_state(&replay);
        assert!(replay.step(&[0.0, f64::INFINITY, 0.0]).is_err());
        assert!(replay.step(&[0.0, 0.0]).is_err());
        assert!(replay.observe(&[f64::NEG_INFINITY, 0.0, 0.0]).is_err());
        assert_eq!(detector_state(&replay), before);
        seen += usize::from(replay.lost());
    }
    assert!(seen > 0, "the threshold 0 is crossed by unmatched readings");
}

#[test]
fn one_reading_is_enough_evidence_and_weight_zero_is_none() {
    let mut channels = vec![
        btr::Channel::sensor("a", -1.0, 1.0, 0.1),
        btr::Channel::sensor("b", -1.0, 1.0, 0.1).with_weight(0.0),
    ];
    channels.push(btr::Channel::motor("u", -1.0, 1.0));
    let mut set = btr::Model::new(channels, with_threshold(100.0)).unwrap();
    let rows: Vec<Vec<f64>> = (0..30).map(|t| vec![t as f64 / 30.0, 0.0]).collect();
    let motors = (0..30).map(|_| vec![0.5]).collect();
    set.add_demo(btr::Demonstration::new(rows, motors)).unwrap();
    let mut replay = set.replay().unwrap();
    // only the weightless sensor read: no evidence
    assert_eq!(replay.step(&[f64::NAN, 0.3]).unwrap().surprise, 0.0);
    assert_eq!(replay.lost_statistic(), 0.0);
    // the weighed one read: evidence, the weightless one changes nothing
    let a = replay.clone().step(&[0.05, 0.9]).unwrap().surprise;
    let b = replay.step(&[0.05, f64::NAN]).unwrap().surprise;
    assert!(a != 0.0 && a.to_bits() == b.to_bits());
    assert_eq!(replay.lost_statistic(), b);
}

#[test]
fn the_detector_keeps_deciding_after_finished() {
    let set = unlike_model(3, 40, 3, with_threshold(0.0), 11).unwrap();
    let mut replay = set.replay().unwrap();
    let following = following_observations(&set, 80, 5);
    let mut finished_at = None;
    for (t, obs) in following.iter().enumerate() {
        if replay.step(obs).unwrap().finished {
            finished_at.get_or_insert(t);
        }
    }
    assert!(finished_at.is_some(), "the run reaches the end");
    assert!(
        !replay.lost(),
        "at the end, on the demonstration's readings"
    );
    let lost = unmatched_observations(10, 3, 9)
        .iter()
        .any(|obs| replay.step(obs).unwrap().lost);
    assert!(lost, "unmatched readings after finished are found lost");
}

#[test]
fn the_detector_parameters_are_checked_by_name() {
    let bad = [
        ("lost_window", serde_json::json!(0)),
        ("lost_window", serde_json::json!(1001)),
        ("lost_window", serde_json::json!(2.5)),
        ("lost_hysteresis", serde_json::json!(-0.1)),
        ("lost_level", serde_json::json!(0.0)),
        ("lost_level", serde_json::json!(1.0)),
        ("lost_threshold", serde_json::json!("high")),
        ("lost_threshold", serde_json::json!([1.0])),
        ("lost_threshold", serde_json::json!(true)),
    ];
    for (name, value) in bad {
        let text = format!(
            r#"{{"channels": [{{"name": "d", "kind": "sensor", "min": 0, "max": 1, "sigma": 0.1}},
                {{"name": "v", "kind": "motor", "min": -1, "max": 1}}],
                "params": {{"{name}": {value}}}, "demos": []}}"#
        );
        let error = btr::Model::from_json(&text).expect_err(&format!("{name} = {value}"));
        assert!(error.message().contains(name), "{error}");
    }
    let mut params = Params::default();
    params.set("lost_threshold", 2.5).unwrap();
    assert_eq!(params.lost_threshold, Some(2.5));
    assert!(params.set("lost_threshold", f64::INFINITY).is_err());
    params.set("lost_threshold", f64::NAN).unwrap();
    assert_eq!(params.lost_threshold, None);
    params
        .set_json("lost_threshold", &serde_json::json!(null))
        .unwrap();
    assert_eq!(params.lost_threshold, None);
}

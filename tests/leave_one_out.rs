//! The leave-one-out replays (SPEC §14.1): fold d is exactly a replay of a model made
//! of the other demonstrations, in order, stepping d's recorded sensor rows; the
//! visitors come back in demonstration order whatever the thread count; a step that
//! matches no state is a time update, reported as such.

use btr::leave_one_out::{FoldVisitor, HeldOutStep, LeaveOneOut};
use btr::{Channel, Demonstration, ErrorKind, Model, Params};
use proptest::collection::vec;
use proptest::prelude::*;
use proptest::test_runner::RngSeed;

/// Everything a step shows, as bits.
#[derive(Debug, Default, PartialEq)]
struct Record {
    steps: Vec<(usize, Vec<u64>, Vec<u64>, u64, bool, Option<u64>, Vec<u64>)>,
}

fn bits(values: &[f64]) -> Vec<u64> {
    values.iter().map(|v| v.to_bits()).collect()
}

impl FoldVisitor for Record {
    fn step(&mut self, s: &HeldOutStep<'_>) {
        self.steps.push((
            s.step,
            bits(s.observation),
            bits(s.command),
            s.p_end.to_bits(),
            s.finished,
            s.log_evidence.map(f64::to_bits),
            bits(s.replay.trajectory_probabilities()),
        ));
    }
}

fn channels(sensors: usize, sigma: f64) -> Vec<Channel> {
    let mut c: Vec<Channel> = (0..sensors)
        .map(|k| Channel::sensor(&format!("s{k}"), 0.0, 1.0, sigma))
        .collect();
    c.push(Channel::motor("u", -1.0, 1.0));
    c.push(Channel::motor("w", 0.0, 2.0));
    c
}

/// A model of `demos`: per demonstration, rows of `sensors` values then two motors.
fn model(demos: &[Vec<Vec<f64>>], sensors: usize, params: Params, sigma: f64) -> Model {
    let mut model = Model::new(channels(sensors, sigma), params).unwrap();
    for rows in demos {
        model
            .add_demo(Demonstration::new(
                rows.iter().map(|r| r[..sensors].to_vec()).collect(),
                rows.iter().map(|r| r[sensors..].to_vec()).collect(),
            ))
            .unwrap();
    }
    model
}

fn demo_sets() -> impl Strategy<Value = (usize, Vec<Vec<Vec<f64>>>, Params)> {
    (1usize..=3, 2usize..=6).prop_flat_map(|(sensors, count)| {
        // values outside the channels' ranges too: the held-out rows are clamped alike
        let row = vec(-0.2..1.2f64, sensors + 2);
        let demo = (2usize..=30).prop_flat_map(move |len| vec(row.clone(), len));
        let params = (
            0.05..1.0f64,
            prop_oneof![Just(0.0), 1e-9..0.3f64],
            0.0..0.3f64,
            1usize..=3,
        )
            .prop_map(|(theta_tau, theta_i, alpha, oversampling)| Params {
                theta_tau,
                theta_i,
                alpha,
                oversampling,
                ..Params::default()
            });
        (Just(sensors), vec(demo, count), params)
    })
}

proptest! {
    #![proptest_config({
        let mut config = ProptestConfig { cases: 64, failure_persistence: None, ..ProptestConfig::default() };
        if std::env::var_os("PROPTEST_RNG_SEED").is_none() {
            config.rng_seed = RngSeed::Fixed(0x6c6f_6f);
        }
        config
    })]

    /// Fold d is bit for bit the replay, by a model built from the other demonstrations
    /// in order, of d's clamped sensor rows; with 1, 2 and 3 threads.
    #[test]
    fn a_fold_is_a_replay_by_the_others((sensors, demos, params) in demo_sets()) {
        let sigma = 0.15;
        let whole = model(&demos, sensors, params.clone(), sigma);
        let folds = LeaveOneOut::new(&whole).unwrap();
        let first = folds.run(&params, &whole.sigmas(), 1, |_| Record::default()).unwrap();
        for threads in [2, 3] {
            let again = folds.run(&params, &whole.sigmas(), threads, |_| Record::default()).unwrap();
            prop_assert_eq!(&again, &first, "{} threads", threads);
        }
        for (d, record) in first.iter().enumerate() {
            let others: Vec<Vec<Vec<f64>>> = demos
                .iter()
                .enumerate()
                .filter(|&(i, _)| i != d)
                .map(|(_, rows)| rows.clone())
                .collect();
            let mut replay = model(&others, sensors, params.clone(), sigma).replay().unwrap();
            prop_assert_eq!(record.steps.len(), demos[d].len());
            for (t, row) in demos[d].iter().enumerate() {
                let observation: Vec<f64> =
                    row[..sensors].iter().map(|v| v.clamp(0.0, 1.0)).collect();
                let (command, evidence) = match replay.step(&observation) {
                    Ok(step) => (step, Some(replay.log_evidence().to_bits())),
                    Err(e) => {
                        prop_assert_eq!(e.kind(), ErrorKind::Degenerate);
                        (replay.step(&vec![f64::NAN; sensors]).unwrap(), None)
                    }
                };
                let got = &record.steps[t];
                prop_assert_eq!(got.0, t);
                prop_assert_eq!(&got.1, &bits(&observation), "fold {} step {}", d, t);
                prop_assert_eq!(&got.2, &bits(&command.command), "fold {} step {}", d, t);
                prop_assert_eq!(got.3, command.p_end.to_bits(), "fold {} step {}", d, t);
                prop_assert_eq!(got.4, command.finished);
                prop_assert_eq!(got.5, evidence, "fold {} step {}", d, t);
                prop_assert_eq!(&got.6, &bits(replay.trajectory_probabilities()));
            }
        }
    }
}

/// A held-out reading whose likelihood is 0 under every other demonstration (α = 0, no
/// ε and a weight so large that the product underflows even in log space) leaves the
/// fold degenerate: it goes on as a time update and says so.
#[test]
fn a_step_matching_no_state_is_a_time_update() {
    let params = Params {
        alpha: 0.0,
        obs_epsilon: 0.0,
        ..Params::default()
    };
    let near = |x: f64| -> Vec<Vec<f64>> {
        (0..12)
            .map(|t| vec![x + 0.001 * t as f64, 0.5, 1.0])
            .collect()
    };
    let demos = vec![near(0.1), near(0.12), near(0.95)];
    let mut channels = channels(1, 0.01);
    channels[0] = channels[0].clone().with_weight(1e300);
    let mut whole = Model::new(channels, params.clone()).unwrap();
    for rows in &demos {
        whole
            .add_demo(Demonstration::new(
                rows.iter().map(|r| r[..1].to_vec()).collect(),
                rows.iter().map(|r| r[1..].to_vec()).collect(),
            ))
            .unwrap();
    }
    let folds = LeaveOneOut::new(&whole).unwrap();
    let records = folds
        .run(&params, &whole.sigmas(), 2, |_| Record::default())
        .unwrap();
    // demonstration 2 is far from the others: every step of its fold is degenerate
    let evidence = |d: usize| -> Vec<Option<f64>> {
        records[d]
            .steps
            .iter()
            .map(|s| s.5.map(f64::from_bits))
            .collect()
    };
    assert!(evidence(2).iter().all(Option::is_none), "{:?}", evidence(2));
    assert_eq!(records[2].steps.len(), 12);
    // its commands are the time updates' mix of the others' commands
    assert!(records[2]
        .steps
        .iter()
        .all(|s| f64::from_bits(s.2[0]) == 0.5));
}

#[test]
fn one_demonstration_has_no_folds() {
    let demos = vec![(0..5).map(|t| vec![t as f64 / 5.0, 0.0, 1.0]).collect()];
    let whole = model(&demos, 1, Params::default(), 0.1);
    let error = LeaveOneOut::new(&whole).unwrap_err();
    assert_eq!(error.kind(), ErrorKind::NoDemonstrations);
    assert!(error.message().contains("at least 2"), "{error}");
}

/// Invalid parameters and σ are refused before any fold runs, naming them.
#[test]
fn invalid_parameters_are_refused() {
    let demos: Vec<Vec<Vec<f64>>> = (0..3)
        .map(|i| {
            (0..6)
                .map(|t| vec![(t + i) as f64 / 10.0, 0.0, 1.0])
                .collect()
        })
        .collect();
    let whole = model(&demos, 1, Params::default(), 0.1);
    let folds = LeaveOneOut::new(&whole).unwrap();
    let bad = Params {
        theta_tau: -1.0,
        ..Params::default()
    };
    let error = folds
        .run(&bad, &[0.1], 1, |_| Record::default())
        .unwrap_err();
    assert!(error.message().contains("theta_tau"), "{error}");
    let error = folds
        .run(&Params::default(), &[0.0], 1, |_| Record::default())
        .unwrap_err();
    assert!(error.message().contains("sigma"), "{error}");
    let error = folds
        .run(&Params::default(), &[0.1, 0.2], 1, |_| Record::default())
        .unwrap_err();
    assert_eq!(error.kind(), ErrorKind::SizeMismatch, "{error}");
}

//! The replay API: initial state, reset, the posterior views, command modes, the
//! stages one by one and argument checks.

mod common;

use btr::{Channel, CommandMode, Demonstration, ErrorKind, Model, Params};
use common::fixtures::{close, recorded, three_demo_model};
use common::{snapshot, total_mass};

#[test]
fn initial_state_is_uniform_over_first_cells() {
    let model = three_demo_model(Params::default());
    let replay = model.replay().unwrap();
    for i in 0..3 {
        let cells = replay.cells(i).unwrap();
        assert_eq!(cells.len(), model.demo_lengths()[i] * 3);
        assert_eq!(cells[0], 1.0 / 3.0);
        assert!(cells[1..].iter().all(|&p| p == 0.0));
        assert_eq!(replay.trajectory_probabilities()[i], 1.0 / 3.0);
    }
    assert_eq!(replay.step_count(), 0);
    assert!(!replay.finished());
    assert!(replay.cells(3).is_none());
}

#[test]
fn reset_returns_to_the_initial_state() {
    let model = three_demo_model(Params::default());
    let fresh = model.replay().unwrap();
    let mut replay = model.replay().unwrap();
    for t in 0..10 {
        replay.step(&recorded(&model, 0, t)).unwrap();
    }
    assert_ne!(snapshot(&replay), snapshot(&fresh));
    replay.reset();
    assert_eq!(snapshot(&replay), snapshot(&fresh));
    // And it replays exactly as a new one.
    let mut fresh = fresh;
    for t in 0..8 {
        let obs = recorded(&model, 1, t);
        assert_eq!(replay.step(&obs).unwrap(), fresh.step(&obs).unwrap());
    }
    assert_eq!(snapshot(&replay), snapshot(&fresh));
}

#[test]
fn a_replay_keeps_the_demonstrations_it_was_made_from() {
    let mut model = three_demo_model(Params::default());
    let reference = model.clone();
    let mut replay = model.replay().unwrap();
    model
        .add_demo(Demonstration::new(
            vec![vec![0.5, 0.5]; 6],
            vec![vec![0.0, 0.0]; 6],
        ))
        .unwrap();
    model
        .set_params(Params {
            theta_tau: 1.0,
            ..Params::default()
        })
        .unwrap();
    assert_eq!(model.demo_count(), 4);
    assert_eq!(replay.demo_count(), 3);
    assert_eq!(replay.params(), &Params::default());
    let mut other = reference.replay().unwrap();
    drop(model);
    drop(reference);
    for t in 0..12 {
        let obs = [3.4 - 0.2 * t as f64, 0.1 * t as f64];
        assert_eq!(replay.step(&obs).unwrap(), other.step(&obs).unwrap());
    }
    assert_eq!(snapshot(&replay), snapshot(&other));
}

#[test]
fn replay_of_an_empty_model_fails() {
    let model = Model::new(
        vec![
            Channel::sensor("a", 0.0, 1.0, 0.1),
            Channel::motor("v", 0.0, 1.0),
        ],
        Params::default(),
    )
    .unwrap();
    assert_eq!(
        model.replay().unwrap_err().kind(),
        ErrorKind::NoDemonstrations
    );
}

#[test]
fn time_distribution_is_the_per_sample_posterior_of_one_demonstration() {
    let model = three_demo_model(Params::default());
    let mut replay = model.replay().unwrap();
    for t in 0..5 {
        replay.step(&recorded(&model, 0, t)).unwrap();
    }
    for i in 0..3 {
        let tau = replay.time_distribution(i).unwrap();
        let cells = replay.cells(i).unwrap();
        assert_eq!(tau.len(), model.demo_lengths()[i]);
        let mass: f64 = cells.iter().sum();
        for (t, q) in tau.iter().enumerate() {
            let want: f64 = cells[t * 3..t * 3 + 3].iter().sum::<f64>() / mass;
            assert!(close(*q, want, 1e-14), "demo {i} sample {t}");
        }
        assert!((tau.iter().sum::<f64>() - 1.0).abs() < 1e-12);
    }
    let error = replay.time_distribution(3).unwrap_err();
    assert_eq!(error.kind(), ErrorKind::InvalidArgument);
    assert!(error.message().contains('3'), "{}", error.message());
}

#[test]
fn most_likely_follows_the_matching_demonstration() {
    let model = three_demo_model(Params::default());
    let mut replay = model.replay().unwrap();
    for t in 0..7 {
        replay.observe(&recorded(&model, 2, t)).unwrap();
        let (demo, sample) = replay.most_likely();
        // Against a direct argmax over the posterior.
        let p = replay.trajectory_probabilities();
        let best = (0..3).fold(0, |b, i| if p[i] > p[b] { i } else { b });
        assert_eq!(demo, best, "step {t}");
        let tau = replay.time_distribution(demo).unwrap();
        assert!(tau.iter().all(|&q| q <= tau[sample]), "step {t}");
        if t >= 3 {
            assert_eq!(demo, 2, "step {t}");
            assert!(sample.abs_diff(t) <= 1, "step {t}: sample {sample}");
        }
        replay.predict();
    }
}

#[test]
fn mean_command_is_the_posterior_mix_of_recorded_commands() {
    let model = three_demo_model(Params::default());
    let mut replay = model.replay().unwrap();
    for t in 0..6 {
        replay.observe(&recorded(&model, 1, t)).unwrap();
        let mut want = [0.0; 2];
        for i in 0..3 {
            let motors = model.demonstration(i).unwrap().motors;
            for (c, p) in replay.cells(i).unwrap().iter().enumerate() {
                for m in 0..2 {
                    want[m] += p * motors[c / 3][m];
                }
            }
        }
        let mut got = [0.0; 2];
        replay.command_into(&mut got).unwrap();
        for m in 0..2 {
            assert!((got[m] - want[m]).abs() < 1e-14, "step {t} motor {m}");
        }
        replay.predict();
    }
}

#[test]
fn most_likely_command_mode_uses_the_best_demonstration_alone() {
    let params = Params {
        command_mode: CommandMode::MostLikely,
        theta_i: 0.1,
        ..Params::default()
    };
    let model = three_demo_model(params.clone());
    let mean_model = three_demo_model(Params {
        command_mode: CommandMode::Mean,
        ..params
    });
    let mut replay = model.replay().unwrap();
    let mut mean = mean_model.replay().unwrap();
    let mut differs = false;
    for t in 0..8 {
        // Readings halfway between demonstrations 0 and 1 keep both likely.
        let (a, b) = (recorded(&model, 0, t), recorded(&model, 1, t));
        let obs = [(a[0] + b[0]) / 2.0, (a[1] + b[1]) / 2.0];
        let step = replay.step(&obs).unwrap();
        let mean_step = mean.step(&obs).unwrap();
        // Same posterior, other command.
        assert_eq!(
            replay.trajectory_probabilities(),
            mean.trajectory_probabilities()
        );
        let p = replay.trajectory_probabilities();
        let best = (0..3).fold(0, |b, i| if p[i] > p[b] { i } else { b });
        let motors = model.demonstration(best).unwrap().motors;
        // The cells were predicted after the command: redo the observation on a copy.
        let mut before = model.replay().unwrap();
        for s in 0..=t {
            let (a, b) = (recorded(&model, 0, s), recorded(&model, 1, s));
            before
                .observe(&[(a[0] + b[0]) / 2.0, (a[1] + b[1]) / 2.0])
                .unwrap();
            if s < t {
                before.predict();
            }
        }
        let cells = before.cells(best).unwrap();
        let mass: f64 = cells.iter().sum();
        for (m, (&u, &mean_u)) in step.command.iter().zip(&mean_step.command).enumerate() {
            let want: f64 = cells
                .iter()
                .enumerate()
                .map(|(c, p)| p * motors[c / 3][m])
                .sum::<f64>()
                / mass;
            assert!(
                (u - want).abs() < 1e-12,
                "step {t} motor {m}: {u} vs {want}"
            );
            differs |= (u - mean_u).abs() > 1e-6;
        }
    }
    assert!(
        differs,
        "with two likely demonstrations the two modes differ"
    );
}

#[test]
fn stages_one_by_one_equal_a_step() {
    let model = three_demo_model(Params {
        theta_i: 0.01,
        ..Params::default()
    });
    let mut whole = model.replay().unwrap();
    let mut stages = model.replay().unwrap();
    let mut command = [0.0; 2];
    for t in 0..10 {
        let obs = [3.4 - 0.25 * t as f64, (0.4 * t as f64).sin()];
        let step = whole.step(&obs).unwrap();
        stages.observe(&obs).unwrap();
        let status = stages.end_test();
        stages.command_into(&mut command).unwrap();
        stages.predict();
        assert_eq!(step.command, command, "step {t}");
        // The step sums p_end in the same pass as the normalisation: equal up to rounding.
        assert!(close(step.p_end, status.p_end, 1e-14), "step {t}");
        assert_eq!(step.finished, status.finished, "step {t}");
        assert_eq!(
            whole.trajectory_probabilities(),
            stages.trajectory_probabilities()
        );
        for i in 0..3 {
            assert_eq!(whole.cells(i), stages.cells(i));
        }
    }
    assert!((total_mass(&whole) - 1.0).abs() < 1e-12);
}

#[test]
fn step_into_checks_the_command_length() {
    let model = three_demo_model(Params::default());
    let mut replay = model.replay().unwrap();
    let before = snapshot(&replay);
    let error = replay.step_into(&[1.0, 0.0], &mut [0.0; 3]).unwrap_err();
    assert_eq!(error.kind(), ErrorKind::SizeMismatch);
    assert!(error.message().contains('3') && error.message().contains('2'));
    assert_eq!(snapshot(&replay), before);
    let mut command = [0.0; 2];
    let status = replay.step_into(&[1.0, 0.0], &mut command).unwrap();
    let mut again = model.replay().unwrap();
    let step = again.step(&[1.0, 0.0]).unwrap();
    assert_eq!(
        (step.command.as_slice(), step.p_end),
        (&command[..], status.p_end)
    );
}

proptest::proptest! {
    #![proptest_config(proptest::test_runner::Config::with_cases(64))]

    /// The model and its replays answer their own layout: the lengths of the
    /// demonstrations, the latent cells (Σ_i L_i · C_r, SPEC §3) and the threads a
    /// replay steps on, each agreeing with what the cells show.
    #[test]
    fn the_model_and_the_replay_answer_their_layout(
        lengths in proptest::collection::vec(2..40usize, 1..7),
        oversampling in 1..7usize,
        threads in 0..5usize,
        later in 1..7usize,
    ) {
        let channels = vec![Channel::sensor("d", 0.0, 1.0, 0.1), Channel::motor("v", -1.0, 1.0)];
        let params = Params { oversampling, threads, ..Params::default() };
        let mut model = Model::new(channels, params).unwrap();
        proptest::prop_assert_eq!(model.cell_count(), 0);
        for &samples in &lengths {
            let sensors = (0..samples).map(|t| vec![t as f64 / samples as f64]).collect();
            model.add_demo(Demonstration::new(sensors, vec![vec![0.5]; samples])).unwrap();
        }
        let cores = std::thread::available_parallelism().map_or(1, |n| n.get());
        proptest::prop_assert_eq!(model.effective_threads(), if threads == 0 { cores } else { threads });
        let cells: usize = lengths.iter().sum::<usize>() * oversampling;
        proptest::prop_assert_eq!(model.cell_count(), cells);
        let replay = model.replay().unwrap();
        proptest::prop_assert_eq!(replay.cell_count(), cells);
        for (i, &samples) in lengths.iter().enumerate() {
            proptest::prop_assert_eq!(model.demo_length(i), Some(samples));
            proptest::prop_assert_eq!(replay.demo_length(i), Some(samples));
            proptest::prop_assert_eq!(replay.cells(i).unwrap().len(), samples * oversampling);
            proptest::prop_assert_eq!(replay.time_distribution(i).unwrap().len(), samples);
        }
        for beyond in [lengths.len(), lengths.len() + 1, usize::MAX] {
            proptest::prop_assert_eq!(model.demo_length(beyond), None);
            proptest::prop_assert_eq!(replay.demo_length(beyond), None);
        }
        // New parameters: the model answers for a replay made now, the old replay for itself.
        model.set_params(Params { oversampling: later, ..Params::default() }).unwrap();
        proptest::prop_assert_eq!(model.cell_count(), lengths.iter().sum::<usize>() * later);
        proptest::prop_assert_eq!(model.effective_threads(), 1);
        proptest::prop_assert_eq!(replay.cell_count(), cells);
    }
}

//! The three controllers on toy demonstration sets: each reproduces the
//! demonstrated command from what it looks at (time, sensors, sensors per step).

use btr_baselines::{time_limit, Controller, Demonstration, Dgp, Error, FitOptions, Ragp, Rpgp};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

fn options() -> FitOptions {
    // small fitting subsamples keep the debug-build tests fast
    FitOptions {
        restarts: 1,
        max_fit_points: 60,
        ..FitOptions::default()
    }
}

/// A time-driven profile: the command is a function of the time step only.
fn timed_command(t: usize) -> Vec<f64> {
    let s = t as f64 / 6.0;
    vec![s.sin(), 0.5 * s.cos()]
}

/// Three runs of the same timed profile; the sensors are noise.
fn timed_demos() -> Vec<Demonstration> {
    let mut rng = ChaCha8Rng::seed_from_u64(1);
    (0..3)
        .map(|_| {
            let sensors = (0..40)
                .map(|_| vec![rng.random_range(0.0..5.0), rng.random_range(0.0..1.0)])
                .collect();
            let motors = (0..40).map(timed_command).collect();
            (sensors, motors)
        })
        .collect()
}

/// A reactive mapping: the command is a function of the sensor only.
fn reactive_command(z: f64) -> Vec<f64> {
    vec![(z - 5.0).tanh(), 1.0 - (-0.4 * z).exp()]
}

/// Runs approaching a wall from different distances at different speeds.
fn reactive_demos() -> Vec<Demonstration> {
    [(10.0, 0.4), (8.0, 0.25), (9.0, 0.3), (10.0, 0.2)]
        .iter()
        .map(|&(start, speed)| {
            let steps = (start / speed) as usize;
            let z: Vec<f64> = (0..steps).map(|t| start - speed * t as f64).collect();
            (
                z.iter().map(|&v| vec![v]).collect(),
                z.iter().map(|&v| reactive_command(v)).collect(),
            )
        })
        .collect()
}

/// A per-step mapping: at step t the command depends on the sensor and on t.
fn replay_command(t: usize, z: f64) -> Vec<f64> {
    vec![(3.0 * z + t as f64 / 3.0).sin()]
}

/// Ten runs of 20 steps whose sensor spreads over [0, 1] across runs, and two
/// longer runs of 25 steps: steps 20–24 have only two samples.
fn replay_demos() -> Vec<Demonstration> {
    (0..12)
        .map(|d| {
            let (length, z0) = if d < 10 {
                (20, d as f64 / 9.0)
            } else {
                (25, 0.3 + 0.4 * (d - 10) as f64)
            };
            let z: Vec<f64> = (0..length).map(|t| z0 + 0.01 * t as f64).collect();
            let sensors = z.iter().map(|&v| vec![v]).collect();
            let motors = z
                .iter()
                .enumerate()
                .map(|(t, &v)| replay_command(t, v))
                .collect();
            (sensors, motors)
        })
        .collect()
}

fn close(got: &[f64], want: &[f64], tolerance: f64) -> bool {
    got.len() == want.len() && got.iter().zip(want).all(|(g, w)| (g - w).abs() < tolerance)
}

#[test]
fn dgp_replays_the_timed_profile_whatever_the_sensors() {
    let demos = timed_demos();
    let mut dgp = Dgp::train(&demos, &options()).unwrap();
    assert_eq!(dgp.name(), "DGP");
    dgp.reset();
    for t in 0..40 {
        let want = timed_command(t);
        for sensors in [[0.0, 0.0], [4.0, 0.9]] {
            let got = dgp.command(t, &sensors).unwrap();
            assert!(
                close(&got, &want, 0.02),
                "step {t}: {got:?} instead of {want:?}"
            );
        }
    }
    // long after the demonstrations, the zero-mean prior
    assert!(close(
        &dgp.command(400, &[1.0, 0.5]).unwrap(),
        &[0.0, 0.0],
        1e-6
    ));
}

#[test]
fn ragp_maps_sensors_to_commands_whatever_the_time() {
    let demos = reactive_demos();
    let mut ragp = Ragp::train(&demos, &options()).unwrap();
    assert_eq!(ragp.name(), "RaGP");
    for z in [0.5, 2.0, 4.5, 5.0, 7.3, 9.5] {
        let want = reactive_command(z);
        for t in [0, 17, 300] {
            let got = ragp.command(t, &[z]).unwrap();
            assert!(
                close(&got, &want, 0.02),
                "sensor {z} at step {t}: {got:?} instead of {want:?}"
            );
        }
    }
    // far outside the sensor range it has seen, the command decays to zero
    let lost = ragp.command(5, &[1000.0]).unwrap();
    assert!(close(&lost, &[0.0, 0.0], 1e-6), "{lost:?}");
}

#[test]
fn rpgp_maps_sensors_to_commands_step_by_step() {
    let demos = replay_demos();
    let mut rpgp = Rpgp::train(&demos, &options()).unwrap();
    assert_eq!(rpgp.name(), "RpGP");
    assert_eq!(
        rpgp.steps(),
        25,
        "one process per step of the longest demonstration"
    );
    for t in [0, 5, 12, 19] {
        assert_eq!(rpgp.regressor(t).unwrap().processes()[0].len(), 12);
        for z in [0.15, 0.5, 0.85] {
            let z = z + 0.01 * t as f64;
            let got = rpgp.command(t, &[z]).unwrap();
            let want = replay_command(t, z);
            assert!(
                close(&got, &want, 0.05),
                "step {t}, sensor {z}: {got:?} instead of {want:?}"
            );
        }
    }
    // the same reading means different commands at different steps
    let early = rpgp.command(2, &[0.5]).unwrap();
    let late = rpgp.command(14, &[0.5]).unwrap();
    assert!((early[0] - late[0]).abs() > 0.5, "{early:?} vs {late:?}");

    // steps 20–24: two samples each, hyperparameters of step 19, still conditioned on their samples
    for t in 20..25 {
        assert_eq!(rpgp.kernel_from(t), Some(19), "step {t}");
        assert_eq!(rpgp.regressor(t).unwrap().processes()[0].len(), 2);
        for (d, (sensors, motors)) in demos.iter().enumerate().skip(10) {
            let got = rpgp.command(t, &sensors[t]).unwrap();
            assert!(
                close(&got, &motors[t], 0.05),
                "step {t}, demonstration {d}: {got:?}"
            );
        }
    }
    assert_eq!(
        rpgp.kernel_from(7),
        Some(7),
        "a step with enough samples is fitted on its own"
    );
    // past the longest demonstration there is no data: zero command
    assert_eq!(rpgp.command(25, &[0.5]).unwrap(), vec![0.0]);
    assert_eq!(rpgp.command(10_000, &[0.5]).unwrap(), vec![0.0]);
}

#[test]
fn controllers_are_deterministic_and_cheap_to_share() {
    fn parallel_safe<T: Controller + Clone + Send + Sync>() {}
    parallel_safe::<Dgp>();
    parallel_safe::<Ragp>();
    parallel_safe::<Rpgp>();
    let demos = replay_demos();
    let mut a = Rpgp::train(&demos, &options()).unwrap();
    let mut b = Rpgp::train(&demos, &options()).unwrap();
    let mut c = a.clone();
    for t in [0, 10, 22] {
        let x = a.command(t, &[0.4]).unwrap();
        assert_eq!(x, b.command(t, &[0.4]).unwrap());
        assert_eq!(x, c.command(t, &[0.4]).unwrap());
    }
}

#[test]
fn runs_last_ten_percent_longer_than_the_longest_demonstration() {
    assert_eq!(time_limit(&replay_demos()), 28); // ⌈1.1 × 25⌉
    assert_eq!(time_limit(&timed_demos()), 44);
}

#[test]
fn bad_demonstrations_and_readings_are_named() {
    let none: Vec<Demonstration> = vec![];
    assert!(matches!(
        Dgp::train(&none, &options()),
        Err(Error::Empty(_))
    ));

    let mut demos = timed_demos();
    demos[2].1[7] = vec![1.0];
    let e = Ragp::train(&demos, &options()).unwrap_err();
    assert_eq!(
        e.to_string(),
        "demonstration 2: motor row 7 has 1 values, expected 2"
    );

    let mut demos = timed_demos();
    demos[1].0.pop();
    let e = Rpgp::train(&demos, &options()).unwrap_err();
    assert_eq!(
        e.to_string(),
        "demonstration 1: 39 sensor rows but 40 motor rows"
    );

    let mut demos = timed_demos();
    demos[0].0[3][1] = f64::NAN;
    let e = Dgp::train(&demos, &options()).unwrap_err();
    assert_eq!(
        e.to_string(),
        "demonstration 0: sensor row 3, column 1 is NaN, not a finite number"
    );

    let mut ragp = Ragp::train(&reactive_demos(), &options()).unwrap();
    assert_eq!(
        ragp.command(0, &[1.0, 2.0]).unwrap_err().to_string(),
        "RaGP: sensor vector has 2 values, the demonstrations have 1"
    );
    assert!(matches!(
        ragp.command(0, &[f64::NAN]),
        Err(Error::SensorNotFinite { index: 0, .. })
    ));
}

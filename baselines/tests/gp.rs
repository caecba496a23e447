//! The Gaussian-process regressor on synthetic data with known answers.

use btr_baselines::linalg::JITTER_MAX;
use btr_baselines::{
    log_marginal_likelihood, Error, FitOptions, GaussianProcess, LengthScales, MultiOutput,
    Regressor, SquaredExponential, TrainingSet,
};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

fn noise(rng: &mut ChaCha8Rng, sd: f64) -> f64 {
    // sum of uniforms: bounded, roughly normal, enough for a test
    (0..4).map(|_| rng.random_range(-1.0..1.0)).sum::<f64>() * sd * (3.0f64 / 4.0).sqrt()
}

fn sine_data(n: usize, sd: f64, seed: u64) -> TrainingSet {
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let xs: Vec<Vec<f64>> = (0..n)
        .map(|i| vec![6.0 * i as f64 / (n - 1) as f64])
        .collect();
    let ys: Vec<Vec<f64>> = xs
        .iter()
        .map(|x| vec![x[0].sin() + noise(&mut rng, sd)])
        .collect();
    TrainingSet::new(&xs, &ys).unwrap()
}

/// Two inputs on [0, 3]²; output 0 depends on x0 only, output 1 on both.
fn plane_function(x: &[f64]) -> [f64; 2] {
    [(2.0 * x[0]).sin(), (x[0] + 0.5 * x[1]).cos()]
}

fn plane_data(n: usize, seed: u64) -> TrainingSet {
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let xs: Vec<Vec<f64>> = (0..n)
        .map(|_| vec![rng.random_range(0.0..3.0), rng.random_range(0.0..3.0)])
        .collect();
    let ys: Vec<Vec<f64>> = xs
        .iter()
        .map(|x| {
            plane_function(x)
                .iter()
                .map(|v| v + noise(&mut rng, 0.02))
                .collect()
        })
        .collect();
    TrainingSet::new(&xs, &ys).unwrap()
}

#[test]
fn one_dimensional_fit_recovers_a_sine() {
    let data = sine_data(40, 0.05, 1);
    let (gp, report) = GaussianProcess::fit(&data, &FitOptions::default()).unwrap();
    let mut worst: f64 = 0.0;
    for i in 0..=100 {
        let x = 0.3 + 5.4 * i as f64 / 100.0;
        worst = worst.max((gp.predict_mean(&[x]).unwrap()[0] - x.sin()).abs());
    }
    assert!(
        worst < 0.08,
        "largest error {worst} with {:?}",
        report.kernel
    );
    // the noise the fit finds is the one in the data (sd 0.05), within a factor of 3
    let sd = report.kernel.noise_variance.sqrt();
    assert!((0.05 / 3.0..0.15).contains(&sd), "noise sd {sd}");
    // confident inside the data, back to the zero-mean prior far from it
    let inside = gp.predict(&[3.0]).unwrap();
    let far = gp.predict(&[60.0]).unwrap();
    assert!(
        inside.variance[0] < 0.01 * report.kernel.signal_variance,
        "{inside:?}"
    );
    assert!(
        far.mean[0].abs() < 1e-6 && (far.variance[0] - report.kernel.signal_variance).abs() < 1e-9
    );
}

#[test]
fn two_dimensional_fit_recovers_both_outputs_and_finds_the_irrelevant_input() {
    let data = plane_data(50, 2);
    let options = FitOptions {
        multi_output: MultiOutput::Independent,
        restarts: 1,
        ..FitOptions::default()
    };
    let regressor = Regressor::fit(&data, &options).unwrap();
    assert_eq!(regressor.processes().len(), 2);
    let mut rng = ChaCha8Rng::seed_from_u64(99);
    let mut square = [0.0; 2];
    let tests = 200;
    for _ in 0..tests {
        let x = [rng.random_range(0.2..2.8), rng.random_range(0.2..2.8)];
        let got = regressor.predict_mean(&x).unwrap();
        let want = plane_function(&x);
        for c in 0..2 {
            square[c] += (got[c] - want[c]).powi(2) / tests as f64;
        }
    }
    let rms = square.map(f64::sqrt);
    assert!(rms[0] < 0.05 && rms[1] < 0.05, "RMS errors {rms:?}");
    // output 0 ignores x1: its length scale there is much longer than along x0
    let k0 = regressor.processes()[0].kernel();
    assert!(k0.length_scales[1] > 5.0 * k0.length_scales[0], "{k0:?}");
}

#[test]
fn shared_process_and_shared_length_scale_also_fit() {
    let data = plane_data(60, 3);
    let options = FitOptions {
        length_scales: LengthScales::Shared,
        ..FitOptions::default()
    };
    let regressor = Regressor::fit(&data, &options).unwrap();
    assert_eq!(
        regressor.processes().len(),
        1,
        "both outputs in one process"
    );
    assert_eq!(regressor.kernels()[0].length_scales.len(), 1);
    let x = [1.3, 1.7];
    let got = regressor.predict_mean(&x).unwrap();
    let want = plane_function(&x);
    assert!(
        (got[0] - want[0]).abs() < 0.1 && (got[1] - want[1]).abs() < 0.1,
        "{got:?} vs {want:?}"
    );
    let p = regressor.predict(&x).unwrap();
    assert_eq!(p.mean, got);
    assert_eq!(p.variance[0], p.variance[1], "one process, one variance");
}

#[test]
fn fitting_improves_the_marginal_likelihood() {
    for (k, data) in [sine_data(30, 0.1, 4), plane_data(40, 5)]
        .iter()
        .enumerate()
    {
        let (gp, report) = GaussianProcess::fit(
            data,
            &FitOptions {
                seed: k as u64,
                ..FitOptions::default()
            },
        )
        .unwrap();
        let before = log_marginal_likelihood(data, &report.initial)
            .unwrap()
            .value;
        let after = log_marginal_likelihood(data, gp.kernel()).unwrap().value;
        assert!((before - report.initial_log_likelihood).abs() < 1e-9 * before.abs().max(1.0));
        assert!((after - report.log_likelihood).abs() < 1e-9 * after.abs().max(1.0));
        assert!((after - gp.log_marginal_likelihood()).abs() < 1e-9 * after.abs().max(1.0));
        assert!(
            after > before + 1.0,
            "data set {k}: ln p went from {before} to {after}"
        );
        assert_eq!(report.failed_starts, 0);
        assert!(report.evaluations > report.starts as u64);
        // and the optimum is a local maximum: no nearby point is better
        let theta = gp.kernel().log_params();
        for i in 0..theta.len() {
            for step in [-0.05, 0.05] {
                let mut t = theta.clone();
                t[i] += step;
                let v = log_marginal_likelihood(data, &SquaredExponential::from_log_params(&t))
                    .unwrap()
                    .value;
                assert!(
                    v <= after + 1e-6,
                    "data set {k}: moving log-parameter {i} by {step} improves {after} to {v}"
                );
            }
        }
    }
}

#[test]
fn analytic_gradient_matches_finite_differences() {
    let data = plane_data(25, 6);
    let kernels = [
        SquaredExponential::new(0.7, vec![0.8, 2.5], 0.03),
        SquaredExponential::new(1.9, vec![1.1], 0.2),
        SquaredExponential::new(0.3, vec![0.2, 0.4], 1e-3),
    ];
    for kernel in &kernels {
        let e = log_marginal_likelihood(&data, kernel).unwrap();
        let theta = kernel.log_params();
        assert_eq!(e.gradient.len(), theta.len());
        for i in 0..theta.len() {
            let h = 1e-5;
            let at = |delta: f64| {
                let mut t = theta.clone();
                t[i] += delta;
                log_marginal_likelihood(&data, &SquaredExponential::from_log_params(&t))
                    .unwrap()
                    .value
            };
            let numeric = (at(h) - at(-h)) / (2.0 * h);
            let error = (numeric - e.gradient[i]).abs();
            assert!(
                error < 1e-5 * numeric.abs().max(1.0),
                "{:?}: d/d{} analytic {} numeric {numeric}",
                kernel,
                kernel.param_names()[i],
                e.gradient[i]
            );
        }
    }
}

#[test]
fn fitting_is_deterministic_given_the_seed() {
    let data = plane_data(40, 7);
    let options = FitOptions {
        seed: 11,
        restarts: 3,
        ..FitOptions::default()
    };
    let a = Regressor::fit(&data, &options).unwrap();
    let b = Regressor::fit(&data, &options).unwrap();
    assert_eq!(a.kernels(), b.kernels());
    assert_eq!(
        a.predict_mean(&[1.0, 2.0]).unwrap(),
        b.predict_mean(&[1.0, 2.0]).unwrap()
    );
}

#[test]
fn large_training_sets_are_subsampled_to_the_caps() {
    let data = sine_data(300, 0.05, 8);
    let options = FitOptions {
        max_points: 80,
        max_fit_points: 30,
        ..FitOptions::default()
    };
    let (gp, report) = GaussianProcess::fit(&data, &options).unwrap();
    assert_eq!(gp.len(), 80);
    assert_eq!(report.fit_points, 30);
    assert!((gp.predict_mean(&[2.0]).unwrap()[0] - 2f64.sin()).abs() < 0.1);
}

#[test]
fn duplicate_inputs_without_noise_get_bounded_jitter() {
    let xs = vec![vec![1.0], vec![1.0], vec![2.0]];
    let ys = vec![vec![0.5], vec![0.5], vec![-0.5]];
    let data = TrainingSet::new(&xs, &ys).unwrap();
    let gp = GaussianProcess::new(&data, SquaredExponential::new(1.0, vec![1.0], 1e-20)).unwrap();
    assert!(
        gp.jitter() > 0.0 && gp.jitter() <= JITTER_MAX,
        "jitter {}",
        gp.jitter()
    );
    let at_one = gp.predict_mean(&[1.0]).unwrap()[0];
    assert!((at_one - 0.5).abs() < 1e-3, "{at_one}");
}

#[test]
fn bad_training_data_and_queries_are_named() {
    let ragged = TrainingSet::new(&[vec![1.0, 2.0], vec![3.0]], &[vec![0.0], vec![1.0]]);
    assert_eq!(
        ragged,
        Err(Error::RaggedRow {
            what: "input".into(),
            row: 1,
            got: 1,
            expected: 2
        })
    );
    let nan = TrainingSet::new(&[vec![1.0], vec![2.0]], &[vec![0.0], vec![f64::NAN]]).unwrap_err();
    assert!(nan.to_string().contains("target row 1, column 0"), "{nan}");
    assert_eq!(
        TrainingSet::new(&[vec![1.0]], &[vec![0.0], vec![1.0]]),
        Err(Error::LengthMismatch {
            inputs: 1,
            targets: 2
        })
    );
    assert!(matches!(TrainingSet::new(&[], &[]), Err(Error::Empty(_))));

    let data = sine_data(10, 0.0, 9);
    let gp = GaussianProcess::new(&data, SquaredExponential::new(1.0, vec![1.0], 0.01)).unwrap();
    assert_eq!(
        gp.predict_mean(&[1.0, 2.0]),
        Err(Error::QueryDimension {
            got: 2,
            expected: 1
        })
    );
    assert!(matches!(
        gp.predict(&[f64::INFINITY]),
        Err(Error::QueryNotFinite { index: 0, .. })
    ));
    assert!(matches!(
        GaussianProcess::new(&data, SquaredExponential::new(1.0, vec![0.0], 0.01)),
        Err(Error::Hyperparameter { .. })
    ));
    let bad = FitOptions {
        max_iters: 0,
        ..FitOptions::default()
    };
    assert!(matches!(
        GaussianProcess::fit(&data, &bad),
        Err(Error::Option(_))
    ));
}

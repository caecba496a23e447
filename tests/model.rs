//! Unit-level checks of each stage through the public API, against straightforward
//! computations of SPEC §4–§7 written here.

mod common;

use btr::jump::jump_factors;
use btr::observation::{Scaled, SensorModel};
use btr::{
    Channel, CommandMode, Demonstration, ErrorKind, Model, Normalization, ObservationModel, Params,
    TimeWindow,
};
use common::{snapshot, total_mass};
use std::f64::consts::{PI, SQRT_2};

// ---------------------------------------------------------------- fixtures

/// Two sensors, two motors, three demonstrations of different lengths.
fn three_demo_model(params: Params) -> Model {
    let channels = vec![
        Channel::sensor("range", 0.0, 4.0, 0.2),
        Channel::motor("speed", -1.0, 1.0),
        Channel::sensor("bearing", -1.0, 1.0, 0.1),
        Channel::motor("turn", -2.0, 2.0),
    ];
    let mut model = Model::new(channels, params).unwrap();
    for (i, length) in [12usize, 8, 15].into_iter().enumerate() {
        let phase = i as f64;
        let sensors = (0..length)
            .map(|t| {
                let x = t as f64;
                vec![
                    3.5 - 0.2 * x - 0.3 * phase,
                    (0.4 * x + 1.7 * phase).sin() * 0.9,
                ]
            })
            .collect();
        let motors = (0..length)
            .map(|t| {
                let x = t as f64;
                vec![0.8 - 0.05 * x - 0.2 * phase, (0.3 * x + phase).cos() * 1.5]
            })
            .collect();
        model
            .add_demo(Demonstration::new(sensors, motors).with_name(&format!("d{i}")))
            .unwrap();
    }
    model
}

/// The recorded sensor row of demonstration `i` at sample `t`.
fn recorded(model: &Model, i: usize, t: usize) -> Vec<f64> {
    model.demonstration(i).unwrap().sensors[t].clone()
}

fn close(a: f64, b: f64, rel: f64) -> bool {
    (a - b).abs() <= rel * a.abs().max(b.abs()) + 1e-300
}

// ---------------------------------------------------------------- SPEC §4: window

/// SPEC §4, written out directly.
fn spec_window(theta: f64, cr: usize, cut: f64) -> Vec<f64> {
    let f = |x: f64| {
        (-(x.ln() * x.ln()) / (2.0 * theta * theta)).exp() / (x * theta * (2.0 * PI).sqrt())
    };
    let mode = f((-theta * theta).exp());
    let mut w = vec![0.0];
    for j in 1..=cr {
        w.push(f(j as f64 / cr as f64));
    }
    while *w.last().unwrap() > cut * mode {
        w.push(f(w.len() as f64 / cr as f64));
    }
    let sum: f64 = w.iter().sum();
    w.iter().map(|v| v / sum).collect()
}

#[test]
fn window_matches_spec_construction() {
    for (theta, cr, cut) in [
        (0.3, 3, 0.02),
        (0.05, 4, 0.02),
        (0.5, 1, 0.02),
        (1.0, 2, 0.1),
        (0.3, 3, 0.5),
        (0.3, 6, 0.001),
        (3.0, 4, 0.02),
    ] {
        let what = format!("theta_tau {theta}, oversampling {cr}, window_cut {cut}");
        let got = TimeWindow::new(theta, cr, cut).unwrap();
        let want = spec_window(theta, cr, cut);
        assert_eq!(got.len(), want.len(), "{what}: W");
        assert_eq!(got.weights()[0], 0.0, "{what}: w[0]");
        for (j, (g, w)) in got.weights().iter().zip(&want).enumerate() {
            assert!(close(*g, *w, 1e-13), "{what}: w[{j}] = {g}, want {w}");
        }
        assert!(
            (got.weights().iter().sum::<f64>() - 1.0).abs() < 1e-14,
            "{what}: sum"
        );
    }
}

#[test]
fn window_cut_keeps_the_first_value_at_or_below_the_cut() {
    let f = |x: f64, theta: f64| {
        (-(x.ln() * x.ln()) / (2.0 * theta * theta)).exp() / (x * theta * (2.0 * PI).sqrt())
    };
    for (theta, cr, cut) in [
        (0.3, 3, 0.02),
        (0.05, 4, 0.02),
        (1.0, 2, 0.1),
        (0.3, 6, 0.001),
    ] {
        let w = TimeWindow::new(theta, cr, cut).unwrap();
        let threshold = cut * f((-theta * theta).exp(), theta);
        let last = w.len() - 1;
        assert!(last > cr, "the window goes beyond x = 1 here");
        // Before normalisation: the last kept value is ≤ the cut, the one before it above.
        assert!(f(last as f64 / cr as f64, theta) <= threshold);
        assert!(f((last - 1) as f64 / cr as f64, theta) > threshold);
    }
    // When even f(1) is below the cut, the window is exactly w[0..=C_r].
    let (theta, cr) = (3.0, 4);
    let w = TimeWindow::new(theta, cr, 0.02).unwrap();
    assert!(f(1.0, theta) <= 0.02 * f((-theta * theta).exp(), theta));
    assert_eq!(w.len(), cr + 1);
}

#[test]
fn replay_uses_the_window_of_its_parameters() {
    let params = Params {
        theta_tau: 0.5,
        oversampling: 2,
        window_cut: 0.05,
        ..Params::default()
    };
    let replay = three_demo_model(params).replay().unwrap();
    assert_eq!(
        replay.window().weights(),
        TimeWindow::new(0.5, 2, 0.05).unwrap().weights()
    );
}

#[test]
fn prediction_moves_mass_forward_and_piles_it_up_at_the_end() {
    let params = Params {
        theta_tau: 0.5,
        oversampling: 2,
        ..Params::default()
    };
    let model = three_demo_model(params);
    let mut replay = model.replay().unwrap();
    // A few steps to spread the mass, then a prediction checked cell by cell.
    for t in 0..6 {
        replay.step(&recorded(&model, 1, t)).unwrap();
    }
    let w = replay.window().weights().to_vec();
    let before: Vec<Vec<f64>> = (0..3).map(|i| replay.cells(i).unwrap().to_vec()).collect();
    replay.predict();
    for (i, cells) in before.iter().enumerate() {
        let n = cells.len();
        let mut want = vec![0.0; n];
        for (c, &p) in cells.iter().enumerate() {
            for (j, &wj) in w.iter().enumerate() {
                want[(c + j).min(n - 1)] += p * wj;
            }
        }
        let got = replay.cells(i).unwrap();
        for c in 0..n {
            assert!(
                (got[c] - want[c]).abs() <= 1e-15,
                "demo {i} cell {c}: {} vs {}",
                got[c],
                want[c]
            );
        }
        let (mass_before, mass_after): (f64, f64) = (cells.iter().sum(), got.iter().sum());
        assert!(
            (mass_before - mass_after).abs() < 1e-15,
            "demo {i} keeps its mass"
        );
    }
    // The last cell of the shortest demonstration now holds mass that passed its end.
    assert!(*replay.cells(1).unwrap().last().unwrap() > 0.0);
}

// ---------------------------------------------------------------- SPEC §6: observation model

struct SensorSpec {
    model: ObservationModel,
    min: f64,
    max: f64,
    sigma: f64,
    normalization: Normalization,
    alpha: f64,
    epsilon: f64,
    weight: f64,
}

impl SensorSpec {
    fn new(model: ObservationModel, normalization: Normalization) -> Self {
        SensorSpec {
            model,
            min: -2.0,
            max: 3.0,
            sigma: 0.4,
            normalization,
            alpha: 0.05,
            epsilon: 1e-150,
            weight: 1.0,
        }
    }

    /// (normalised value, normalised σ, R) per SPEC §2.
    fn normalise(&self, x: f64) -> f64 {
        match self.normalization {
            Normalization::Range => (x - self.min) * 2.0 / (self.max - self.min) - 1.0,
            Normalization::None => x,
        }
    }

    fn sigma_n(&self) -> f64 {
        match self.normalization {
            Normalization::Range => self.sigma * 2.0 / (self.max - self.min),
            Normalization::None => self.sigma,
        }
    }

    fn range(&self) -> f64 {
        match self.normalization {
            Normalization::Range => 2.0,
            Normalization::None => self.max - self.min,
        }
    }

    fn sensor_model(&self) -> SensorModel {
        SensorModel {
            model: self.model,
            sigma: self.sigma,
            scale: match self.normalization {
                Normalization::Range => 2.0 / (self.max - self.min),
                Normalization::None => 1.0,
            },
            alpha: self.alpha,
            epsilon: self.epsilon,
            range: self.range(),
            weight: self.weight,
        }
    }

    /// seg(a, b) of SPEC §6, normalised values.
    fn seg(&self, a: f64, b: f64, z: f64) -> f64 {
        let s = self.sigma_n();
        if (b - a).abs() < 1e-150 {
            return match self.model {
                ObservationModel::Gaussian => {
                    (-(a - z) * (a - z) / (2.0 * s * s)).exp() / (s * (2.0 * PI).sqrt()) / 2.0
                }
                ObservationModel::Cauchy => 1.0 / (PI * s * (1.0 + ((a - z) / s).powi(2))) / 2.0,
            };
        }
        match self.model {
            ObservationModel::Gaussian => {
                (libm::erf((b - z) / (SQRT_2 * s)) - libm::erf((a - z) / (SQRT_2 * s)))
                    / (4.0 * (b - a))
            }
            ObservationModel::Cauchy => {
                (((b - z) / s).atan() - ((a - z) / s).atan()) / (2.0 * PI * (b - a))
            }
        }
    }

    /// d_t of SPEC §6 for every t (normalised values).
    fn densities(&self, recorded: &[f64], z: f64) -> Vec<f64> {
        let s: Vec<f64> = recorded.iter().map(|&x| self.normalise(x)).collect();
        let z = self.normalise(z);
        let n = s.len();
        (0..n)
            .map(|t| {
                if t == 0 {
                    2.0 * self.seg(s[0], s[1], z)
                } else if t == n - 1 {
                    2.0 * self.seg(s[n - 2], s[n - 1], z)
                } else {
                    self.seg(s[t - 1], s[t], z) + self.seg(s[t], s[t + 1], z)
                }
            })
            .collect()
    }

    /// factor_k(t) of SPEC §6 for every t.
    fn factors(&self, recorded: &[f64], z: f64) -> Vec<f64> {
        self.densities(recorded, z)
            .into_iter()
            .map(|d| {
                ((1.0 - self.alpha) * (d + self.epsilon) + self.alpha / self.range())
                    .powf(self.weight)
            })
            .collect()
    }

    /// The library's factors, through `SensorModel::apply` from a likelihood of 1.
    fn applied(&self, recorded: &[f64], z: f64) -> Vec<Scaled> {
        let mut shared = vec![0.0; recorded.len()];
        let mut like = vec![Scaled::ONE; recorded.len()];
        self.sensor_model()
            .apply(recorded, z, &mut shared, &mut like);
        like
    }
}

fn value(s: Scaled) -> f64 {
    s.relative(0)
}

fn ln_value(s: Scaled) -> f64 {
    s.mantissa.ln() + s.exponent as f64 * std::f64::consts::LN_2
}

const MODELS: [ObservationModel; 2] = [ObservationModel::Gaussian, ObservationModel::Cauchy];
const NORMALISATIONS: [Normalization; 2] = [Normalization::Range, Normalization::None];

#[test]
fn segment_likelihood_matches_spec() {
    let recorded = [0.1, 0.4, 0.3, 1.2, 1.25, -0.6, 0.0, 2.1];
    for model in MODELS {
        for normalization in NORMALISATIONS {
            for (alpha, epsilon, weight) in [
                (0.05, 1e-150, 1.0),
                (0.0, 0.0, 1.0),
                (0.2, 1e-100, 0.5),
                (0.01, 1e-150, 2.5),
            ] {
                let spec = SensorSpec {
                    alpha,
                    epsilon,
                    weight,
                    ..SensorSpec::new(model, normalization)
                };
                for z in [-0.9, 0.0, 0.35, 1.22, 2.5] {
                    let want = spec.factors(&recorded, z);
                    let got = spec.applied(&recorded, z);
                    for t in 0..recorded.len() {
                        assert!(
                            close(value(got[t]), want[t], 1e-10),
                            "{model:?} {normalization:?} α {alpha} ε {epsilon} weight {weight} \
                             z {z} t {t}: got {}, want {}",
                            value(got[t]),
                            want[t]
                        );
                    }
                }
            }
        }
    }
}

#[test]
fn equal_consecutive_values_use_the_density_branch() {
    // Runs of equal recorded values: segments of length 0, including at both ends.
    let recorded = [0.5, 0.5, 0.5, 1.0, 1.4, 1.4];
    for model in MODELS {
        for normalization in NORMALISATIONS {
            let spec = SensorSpec::new(model, normalization);
            for z in [0.5, 0.7, 1.4, -1.0] {
                let got = spec.applied(&recorded, z);
                let want = spec.factors(&recorded, z);
                for t in 0..recorded.len() {
                    assert!(
                        close(value(got[t]), want[t], 1e-10),
                        "{model:?} {normalization:?} z {z} t {t}: got {}, want {}",
                        value(got[t]),
                        want[t]
                    );
                }
                // t = 0 and t = 1 sit in the run: both are the plain density at 0.5.
                let sigma = spec.sigma_n();
                let u = (spec.normalise(0.5) - spec.normalise(z)) / sigma;
                let density = match model {
                    ObservationModel::Gaussian => {
                        (-u * u / 2.0).exp() / (sigma * (2.0 * PI).sqrt())
                    }
                    ObservationModel::Cauchy => 1.0 / (PI * sigma * (1.0 + u * u)),
                };
                let f = (1.0 - spec.alpha) * (density + spec.epsilon) + spec.alpha / spec.range();
                assert!(close(value(got[0]), f, 1e-12), "{model:?} t 0");
                assert!(close(value(got[1]), f, 1e-12), "{model:?} t 1");
            }
        }
    }
    // Values that differ by less than 1e-150 (normalised) count as equal too.
    let recorded = [1e-160, 2e-160, 0.3];
    for model in MODELS {
        let spec = SensorSpec {
            min: -1.0,
            max: 1.0,
            ..SensorSpec::new(model, Normalization::None)
        };
        let got = spec.applied(&recorded, 0.1);
        let want = spec.factors(&recorded, 0.1);
        for t in 0..3 {
            assert!(close(value(got[t]), want[t], 1e-10), "{model:?} t {t}");
        }
        assert!(close(
            value(got[0]),
            value(spec.applied(&[0.0, 0.0], 0.1)[0]),
            1e-12
        ));
    }
}

#[test]
fn ends_double_their_single_segment() {
    for model in MODELS {
        let spec = SensorSpec {
            alpha: 0.0,
            epsilon: 0.0,
            ..SensorSpec::new(model, Normalization::None)
        };
        // Two samples: d_0 = d_1 = 2·seg(s_0, s_1) = the mean density over the segment.
        let got = spec.applied(&[0.2, 1.0], 0.5);
        let s = spec.sigma;
        let mean_density = match model {
            ObservationModel::Gaussian => {
                (libm::erf(0.5 / (SQRT_2 * s)) - libm::erf(-0.3 / (SQRT_2 * s))) / (2.0 * 0.8)
            }
            ObservationModel::Cauchy => ((0.5 / s).atan() - (-0.3 / s).atan()) / (PI * 0.8),
        };
        assert!(close(value(got[0]), mean_density, 1e-12), "{model:?}");
        assert!(close(value(got[1]), mean_density, 1e-12), "{model:?}");
        // Longer: the first and last use one segment each, doubled.
        let recorded = [0.0, 0.6, 0.9, 1.7];
        let got = spec.applied(&recorded, 0.8);
        let two = spec.applied(&recorded[..2], 0.8);
        let tail = spec.applied(&recorded[2..], 0.8);
        assert!(
            close(value(got[0]), value(two[0]), 1e-14),
            "{model:?} first"
        );
        assert!(
            close(value(got[3]), value(tail[1]), 1e-14),
            "{model:?} last"
        );
    }
}

#[test]
fn density_of_every_sample_integrates_to_one() {
    // d_t as a function of the reading is a proper density (SPEC §6), ends included.
    let recorded = [0.0, 0.3, 0.3, 0.8, 0.5, 1.0];
    let spec = SensorSpec {
        min: -5.0,
        max: 6.0,
        sigma: 0.1,
        alpha: 0.0,
        epsilon: 0.0,
        ..SensorSpec::new(ObservationModel::Gaussian, Normalization::None)
    };
    let (from, to, h) = (-1.5, 2.5, 0.001);
    let steps = ((to - from) / h) as usize;
    let mut integral = vec![0.0; recorded.len()];
    for j in 0..=steps {
        let z = from + j as f64 * h;
        let weight = if j == 0 || j == steps { 0.5 } else { 1.0 };
        for (sum, l) in integral.iter_mut().zip(spec.applied(&recorded, z)) {
            *sum += weight * h * value(l);
        }
    }
    for (t, sum) in integral.iter().enumerate() {
        assert!((sum - 1.0).abs() < 1e-6, "∫ d_{t} = {sum}");
    }
}

/// ln seg(a, b) by Simpson's rule on the log density (independent of erf/atan).
fn ln_seg_quadrature(model: ObservationModel, a: f64, b: f64, z: f64, s: f64) -> f64 {
    let ln_density = |x: f64| match model {
        ObservationModel::Gaussian => {
            -(x - z) * (x - z) / (2.0 * s * s) - (s * (2.0 * PI).sqrt()).ln()
        }
        ObservationModel::Cauchy => -(PI * s * (1.0 + ((x - z) / s).powi(2))).ln(),
    };
    let n = 20_000;
    let h = (b - a) / n as f64;
    let terms: Vec<f64> = (0..=n)
        .map(|j| {
            let w = if j == 0 || j == n {
                1.0
            } else if j % 2 == 1 {
                4.0
            } else {
                2.0
            };
            ln_density(a + j as f64 * h) + (w * h / 3.0_f64).ln()
        })
        .collect();
    let top = terms.iter().copied().fold(f64::NEG_INFINITY, f64::max);
    let integral = top + terms.iter().map(|t| (t - top).exp()).sum::<f64>().ln();
    integral - (2.0 * (b - a)).ln()
}

#[test]
fn far_tail_likelihood_stays_exact_in_log_space() {
    // α = ε = 0 and readings 40–2000 σ away: the plain formulas give 0, SPEC §6 does not.
    let recorded = [0.0, 0.1, 0.25, 0.3];
    for model in MODELS {
        let spec = SensorSpec {
            min: -1000.0,
            max: 1000.0,
            sigma: 0.01,
            alpha: 0.0,
            epsilon: 0.0,
            ..SensorSpec::new(model, Normalization::None)
        };
        for z in [0.7, -3.0, 20.0] {
            let got = spec.applied(&recorded, z);
            let ln_seg =
                |t: usize| ln_seg_quadrature(model, recorded[t], recorded[t + 1], z, spec.sigma);
            let ln_add = |a: f64, b: f64| a.max(b) + (-(a - b).abs()).exp().ln_1p();
            let want = [
                std::f64::consts::LN_2 + ln_seg(0),
                ln_add(ln_seg(0), ln_seg(1)),
                ln_add(ln_seg(1), ln_seg(2)),
                std::f64::consts::LN_2 + ln_seg(2),
            ];
            for t in 0..4 {
                assert!(got[t].mantissa > 0.0, "{model:?} z {z} t {t}: likelihood 0");
                let g = ln_value(got[t]);
                assert!(
                    (g - want[t]).abs() < 1e-6 * want[t].abs().max(1.0),
                    "{model:?} z {z} t {t}: ln got {g}, want {}",
                    want[t]
                );
            }
            // Closer samples are likelier, however far the reading.
            if z > 0.3 {
                assert!(ln_value(got[3]) > ln_value(got[0]), "{model:?} z {z}");
            }
        }
    }
}

#[test]
fn weight_is_an_exponent_on_the_factor() {
    let recorded = [0.1, 0.4, 0.3, 1.2];
    for model in MODELS {
        let plain = SensorSpec::new(model, Normalization::Range);
        let weighted = SensorSpec {
            weight: 3.5,
            ..SensorSpec::new(model, Normalization::Range)
        };
        let (p, w) = (
            plain.applied(&recorded, 0.5),
            weighted.applied(&recorded, 0.5),
        );
        for t in 0..recorded.len() {
            assert!(
                close(ln_value(w[t]), 3.5 * ln_value(p[t]), 1e-12),
                "{model:?} t {t}"
            );
        }
    }
}

// ---------------------------------------------------------------- SPEC §5: jumps

#[test]
fn jump_factor_with_one_demonstration_is_one() {
    for theta in [0.0, 1e-8, 0.5, 1.0] {
        for mass in [1.0, 0.3, 1e-200] {
            let mut f = [f64::NAN];
            jump_factors(theta, &[mass], &mut f);
            assert_eq!(f, [1.0], "θ_I {theta} mass {mass}");
        }
    }
}

#[test]
fn jump_factors_apply_the_jump_matrix() {
    let mass = [0.55, 0.25, 0.12, 0.06, 0.02];
    let n = mass.len();
    for theta in [0.0, 1e-8, 0.1, 0.5, 1.0] {
        let mut f = [0.0; 5];
        jump_factors(theta, &mass, &mut f);
        for i in 0..n {
            let tm: f64 = (0..n)
                .map(|j| {
                    let t = if i == j {
                        1.0 - theta
                    } else {
                        theta / (n - 1) as f64
                    };
                    t * mass[j]
                })
                .sum();
            assert!(close(f[i] * mass[i], tm, 1e-14), "θ_I {theta} row {i}");
        }
        // T is stochastic: the total mass is kept.
        let after: f64 = f.iter().zip(&mass).map(|(f, m)| f * m).sum();
        assert!(close(after, 1.0, 1e-15), "θ_I {theta}: total {after}");
    }
    // Two demonstrations, θ_I = 1: the masses swap.
    let mut f = [0.0; 2];
    jump_factors(1.0, &[0.8, 0.2], &mut f);
    assert!(close(f[0] * 0.8, 0.2, 1e-15) && close(f[1] * 0.2, 0.8, 1e-15));
}

#[test]
fn jump_with_theta_one_keeps_a_small_mass() {
    // θ_I = 1, two demonstrations: T swaps the masses exactly, (T·m)_0 = m_1.
    let mass = [1.0, 1e-20];
    let mut f = [0.0; 2];
    jump_factors(1.0, &mass, &mut f);
    assert!(
        close(f[0] * mass[0], 1e-20, 1e-12),
        "(T·m)_0 = {:e}",
        f[0] * mass[0]
    );
    assert!(
        close(f[1] * mass[1], 1.0, 1e-12),
        "(T·m)_1 = {:e}",
        f[1] * mass[1]
    );
    // Five demonstrations, θ_I = 0.999: (T·m)_0 = 0.001·m_0 + 0.999/4·Σ_{j≠0} m_j.
    let mass = [1.0, 1e-18, 2e-18, 0.0, 1e-18];
    let mut f = [0.0; 5];
    jump_factors(0.999, &mass, &mut f);
    let want = 0.001 + 0.999 / 4.0 * 4e-18;
    assert!(
        close(f[0] * mass[0], want, 1e-12),
        "(T·m)_0 = {:e}",
        f[0] * mass[0]
    );
}

#[test]
fn observation_applies_jumps_to_the_demonstration_masses() {
    let params = Params {
        theta_i: 0.3,
        ..Params::default()
    };
    let model = three_demo_model(params);
    let mut replay = model.replay().unwrap();
    for t in 0..4 {
        replay.step(&recorded(&model, 2, t)).unwrap();
    }
    let mass = replay.trajectory_probabilities().to_vec();
    let shapes: Vec<Vec<f64>> = (0..3)
        .map(|i| replay.time_distribution(i).unwrap())
        .collect();
    // An observation with every reading missing: only the jump acts.
    replay.observe(&[f64::NAN, f64::NAN]).unwrap();
    let total: f64 = mass.iter().sum();
    for i in 0..3 {
        let want = 0.7 * mass[i] + 0.15 * (total - mass[i]);
        let got = replay.trajectory_probabilities()[i];
        assert!(close(got, want, 1e-13), "demo {i}: {got} vs {want}");
        let shape = replay.time_distribution(i).unwrap();
        for (a, b) in shape.iter().zip(&shapes[i]) {
            assert!(
                (a - b).abs() < 1e-14,
                "demo {i} keeps its time distribution"
            );
        }
    }
}

// ---------------------------------------------------------------- SPEC §7: end test

#[test]
fn end_test_counts_the_last_end_steps_samples() {
    let params = Params {
        end_steps: 4,
        oversampling: 2,
        ..Params::default()
    };
    let model = three_demo_model(params);
    let mut replay = model.replay().unwrap();
    for t in 0..7 {
        let obs = recorded(&model, 0, t);
        let mut stages = replay.clone();
        let step = replay.step(&obs).unwrap();
        stages.observe(&obs).unwrap();
        let want: f64 = (0..3)
            .map(|i| {
                let cells = stages.cells(i).unwrap();
                cells[cells.len() - 4 * 2..].iter().sum::<f64>()
            })
            .sum();
        assert!(
            close(step.p_end, want, 1e-14),
            "step {t}: {} vs {want}",
            step.p_end
        );
        assert_eq!(step.finished, step.p_end > 0.9);
        assert!(close(stages.end_test().p_end, step.p_end, 1e-14));
    }
}

#[test]
fn end_steps_longer_than_a_demonstration_counts_all_of_it() {
    // end_steps = 10 > 8 samples of demo 1: all its mass is "at the end" from the start.
    let model = three_demo_model(Params {
        end_steps: 10,
        ..Params::default()
    });
    let replay = model.replay().unwrap();
    let status = replay.end_test();
    let want = 1.0 / 3.0; // only demo 1's cell 0 is within its last 10 samples
    assert!(
        close(status.p_end, want, 1e-15),
        "{} vs {want}",
        status.p_end
    );
    // Every demonstration shorter than end_steps: p_end is 1 and the replay is finished.
    let mut replay = three_demo_model(Params {
        end_steps: 20,
        ..Params::default()
    })
    .replay()
    .unwrap();
    let step = replay.step(&[3.0, 0.0]).unwrap();
    assert!((step.p_end - 1.0).abs() < 1e-15);
    assert!(step.finished);
}

#[test]
fn end_probability_one_never_finishes() {
    // SPEC §8 allows C_fp = 1, and finished = p_end > C_fp: p_end is a probability, so
    // such a replay is never finished, even with all the mass at the end.
    let channels = vec![
        Channel::sensor("a", 0.0, 1.0, 0.1),
        Channel::motor("v", 0.0, 1.0),
    ];
    let params = Params {
        end_steps: 50,
        end_probability: 1.0,
        theta_i: 0.3,
        ..Params::default()
    };
    let mut model = Model::new(channels, params).unwrap();
    for k in 0..7 {
        let sensors = (0..5)
            .map(|t| vec![(t as f64 * 0.1 * k as f64 + 0.1) % 1.0])
            .collect();
        model
            .add_demo(Demonstration::new(sensors, vec![vec![0.1]; 5]))
            .unwrap();
    }
    let mut replay = model.replay().unwrap();
    for t in 0..40 {
        let step = replay.step(&[(t as f64 * 0.37) % 1.0]).unwrap();
        assert!(step.p_end <= 1.0, "step {t}: p_end = {:e}", step.p_end);
        assert!(
            !step.finished,
            "step {t}: finished with p_end = {:e}",
            step.p_end
        );
    }
}

// ---------------------------------------------------------------- replay API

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

// ---------------------------------------------------------------- serialisation

/// Models covering every parameter, a weighted sensor and clamped values.
fn round_trip_models() -> Vec<Model> {
    let params = [
        Params::default(),
        Params {
            theta_tau: 0.45,
            theta_i: 0.02,
            alpha: 0.0,
            oversampling: 2,
            window_cut: 0.03,
            end_steps: 3,
            end_probability: 0.6,
            obs_epsilon: 0.0,
            normalization: Normalization::None,
            observation_model: ObservationModel::Cauchy,
            command_mode: CommandMode::MostLikely,
            threads: 2,
        },
    ];
    params
        .into_iter()
        .map(|params| {
            let base = three_demo_model(params);
            let channels: Vec<Channel> = base
                .channels()
                .iter()
                .map(|c| match c.name.as_str() {
                    "bearing" => c.clone().with_weight(0.5),
                    _ => c.clone(),
                })
                .collect();
            let mut model = Model::new(channels, base.params().clone()).unwrap();
            for i in 0..base.demo_count() {
                model
                    .add_demo(base.demonstration(i).unwrap())
                    .unwrap();
            }
            model
                .add_demo(Demonstration::new(
                    vec![vec![9.0, -5.0], vec![-1.0, 5.0], vec![2.0, 0.0]],
                    vec![vec![3.0, -3.0], vec![0.0, 0.0], vec![-3.0, 3.0]],
                ))
                .unwrap();
            model
        })
        .collect()
}

fn round_trip_observation(t: usize) -> [f64; 2] {
    [
        3.6 - 0.22 * t as f64,
        if t % 5 == 4 { f64::NAN } else { 0.3 },
    ]
}

#[test]
fn json_round_trip_replays_identically() {
    for model in round_trip_models() {
        let text = model.to_json_string();
        let back = Model::from_json(&text).unwrap();
        assert_eq!(back.channels(), model.channels());
        assert_eq!(back.params(), model.params());
        assert_eq!(
            back.demonstration(3).unwrap().sensors[0],
            [4.0, -1.0],
            "clamped"
        );
        for i in 0..model.demo_count() {
            assert_eq!(back.demonstration(i), model.demonstration(i), "demo {i}");
        }
        let (mut a, mut b) = (model.replay().unwrap(), back.replay().unwrap());
        for t in 0..14 {
            let obs = round_trip_observation(t);
            assert_eq!(a.step(&obs).unwrap(), b.step(&obs).unwrap(), "step {t}");
        }
        assert_eq!(snapshot(&a), snapshot(&b));
        assert_eq!(
            back.to_json_string(),
            text,
            "a second trip gives the same text"
        );
    }
}

#[test]
fn mean_command_never_leaves_the_recorded_range() {
    // Every recorded speed is the channel maximum: U = Σ p · 1 must not exceed 1.
    let channels = vec![
        Channel::sensor("a", 0.0, 1.0, 0.05),
        Channel::sensor("b", 0.0, 1.0, 0.3),
        Channel::motor("speed", -1.0, 1.0),
    ];
    let mut model = Model::new(channels, Params::default()).unwrap();
    for k in 0..5 {
        let sensors = (0..9)
            .map(|t| vec![((t + k) as f64 * 0.37) % 1.0, (k as f64 * 0.21) % 1.0])
            .collect();
        model
            .add_demo(Demonstration::new(sensors, vec![vec![1.0]; 9]))
            .unwrap();
    }
    let mut replay = model.replay().unwrap();
    for t in 0..30 {
        let step = replay.step(&[(t as f64 * 0.61) % 1.0, 0.4]).unwrap();
        assert!(
            step.command[0] <= 1.0,
            "step {t}: {:e}",
            step.command[0] - 1.0
        );
    }
}

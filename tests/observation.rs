//! SPEC §6, the observation model: segment likelihoods, the density branch, the ends,
//! far tails in log space and the weight exponent, through the public API against
//! straightforward computations written here.

mod common;

use btr::observation::{Scaled, SensorModel};
use btr::{Normalization, ObservationModel};
use common::fixtures::close;
use std::f64::consts::{PI, SQRT_2};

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

//! A straightforward transcription of SPEC §4–§7, §15 and §16, the way the authors' loops compute
//! it: every latent cell evaluates its sample's likelihood afresh, two erf (or atan)
//! per segment, as a plain product. It is the baseline of `btr-dev bench` and an
//! independent oracle for the tests; it has none of [`btr::Replay`]'s care for
//! speed or for products that leave the range of `f64`.

use btr::channel::Channel;
use btr::error::{Error, ErrorKind, Result};
use btr::model::Model;
use btr::params::{ObservationModel, Params};
use btr::window::TimeWindow;
use std::f64::consts::PI;

/// One demonstration's normalised sensor rows `[t][k]` and motor rows `[t][m]`.
type Rows = (Vec<Vec<f64>>, Vec<Vec<f64>>);

/// The posterior over (demonstration, cell), computed the plain way.
#[derive(Clone, Debug)]
pub struct ReferenceReplay {
    params: Params,
    sensors: Vec<Channel>,
    /// Per demonstration: normalised sensor rows `[t][k]` and motor rows `[t][m]`.
    demos: Vec<Rows>,
    window: Vec<f64>,
    /// p(i, c).
    pub cells: Vec<Vec<f64>>,
    /// s_t of the last step (SPEC §15), 0 before any.
    pub surprise: f64,
    /// The lost detector (SPEC §16) on the steps' surprises.
    pub detector: ReferenceDetector,
}

/// SPEC §16 read plainly: every surprise kept, the mean of the last W recomputed.
#[derive(Clone, Debug)]
pub struct ReferenceDetector {
    window: usize,
    threshold: Option<f64>,
    hysteresis: f64,
    /// s_t of every step with a reading that weighs, in order.
    pub surprises: Vec<f64>,
    /// The statistic S_t after the last such step (0 before any).
    pub statistic: f64,
    /// Whether the replay is lost.
    pub lost: bool,
}

impl ReferenceDetector {
    /// The detector of `params`, tracking, with nothing seen.
    pub fn new(params: &Params) -> Self {
        ReferenceDetector {
            window: params.lost_window,
            threshold: params.lost_threshold,
            hysteresis: params.lost_hysteresis,
            surprises: Vec::new(),
            statistic: 0.0,
            lost: false,
        }
    }

    /// Takes the surprise of a step whose readings weigh.
    pub fn update(&mut self, surprise: f64) {
        self.surprises.push(surprise);
        let n = self.surprises.len();
        let last = &self.surprises[n.saturating_sub(self.window)..];
        self.statistic = last.iter().sum::<f64>() / last.len() as f64;
        if let Some(h) = self.threshold {
            self.lost = if self.lost {
                self.statistic > h - self.hysteresis
            } else {
                n >= self.window && self.statistic > h
            };
        }
    }
}

impl ReferenceReplay {
    /// The initial state of SPEC §3 for `model`.
    pub fn new(model: &Model) -> Result<Self> {
        let n = model.demo_count();
        if n == 0 {
            return Err(Error::new(ErrorKind::NoDemonstrations, "no demonstrations"));
        }
        let params = model.params().clone();
        let sensors: Vec<Channel> = model.sensor_channels().into_iter().cloned().collect();
        let norm = |k: usize, x: f64| {
            let (a, b) = params.normalization.affine(&sensors[k]);
            sensors[k].clamp(x) * a + b
        };
        let demos = (0..n)
            .map(|i| {
                let d = model.demonstration(i).expect("index in range");
                let s: Vec<Vec<f64>> = d
                    .sensors
                    .iter()
                    .map(|row| row.iter().enumerate().map(|(k, &x)| norm(k, x)).collect())
                    .collect();
                (s, d.motors)
            })
            .collect::<Vec<_>>();
        let window = TimeWindow::new(params.theta_tau, params.oversampling, params.window_cut)?
            .weights()
            .to_vec();
        let cells = demos
            .iter()
            .map(|(s, _): &Rows| {
                let mut c = vec![0.0; s.len() * params.oversampling];
                c[0] = 1.0 / n as f64;
                c
            })
            .collect();
        Ok(ReferenceReplay {
            detector: ReferenceDetector::new(&params),
            surprise: 0.0,
            params,
            sensors,
            demos,
            window,
            cells,
        })
    }

    /// seg(a, b) of SPEC §6 for reading z and scale σ (normalised units).
    fn seg(&self, a: f64, b: f64, z: f64, sigma: f64) -> f64 {
        let gaussian = self.params.observation_model == ObservationModel::Gaussian;
        if (b - a).abs() < 1e-150 {
            let density = if gaussian {
                (-(a - z) * (a - z) / (2.0 * sigma * sigma)).exp() / (sigma * (2.0 * PI).sqrt())
            } else {
                1.0 / (PI * sigma * (1.0 + ((a - z) / sigma).powi(2)))
            };
            return density / 2.0;
        }
        if gaussian {
            let s = 2f64.sqrt() * sigma;
            (libm::erf((b - z) / s) - libm::erf((a - z) / s)) / (4.0 * (b - a))
        } else {
            (((b - z) / sigma).atan() - ((a - z) / sigma).atan()) / (2.0 * PI * (b - a))
        }
    }

    /// like_i(t) = Π_k factor_k(t) for the normalised readings `z` (NaN = missing).
    fn likelihood(&self, i: usize, t: usize, z: &[f64]) -> f64 {
        let s = &self.demos[i].0;
        let last = s.len() - 1;
        let p = &self.params;
        let mut like = 1.0;
        for (k, channel) in self.sensors.iter().enumerate() {
            if z[k].is_nan() {
                continue;
            }
            let sigma = channel.sigma.unwrap() * p.normalization.affine(channel).0;
            let d = match t {
                0 => 2.0 * self.seg(s[0][k], s[1][k], z[k], sigma),
                _ if t == last => 2.0 * self.seg(s[t - 1][k], s[t][k], z[k], sigma),
                _ => {
                    self.seg(s[t - 1][k], s[t][k], z[k], sigma)
                        + self.seg(s[t][k], s[t + 1][k], z[k], sigma)
                }
            };
            let range = p.normalization.range(channel);
            let factor = (1.0 - p.alpha) * (d + p.obs_epsilon) + p.alpha / range;
            like *= factor.powf(channel.weight);
        }
        like
    }

    /// One step of SPEC §7; returns (command, p_end).
    pub fn step(&mut self, observation: &[f64]) -> Result<(Vec<f64>, f64)> {
        let p = self.params.clone();
        let n = self.cells.len();
        let z: Vec<f64> = observation
            .iter()
            .enumerate()
            .map(|(k, &x)| {
                let (a, b) = p.normalization.affine(&self.sensors[k]);
                if x.is_nan() {
                    x
                } else {
                    self.sensors[k].clamp(x) * a + b
                }
            })
            .collect();
        // §5: jump factors from the full matrix.
        let mass: Vec<f64> = self.cells.iter().map(|c| c.iter().sum()).collect();
        let jump: Vec<f64> = (0..n)
            .map(|i| {
                if n == 1 {
                    return 1.0;
                }
                let tm: f64 = (0..n)
                    .map(|j| if i == j { 1.0 - p.theta_i } else { p.theta_i / (n - 1) as f64 } * mass[j])
                    .sum();
                if mass[i] > 0.0 {
                    tm / mass[i]
                } else {
                    0.0
                }
            })
            .collect();
        // §7.1: observe, per cell, and normalise.
        let cr = p.oversampling;
        let mut next = self.cells.clone();
        for i in 0..n {
            for c in 0..next[i].len() {
                next[i][c] *= jump[i] * self.likelihood(i, c / cr, &z);
            }
        }
        let total: f64 = next.iter().flatten().sum();
        if !(total.is_finite() && total > 0.0) {
            return Err(Error::new(ErrorKind::Degenerate, format!("total {total}")));
        }
        next.iter_mut().flatten().for_each(|v| *v /= total);
        self.cells = next;
        // §15: the surprise is −ln of the normaliser; no weighing reading, no evidence.
        let weighs = (0..z.len()).any(|k| !z[k].is_nan() && self.sensors[k].weight != 0.0);
        self.surprise = if weighs { -total.ln() } else { 0.0 };
        if weighs {
            self.detector.update(self.surprise);
        }
        // §7.2 and §7.3.
        let mut p_end = 0.0;
        let mut command = vec![0.0; self.demos[0].1[0].len()];
        for (cells, (s, motors)) in self.cells.iter().zip(&self.demos) {
            let end = p.end_steps.min(s.len()) * cr;
            p_end += cells[cells.len() - end..].iter().sum::<f64>();
            for (c, &q) in cells.iter().enumerate() {
                for (u, v) in command.iter_mut().zip(&motors[c / cr]) {
                    *u += q * v;
                }
            }
        }
        // §4: predict.
        for cells in &mut self.cells {
            let len = cells.len();
            let mut moved = vec![0.0; len];
            for (c, &q) in cells.iter().enumerate() {
                for (j, &w) in self.window.iter().enumerate() {
                    moved[(c + j).min(len - 1)] += q * w;
                }
            }
            *cells = moved;
        }
        Ok((command, p_end))
    }

    /// p(I = i) of the current state.
    pub fn trajectory_probabilities(&self) -> Vec<f64> {
        self.cells.iter().map(|c| c.iter().sum()).collect()
    }
}

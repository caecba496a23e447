//! Gaussian-process regression with a zero prior mean (Rasmussen & Williams
//! 2006, algorithm 2.1): training factorises K + σ_n² I once, prediction is
//! a kernel vector and a dot product (plus a triangular solve for the variance).
//!
//! Several output columns may share one process, i.e. one kernel and one
//! factorisation; their log marginal likelihoods add up.

use crate::error::{Error, Result};
use crate::kernel::SquaredExponential;
use crate::linalg::{self, Factor};
use nalgebra::{DMatrix, DVector};

/// Training inputs (n × d) and targets (n × m), checked to be finite and rectangular.
#[derive(Clone, Debug, PartialEq)]
pub struct TrainingSet {
    pub inputs: DMatrix<f64>,
    pub targets: DMatrix<f64>,
}

fn rows_to_matrix(rows: &[Vec<f64>], what: &str) -> Result<DMatrix<f64>> {
    let first = rows
        .first()
        .ok_or_else(|| Error::Empty(format!("no {what} rows")))?;
    let width = first.len();
    if width == 0 {
        return Err(Error::Empty(format!("{what} rows have no values")));
    }
    for (row, r) in rows.iter().enumerate() {
        if r.len() != width {
            return Err(Error::RaggedRow {
                what: what.into(),
                row,
                got: r.len(),
                expected: width,
            });
        }
        if let Some((column, &value)) = r.iter().enumerate().find(|(_, v)| !v.is_finite()) {
            return Err(Error::NotFinite {
                what: what.into(),
                row,
                column,
                value,
            });
        }
    }
    Ok(DMatrix::from_fn(rows.len(), width, |i, j| rows[i][j]))
}

impl TrainingSet {
    /// One input row and one target row per training point.
    pub fn new(inputs: &[Vec<f64>], targets: &[Vec<f64>]) -> Result<Self> {
        if inputs.len() != targets.len() {
            return Err(Error::LengthMismatch {
                inputs: inputs.len(),
                targets: targets.len(),
            });
        }
        Ok(TrainingSet {
            inputs: rows_to_matrix(inputs, "input")?,
            targets: rows_to_matrix(targets, "target")?,
        })
    }

    pub fn len(&self) -> usize {
        self.inputs.nrows()
    }
    pub fn is_empty(&self) -> bool {
        self.len() == 0
    }
    pub fn input_dim(&self) -> usize {
        self.inputs.ncols()
    }
    pub fn output_dim(&self) -> usize {
        self.targets.ncols()
    }

    /// The points at `rows`, in that order.
    pub fn rows(&self, rows: &[usize]) -> TrainingSet {
        TrainingSet {
            inputs: self.inputs.select_rows(rows),
            targets: self.targets.select_rows(rows),
        }
    }

    /// The same inputs with only target column `column`.
    pub fn column(&self, column: usize) -> TrainingSet {
        TrainingSet {
            inputs: self.inputs.clone(),
            targets: self.targets.columns(column, 1).into_owned(),
        }
    }
}

/// Inputs divided by their length scales, row-major, so that the kernel is
/// σ_f² exp(−½ ‖s_a − s_b‖²).
fn scaled_inputs(inputs: &DMatrix<f64>, kernel: &SquaredExponential) -> Vec<f64> {
    let (n, d) = inputs.shape();
    let mut s = Vec::with_capacity(n * d);
    for i in 0..n {
        for j in 0..d {
            s.push(inputs[(i, j)] / kernel.length_scale(j));
        }
    }
    s
}

fn squared_distance(a: &[f64], b: &[f64]) -> f64 {
    a.iter().zip(b).map(|(x, y)| (x - y) * (x - y)).sum()
}

/// The noise-free covariance matrix of the training inputs.
fn signal_covariance(scaled: &[f64], n: usize, d: usize, signal_variance: f64) -> DMatrix<f64> {
    let mut k = DMatrix::zeros(n, n);
    for b in 0..n {
        k[(b, b)] = signal_variance;
        let sb = &scaled[b * d..(b + 1) * d];
        for a in (b + 1)..n {
            let v =
                signal_variance * (-0.5 * squared_distance(&scaled[a * d..(a + 1) * d], sb)).exp();
            k[(a, b)] = v;
            k[(b, a)] = v;
        }
    }
    k
}

/// The log marginal likelihood ln p(Y | X, θ) and its gradient with respect
/// to the log-parameters of [`SquaredExponential::log_params`].
#[derive(Clone, Debug, PartialEq)]
pub struct Evaluation {
    pub value: f64,
    pub gradient: Vec<f64>,
    /// Diagonal jitter the factorisation needed (see [`linalg::cholesky`]).
    pub jitter: f64,
}

/// ln p(Y | X) = −½ tr(Yᵀ K_y⁻¹ Y) − (m/2) ln|K_y| − (nm/2) ln 2π, with
/// K_y = K + σ_n² I, and ∂/∂θ = ½ tr((α αᵀ − m K_y⁻¹) ∂K_y/∂θ), α = K_y⁻¹ Y.
pub fn log_marginal_likelihood(
    data: &TrainingSet,
    kernel: &SquaredExponential,
) -> Result<Evaluation> {
    let (n, d) = data.inputs.shape();
    let m = data.output_dim() as f64;
    kernel.check(d)?;
    let scaled = scaled_inputs(&data.inputs, kernel);
    let k = signal_covariance(&scaled, n, d, kernel.signal_variance);
    let mut ky = k.clone();
    for i in 0..n {
        ky[(i, i)] += kernel.noise_variance;
    }
    let factor = linalg::cholesky(ky)?;
    let alpha = factor.cholesky.solve(&data.targets);
    let data_fit = data.targets.component_mul(&alpha).sum();
    let value = -0.5 * data_fit
        - 0.5 * m * factor.log_determinant()
        - 0.5 * n as f64 * m * (2.0 * std::f64::consts::PI).ln();

    let w = &alpha * alpha.transpose() - factor.cholesky.inverse() * m;
    let shared = kernel.length_scales.len() == 1;
    let mut length_grad = vec![0.0; kernel.length_scales.len()];
    let mut signal_grad = 0.0;
    for b in 0..n {
        signal_grad += 0.5 * w[(b, b)] * k[(b, b)];
        let sb = &scaled[b * d..(b + 1) * d];
        for a in (b + 1)..n {
            // both (a, b) and (b, a): the factor ½ cancels
            let wk = w[(a, b)] * k[(a, b)];
            signal_grad += wk;
            let sa = &scaled[a * d..(a + 1) * d];
            if shared {
                length_grad[0] += wk * squared_distance(sa, sb);
            } else {
                for j in 0..d {
                    let diff = sa[j] - sb[j];
                    length_grad[j] += wk * diff * diff;
                }
            }
        }
    }
    let noise_grad = 0.5 * kernel.noise_variance * w.trace();
    let mut gradient = Vec::with_capacity(length_grad.len() + 2);
    gradient.push(signal_grad);
    gradient.extend(length_grad);
    gradient.push(noise_grad);
    Ok(Evaluation {
        value,
        gradient,
        jitter: factor.jitter,
    })
}

/// A trained process: its kernel, the training inputs and the solved weights.
#[derive(Clone, Debug)]
pub struct GaussianProcess {
    kernel: SquaredExponential,
    dim: usize,
    scaled: Vec<f64>,
    factor: Factor,
    alpha: DMatrix<f64>,
    log_marginal_likelihood: f64,
}

/// Predictive mean and variance at one point, one entry per output.
#[derive(Clone, Debug, PartialEq)]
pub struct Prediction {
    pub mean: Vec<f64>,
    /// Variance of the latent function (without the observation noise σ_n²).
    pub variance: Vec<f64>,
}

impl GaussianProcess {
    /// Conditions the zero-mean prior with `kernel` on `data`.
    pub fn new(data: &TrainingSet, kernel: SquaredExponential) -> Result<Self> {
        let (n, d) = data.inputs.shape();
        kernel.check(d)?;
        let scaled = scaled_inputs(&data.inputs, &kernel);
        let mut ky = signal_covariance(&scaled, n, d, kernel.signal_variance);
        for i in 0..n {
            ky[(i, i)] += kernel.noise_variance;
        }
        let factor = linalg::cholesky(ky)?;
        let alpha = factor.cholesky.solve(&data.targets);
        let m = data.output_dim() as f64;
        let log_marginal_likelihood = -0.5 * data.targets.component_mul(&alpha).sum()
            - 0.5 * m * factor.log_determinant()
            - 0.5 * n as f64 * m * (2.0 * std::f64::consts::PI).ln();
        Ok(GaussianProcess {
            kernel,
            dim: d,
            scaled,
            factor,
            alpha,
            log_marginal_likelihood,
        })
    }

    pub fn kernel(&self) -> &SquaredExponential {
        &self.kernel
    }
    /// Number of training points.
    pub fn len(&self) -> usize {
        self.alpha.nrows()
    }
    pub fn is_empty(&self) -> bool {
        self.len() == 0
    }
    pub fn input_dim(&self) -> usize {
        self.dim
    }
    pub fn output_dim(&self) -> usize {
        self.alpha.ncols()
    }
    /// Diagonal jitter the training covariance needed (0 when none).
    pub fn jitter(&self) -> f64 {
        self.factor.jitter
    }
    /// ln p(Y | X, θ) of the training data.
    pub fn log_marginal_likelihood(&self) -> f64 {
        self.log_marginal_likelihood
    }

    fn cross_covariance(&self, x: &[f64]) -> Result<DVector<f64>> {
        if x.len() != self.dim {
            return Err(Error::QueryDimension {
                got: x.len(),
                expected: self.dim,
            });
        }
        if let Some((index, &value)) = x.iter().enumerate().find(|(_, v)| !v.is_finite()) {
            return Err(Error::QueryNotFinite { index, value });
        }
        let q: Vec<f64> = x
            .iter()
            .enumerate()
            .map(|(j, v)| v / self.kernel.length_scale(j))
            .collect();
        let d = self.dim;
        Ok(DVector::from_fn(self.len(), |i, _| {
            self.kernel.signal_variance
                * (-0.5 * squared_distance(&self.scaled[i * d..(i + 1) * d], &q)).exp()
        }))
    }

    /// The posterior mean k(x, X) α at `x`.
    pub fn predict_mean(&self, x: &[f64]) -> Result<Vec<f64>> {
        let k = self.cross_covariance(x)?;
        Ok(self.alpha.tr_mul(&k).iter().copied().collect())
    }

    /// Posterior mean and latent variance σ_f² − vᵀv, v = L⁻¹ k(X, x), at `x`.
    pub fn predict(&self, x: &[f64]) -> Result<Prediction> {
        let k = self.cross_covariance(x)?;
        let mean = self.alpha.tr_mul(&k).iter().copied().collect();
        let v = self
            .factor
            .cholesky
            .l_dirty()
            .solve_lower_triangular(&k)
            .expect("a Cholesky factor has a positive diagonal");
        let variance = (self.kernel.signal_variance - v.norm_squared()).max(0.0);
        Ok(Prediction {
            mean,
            variance: vec![variance; self.output_dim()],
        })
    }
}

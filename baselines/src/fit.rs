//! Hyperparameters by maximum marginal likelihood.
//!
//! The optimiser is argmin's L-BFGS with a Moré–Thuente line search, as the
//! paper's scikit-learn models used L-BFGS(-B). It works on the log-parameters
//! θ = [ln σ_f², ln ℓ…, ln σ_n²], each kept inside a box around a start taken
//! from the data: θ = lo + (hi − lo)·sigmoid(φ), and φ is unconstrained. The
//! likelihood is therefore never evaluated outside the box, where it would be
//! numerically degenerate (vanishing noise, infinite length scales).
//!
//! The first start is the data-driven one; each restart perturbs it by up to
//! ±2 in every log-parameter (a factor e² ≈ 7.4), drawn from a ChaCha stream
//! seeded by [`FitOptions::seed`]. The best of all starts is kept.
//!
//! Training sets larger than [`FitOptions::max_points`] are subsampled
//! uniformly without replacement (same stream); the hyperparameters are fitted
//! on a further subsample of at most [`FitOptions::max_fit_points`] of those.

use crate::error::{Error, Result};
use crate::gp::{log_marginal_likelihood, GaussianProcess, Prediction, TrainingSet};
use crate::kernel::{LengthScales, SquaredExponential};
use argmin::core::{CostFunction, Executor, Gradient, State};
use argmin::solver::linesearch::MoreThuenteLineSearch;
use argmin::solver::quasinewton::LBFGS;
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use std::cell::{Cell, RefCell};

/// How several output columns are modelled.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub enum MultiOutput {
    /// One process for all columns: one kernel fitted to the summed marginal
    /// likelihood, one factorisation. This is what scikit-learn's
    /// `GaussianProcessRegressor` does with a multi-column target.
    #[default]
    Shared,
    /// One process per column, each with its own hyperparameters.
    Independent,
}

/// Options of hyperparameter fitting.
#[derive(Clone, Debug, PartialEq)]
pub struct FitOptions {
    pub length_scales: LengthScales,
    pub multi_output: MultiOutput,
    /// Starts besides the data-driven one.
    pub restarts: usize,
    /// L-BFGS iterations per start.
    pub max_iters: u64,
    /// Most training points a process conditions on.
    pub max_points: usize,
    /// Most training points the marginal likelihood is evaluated on while fitting.
    pub max_fit_points: usize,
    pub seed: u64,
}

/// Cap on the points a process keeps (one O(n³) factorisation, O(n) per prediction).
pub const MAX_POINTS: usize = 1500;
/// Cap on the points used to fit hyperparameters (O(n³) per likelihood evaluation).
pub const MAX_FIT_POINTS: usize = 400;

impl Default for FitOptions {
    fn default() -> Self {
        FitOptions {
            length_scales: LengthScales::Ard,
            multi_output: MultiOutput::Shared,
            restarts: 2,
            max_iters: 60,
            max_points: MAX_POINTS,
            max_fit_points: MAX_FIT_POINTS,
            seed: 0,
        }
    }
}

impl FitOptions {
    fn check(&self) -> Result<()> {
        if self.max_points == 0 || self.max_fit_points == 0 {
            return Err(Error::Option(
                "max_points and max_fit_points must be at least 1".into(),
            ));
        }
        if self.max_iters == 0 {
            return Err(Error::Option("max_iters must be at least 1".into()));
        }
        Ok(())
    }
}

/// What fitting found.
#[derive(Clone, Debug, PartialEq)]
pub struct FitReport {
    /// The data-driven starting hyperparameters.
    pub initial: SquaredExponential,
    /// ln p(Y | X) at the start, on the fitting subsample.
    pub initial_log_likelihood: f64,
    /// The fitted hyperparameters.
    pub kernel: SquaredExponential,
    /// ln p(Y | X) at the optimum, on the fitting subsample.
    pub log_likelihood: f64,
    pub starts: usize,
    /// Starts whose run failed (the others decide the optimum).
    pub failed_starts: usize,
    /// Likelihood evaluations over all starts.
    pub evaluations: u64,
    pub fit_points: usize,
}

/// A per-coordinate box [lo, hi] for the log-parameters.
#[derive(Clone, Debug)]
struct Bounds {
    lo: Vec<f64>,
    hi: Vec<f64>,
}

fn sigmoid(x: f64) -> f64 {
    1.0 / (1.0 + (-x).exp())
}

impl Bounds {
    fn theta(&self, phi: &[f64]) -> Vec<f64> {
        phi.iter()
            .enumerate()
            .map(|(k, &p)| self.lo[k] + (self.hi[k] - self.lo[k]) * sigmoid(p))
            .collect()
    }
    /// dθ/dφ per coordinate.
    fn slope(&self, phi: &[f64]) -> Vec<f64> {
        phi.iter()
            .enumerate()
            .map(|(k, &p)| {
                let s = sigmoid(p);
                (self.hi[k] - self.lo[k]) * s * (1.0 - s)
            })
            .collect()
    }
    fn phi(&self, theta: &[f64]) -> Vec<f64> {
        theta
            .iter()
            .enumerate()
            .map(|(k, &t)| {
                let u = ((t - self.lo[k]) / (self.hi[k] - self.lo[k])).clamp(1e-6, 1.0 - 1e-6);
                (u / (1.0 - u)).ln()
            })
            .collect()
    }
}

/// Sample standard deviation of input column `j` (1 for a constant column).
fn spread(data: &TrainingSet, j: usize) -> f64 {
    let column = data.inputs.column(j);
    let mean = column.mean();
    let var = column.iter().map(|v| (v - mean) * (v - mean)).sum::<f64>() / column.len() as f64;
    let sd = var.sqrt();
    if sd > 1e-12 * mean.abs().max(1.0) {
        sd
    } else {
        1.0
    }
}

/// The start: σ_f² the mean square s² of the targets (the prior mean is
/// zero), ℓ_j the spread of input j, σ_n² = s²/10; and the box around it:
/// σ_f² from 10⁻⁴ s² to 10² s², ℓ_j within ×/÷ 10³ of its start, σ_n² from
/// 10⁻⁴ s² to 10 s².
///
/// The noise floor (a noise standard deviation of 1 % of the targets' RMS)
/// keeps K + σ_n² I well conditioned: without it, dense noise-free samples
/// (a robot standing still at 10 Hz) drive σ_n² to zero, the factorisation
/// loses all precision and the likelihood surface turns to round-off.
fn start_and_bounds(
    data: &TrainingSet,
    length_scales: LengthScales,
) -> (SquaredExponential, Bounds) {
    let mean_square = data.targets.norm_squared() / data.targets.len() as f64;
    let signal = if mean_square > 1e-300 {
        mean_square
    } else {
        1.0
    };
    let spreads: Vec<f64> = (0..data.input_dim()).map(|j| spread(data, j)).collect();
    let lengths = match length_scales {
        LengthScales::Ard => spreads,
        LengthScales::Shared => {
            vec![(spreads.iter().map(|s| s * s).sum::<f64>() / spreads.len() as f64).sqrt()]
        }
    };
    let start = SquaredExponential::new(signal, lengths, 0.1 * signal);
    let theta = start.log_params();
    let k = theta.len();
    let (ln_signal, ln10) = (signal.ln(), 10f64.ln());
    let mut lo = Vec::with_capacity(k);
    let mut hi = Vec::with_capacity(k);
    lo.push(ln_signal - 4.0 * ln10);
    hi.push(ln_signal + 2.0 * ln10);
    for t in &theta[1..k - 1] {
        lo.push(t - 3.0 * ln10);
        hi.push(t + 3.0 * ln10);
    }
    lo.push(ln_signal - 4.0 * ln10);
    hi.push(ln_signal + ln10);
    (start, Bounds { lo, hi })
}

/// A point φ with its cost and gradient.
type Evaluated = (Vec<f64>, f64, Vec<f64>);

/// −ln p(Y | X) as a function of φ, with the last evaluation cached since
/// argmin asks for the cost and the gradient at the same point separately.
struct NegativeLogLikelihood<'a> {
    data: &'a TrainingSet,
    bounds: &'a Bounds,
    cache: RefCell<Option<Evaluated>>,
    evaluations: Cell<u64>,
}

impl NegativeLogLikelihood<'_> {
    fn evaluate(&self, phi: &[f64]) -> Result<(f64, Vec<f64>)> {
        if let Some((p, c, g)) = self.cache.borrow().as_ref() {
            if p.as_slice() == phi {
                return Ok((*c, g.clone()));
            }
        }
        let kernel = SquaredExponential::from_log_params(&self.bounds.theta(phi));
        let e = log_marginal_likelihood(self.data, &kernel)?;
        self.evaluations.set(self.evaluations.get() + 1);
        let slope = self.bounds.slope(phi);
        let grad: Vec<f64> = e.gradient.iter().zip(&slope).map(|(g, s)| -g * s).collect();
        *self.cache.borrow_mut() = Some((phi.to_vec(), -e.value, grad.clone()));
        Ok((-e.value, grad))
    }
}

impl CostFunction for NegativeLogLikelihood<'_> {
    type Param = Vec<f64>;
    type Output = f64;
    fn cost(&self, phi: &Vec<f64>) -> std::result::Result<f64, argmin::core::Error> {
        Ok(self.evaluate(phi)?.0)
    }
}

impl Gradient for NegativeLogLikelihood<'_> {
    type Param = Vec<f64>;
    type Gradient = Vec<f64>;
    fn gradient(&self, phi: &Vec<f64>) -> std::result::Result<Vec<f64>, argmin::core::Error> {
        Ok(self.evaluate(phi)?.1)
    }
}

/// Runs L-BFGS from `phi0`; returns the best φ, its cost and the evaluations spent.
fn minimise(
    data: &TrainingSet,
    bounds: &Bounds,
    phi0: Vec<f64>,
    max_iters: u64,
) -> std::result::Result<(Vec<f64>, f64, u64), String> {
    let problem = NegativeLogLikelihood {
        data,
        bounds,
        cache: RefCell::new(None),
        evaluations: Cell::new(0),
    };
    let solver = LBFGS::new(MoreThuenteLineSearch::new(), 7)
        .with_tolerance_grad(1e-6)
        .and_then(|s| s.with_tolerance_cost(1e-10))
        .map_err(|e| e.to_string())?;
    let result = Executor::new(problem, solver)
        .configure(|state| state.param(phi0).max_iters(max_iters))
        .run()
        .map_err(|e| e.to_string())?;
    let evaluations = result
        .problem
        .problem
        .as_ref()
        .map_or(0, |p| p.evaluations.get());
    let state = result.state();
    let best = state
        .get_best_param()
        .cloned()
        .ok_or("no parameter was evaluated")?;
    let cost = state.get_best_cost();
    if !cost.is_finite() {
        return Err(format!("the best cost is {cost}"));
    }
    Ok((best, cost, evaluations))
}

/// Fits the kernel's hyperparameters to all of `data` (no subsampling).
/// Deterministic given `seed`.
pub fn fit_hyperparameters(
    data: &TrainingSet,
    options: &FitOptions,
    seed: u64,
) -> Result<(SquaredExponential, FitReport)> {
    options.check()?;
    let (start, bounds) = start_and_bounds(data, options.length_scales);
    let theta0 = start.log_params();
    let initial_log_likelihood = log_marginal_likelihood(data, &start)?.value;
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let mut best: Option<(Vec<f64>, f64)> = None;
    let mut failed = 0;
    let mut last_error = String::new();
    let mut evaluations = 0;
    for s in 0..=options.restarts {
        let theta: Vec<f64> = if s == 0 {
            theta0.clone()
        } else {
            theta0
                .iter()
                .map(|t| t + rng.random_range(-2.0..=2.0))
                .collect()
        };
        match minimise(data, &bounds, bounds.phi(&theta), options.max_iters) {
            Ok((phi, cost, evals)) => {
                evaluations += evals;
                if best.as_ref().is_none_or(|(_, c)| cost < *c) {
                    best = Some((phi, cost));
                }
            }
            Err(e) => {
                failed += 1;
                last_error = e;
            }
        }
    }
    let (phi, cost) = best.ok_or(Error::Fit(last_error))?;
    let kernel = SquaredExponential::from_log_params(&bounds.theta(&phi));
    let report = FitReport {
        initial: start,
        initial_log_likelihood,
        kernel: kernel.clone(),
        log_likelihood: -cost,
        starts: options.restarts + 1,
        failed_starts: failed,
        evaluations,
        fit_points: data.len(),
    };
    Ok((kernel, report))
}

/// Row indices kept for the model and, nested in them, those used for fitting.
fn subsample(n: usize, options: &FitOptions, rng: &mut ChaCha8Rng) -> (Vec<usize>, Vec<usize>) {
    let keep = n.min(options.max_points);
    let order: Vec<usize> = if keep < n {
        rand::seq::index::sample(rng, n, keep).into_vec()
    } else {
        (0..n).collect()
    };
    let mut model = order.clone();
    model.sort_unstable();
    let mut fit = order[..keep.min(options.max_fit_points)].to_vec();
    fit.sort_unstable();
    (model, fit)
}

/// A seed for item `index` derived from `seed` (SplitMix64 finaliser).
pub fn derive_seed(seed: u64, index: u64) -> u64 {
    let mut z = seed.wrapping_add(index.wrapping_add(1).wrapping_mul(0x9E37_79B9_7F4A_7C15));
    z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
    z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
    z ^ (z >> 31)
}

/// A multi-output regressor: one process for all outputs, or one per output
/// (see [`MultiOutput`]); its predictions are the outputs in column order.
#[derive(Clone, Debug)]
pub struct Regressor {
    processes: Vec<GaussianProcess>,
    reports: Vec<FitReport>,
}

impl Regressor {
    /// Subsamples `data` to the caps, fits hyperparameters, conditions on the kept points.
    pub fn fit(data: &TrainingSet, options: &FitOptions) -> Result<Self> {
        options.check()?;
        let mut rng = ChaCha8Rng::seed_from_u64(options.seed);
        let (model_rows, fit_rows) = subsample(data.len(), options, &mut rng);
        let model_data = if model_rows.len() < data.len() {
            data.rows(&model_rows)
        } else {
            data.clone()
        };
        let fit_data = data.rows(&fit_rows);
        let groups: Vec<Option<usize>> = match options.multi_output {
            MultiOutput::Shared => vec![None],
            MultiOutput::Independent => (0..data.output_dim()).map(Some).collect(),
        };
        let mut processes = Vec::with_capacity(groups.len());
        let mut reports = Vec::with_capacity(groups.len());
        for (g, column) in groups.into_iter().enumerate() {
            let (fit_part, model_part) = match column {
                None => (fit_data.clone(), model_data.clone()),
                Some(c) => (fit_data.column(c), model_data.column(c)),
            };
            let (kernel, report) =
                fit_hyperparameters(&fit_part, options, derive_seed(options.seed, g as u64))?;
            processes.push(GaussianProcess::new(&model_part, kernel)?);
            reports.push(report);
        }
        Ok(Regressor { processes, reports })
    }

    /// Conditions on all of `data` with given kernels: one for a shared
    /// process, or one per output column.
    pub fn with_kernels(data: &TrainingSet, kernels: &[SquaredExponential]) -> Result<Self> {
        let processes = match kernels.len() {
            1 => vec![GaussianProcess::new(data, kernels[0].clone())?],
            m if m == data.output_dim() => kernels
                .iter()
                .enumerate()
                .map(|(c, k)| GaussianProcess::new(&data.column(c), k.clone()))
                .collect::<Result<_>>()?,
            m => {
                return Err(Error::Option(format!(
                    "{m} kernels for {} outputs (give 1 or {})",
                    data.output_dim(),
                    data.output_dim()
                )))
            }
        };
        Ok(Regressor {
            processes,
            reports: vec![],
        })
    }

    /// The processes, in output order.
    pub fn processes(&self) -> &[GaussianProcess] {
        &self.processes
    }
    /// Their kernels.
    pub fn kernels(&self) -> Vec<SquaredExponential> {
        self.processes.iter().map(|p| p.kernel().clone()).collect()
    }
    /// What fitting found, per process (empty when built with given kernels).
    pub fn reports(&self) -> &[FitReport] {
        &self.reports
    }
    pub fn input_dim(&self) -> usize {
        self.processes[0].input_dim()
    }
    pub fn output_dim(&self) -> usize {
        self.processes.iter().map(|p| p.output_dim()).sum()
    }

    pub fn predict_mean(&self, x: &[f64]) -> Result<Vec<f64>> {
        let mut out = Vec::with_capacity(self.output_dim());
        for p in &self.processes {
            out.extend(p.predict_mean(x)?);
        }
        Ok(out)
    }

    pub fn predict(&self, x: &[f64]) -> Result<Prediction> {
        let mut mean = Vec::with_capacity(self.output_dim());
        let mut variance = Vec::with_capacity(self.output_dim());
        for p in &self.processes {
            let pr = p.predict(x)?;
            mean.extend(pr.mean);
            variance.extend(pr.variance);
        }
        Ok(Prediction { mean, variance })
    }
}

impl GaussianProcess {
    /// Subsamples `data` to the caps, fits the hyperparameters, conditions on
    /// the kept points; all output columns share the kernel.
    pub fn fit(data: &TrainingSet, options: &FitOptions) -> Result<(Self, FitReport)> {
        let shared = FitOptions {
            multi_output: MultiOutput::Shared,
            ..options.clone()
        };
        let mut r = Regressor::fit(data, &shared)?;
        Ok((r.processes.remove(0), r.reports.remove(0)))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn subsamples_are_nested_capped_and_deterministic() {
        let options = FitOptions {
            max_points: 50,
            max_fit_points: 20,
            ..FitOptions::default()
        };
        let (m1, f1) = subsample(200, &options, &mut ChaCha8Rng::seed_from_u64(3));
        let (m2, f2) = subsample(200, &options, &mut ChaCha8Rng::seed_from_u64(3));
        assert_eq!((m1.len(), f1.len()), (50, 20));
        assert_eq!((&m1, &f1), (&m2, &f2));
        assert!(f1.iter().all(|i| m1.binary_search(i).is_ok()));
        let (all, fit) = subsample(10, &options, &mut ChaCha8Rng::seed_from_u64(3));
        assert_eq!(all, (0..10).collect::<Vec<_>>());
        assert_eq!(fit, all);
    }

    #[test]
    fn bounds_map_phi_into_the_box_and_back() {
        let b = Bounds {
            lo: vec![-1.0, 0.0],
            hi: vec![1.0, 10.0],
        };
        let theta = b.theta(&[-50.0, 50.0]);
        assert!(theta[0] >= -1.0 && theta[1] <= 10.0);
        let back = b.theta(&b.phi(&[0.25, 3.0]));
        assert!((back[0] - 0.25).abs() < 1e-9 && (back[1] - 3.0).abs() < 1e-9);
    }
}

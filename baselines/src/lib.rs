//! Gaussian-process baselines for Bayesian Trajectory Replay: the DGP, RaGP
//! and RpGP controllers of the paper's §5.1, on a zero-mean Gaussian-process
//! regressor with a squared-exponential kernel whose hyperparameters maximise
//! the marginal likelihood. See `README.md` for the choices and their reasons.

pub mod controllers;
pub mod error;
pub mod fit;
pub mod gp;
pub mod kernel;
pub mod linalg;

pub use controllers::{time_limit, Controller, Demonstration, Dgp, Ragp, Rpgp};
pub use error::{Error, Result};
pub use fit::{fit_hyperparameters, FitOptions, FitReport, MultiOutput, Regressor};
pub use gp::{log_marginal_likelihood, Evaluation, GaussianProcess, Prediction, TrainingSet};
pub use kernel::{LengthScales, SquaredExponential};

//! Errors of the baselines: each names what was wrong and where.

use thiserror::Error;

#[derive(Debug, Error, Clone, PartialEq)]
pub enum Error {
    #[error("no training data: {0}")]
    Empty(String),
    #[error("{what} row {row} has {got} values, expected {expected}")]
    RaggedRow {
        what: String,
        row: usize,
        got: usize,
        expected: usize,
    },
    #[error("{what} row {row}, column {column} is {value}, not a finite number")]
    NotFinite {
        what: String,
        row: usize,
        column: usize,
        value: f64,
    },
    #[error("{inputs} input rows but {targets} target rows")]
    LengthMismatch { inputs: usize, targets: usize },
    #[error("query point has {got} values, the process was trained on {expected}")]
    QueryDimension { got: usize, expected: usize },
    #[error("query value {index} is {value}, not a finite number")]
    QueryNotFinite { index: usize, value: f64 },
    #[error("matrix is {rows}×{columns}, a covariance must be square")]
    NotSquare { rows: usize, columns: usize },
    #[error("covariance entry ({row}, {column}) is {value}, not a finite number")]
    CovarianceNotFinite {
        row: usize,
        column: usize,
        value: f64,
    },
    #[error(
        "covariance is not symmetric: entry ({row}, {column}) is {upper}, its mirror is {lower}"
    )]
    NotSymmetric {
        row: usize,
        column: usize,
        upper: f64,
        lower: f64,
    },
    #[error(
        "covariance of size {size} is not positive definite, even with {max_jitter:e} added to its diagonal"
    )]
    NotPositiveDefinite { size: usize, max_jitter: f64 },
    #[error("hyperparameter {name} is {value}; it must be finite and positive")]
    Hyperparameter { name: String, value: f64 },
    #[error("kernel has {got} length scales for {dim} input dimensions (give 1 or {dim})")]
    LengthScaleCount { got: usize, dim: usize },
    #[error("invalid option: {0}")]
    Option(String),
    #[error("hyperparameter fitting failed from every start; last error: {0}")]
    Fit(String),
    #[error("demonstration {demo}: {message}")]
    Demonstration { demo: usize, message: String },
    #[error("{controller}: sensor vector has {got} values, the demonstrations have {expected}")]
    SensorDimension {
        controller: String,
        got: usize,
        expected: usize,
    },
    #[error("{controller}: sensor {index} is {value}, not a finite number")]
    SensorNotFinite {
        controller: String,
        index: usize,
        value: f64,
    },
}

pub type Result<T> = std::result::Result<T, Error>;

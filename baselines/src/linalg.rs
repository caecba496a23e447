//! Cholesky factorisation of covariance matrices, with bounded diagonal jitter.
//!
//! A covariance built from a valid kernel is positive semi-definite in exact
//! arithmetic, but with near-duplicate inputs and a small noise variance
//! round-off can make a pivot non-positive. We then add a jitter ε·I, starting
//! at [`JITTER_START`] times the mean diagonal and growing tenfold up to
//! [`JITTER_MAX`] times it. A matrix still not factorisable then is rejected:
//! it is genuinely indefinite, not a victim of round-off.

use crate::error::{Error, Result};
use nalgebra::{Cholesky, DMatrix, Dyn};

/// First jitter tried, relative to the mean of the diagonal.
pub const JITTER_START: f64 = 1e-10;
/// Largest jitter tried, relative to the mean of the diagonal.
pub const JITTER_MAX: f64 = 1e-6;

/// A Cholesky factor `L Lᵀ = A + jitter·I`.
#[derive(Clone, Debug)]
pub struct Factor {
    pub cholesky: Cholesky<f64, Dyn>,
    /// What was added to the diagonal (0 when none was needed).
    pub jitter: f64,
}

impl Factor {
    /// ln det(A + jitter·I).
    pub fn log_determinant(&self) -> f64 {
        2.0 * self
            .cholesky
            .l_dirty()
            .diagonal()
            .iter()
            .map(|d| d.ln())
            .sum::<f64>()
    }
}

/// Factorises the symmetric matrix `a`, adding jitter within the documented
/// bound if round-off requires it. Rejects non-square, non-finite,
/// asymmetric and indefinite input.
pub fn cholesky(a: DMatrix<f64>) -> Result<Factor> {
    let n = a.nrows();
    if a.ncols() != n {
        return Err(Error::NotSquare {
            rows: n,
            columns: a.ncols(),
        });
    }
    if n == 0 {
        return Err(Error::Empty("a covariance of size 0".into()));
    }
    let mut scale = 0.0f64;
    for j in 0..n {
        for i in 0..n {
            let v = a[(i, j)];
            if !v.is_finite() {
                return Err(Error::CovarianceNotFinite {
                    row: i,
                    column: j,
                    value: v,
                });
            }
            scale = scale.max(v.abs());
        }
    }
    for j in 0..n {
        for i in (j + 1)..n {
            let (lower, upper) = (a[(i, j)], a[(j, i)]);
            if (lower - upper).abs() > 1e-12 * scale {
                return Err(Error::NotSymmetric {
                    row: j,
                    column: i,
                    upper,
                    lower,
                });
            }
        }
    }
    let mean_diagonal = a.diagonal().mean();
    let bound = JITTER_MAX * mean_diagonal.abs().max(f64::MIN_POSITIVE);
    if mean_diagonal <= 0.0 {
        return Err(Error::NotPositiveDefinite {
            size: n,
            max_jitter: bound,
        });
    }
    if let Some(cholesky) = Cholesky::new(a.clone()) {
        return Ok(Factor {
            cholesky,
            jitter: 0.0,
        });
    }
    let mut jitter = JITTER_START * mean_diagonal;
    while jitter <= bound * (1.0 + 1e-9) {
        let mut shifted = a.clone();
        for i in 0..n {
            shifted[(i, i)] += jitter;
        }
        if let Some(cholesky) = Cholesky::new(shifted) {
            return Ok(Factor { cholesky, jitter });
        }
        jitter *= 10.0;
    }
    Err(Error::NotPositiveDefinite {
        size: n,
        max_jitter: bound,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn factorises_a_positive_definite_matrix_without_jitter() {
        let a = DMatrix::from_row_slice(2, 2, &[4.0, 2.0, 2.0, 3.0]);
        let f = cholesky(a.clone()).unwrap();
        assert_eq!(f.jitter, 0.0);
        let l = f.cholesky.l();
        assert!((l.clone() * l.transpose() - a).norm() < 1e-12);
        assert!((f.log_determinant() - 8f64.ln()).abs() < 1e-12);
    }

    #[test]
    fn singular_gram_matrix_is_factorised_with_bounded_jitter() {
        // rank one: u uᵀ with three equal rows, singular but positive semi-definite
        let u = [1.0, 1.0, 1.0];
        let a = DMatrix::from_fn(3, 3, |i, j| u[i] * u[j]);
        let f = cholesky(a).unwrap();
        assert!(
            f.jitter > 0.0 && f.jitter <= JITTER_MAX,
            "jitter {}",
            f.jitter
        );
    }

    #[test]
    fn indefinite_matrix_is_rejected() {
        let a = DMatrix::from_row_slice(2, 2, &[1.0, 2.0, 2.0, 1.0]);
        match cholesky(a) {
            Err(Error::NotPositiveDefinite {
                size: 2,
                max_jitter,
            }) => assert!((max_jitter - 1e-6).abs() < 1e-18),
            other => panic!("expected NotPositiveDefinite, got {other:?}"),
        }
    }

    #[test]
    fn malformed_matrices_are_rejected_with_their_defect() {
        assert!(matches!(
            cholesky(DMatrix::zeros(2, 3)),
            Err(Error::NotSquare {
                rows: 2,
                columns: 3
            })
        ));
        let mut a = DMatrix::identity(3, 3);
        a[(2, 1)] = f64::NAN;
        assert!(matches!(
            cholesky(a),
            Err(Error::CovarianceNotFinite {
                row: 2,
                column: 1,
                ..
            })
        ));
        let mut a = DMatrix::identity(3, 3);
        a[(0, 2)] = 0.5;
        assert!(matches!(
            cholesky(a),
            Err(Error::NotSymmetric {
                row: 0,
                column: 2,
                ..
            })
        ));
        assert!(matches!(
            cholesky(-DMatrix::<f64>::identity(2, 2)),
            Err(Error::NotPositiveDefinite { .. })
        ));
    }
}

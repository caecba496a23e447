//! The squared-exponential covariance with additive observation noise:
//!
//! k(x, x') = σ_f² exp(−½ Σ_j (x_j − x'_j)² / ℓ_j²) + σ_n² δ(x, x')
//!
//! with one length scale ℓ_j per input dimension (automatic relevance
//! determination, ARD) or one shared by all dimensions.

use crate::error::{Error, Result};

/// How many length scales the kernel has.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub enum LengthScales {
    /// One per input dimension: the marginal likelihood decides how much each
    /// dimension matters, and dimensions in different units (proximeter
    /// centimetres, camera intensity) need no hand scaling.
    #[default]
    Ard,
    /// One for all input dimensions (an isotropic kernel).
    Shared,
}

/// Hyperparameters of the squared-exponential kernel with noise.
#[derive(Clone, Debug, PartialEq)]
pub struct SquaredExponential {
    /// σ_f², the prior variance of the latent function.
    pub signal_variance: f64,
    /// ℓ: either one per input dimension, or a single one shared by all.
    pub length_scales: Vec<f64>,
    /// σ_n², the variance of the observation noise.
    pub noise_variance: f64,
}

impl SquaredExponential {
    pub fn new(signal_variance: f64, length_scales: Vec<f64>, noise_variance: f64) -> Self {
        SquaredExponential {
            signal_variance,
            length_scales,
            noise_variance,
        }
    }

    /// The length scale of input dimension `j`.
    pub fn length_scale(&self, j: usize) -> f64 {
        if self.length_scales.len() == 1 {
            self.length_scales[0]
        } else {
            self.length_scales[j]
        }
    }

    /// Checks the hyperparameters for inputs of dimension `dim`.
    pub fn check(&self, dim: usize) -> Result<()> {
        let positive = |name: String, value: f64| {
            if value.is_finite() && value > 0.0 {
                Ok(())
            } else {
                Err(Error::Hyperparameter { name, value })
            }
        };
        positive("signal variance".into(), self.signal_variance)?;
        positive("noise variance".into(), self.noise_variance)?;
        let n = self.length_scales.len();
        if n != 1 && n != dim {
            return Err(Error::LengthScaleCount { got: n, dim });
        }
        for (j, &l) in self.length_scales.iter().enumerate() {
            positive(format!("length scale {j}"), l)?;
        }
        Ok(())
    }

    /// The noise-free covariance σ_f² exp(−½ Σ_j ((a_j − b_j)/ℓ_j)²).
    pub fn covariance(&self, a: &[f64], b: &[f64]) -> f64 {
        let r2: f64 = a
            .iter()
            .zip(b)
            .enumerate()
            .map(|(j, (x, y))| {
                let d = (x - y) / self.length_scale(j);
                d * d
            })
            .sum();
        self.signal_variance * (-0.5 * r2).exp()
    }

    /// The optimiser's coordinates: [ln σ_f², ln ℓ_1, …, ln ℓ_k, ln σ_n²].
    pub fn log_params(&self) -> Vec<f64> {
        let mut p = Vec::with_capacity(self.length_scales.len() + 2);
        p.push(self.signal_variance.ln());
        p.extend(self.length_scales.iter().map(|l| l.ln()));
        p.push(self.noise_variance.ln());
        p
    }

    /// The inverse of [`log_params`](Self::log_params).
    pub fn from_log_params(p: &[f64]) -> Self {
        assert!(
            p.len() >= 3,
            "a squared-exponential kernel has at least 3 log-parameters"
        );
        let k = p.len() - 2;
        SquaredExponential {
            signal_variance: p[0].exp(),
            length_scales: p[1..=k].iter().map(|v| v.exp()).collect(),
            noise_variance: p[k + 1].exp(),
        }
    }

    /// Names of the log-parameters, in the order of [`log_params`](Self::log_params).
    pub fn param_names(&self) -> Vec<String> {
        let mut names = vec!["ln signal variance".to_string()];
        names.extend((0..self.length_scales.len()).map(|j| format!("ln length scale {j}")));
        names.push("ln noise variance".into());
        names
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn covariance_is_signal_variance_at_zero_distance_and_decays() {
        let k = SquaredExponential::new(2.0, vec![1.0, 10.0], 0.1);
        assert_eq!(k.covariance(&[1.0, 2.0], &[1.0, 2.0]), 2.0);
        let near = k.covariance(&[0.0, 0.0], &[0.0, 1.0]);
        let far = k.covariance(&[0.0, 0.0], &[1.0, 0.0]);
        assert!((far - 2.0 * (-0.5f64).exp()).abs() < 1e-12);
        assert!(
            near > far,
            "the long length scale makes dimension 1 matter less"
        );
    }

    #[test]
    fn log_params_round_trip_and_checks() {
        let k = SquaredExponential::new(0.5, vec![3.0], 1e-3);
        let back = SquaredExponential::from_log_params(&k.log_params());
        assert!(
            (back.signal_variance - 0.5).abs() < 1e-12
                && (back.noise_variance - 1e-3).abs() < 1e-15
        );
        assert!(
            k.check(4).is_ok(),
            "a shared length scale fits any dimension"
        );
        assert_eq!(
            SquaredExponential::new(1.0, vec![1.0, 1.0], 1.0).check(3),
            Err(Error::LengthScaleCount { got: 2, dim: 3 })
        );
        assert!(matches!(
            SquaredExponential::new(1.0, vec![1.0], -1.0).check(1),
            Err(Error::Hyperparameter { value, .. }) if value == -1.0
        ));
    }
}

//! The time transition (SPEC §4): a log-normal window over latent cells, and the
//! prediction that moves mass forward inside each demonstration.

use crate::error::{Error, Result};
use crate::format::shown;
use crate::tally::{tally, Work};

/// Longest window accepted; longer ones come only from extreme `theta_tau`/`window_cut`.
const MAX_WINDOW: usize = 1 << 20;

/// The normalised transition weights w[0..W) of SPEC §4.
#[derive(Clone, Debug, PartialEq)]
pub struct TimeWindow {
    weights: Vec<f64>,
    /// tail[j] = Σ_{k ≥ j} w[k]: what a cell sends at or beyond j cells ahead.
    tail: Vec<f64>,
}

/// Log-normal density with log-mean 0 and log-std θ_τ (SPEC §4):
/// f(x) = exp(−(ln x)² / (2 θ_τ²)) / (x · θ_τ · √(2π)).
fn log_normal(x: f64, theta_tau: f64) -> f64 {
    let l = x.ln();
    (-(l * l) / (2.0 * theta_tau * theta_tau)).exp()
        / (x * theta_tau * (2.0 * std::f64::consts::PI).sqrt())
}

impl TimeWindow {
    /// Builds the window of SPEC §4 for θ_τ, C_r and C_w.
    ///
    /// ```
    /// let w = btr::TimeWindow::new(0.3, 3, 0.02).unwrap();
    /// assert_eq!(w.weights()[0], 0.0);
    /// assert!((w.weights().iter().sum::<f64>() - 1.0).abs() < 1e-12);
    /// ```
    pub fn new(theta_tau: f64, oversampling: usize, window_cut: f64) -> Result<Self> {
        if oversampling >= MAX_WINDOW {
            return Err(Error::invalid(format!(
                "parameter 'oversampling' = {oversampling} is invalid: the time window needs \
                 more than {MAX_WINDOW} cells"
            )));
        }
        let f = |j: usize| log_normal(j as f64 / oversampling as f64, theta_tau);
        let cut = window_cut * log_normal((-theta_tau * theta_tau).exp(), theta_tau);
        let mut weights = vec![0.0];
        weights.extend((1..=oversampling).map(f));
        // Keep appending while the last appended value is above the cut, so the last one
        // kept is the first at or below it.
        while *weights.last().expect("not empty") > cut {
            if weights.len() >= MAX_WINDOW {
                return Err(Error::invalid(format!(
                    "parameters theta_tau = {}, window_cut = {} give a time window longer \
                     than {MAX_WINDOW} cells",
                    shown(theta_tau),
                    shown(window_cut)
                )));
            }
            weights.push(f(weights.len()));
        }
        let sum: f64 = weights.iter().sum();
        if !(sum.is_finite() && sum > 0.0) || weights.iter().any(|w| !w.is_finite()) {
            return Err(Error::invalid(format!(
                "parameter theta_tau = {} gives a time window that is not finite",
                shown(theta_tau)
            )));
        }
        weights.iter_mut().for_each(|w| *w /= sum);
        let mut tail = weights.clone();
        for j in (0..tail.len() - 1).rev() {
            tail[j] += tail[j + 1];
        }
        Ok(TimeWindow { weights, tail })
    }

    /// The weights, `w[0]` = 0, summing to 1.
    pub fn weights(&self) -> &[f64] {
        &self.weights
    }

    /// W, the number of weights.
    pub fn len(&self) -> usize {
        self.weights.len()
    }

    /// Always false: a window has at least `w[0]` and `w[1]`.
    pub fn is_empty(&self) -> bool {
        self.weights.is_empty()
    }

    /// Prediction inside one demonstration (SPEC §4): cell c sends `p·w[j]` to cell
    /// min(c + j, n − 1), so mass that would pass the end piles up in the last cell.
    /// (`scratch` is no longer needed: the prediction runs in place.)
    #[inline(always)]
    pub fn predict(&self, cells: &mut [f64], _scratch: &mut [f64]) {
        let n = cells.len();
        let last = n - 1;
        let w = &self.weights;
        // Everything reaching the last cell or beyond lands on it, read first:
        // q[n − 1] = Σ_c p[c] · Σ_{j ≥ max(1, n − 1 − c)} w[j].
        let reach = w.len().min(n);
        tally(Work::Predict, reach);
        let mut end = 0.0;
        for (c, &p) in cells.iter().enumerate().skip(n - reach) {
            end += p * self.tail[(last - c).max(1)];
        }
        // Inside, q[c] = Σ_{j=1}^{min(W−1, c)} w[j] · p[c − j] (w[0] = 0: nothing stays),
        // summed in order of j. q[c] reads only cells before c, so going from the end
        // to the start the cells are overwritten in place, sixteen at a time (four
        // vectors: enough independent sums to hide the additions' latency).
        const BLOCK: usize = 16;
        let mut hi = last;
        while hi >= BLOCK + w.len() - 1 {
            let start = hi - BLOCK;
            let mut q = [0.0; BLOCK];
            tally(Work::Predict, (w.len() - 1) * BLOCK);
            for (j, &wj) in w.iter().enumerate().skip(1) {
                let from = &cells[start - j..start - j + BLOCK];
                for (q, &p) in q.iter_mut().zip(from) {
                    *q += wj * p;
                }
            }
            cells[start..hi].copy_from_slice(&q);
            hi = start;
        }
        for c in (0..hi).rev() {
            tally(Work::Predict, (w.len() - 1).min(c));
            let mut q = 0.0;
            for (j, &wj) in w.iter().enumerate().skip(1).take(c) {
                q += wj * cells[c - j];
            }
            cells[c] = q;
        }
        cells[last] = end;
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn window_follows_spec_construction() {
        let (theta, cr, cw) = (0.3, 3, 0.02);
        let w = TimeWindow::new(theta, cr, cw).unwrap();
        let f = |j: usize| log_normal(j as f64 / cr as f64, theta);
        let cut = cw * log_normal((-theta * theta).exp(), theta);
        let raw: Vec<f64> = (0..w.len())
            .map(|j| if j == 0 { 0.0 } else { f(j) })
            .collect();
        let sum: f64 = raw.iter().sum();
        for (got, want) in w.weights().iter().zip(&raw) {
            assert!((got - want / sum).abs() < 1e-15);
        }
        // The last kept value is the first at or below the cut; the one before is above it.
        let last = w.len() - 1;
        assert!(raw[last] <= cut && raw[last - 1] > cut);
        assert!(last > cr);
    }

    #[test]
    fn window_keeps_the_first_oversampling_weights_even_below_the_cut() {
        // Large θ_τ: the mode is at a tiny x, every f(j/C_r) is below the cut.
        let w = TimeWindow::new(3.0, 4, 0.02).unwrap();
        assert_eq!(w.len(), 5);
    }

    #[test]
    fn prediction_keeps_mass_and_piles_up_at_the_end() {
        let w = TimeWindow::new(0.3, 3, 0.02).unwrap();
        let mut cells = vec![0.0; 12];
        cells[0] = 0.25;
        cells[10] = 0.75;
        let mut scratch = vec![0.0; 12];
        w.predict(&mut cells, &mut scratch);
        assert_eq!(cells[0], 0.0);
        assert!((cells.iter().sum::<f64>() - 1.0).abs() < 1e-15);
        // cell 10 can only send to 11
        assert!((cells[11] - 0.75 - 0.25 * w.weights().iter().skip(11).sum::<f64>()).abs() < 1e-15);
        for (j, (cell, weight)) in cells.iter().zip(w.weights()).enumerate().take(10).skip(1) {
            assert!((cell - 0.25 * weight).abs() < 1e-15, "cell {j}");
        }
    }

    #[test]
    fn prediction_follows_spec_at_every_length() {
        // SPEC §4 as written (cell c sends p·w[j] to min(c + j, n − 1)), against the
        // in-place blocks, for lengths below, at and across the block edges.
        for (theta, cr) in [(0.3, 3), (0.05, 1), (1.5, 4)] {
            let w = TimeWindow::new(theta, cr, 0.02).unwrap();
            for n in 1..90 {
                let cells: Vec<f64> = (0..n).map(|c| 1.0 + ((c * 7919) % 13) as f64).collect();
                let mut want = vec![0.0; n];
                for (c, &p) in cells.iter().enumerate() {
                    for (j, &wj) in w.weights().iter().enumerate() {
                        want[(c + j).min(n - 1)] += p * wj;
                    }
                }
                let mut got = cells.clone();
                w.predict(&mut got, &mut []);
                for (c, (g, e)) in got.iter().zip(&want).enumerate() {
                    assert!(
                        (g - e).abs() <= 1e-13 * e.abs().max(1.0),
                        "n {n} cell {c}: {g} vs {e}"
                    );
                }
            }
        }
    }

    #[test]
    fn absurd_parameters_are_rejected() {
        assert!(TimeWindow::new(1e-320, 3, 0.02).is_err());
        let error = TimeWindow::new(0.3, 1_000_000_000_000, 0.02).unwrap_err();
        assert!(error.message().contains("oversampling"), "{error}");
    }
}

//! The lost detector's calibration (SPEC §17): the threshold `lost_threshold` set from
//! the demonstrations alone. Every demonstration is held out in turn and replayed by a
//! model of the others ([`crate::leave_one_out`], the folds the tuner scores); the
//! detector's statistic S_t is read at every step through the folds' visitor; the
//! threshold is the level that the share `lost_level` of such runs would cross, plus an
//! allowance (`lost_margin` nats per unit of sensor weight) for a robot that the blended
//! command drives between and beside the demonstrated paths.
//!
//! ```
//! use btr::{calibration, Channel, Demonstration, Model, Params};
//! let mut model = Model::new(
//!     vec![Channel::sensor("d", 0.0, 1.0, 0.1), Channel::motor("v", 0.0, 1.0)],
//!     Params::default(),
//! )?;
//! for speed in [1.0, 0.9, 1.1, 0.95, 1.05] {
//!     let rows: Vec<f64> = (0..30).map(|t| (t as f64 * 0.04 * speed).min(1.0)).collect();
//!     model.add_demo(Demonstration::new(
//!         rows.iter().map(|&x| vec![x]).collect(),
//!         rows.iter().map(|&x| vec![1.0 - x]).collect(),
//!     ))?;
//! }
//! let found = calibration::calibrate(&model, 1)?;
//! assert_eq!(found.rule, calibration::Rule::Fitted); // 5 folds: too few for β = 0.01
//! found.apply(&mut model)?;
//! assert_eq!(model.params().lost_threshold, Some(found.threshold));
//! # Ok::<(), btr::Error>(())
//! ```

use crate::error::{Error, ErrorKind, Result};
use crate::leave_one_out::{FoldVisitor, HeldOutStep, LeaveOneOut};
use crate::model::Model;
use crate::params::MAX_THREADS;

/// How far above the folds' median a fold's largest statistic must be, in median
/// absolute deviations, to be singular (SPEC §17 step 2).
pub const SINGULAR_MADS: f64 = 5.0;

/// Euler–Mascheroni constant γ (the mean of the standard Gumbel law).
const EULER_GAMMA: f64 = 0.577_215_664_901_532_9;

/// Which rule of SPEC §17 step 3 set the threshold.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Rule {
    /// h = M_(rank), the conformal order statistic of the kept folds' maxima (1-based):
    /// a new run exchangeable with the held-out ones is found lost with probability at
    /// most `lost_level`.
    Conformal {
        /// ⌈(K + 1)(1 − β)⌉.
        rank: usize,
    },
    /// Too few folds for an order statistic: the (1 − β) quantile of a Gumbel law fitted
    /// to the maxima by their mean and standard deviation, never below the largest
    /// maximum plus the hysteresis. The guarantee is the fit's.
    Fitted,
}

impl Rule {
    /// `conformal` or `fitted`.
    pub fn name(self) -> &'static str {
        match self {
            Rule::Conformal { .. } => "conformal",
            Rule::Fitted => "fitted",
        }
    }
}

/// What one fold gave the calibration.
#[derive(Clone, Debug, PartialEq)]
pub struct FoldMaximum {
    /// The held-out demonstration (its index in the model).
    pub demo: usize,
    /// M_d = max S_t over the fold's steps whose window was full; `None` when the window
    /// never filled (fewer than `lost_window` steps with readings).
    pub maximum: Option<f64>,
    /// The step of that maximum.
    pub at: Option<usize>,
    /// Steps whose observation matched no state (taken as time updates, SPEC §14.1):
    /// in use such a step fails; they leave S_t as it was.
    pub degenerate_steps: usize,
    /// Left out of the threshold as the only one of its kind (SPEC §17 step 2).
    pub singular: bool,
}

/// The result of a calibration: the threshold and how it was found.
#[derive(Clone, Debug, PartialEq)]
pub struct Calibration {
    /// h, nats: `lost_threshold`, the folds' level plus the allowance.
    pub threshold: f64,
    /// The level the rule read from the folds, nats (SPEC §17 step 3).
    pub fold_level: f64,
    /// The closed-loop allowance added to it, nats: `lost_margin` × the sensors' weight.
    pub allowance: f64,
    /// `lost_margin`, nats per unit of sensor weight.
    pub margin: f64,
    /// β, the false-alarm share it was set for: `lost_level`.
    pub level: f64,
    /// The rule that set h.
    pub rule: Rule,
    /// K, the folds the threshold was read from (neither singular nor too short).
    pub kept: usize,
    /// Every fold, in demonstration order.
    pub folds: Vec<FoldMaximum>,
}

impl Calibration {
    /// Writes h, β and the margin into `model`'s parameters (`lost_threshold`,
    /// `lost_level`, `lost_margin`); the window and hysteresis stay as calibrated. On
    /// error nothing changes.
    pub fn apply(&self, model: &mut Model) -> Result<()> {
        let mut params = model.params().clone();
        params.lost_threshold = Some(self.threshold);
        params.lost_level = self.level;
        params.lost_margin = self.margin;
        model.set_params(params)
    }

    /// The singular folds' demonstrations, in order.
    pub fn singular(&self) -> Vec<usize> {
        self.folds
            .iter()
            .filter(|f| f.singular)
            .map(|f| f.demo)
            .collect()
    }
}

/// The largest S_t of a fold over its full windows, read from the replay's own
/// detector (the one a run in use has).
#[derive(Default)]
struct Highest {
    maximum: Option<(f64, usize)>,
    degenerate_steps: usize,
}

impl FoldVisitor for Highest {
    fn step(&mut self, step: &HeldOutStep<'_>) {
        if step.log_evidence.is_none() {
            self.degenerate_steps += 1;
            return;
        }
        if !step.replay.lost_window_full() {
            return;
        }
        let s = step.replay.lost_statistic();
        if self.maximum.is_none_or(|(m, _)| s > m) {
            self.maximum = Some((s, step.step));
        }
    }
}

/// Calibrates the detector of `model` (SPEC §17) with its parameters, σ and
/// demonstrations, its folds on `threads` threads (0: one per core; the result is the
/// same for every count; at most [`MAX_THREADS`]). Fails, naming why, with fewer than 2
/// demonstrations or fewer than 2 folds whose detector window fills.
pub fn calibrate(model: &Model, threads: usize) -> Result<Calibration> {
    if threads > MAX_THREADS {
        return Err(Error::invalid(format!(
            "calibration: {threads} threads asked, at most {MAX_THREADS}"
        )));
    }
    let params = model.params();
    let folds = LeaveOneOut::new(model).map_err(|e| e.context("calibration"))?;
    let visitors = folds.run(params, &model.sigmas(), threads, |_| Highest::default())?;
    let mut folds: Vec<FoldMaximum> = visitors
        .into_iter()
        .enumerate()
        .map(|(demo, v)| FoldMaximum {
            demo,
            maximum: v.maximum.map(|m| m.0),
            at: v.maximum.map(|m| m.1),
            degenerate_steps: v.degenerate_steps,
            singular: false,
        })
        .collect();
    let maxima: Vec<f64> = folds.iter().filter_map(|f| f.maximum).collect();
    if maxima.len() < 2 {
        return Err(Error::new(
            ErrorKind::NoDemonstrations,
            format!(
                "calibration: {} of the {} held-out demonstrations filled the detector's \
                 window of {} steps with readings; at least 2 must (record longer \
                 demonstrations or lower lost_window)",
                maxima.len(),
                folds.len(),
                params.lost_window
            ),
        ));
    }
    // Step 2: singular folds, far above the others.
    let mid = median(&maxima);
    let deviations: Vec<f64> = maxima.iter().map(|m| (m - mid).abs()).collect();
    let mad = median(&deviations);
    for f in &mut folds {
        f.singular = f
            .maximum
            .is_some_and(|m| mad > 0.0 && m - mid > SINGULAR_MADS * mad);
    }
    let mut kept: Vec<f64> = folds
        .iter()
        .filter(|f| !f.singular)
        .filter_map(|f| f.maximum)
        .collect();
    kept.sort_by(f64::total_cmp);
    let (fold_level, rule) = threshold(&kept, params.lost_level, params.lost_hysteresis);
    // Step 3's allowance: lost_margin nats for each unit of sensor weight.
    let weight: f64 = model.sensor_channels().iter().map(|c| c.weight).sum();
    let allowance = params.lost_margin * weight;
    if !(fold_level + allowance).is_finite() {
        // a threshold must be finite (SPEC §8): refuse rather than write none
        return Err(Error::invalid(format!(
            "calibration: the threshold {fold_level} + lost_margin {} × sensor weight {weight} \
             is not a finite number; lower lost_margin (or lost_hysteresis)",
            params.lost_margin
        )));
    }
    Ok(Calibration {
        threshold: fold_level + allowance,
        fold_level,
        allowance,
        margin: params.lost_margin,
        level: params.lost_level,
        rule,
        kept: kept.len(),
        folds,
    })
}

/// SPEC §17 step 3 on the kept maxima `sorted` ascending (at least 2) at level `beta`.
fn threshold(sorted: &[f64], beta: f64, hysteresis: f64) -> (f64, Rule) {
    let k = sorted.len();
    // ⌈(K + 1)(1 − β)⌉, with a hair of tolerance so that an exact product is not
    // pushed up by its rounding.
    let rank = (((k + 1) as f64) * (1.0 - beta) - 1e-9).ceil().max(1.0) as usize;
    if rank <= k {
        return (sorted[rank - 1], Rule::Conformal { rank });
    }
    let n = k as f64;
    let mean = sorted.iter().sum::<f64>() / n;
    let sd = (sorted.iter().map(|m| (m - mean).powi(2)).sum::<f64>() / (n - 1.0)).sqrt();
    // Gumbel by moments: scale b = sd·√6/π, location μ = mean − γ·b;
    // quantile q = μ − b·ln(−ln(1 − β)).
    let scale = sd * 6f64.sqrt() / std::f64::consts::PI;
    let location = mean - EULER_GAMMA * scale;
    let quantile = location - scale * (-(1.0 - beta).ln()).ln();
    (quantile.max(sorted[k - 1] + hysteresis), Rule::Fitted)
}

/// The median of `values` (not empty): the mean of the middle two for an even count.
fn median(values: &[f64]) -> f64 {
    let mut v = values.to_vec();
    v.sort_by(f64::total_cmp);
    let n = v.len();
    if n % 2 == 1 {
        v[n / 2]
    } else {
        0.5 * (v[n / 2 - 1] + v[n / 2])
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_conformal_rank_needs_enough_folds() {
        // 99 folds at β = 0.01: rank ⌈100 · 0.99⌉ = 99, the largest
        let sorted: Vec<f64> = (0..99).map(f64::from).collect();
        assert_eq!(
            threshold(&sorted, 0.01, 1.0),
            (98.0, Rule::Conformal { rank: 99 })
        );
        // 98 folds: ⌈99 · 0.99⌉ = 99 > 98, fitted, at least the largest + Δh
        let (h, rule) = threshold(&sorted[..98], 0.01, 1.0);
        assert_eq!(rule, Rule::Fitted);
        assert!(h >= 97.0 + 1.0);
        // 19 folds at β = 0.1: ⌈20 · 0.9⌉ = 18
        let sorted: Vec<f64> = (0..19).map(f64::from).collect();
        assert_eq!(
            threshold(&sorted, 0.1, 1.0),
            (17.0, Rule::Conformal { rank: 18 })
        );
    }

    #[test]
    fn the_fitted_quantile_is_the_gumbel_one() {
        // mean 1, sd 1: b = √6/π, μ = 1 − γb; q(0.99) = μ − b ln(−ln 0.99) ≈ 4.137
        let (h, rule) = threshold(&[0.0, 1.0, 2.0], 0.01, 0.0);
        assert_eq!(rule, Rule::Fitted);
        let b = 6f64.sqrt() / std::f64::consts::PI;
        let want = 1.0 - EULER_GAMMA * b - b * (-(0.99f64).ln()).ln();
        assert!((h - want).abs() < 1e-12 && (h - 4.1367).abs() < 1e-3, "{h}");
        // equal maxima: no spread, the largest + Δh
        assert_eq!(threshold(&[2.0, 2.0], 0.01, 0.5), (2.5, Rule::Fitted));
    }

    #[test]
    fn the_median_of_an_even_count_is_the_middle_mean() {
        assert_eq!(median(&[3.0, 1.0, 2.0]), 2.0);
        assert_eq!(median(&[4.0, 1.0, 3.0, 2.0]), 2.5);
    }
}

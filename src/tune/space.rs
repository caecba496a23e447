//! What the search moves (SPEC §14.3): θ_τ, θ_I, α and one σ scale per group of
//! sensors, each on a log scale within its bounds; θ_I and α also reach 0, one step
//! below their lower bound.

use crate::channel::Channel;
use crate::error::{Error, Result};
use crate::model::Model;
use crate::params::Params;

/// Bounds of θ_τ.
pub const THETA_TAU_BOUNDS: (f64, f64) = (0.02, 2.0);
/// Bounds of θ_I above 0 (0 is reachable too).
pub const THETA_I_BOUNDS: (f64, f64) = (1e-14, 0.5);
/// Bounds of α above 0 (0 is reachable too).
pub const ALPHA_BOUNDS: (f64, f64) = (1e-6, 0.5);
/// Bounds of a sensor's σ as fractions of its channel's range (max − min).
pub const SIGMA_BOUNDS: (f64, f64) = (1e-3, 1.0);

/// What a coordinate sets.
#[derive(Clone, Debug, PartialEq)]
pub(crate) enum Knob {
    ThetaTau,
    ThetaI,
    Alpha,
    /// The σ of these sensors (indices among the sensor channels), all scaled alike.
    Sigma(Vec<usize>),
}

/// One coordinate of the search, on a log10 scale.
#[derive(Clone, Debug, PartialEq)]
pub(crate) struct Dimension {
    /// `theta_tau`, `theta_i`, `alpha`, or `sigma.GROUP` (a group, or a sensor without one).
    pub name: String,
    pub knob: Knob,
    /// log10 of the bounds: of the value, or for σ of the scale on the start's σ.
    pub lower: f64,
    pub upper: f64,
    /// Whether the value 0 (log10 = −∞) lies one step below `lower`.
    pub zero: bool,
    /// First and smallest steps, log10 units.
    pub first_step: f64,
    pub last_step: f64,
}

/// A point of the search: one log10 value per dimension (−∞ for 0; for σ, the log10
/// of the scale on the start's σ).
pub(crate) type Point = Vec<f64>;

/// The parameters and σ of a point, from the start's (`params`, `sigmas`, at the
/// point `start`): a dimension still at its start keeps the start's value exactly.
pub(crate) fn apply(
    dims: &[Dimension],
    point: &[f64],
    start: &[f64],
    params: &Params,
    sigmas: &[f64],
) -> (Params, Vec<f64>) {
    let mut params = params.clone();
    let mut sigmas = sigmas.to_vec();
    let start_sigmas = sigmas.clone();
    for ((dim, &x), &x0) in dims.iter().zip(point).zip(start) {
        if x.to_bits() == x0.to_bits() {
            continue;
        }
        match &dim.knob {
            Knob::ThetaTau => params.theta_tau = dim.value(x, 1.0),
            Knob::ThetaI => params.theta_i = dim.value(x, 1.0),
            Knob::Alpha => params.alpha = dim.value(x, 1.0),
            Knob::Sigma(sensors) => {
                // the first sensor's σ rounded, the others scaled alike and rounded
                // (sensors that started equal stay equal)
                let first = start_sigmas[sensors[0]];
                let factor = dim.value(x, first) / first;
                sensors
                    .iter()
                    .for_each(|&k| sigmas[k] = round_significant(start_sigmas[k] * factor));
                sigmas[sensors[0]] = dim.value(x, first);
            }
        }
    }
    (params, sigmas)
}

impl Dimension {
    /// The value at log10 coordinate `x`, rounded to [`SIGNIFICANT_DIGITS`]: 10^x (0
    /// for −∞), or for σ the σ of the group's first sensor, `first` at the start, times
    /// 10^x.
    pub(crate) fn value(&self, x: f64, first: f64) -> f64 {
        if x == f64::NEG_INFINITY {
            return 0.0;
        }
        let raw = match self.knob {
            Knob::Sigma(_) => first * 10f64.powf(x),
            _ => 10f64.powf(x),
        };
        round_significant(raw)
    }
}

/// `x` rounded to [`SIGNIFICANT_DIGITS`] significant digits.
pub(crate) fn round_significant(x: f64) -> f64 {
    if x == 0.0 || !x.is_finite() {
        return x;
    }
    // through text: the nearest double to the decimal number
    format!("{:.*e}", (SIGNIFICANT_DIGITS - 1) as usize, x)
        .parse()
        .expect("a formatted number parses")
}

/// The start point: each dimension's log10 value in the model (σ scale 1: 0).
pub(crate) fn start(dims: &[Dimension], params: &Params) -> Point {
    dims.iter()
        .map(|d| match d.knob {
            Knob::ThetaTau => params.theta_tau.log10(),
            Knob::ThetaI => params.theta_i.log10(),
            Knob::Alpha => params.alpha.log10(),
            Knob::Sigma(_) => 0.0,
        })
        .collect()
}

/// The point `step` (log10 units, either sign) away from `x` along `dim`, kept within
/// the bounds; 0 below the lower bound where 0 is reachable, and from 0 the lower bound.
/// Values are rounded to [`SIGNIFICANT_DIGITS`] (the file gets the value scored).
pub(crate) fn moved(dim: &Dimension, x: f64, step: f64) -> f64 {
    if x == f64::NEG_INFINITY {
        return if step > 0.0 { dim.lower } else { x };
    }
    let y = x + step;
    if y < dim.lower {
        // the edge first, then 0
        if dim.zero && x <= dim.lower {
            f64::NEG_INFINITY
        } else {
            dim.lower
        }
    } else {
        rounded(y.min(dim.upper)).clamp(dim.lower, dim.upper)
    }
}

/// Points of a σ scan: factors ¼, ½, 2 and 4 on the start's σ (log10).
const SIGMA_SCAN: [f64; 4] = [
    -2.0 * std::f64::consts::LOG10_2,
    -std::f64::consts::LOG10_2,
    std::f64::consts::LOG10_2,
    2.0 * std::f64::consts::LOG10_2,
];

/// Points of a θ_τ, θ_I or α scan: this many, evenly spaced on the log scale from the
/// lower bound to the upper one.
const SCAN_POINTS: usize = 5;

/// The coarse scan's points along `dim` (SPEC §14.3), other than `x`: for θ_τ, θ_I
/// and α, [`SCAN_POINTS`] evenly spaced on the log scale across the bounds (both
/// included), and 0 where reachable; for σ, the factors ¼, ½, 2, 4 on the start's σ
/// within the bounds. Rounded as [`moved`] rounds, in increasing order, no point twice.
pub(crate) fn scan_points(dim: &Dimension, x: f64) -> Vec<f64> {
    let raw: Vec<f64> = match dim.knob {
        Knob::Sigma(_) => SIGMA_SCAN.to_vec(),
        _ => {
            let span = dim.upper - dim.lower;
            let last = (SCAN_POINTS - 1) as f64;
            let zero = dim.zero.then_some(f64::NEG_INFINITY);
            zero.into_iter()
                .chain((0..SCAN_POINTS).map(|j| dim.lower + span * j as f64 / last))
                .collect()
        }
    };
    let mut points: Vec<f64> = Vec::new();
    for y in raw {
        let y = if y.is_finite() {
            rounded(y).clamp(dim.lower, dim.upper)
        } else {
            y
        };
        if y.to_bits() != x.to_bits() && points.last().is_none_or(|p| p.to_bits() != y.to_bits()) {
            points.push(y);
        }
    }
    points
}

/// Significant digits of the values the search tries.
pub(crate) const SIGNIFICANT_DIGITS: i32 = 3;

/// log10 of 10^x rounded to [`SIGNIFICANT_DIGITS`]: points that make the same value
/// are one point.
fn rounded(x: f64) -> f64 {
    round_significant(10f64.powf(x)).log10()
}

/// The names `only` may hold: the three parameters, `sigma` (every σ dimension), and
/// each σ dimension's own name.
pub(crate) fn names(dims: &[Dimension]) -> Vec<String> {
    let mut names: Vec<String> = ["theta_tau", "theta_i", "alpha", "sigma"]
        .map(String::from)
        .to_vec();
    names.extend(
        dims.iter()
            .filter(|d| matches!(d.knob, Knob::Sigma(_)))
            .map(|d| d.name.clone()),
    );
    names
}

/// Every dimension of `model`, then those `only` names (all when `only` is empty); an
/// unknown name is an error naming the closest known one.
pub(crate) fn dimensions(model: &Model, only: &[String]) -> Result<Vec<Dimension>> {
    let log = |(lo, hi): (f64, f64)| (lo.log10(), hi.log10());
    let real = |name: &str, knob, bounds, zero, first_step, last_step| {
        let (lower, upper) = log(bounds);
        Dimension {
            name: name.to_string(),
            knob,
            lower,
            upper,
            zero,
            first_step,
            last_step,
        }
    };
    let params = model.params();
    let mut all = vec![
        real(
            "theta_tau",
            Knob::ThetaTau,
            THETA_TAU_BOUNDS,
            false,
            2f64.log10(),
            0.01,
        ),
        real("theta_i", Knob::ThetaI, THETA_I_BOUNDS, true, 2.0, 0.25),
        real("alpha", Knob::Alpha, ALPHA_BOUNDS, true, 1.0, 0.1),
    ];
    // A start outside the bounds: the bounds widen to hold it.
    for (d, x0) in all
        .iter_mut()
        .zip([params.theta_tau, params.theta_i, params.alpha])
    {
        if x0 > 0.0 {
            d.lower = d.lower.min(x0.log10());
            d.upper = d.upper.max(x0.log10());
        }
    }
    for (name, sensors) in sigma_groups(&model.sensor_channels()) {
        let channels = model.sensor_channels();
        // The scale's bounds keep every sensor of the group within its own.
        let (mut lower, mut upper) = (f64::NEG_INFINITY, f64::INFINITY);
        for &k in &sensors {
            let c = channels[k];
            let sigma = c.sigma.expect("sensor channels have a sigma");
            let range = c.max - c.min;
            lower = lower.max((SIGMA_BOUNDS.0 * range / sigma).log10());
            upper = upper.min((SIGMA_BOUNDS.1 * range / sigma).log10());
        }
        // A start outside the bounds: the bounds widen to hold it.
        let (lower, upper) = (lower.min(0.0), upper.max(0.0));
        all.push(Dimension {
            name: format!("sigma.{name}"),
            knob: Knob::Sigma(sensors),
            lower,
            upper,
            zero: false,
            first_step: 2f64.log10(),
            last_step: 0.01,
        });
    }
    if only.is_empty() {
        return Ok(all);
    }
    let known = names(&all);
    let known: Vec<&str> = known.iter().map(String::as_str).collect();
    for name in only {
        if !known.contains(&name.as_str()) {
            return Err(Error::invalid(crate::keys::unknown(
                "parameter to tune",
                name,
                &known,
            )));
        }
    }
    let wanted = |d: &Dimension| {
        only.iter()
            .any(|n| n == &d.name || (n == "sigma" && matches!(d.knob, Knob::Sigma(_))))
    };
    Ok(all.into_iter().filter(wanted).collect())
}

/// The σ dimensions: sensors that name one group share one; a sensor without a group
/// is in the group of its own name. Sensors of weight 0 (ignored by the likelihood) have
/// none. In the order of each group's first sensor.
fn sigma_groups(sensors: &[&Channel]) -> Vec<(String, Vec<usize>)> {
    let mut groups: Vec<(String, Vec<usize>)> = Vec::new();
    for (k, c) in sensors.iter().enumerate() {
        if c.weight == 0.0 {
            continue;
        }
        let group = c.group.as_ref().unwrap_or(&c.name);
        match groups.iter_mut().find(|(name, _)| name == group) {
            Some((_, members)) => members.push(k),
            None => groups.push((group.clone(), vec![k])),
        }
    }
    groups
}

//! Channels and normalisation (SPEC §2).
//!
//! A channel is one sensor or motor value of the robot, with its range. Sensor
//! channels carry the noise scale σ of the observation model and an optional
//! weight (an exponent on that sensor's likelihood).

use crate::error::{Error, Result};
use crate::format::shown;
use serde::{Deserialize, Serialize};

/// Whether a channel is read from the robot or sent to it.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum ChannelKind {
    /// A sensor value ζ_k, observed at replay.
    Sensor,
    /// A motor command v, produced at replay.
    Motor,
}

/// One named value of the robot (SPEC §2).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Channel {
    /// Name, unique in a model (CSV column header).
    pub name: String,
    /// Sensor or motor.
    pub kind: ChannelKind,
    /// Lower end of the range; values below are clamped.
    pub min: f64,
    /// Upper end of the range; values above are clamped.
    pub max: f64,
    /// Noise scale σ_k in raw units; required (> 0) for sensors.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub sigma: Option<f64>,
    /// Exponent on the sensor's likelihood (≥ 0, 0 ignores the sensor).
    #[serde(default = "one")]
    pub weight: f64,
    /// Sensors of one kind (several proximeters, the beams of a scan) name the same
    /// group: tuning gives them one σ scale ([`crate::tune`]). Sensors only.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub group: Option<String>,
}

fn one() -> f64 {
    1.0
}

impl Channel {
    /// A sensor channel with range `[min, max]` and noise scale `sigma` (raw units).
    pub fn sensor(name: &str, min: f64, max: f64, sigma: f64) -> Self {
        Channel {
            name: name.to_string(),
            kind: ChannelKind::Sensor,
            min,
            max,
            sigma: Some(sigma),
            weight: 1.0,
            group: None,
        }
    }

    /// A motor channel with range `[min, max]`.
    pub fn motor(name: &str, min: f64, max: f64) -> Self {
        Channel {
            name: name.to_string(),
            kind: ChannelKind::Motor,
            min,
            max,
            sigma: None,
            weight: 1.0,
            group: None,
        }
    }

    /// The same channel with likelihood weight `weight`.
    pub fn with_weight(mut self, weight: f64) -> Self {
        self.weight = weight;
        self
    }

    /// The same sensor channel in group `group` (sensors of one kind share a σ scale
    /// when tuned).
    pub fn with_group(mut self, group: &str) -> Self {
        self.group = Some(group.to_string());
        self
    }

    /// `value` clamped to the channel's range (SPEC §2).
    #[inline]
    pub fn clamp(&self, value: f64) -> f64 {
        value.clamp(self.min, self.max)
    }

    /// Checks SPEC §2: `min < max` (finite), and for sensors `sigma > 0`, `weight ≥ 0`,
    /// a `group` not empty; a motor has no group.
    pub fn validate(&self) -> Result<()> {
        let name = &self.name;
        if name.is_empty() {
            return Err(Error::invalid("channel with an empty name"));
        }
        if !self.min.is_finite() || !self.max.is_finite() {
            return Err(Error::invalid(format!(
                "channel '{name}': min and max must be finite numbers (min = {}, max = {})",
                shown(self.min),
                shown(self.max)
            )));
        }
        if self.min >= self.max {
            return Err(Error::invalid(format!(
                "channel '{name}': min must be below max (min = {}, max = {})",
                shown(self.min),
                shown(self.max)
            )));
        }
        if self.kind == ChannelKind::Sensor {
            match self.sigma {
                None => {
                    return Err(Error::invalid(format!(
                        "channel '{name}': a sensor channel needs 'sigma'"
                    )))
                }
                Some(s) if !(s.is_finite() && s > 0.0) => {
                    return Err(Error::invalid(format!(
                        "channel '{name}': sigma must be a finite number > 0 (got {})",
                        shown(s)
                    )))
                }
                Some(_) => {}
            }
            if !(self.weight.is_finite() && self.weight >= 0.0) {
                return Err(Error::invalid(format!(
                    "channel '{name}': weight must be a finite number >= 0 (got {})",
                    shown(self.weight)
                )));
            }
        }
        match (&self.group, self.kind) {
            (Some(group), ChannelKind::Sensor) if group.is_empty() => Err(Error::invalid(format!(
                "channel '{name}': group must not be empty"
            ))),
            (Some(_), ChannelKind::Motor) => Err(Error::invalid(format!(
                "channel '{name}': a motor channel has no group (a group shares a sensor σ)"
            ))),
            _ => Ok(()),
        }
    }
}

/// How sensor values are scaled before the observation model (SPEC §2).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Normalization {
    /// Map `[min, max]` to `[-1, 1]`; σ scales alike and the range R_k is 2.
    #[default]
    Range,
    /// Keep raw units; R_k = max − min.
    None,
}

impl Normalization {
    /// The affine map of SPEC §2 as `(scale, offset)`: normalised = raw·scale + offset.
    pub fn affine(self, channel: &Channel) -> (f64, f64) {
        match self {
            Normalization::Range => {
                let scale = 2.0 / (channel.max - channel.min);
                (scale, -channel.min * scale - 1.0)
            }
            Normalization::None => (1.0, 0.0),
        }
    }

    /// The sensor range R_k in normalised units (SPEC §2).
    pub fn range(self, channel: &Channel) -> f64 {
        match self {
            Normalization::Range => 2.0,
            Normalization::None => channel.max - channel.min,
        }
    }

    /// The parameter's file spelling.
    pub fn name(self) -> &'static str {
        match self {
            Normalization::Range => "range",
            Normalization::None => "none",
        }
    }
}

/// Every problem of a model's channels (SPEC §2), in order: each channel's own rules,
/// unique names, at least one sensor and one motor.
pub(crate) fn channel_problems(channels: &[Channel]) -> Vec<Error> {
    let mut problems = Vec::new();
    for (index, channel) in channels.iter().enumerate() {
        if let Err(e) = channel.validate() {
            problems.push(e.context(format!("channels[{index}]")));
        }
        if let Some(first) = channels[..index]
            .iter()
            .position(|c| c.name == channel.name)
        {
            problems.push(Error::invalid(format!(
                "channels[{index}]: duplicate channel name '{}' (also channels[{first}])",
                channel.name
            )));
        }
    }
    for (kind, name) in [
        (ChannelKind::Sensor, "sensor"),
        (ChannelKind::Motor, "motor"),
    ] {
        if !channels.iter().any(|c| c.kind == kind) {
            problems.push(Error::invalid(format!("channels: no {name} channel")));
        }
    }
    problems
}

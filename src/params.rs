//! Meta parameters (SPEC §8) and their validation.

use crate::channel::Normalization;
use crate::error::{Error, Result};
use serde::{Deserialize, Serialize};

/// The noise model of one sensor reading (SPEC §6).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum ObservationModel {
    /// Gaussian noise of scale σ_k.
    #[default]
    Gaussian,
    /// Cauchy noise of scale σ_k (heavier tails).
    Cauchy,
}

impl ObservationModel {
    /// The parameter's file spelling.
    pub fn name(self) -> &'static str {
        match self {
            ObservationModel::Gaussian => "gaussian",
            ObservationModel::Cauchy => "cauchy",
        }
    }
}

/// How the command is made from the posterior (SPEC §7 step 3).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum CommandMode {
    /// U_t = Σ_{i,c} p(i, c) · v_i[c / C_r] — the reference.
    #[default]
    Mean,
    /// The mean command of the most likely demonstration alone (paper §6.2.2):
    /// U_t = Σ_c p(c | I = i*) · v_{i*}[c / C_r], i* = argmax p(I = i).
    MostLikely,
}

impl CommandMode {
    /// The parameter's file spelling.
    pub fn name(self) -> &'static str {
        match self {
            CommandMode::Mean => "mean",
            CommandMode::MostLikely => "most_likely",
        }
    }
}

/// The meta parameters of SPEC §8. `Params::default()` gives the SPEC defaults.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(default)]
pub struct Params {
    /// θ_τ, log-std of the time-stretch log-normal (> 0).
    pub theta_tau: f64,
    /// θ_I, probability of jumping to another demonstration each step ([0, 1]).
    pub theta_i: f64,
    /// α, outlier rate of a reading ([0, 1]).
    pub alpha: f64,
    /// C_r, latent cells per recorded sample (≥ 1).
    pub oversampling: usize,
    /// C_w, where the time window is cut, relative to its mode ((0, 1)).
    pub window_cut: f64,
    /// C_f, samples at the end of a demonstration that count as "the end" (≥ 1).
    pub end_steps: usize,
    /// C_fp, end probability above which the replay is finished ((0, 1]).
    pub end_probability: f64,
    /// ε, added to each segment density so a likelihood is never exactly 0 (≥ 0).
    pub obs_epsilon: f64,
    /// Sensor normalisation.
    pub normalization: Normalization,
    /// Sensor noise model.
    pub observation_model: ObservationModel,
    /// Command mode.
    pub command_mode: CommandMode,
    /// Worker threads for a step (0 = all cores); results are identical for every value.
    pub threads: usize,
}

impl Default for Params {
    fn default() -> Self {
        Params {
            theta_tau: 0.3,
            theta_i: 1e-8,
            alpha: 0.01,
            oversampling: 3,
            window_cut: 0.02,
            end_steps: 10,
            end_probability: 0.9,
            obs_epsilon: 1e-150,
            normalization: Normalization::Range,
            observation_model: ObservationModel::Gaussian,
            command_mode: CommandMode::Mean,
            threads: 1,
        }
    }
}

/// Most worker threads a replay may ask for (each is a real thread).
pub const MAX_THREADS: usize = 256;

/// The names of every parameter, in SPEC §8 order.
pub const PARAMETER_NAMES: [&str; 12] = [
    "theta_tau",
    "theta_i",
    "alpha",
    "oversampling",
    "window_cut",
    "end_steps",
    "end_probability",
    "obs_epsilon",
    "normalization",
    "observation_model",
    "command_mode",
    "threads",
];

fn bad(name: &str, value: impl std::fmt::Display, rule: &str) -> Error {
    Error::invalid(format!("parameter '{name}' = {value} is invalid: {rule}"))
}

/// A number for a message, in shortest round-trip form: `1e-300`, not 300 digits;
/// whole numbers without ".0".
///
/// ```
/// assert_eq!(btr::params::shown(1e-300), "1e-300");
/// assert_eq!(btr::params::shown(0.25), "0.25");
/// assert_eq!(btr::params::shown(3.0), "3");
/// ```
pub fn shown(x: f64) -> String {
    if x.fract() == 0.0 && x.abs() < 1e16 {
        format!("{x}")
    } else {
        format!("{x:?}")
    }
}

impl Params {
    /// Checks every parameter against SPEC §8; the error names the parameter and the value.
    pub fn validate(&self) -> Result<()> {
        let p = self;
        if !(p.theta_tau.is_finite() && p.theta_tau > 0.0) {
            return Err(bad(
                "theta_tau",
                shown(p.theta_tau),
                "must be finite and > 0",
            ));
        }
        if !(0.0..=1.0).contains(&p.theta_i) {
            return Err(bad("theta_i", shown(p.theta_i), "must be in [0, 1]"));
        }
        if !(0.0..=1.0).contains(&p.alpha) {
            return Err(bad("alpha", shown(p.alpha), "must be in [0, 1]"));
        }
        if p.oversampling < 1 {
            return Err(bad(
                "oversampling",
                p.oversampling,
                "must be an integer >= 1",
            ));
        }
        if !(p.window_cut > 0.0 && p.window_cut < 1.0) {
            return Err(bad("window_cut", shown(p.window_cut), "must be in (0, 1)"));
        }
        if p.end_steps < 1 {
            return Err(bad("end_steps", p.end_steps, "must be an integer >= 1"));
        }
        if !(p.end_probability > 0.0 && p.end_probability <= 1.0) {
            return Err(bad(
                "end_probability",
                shown(p.end_probability),
                "must be in (0, 1]",
            ));
        }
        if p.threads > MAX_THREADS {
            return Err(bad(
                "threads",
                p.threads,
                &format!("must be at most {MAX_THREADS}"),
            ));
        }
        if !(p.obs_epsilon.is_finite() && p.obs_epsilon >= 0.0) {
            return Err(bad(
                "obs_epsilon",
                shown(p.obs_epsilon),
                "must be finite and >= 0",
            ));
        }
        Ok(())
    }

    /// Sets one parameter from its SPEC §8 name and a JSON value; on error nothing changes.
    ///
    /// ```
    /// let mut params = btr::Params::default();
    /// params.set("theta_tau", &serde_json::json!(0.5)).unwrap();
    /// assert_eq!(params.theta_tau, 0.5);
    /// assert!(params.set("oversampling", &serde_json::json!(2.5)).is_err());
    /// ```
    pub fn set(&mut self, name: &str, value: &serde_json::Value) -> Result<()> {
        let mut next = self.clone();
        let number = || {
            value
                .as_f64()
                .ok_or_else(|| bad(name, value, "must be a number"))
        };
        let integer = || {
            value
                .as_u64()
                .and_then(|v| usize::try_from(v).ok())
                .ok_or_else(|| bad(name, value, "must be a non-negative integer"))
        };
        let text = || {
            value
                .as_str()
                .ok_or_else(|| bad(name, value, "must be a string"))
        };
        match name {
            "theta_tau" => next.theta_tau = number()?,
            "theta_i" => next.theta_i = number()?,
            "alpha" => next.alpha = number()?,
            "oversampling" => next.oversampling = integer()?,
            "window_cut" => next.window_cut = number()?,
            "end_steps" => next.end_steps = integer()?,
            "end_probability" => next.end_probability = number()?,
            "obs_epsilon" => next.obs_epsilon = number()?,
            "threads" => next.threads = integer()?,
            "normalization" => {
                next.normalization = match text()? {
                    "range" => Normalization::Range,
                    "none" => Normalization::None,
                    _ => return Err(bad(name, value, "must be \"range\" or \"none\"")),
                }
            }
            "observation_model" => {
                next.observation_model = match text()? {
                    "gaussian" => ObservationModel::Gaussian,
                    "cauchy" => ObservationModel::Cauchy,
                    _ => return Err(bad(name, value, "must be \"gaussian\" or \"cauchy\"")),
                }
            }
            "command_mode" => {
                next.command_mode = match text()? {
                    "mean" => CommandMode::Mean,
                    "most_likely" => CommandMode::MostLikely,
                    _ => return Err(bad(name, value, "must be \"mean\" or \"most_likely\"")),
                }
            }
            _ => {
                return Err(Error::invalid(crate::keys::unknown(
                    "parameter",
                    name,
                    &PARAMETER_NAMES,
                )))
            }
        }
        next.validate()?;
        *self = next;
        Ok(())
    }

    /// Builds parameters from a JSON object of SPEC §8 keys (every key optional); an
    /// unknown key is an error naming the closest known one (SPEC §9), an invalid value
    /// one naming the parameter and the value. The first problem is returned.
    pub fn from_json_object(object: &serde_json::Map<String, serde_json::Value>) -> Result<Self> {
        let (params, problems) = Self::from_json_object_all(object);
        match problems.into_iter().next() {
            Some(problem) => Err(problem),
            None => Ok(params),
        }
    }

    /// [`Params::from_json_object`] with every problem: the parameters that are valid
    /// set, the others left at their defaults, and one error per key refused.
    pub fn from_json_object_all(
        object: &serde_json::Map<String, serde_json::Value>,
    ) -> (Self, Vec<Error>) {
        // Every rule of SPEC §8 concerns one parameter alone, so setting them one by one
        // onto the (valid) defaults finds each invalid one by name.
        let mut params = Params::default();
        let mut problems = Vec::new();
        for (name, value) in object {
            let result = if PARAMETER_NAMES.contains(&name.as_str()) {
                params.set(name, value)
            } else {
                Err(Error::parse(crate::keys::unknown(
                    "parameter",
                    name,
                    &PARAMETER_NAMES,
                )))
            };
            if let Err(problem) = result {
                problems.push(problem);
            }
        }
        (params, problems)
    }

    /// The parameters as a JSON object with every key.
    pub fn to_json_object(&self) -> serde_json::Value {
        serde_json::to_value(self).expect("parameters always serialise")
    }
}

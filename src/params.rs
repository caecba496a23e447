//! Meta parameters (SPEC §8) and their validation.

use crate::channel::Normalization;
use crate::error::{quoted, Error, Result};
/// The number formatting of messages, also reachable here (its former home).
pub use crate::format::shown;
use crate::window::TimeWindow;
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

/// The value of one parameter, as [`Params::set`] takes it and [`Params::get`] gives it.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum ParamValue<'a> {
    /// A whole number (integer parameters; real ones take it too).
    Integer(u64),
    /// A number (real parameters; integer ones take it when it is whole).
    Number(f64),
    /// A choice's spelling: "range", "cauchy", "most_likely", …
    Text(&'a str),
}

impl From<f64> for ParamValue<'_> {
    fn from(x: f64) -> Self {
        ParamValue::Number(x)
    }
}

impl From<u64> for ParamValue<'_> {
    fn from(n: u64) -> Self {
        ParamValue::Integer(n)
    }
}

impl From<usize> for ParamValue<'_> {
    fn from(n: usize) -> Self {
        ParamValue::Integer(n as u64)
    }
}

impl<'a> From<&'a str> for ParamValue<'a> {
    fn from(text: &'a str) -> Self {
        ParamValue::Text(text)
    }
}

/// Written as in a demo-set file: `3`, `0.25`, `"cauchy"`.
impl std::fmt::Display for ParamValue<'_> {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match *self {
            ParamValue::Integer(n) => write!(f, "{n}"),
            ParamValue::Number(x) => match serde_json::Number::from_f64(x) {
                Some(number) => write!(f, "{number}"),
                None => write!(f, "{x}"),
            },
            ParamValue::Text(text) => write!(f, "{}", serde_json::Value::from(text)),
        }
    }
}

/// What a parameter holds.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
enum Kind {
    Real,
    Integer,
    Choice,
}

/// The kind of the parameter `name`, or an error naming the closest known name.
fn kind_of(name: &str) -> Result<Kind> {
    Ok(match name {
        "theta_tau" | "theta_i" | "alpha" | "window_cut" | "end_probability" | "obs_epsilon" => {
            Kind::Real
        }
        "oversampling" | "end_steps" | "threads" => Kind::Integer,
        "normalization" | "observation_model" | "command_mode" => Kind::Choice,
        _ => {
            return Err(Error::invalid(crate::keys::unknown(
                "parameter",
                name,
                &PARAMETER_NAMES,
            )))
        }
    })
}

/// The error for `value` refused for parameter `name` (a known name): the value as
/// written, cut to a short excerpt whatever its size.
fn bad(name: &str, value: impl std::fmt::Display, rule: &str) -> Error {
    Error::invalid(format!(
        "parameter '{name}' = {} is invalid: {rule}",
        quoted(value)
    ))
}

/// A parameter's value as a demo-set file gives it: a number, a string, or something
/// else, of which only a short rendering is kept (a value that is refused is never
/// held whole, whatever its size).
#[derive(Clone, Debug, PartialEq)]
pub(crate) enum Given {
    /// A non-negative integer.
    Integer(u64),
    /// Any other number.
    Number(f64),
    /// A string.
    Text(String),
    /// `true`, `false`, `null`, an array or an object, as written (cut short).
    Other(String),
}

/// Written as in the file: `3`, `0.25`, `"cauchy"`, `[0.1]`.
impl std::fmt::Display for Given {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            Given::Integer(n) => write!(f, "{n}"),
            Given::Number(x) => f.write_str(&shown(*x)),
            Given::Text(text) => write!(f, "{}", ParamValue::Text(text)),
            Given::Other(text) => f.write_str(text),
        }
    }
}

impl Given {
    /// The value of a JSON document's `params` entry.
    fn of_json(value: &serde_json::Value) -> Given {
        match value {
            serde_json::Value::String(text) => Given::Text(text.clone()),
            serde_json::Value::Number(n) => match (n.as_u64(), n.as_f64()) {
                (Some(n), _) => Given::Integer(n),
                (None, Some(x)) => Given::Number(x),
                (None, None) => Given::Other(quoted(n)),
            },
            other => Given::Other(quoted(other)),
        }
    }
}

impl Params {
    /// [`Params::validate`], and the time window the parameters make (SPEC §4, §8): the
    /// checks of a model's parameters.
    pub(crate) fn check(&self) -> Result<()> {
        self.validate()?;
        TimeWindow::new(self.theta_tau, self.oversampling, self.window_cut)?;
        Ok(())
    }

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

    /// Sets one parameter from its SPEC §8 name; on error nothing changes. Real
    /// parameters take any finite number, integer parameters a non-negative whole
    /// number (2.5 is refused), the three choices their file spelling.
    ///
    /// ```
    /// let mut params = btr::Params::default();
    /// params.set("theta_tau", 0.5).unwrap();
    /// params.set("oversampling", 2.0).unwrap();
    /// params.set("command_mode", "most_likely").unwrap();
    /// assert_eq!((params.theta_tau, params.oversampling), (0.5, 2));
    /// assert!(params.set("oversampling", 2.5).is_err());
    /// assert!(params.set("command_mode", 1.0).is_err());
    /// ```
    pub fn set<'a>(&mut self, name: &str, value: impl Into<ParamValue<'a>>) -> Result<()> {
        let value = value.into();
        let kind = kind_of(name)?;
        if let ParamValue::Number(x) = value {
            if !x.is_finite() {
                return Err(bad(name, value, "must be a finite number"));
            }
        }
        let mut next = self.clone();
        let real = || match value {
            ParamValue::Integer(n) => Ok(n as f64),
            ParamValue::Number(x) => Ok(x),
            ParamValue::Text(_) => Err(bad(name, value, "must be a number")),
        };
        let integer = || {
            match value {
                ParamValue::Integer(n) => usize::try_from(n).ok(),
                ParamValue::Number(x) if x.fract() == 0.0 && (0.0..9.0e15).contains(&x) => {
                    usize::try_from(x as u64).ok()
                }
                _ => None,
            }
            .ok_or_else(|| bad(name, value, "must be a non-negative integer"))
        };
        let text = || match value {
            ParamValue::Text(t) => Ok(t),
            _ => Err(bad(name, value, "must be a string")),
        };
        match kind {
            Kind::Real => *next.real_mut(name) = real()?,
            Kind::Integer => *next.integer_mut(name) = integer()?,
            Kind::Choice => match name {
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
                _ => {
                    next.command_mode = match text()? {
                        "mean" => CommandMode::Mean,
                        "most_likely" => CommandMode::MostLikely,
                        _ => return Err(bad(name, value, "must be \"mean\" or \"most_likely\"")),
                    }
                }
            },
        }
        next.validate()?;
        *self = next;
        Ok(())
    }

    /// Sets one parameter from its SPEC §8 name and its value in a demo-set file (SPEC
    /// §9): there, integer parameters are written as integers (`3`, not `3.0`).
    ///
    /// ```
    /// let mut params = btr::Params::default();
    /// params.set_json("theta_tau", &serde_json::json!(0.5)).unwrap();
    /// assert_eq!(params.theta_tau, 0.5);
    /// assert!(params.set_json("oversampling", &serde_json::json!(3.0)).is_err());
    /// ```
    pub fn set_json(&mut self, name: &str, value: &serde_json::Value) -> Result<()> {
        let kind = kind_of(name)?;
        let given = match (kind, value) {
            // A string given to a non-text parameter is shown as written, not copied.
            (Kind::Real | Kind::Integer, serde_json::Value::String(_)) => {
                Given::Other(quoted(value))
            }
            _ => Given::of_json(value),
        };
        self.set_given(name, &given)
    }

    /// [`Params::set_json`] of a value as the demo-set loader reads it.
    pub(crate) fn set_given(&mut self, name: &str, given: &Given) -> Result<()> {
        let kind = kind_of(name)?;
        let refused = |rule| Err(bad(name, given, rule));
        let value = match (kind, given) {
            (_, Given::Text(text)) => ParamValue::Text(text),
            (Kind::Integer, Given::Integer(n)) => ParamValue::Integer(*n),
            (Kind::Integer, _) => return refused("must be a non-negative integer"),
            (_, Given::Integer(n)) => ParamValue::Integer(*n),
            (_, Given::Number(x)) => ParamValue::Number(*x),
            (Kind::Choice, Given::Other(_)) => return refused("must be a string"),
            (_, Given::Other(_)) => return refused("must be a number"),
        };
        self.set(name, value)
    }

    /// Reads one parameter by its SPEC §8 name: a number, a whole number or a choice's
    /// spelling.
    ///
    /// ```
    /// use btr::params::ParamValue;
    /// let params = btr::Params::default();
    /// assert_eq!(params.get("theta_tau").unwrap(), ParamValue::Number(0.3));
    /// assert_eq!(params.get("oversampling").unwrap(), ParamValue::Integer(3));
    /// assert_eq!(params.get("command_mode").unwrap(), ParamValue::Text("mean"));
    /// assert!(params.get("theta").is_err());
    /// ```
    pub fn get(&self, name: &str) -> Result<ParamValue<'static>> {
        Ok(match kind_of(name)? {
            Kind::Real => ParamValue::Number(match name {
                "theta_tau" => self.theta_tau,
                "theta_i" => self.theta_i,
                "alpha" => self.alpha,
                "window_cut" => self.window_cut,
                "end_probability" => self.end_probability,
                _ => self.obs_epsilon,
            }),
            Kind::Integer => ParamValue::Integer(match name {
                "oversampling" => self.oversampling,
                "end_steps" => self.end_steps,
                _ => self.threads,
            } as u64),
            Kind::Choice => ParamValue::Text(match name {
                "normalization" => self.normalization.name(),
                "observation_model" => self.observation_model.name(),
                _ => self.command_mode.name(),
            }),
        })
    }

    /// The real parameter `name` (one of [`Kind::Real`]'s names).
    fn real_mut(&mut self, name: &str) -> &mut f64 {
        match name {
            "theta_tau" => &mut self.theta_tau,
            "theta_i" => &mut self.theta_i,
            "alpha" => &mut self.alpha,
            "window_cut" => &mut self.window_cut,
            "end_probability" => &mut self.end_probability,
            "obs_epsilon" => &mut self.obs_epsilon,
            _ => unreachable!("{name} is not a real parameter"),
        }
    }

    /// The integer parameter `name` (one of [`Kind::Integer`]'s names).
    fn integer_mut(&mut self, name: &str) -> &mut usize {
        match name {
            "oversampling" => &mut self.oversampling,
            "end_steps" => &mut self.end_steps,
            "threads" => &mut self.threads,
            _ => unreachable!("{name} is not an integer parameter"),
        }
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
                params.set_json(name, value)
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

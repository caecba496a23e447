//! Meta parameters (SPEC §8) and their validation. One table, [`PARAMETERS`], holds each
//! parameter's name, kind, default, bounds and field of [`Params`]; naming, reading,
//! setting and checking a parameter by name all go by it.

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
    /// The detector's threshold on the windowed mean surprise, nats (SPEC §16); `None`:
    /// no calibration, the replay is never found lost.
    pub lost_threshold: Option<f64>,
    /// Steps with readings the detector's statistic averages (SPEC §16).
    pub lost_window: usize,
    /// How far below the threshold the statistic must fall to leave `lost`, nats.
    pub lost_hysteresis: f64,
    /// The share of in-distribution runs the threshold was calibrated to let cross it.
    pub lost_level: f64,
    /// The calibration's closed-loop allowance, nats per unit of sensor weight, added to
    /// the folds' level (SPEC §17 step 3).
    pub lost_margin: f64,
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
            lost_threshold: None,
            lost_window: 5,
            lost_hysteresis: 1.0,
            lost_level: 0.01,
            lost_margin: 1.5,
        }
    }
}

/// Most worker threads a replay may ask for (each is a real thread).
pub const MAX_THREADS: usize = 256;

/// Longest window of the lost detector (steps; 100 s at 10 Hz).
pub const MAX_LOST_WINDOW: usize = 1000;

/// The type of a choice parameter: its values and their spellings in a demo-set file.
pub trait Choice: Copy + PartialEq + std::fmt::Debug + Sync + 'static {
    /// Every value, in SPEC §8's order.
    const ALL: &'static [Self];
    /// The value's spelling.
    fn spelling(self) -> &'static str;
}

impl Choice for Normalization {
    const ALL: &'static [Self] = &[Normalization::Range, Normalization::None];
    fn spelling(self) -> &'static str {
        self.name()
    }
}

impl Choice for ObservationModel {
    const ALL: &'static [Self] = &[ObservationModel::Gaussian, ObservationModel::Cauchy];
    fn spelling(self) -> &'static str {
        self.name()
    }
}

impl Choice for CommandMode {
    const ALL: &'static [Self] = &[CommandMode::Mean, CommandMode::MostLikely];
    fn spelling(self) -> &'static str {
        self.name()
    }
}

/// A choice parameter's field as the table reaches it, whatever its [`Choice`] type.
pub trait ChoiceField: std::fmt::Debug + Sync {
    /// The current value's spelling.
    fn spelling(&self) -> &'static str;
    /// Every spelling the parameter takes, in SPEC §8's order.
    fn spellings(&self) -> Vec<&'static str>;
    /// Takes the value spelled `text`; false, and unchanged, when no value is.
    fn choose(&mut self, text: &str) -> bool;
}

impl<T: Choice> ChoiceField for T {
    fn spelling(&self) -> &'static str {
        Choice::spelling(*self)
    }

    fn spellings(&self) -> Vec<&'static str> {
        T::ALL.iter().map(|value| value.spelling()).collect()
    }

    fn choose(&mut self, text: &str) -> bool {
        match T::ALL.iter().find(|value| value.spelling() == text) {
            Some(&value) => {
                *self = value;
                true
            }
            None => false,
        }
    }
}

/// How a row of [`PARAMETERS`] reaches its field of [`Params`].
pub struct Field<T: ?Sized + 'static> {
    read: fn(&Params) -> &T,
    write: fn(&mut Params) -> &mut T,
}

impl<T: ?Sized> Clone for Field<T> {
    fn clone(&self) -> Self {
        *self
    }
}

impl<T: ?Sized> Copy for Field<T> {}

impl<T: ?Sized> std::fmt::Debug for Field<T> {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str("Field")
    }
}

/// One end of a real parameter's interval.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Bound {
    /// The end excluded: `(a` or `b)`.
    Open(f64),
    /// The end included: `[a` or `b]`.
    Closed(f64),
    /// No end: the value need only be finite.
    Unbounded,
}

use Bound::{Closed, Open, Unbounded};

/// What a parameter holds, its SPEC §8 default and the values it takes.
#[derive(Clone, Copy, Debug)]
pub enum Domain {
    /// A finite number between `low` and `high`.
    Real {
        /// The SPEC §8 default.
        default: f64,
        /// The lower end.
        low: Bound,
        /// The upper end.
        high: Bound,
        /// The field of [`Params`].
        field: Field<f64>,
    },
    /// A whole number in `[least, most]` (`most` = `usize::MAX`: no upper end).
    Integer {
        /// The SPEC §8 default.
        default: usize,
        /// The least value taken.
        least: usize,
        /// The largest value taken.
        most: usize,
        /// The field of [`Params`].
        field: Field<usize>,
    },
    /// A finite number, or none: `null` in a file, NaN through [`Params::set`] and the
    /// C ABI (as a missing reading is). Its default is none.
    Optional {
        /// The field of [`Params`].
        field: Field<Option<f64>>,
    },
    /// One of the spellings of a [`Choice`] type.
    Choice {
        /// The SPEC §8 default.
        default: &'static dyn ChoiceField,
        /// The field of [`Params`].
        field: Field<dyn ChoiceField>,
    },
}

/// One parameter of SPEC §8: a row of [`PARAMETERS`].
#[derive(Clone, Copy, Debug)]
pub struct Parameter {
    /// Its SPEC §8 name: the key in a demo-set file, the name in the C ABI, the field of
    /// [`Params`].
    pub name: &'static str,
    /// What it holds, its default and its bounds.
    pub domain: Domain,
}

/// A row of [`PARAMETERS`]: the parameter named as its field of [`Params`].
macro_rules! row {
    ($field:ident, Optional) => {
        Parameter {
            name: stringify!($field),
            domain: Domain::Optional {
                field: Field { read: |p| &p.$field, write: |p| &mut p.$field },
            },
        }
    };
    ($field:ident, $domain:ident { $($rule:tt)* }) => {
        Parameter {
            name: stringify!($field),
            domain: Domain::$domain {
                $($rule)*,
                field: Field { read: |p| &p.$field, write: |p| &mut p.$field },
            },
        }
    };
}

/// Every parameter, in SPEC §8's order: the one table that naming, reading, setting and
/// checking a parameter go by. A new parameter is a field of [`Params`], its default
/// there and one row here.
#[rustfmt::skip]
pub static PARAMETERS: &[Parameter] = &[
    row!(theta_tau,         Real { default: 0.3,    low: Open(0.0),   high: Unbounded }),
    row!(theta_i,           Real { default: 1e-8,   low: Closed(0.0), high: Closed(1.0) }),
    row!(alpha,             Real { default: 0.01,   low: Closed(0.0), high: Closed(1.0) }),
    row!(oversampling,      Integer { default: 3,   least: 1, most: usize::MAX }),
    row!(window_cut,        Real { default: 0.02,   low: Open(0.0),   high: Open(1.0) }),
    row!(end_steps,         Integer { default: 10,  least: 1, most: usize::MAX }),
    row!(end_probability,   Real { default: 0.9,    low: Open(0.0),   high: Closed(1.0) }),
    row!(obs_epsilon,       Real { default: 1e-150, low: Closed(0.0), high: Unbounded }),
    row!(normalization,     Choice { default: &Normalization::Range }),
    row!(observation_model, Choice { default: &ObservationModel::Gaussian }),
    row!(command_mode,      Choice { default: &CommandMode::Mean }),
    row!(threads,           Integer { default: 1,   least: 0, most: MAX_THREADS }),
    row!(lost_threshold,    Optional),
    row!(lost_window,       Integer { default: 5,   least: 1, most: MAX_LOST_WINDOW }),
    row!(lost_hysteresis,   Real { default: 1.0,    low: Closed(0.0), high: Unbounded }),
    row!(lost_level,        Real { default: 0.01,   low: Open(0.0),   high: Open(1.0) }),
    row!(lost_margin,       Real { default: 1.5,    low: Closed(0.0), high: Unbounded }),
];

/// The names of every parameter, in SPEC §8 order (those of [`PARAMETERS`]).
pub const PARAMETER_NAMES: [&str; PARAMETERS.len()] = {
    let mut names = [""; PARAMETERS.len()];
    let mut i = 0;
    while i < names.len() {
        names[i] = PARAMETERS[i].name;
        i += 1;
    }
    names
};

/// The parameter `name`, or an error naming the closest known name.
pub fn parameter(name: &str) -> Result<&'static Parameter> {
    PARAMETERS
        .iter()
        .find(|row| row.name == name)
        .ok_or_else(|| Error::invalid(crate::keys::unknown("parameter", name, &PARAMETER_NAMES)))
}

impl Bound {
    /// Whether this lower end lets `x` through.
    fn lower_admits(self, x: f64) -> bool {
        match self {
            Open(a) => a < x,
            Closed(a) => a <= x,
            Unbounded => true,
        }
    }

    /// Whether this upper end lets `x` through.
    fn upper_admits(self, x: f64) -> bool {
        match self {
            Open(b) => x < b,
            Closed(b) => x <= b,
            Unbounded => true,
        }
    }
}

impl Parameter {
    /// The SPEC §8 default.
    pub fn default_value(&self) -> ParamValue<'static> {
        match self.domain {
            Domain::Real { default, .. } => ParamValue::Number(default),
            Domain::Integer { default, .. } => ParamValue::Integer(default as u64),
            Domain::Optional { .. } => ParamValue::None,
            Domain::Choice { default, .. } => ParamValue::Text(default.spelling()),
        }
    }

    /// The spellings a choice parameter takes; none for a number.
    pub fn choices(&self) -> Vec<&'static str> {
        match self.domain {
            Domain::Choice { default, .. } => default.spellings(),
            _ => Vec::new(),
        }
    }

    /// Whether SPEC §8 allows `value` (of this parameter's kind).
    fn admits(&self, value: ParamValue) -> bool {
        match (self.domain, value) {
            (Domain::Real { low, high, .. }, ParamValue::Number(x)) => {
                x.is_finite() && low.lower_admits(x) && high.upper_admits(x)
            }
            (Domain::Integer { least, most, .. }, ParamValue::Integer(n)) => {
                usize::try_from(n).is_ok_and(|n| (least..=most).contains(&n))
            }
            (Domain::Optional { .. }, ParamValue::Number(x)) => x.is_finite(),
            (Domain::Optional { .. }, ParamValue::None) => true,
            (Domain::Choice { .. }, ParamValue::Text(text)) => self.choices().contains(&text),
            _ => false,
        }
    }

    /// What SPEC §8 asks of the value, as error messages say it: "must be in (0, 1]".
    pub fn rule(&self) -> String {
        match self.domain {
            Domain::Real { low, high, .. } => match (low, high) {
                (Open(a) | Closed(a), Open(b) | Closed(b)) => {
                    let start = if matches!(low, Open(_)) { '(' } else { '[' };
                    let end = if matches!(high, Open(_)) { ')' } else { ']' };
                    format!("must be in {start}{}, {}{end}", shown(a), shown(b))
                }
                _ => {
                    let mut rule = String::from("must be finite");
                    match low {
                        Open(a) => rule += &format!(" and > {}", shown(a)),
                        Closed(a) => rule += &format!(" and >= {}", shown(a)),
                        Unbounded => {}
                    }
                    match high {
                        Open(b) => rule += &format!(" and < {}", shown(b)),
                        Closed(b) => rule += &format!(" and <= {}", shown(b)),
                        Unbounded => {}
                    }
                    rule
                }
            },
            Domain::Integer { least, most, .. } => match (least, most) {
                (least, usize::MAX) => format!("must be an integer >= {least}"),
                (0, most) => format!("must be at most {most}"),
                (least, most) => format!("must be an integer in [{least}, {most}]"),
            },
            Domain::Optional { .. } => "must be a finite number, or null for none".into(),
            Domain::Choice { default, .. } => {
                let quoted: Vec<String> = default
                    .spellings()
                    .iter()
                    .map(|s| format!("\"{s}\""))
                    .collect();
                match quoted.split_last() {
                    Some((last, [])) => format!("must be {last}"),
                    Some((last, rest)) => format!("must be {} or {last}", rest.join(", ")),
                    None => "has no value".into(),
                }
            }
        }
    }

    /// The parameter's value in `params`.
    fn read(&self, params: &Params) -> ParamValue<'static> {
        match self.domain {
            Domain::Real { field, .. } => ParamValue::Number(*(field.read)(params)),
            Domain::Integer { field, .. } => ParamValue::Integer(*(field.read)(params) as u64),
            Domain::Optional { field } => match *(field.read)(params) {
                Some(x) => ParamValue::Number(x),
                None => ParamValue::None,
            },
            Domain::Choice { field, .. } => ParamValue::Text((field.read)(params).spelling()),
        }
    }

    /// Checks the parameter's value in `params` against SPEC §8; the error names the
    /// parameter and the value.
    fn check(&self, params: &Params) -> Result<()> {
        let value = self.read(params);
        if self.admits(value) {
            return Ok(());
        }
        let shown_value = match value {
            ParamValue::Number(x) => shown(x),
            other => other.to_string(),
        };
        Err(bad(self.name, shown_value, &self.rule()))
    }

    /// Writes `value` into the parameter's field of `params`, converted to its kind
    /// (no bounds checked): a real takes any number, an integer a non-negative whole
    /// number, a choice one of its spellings.
    fn write(&self, params: &mut Params, value: ParamValue) -> Result<()> {
        let name = self.name;
        match self.domain {
            Domain::Real { field, .. } => {
                *(field.write)(params) = match value {
                    ParamValue::Integer(n) => n as f64,
                    ParamValue::Number(x) => x,
                    ParamValue::Text(_) | ParamValue::None => {
                        return Err(bad(name, value, "must be a number"))
                    }
                }
            }
            Domain::Optional { field } => {
                *(field.write)(params) = match value {
                    ParamValue::Integer(n) => Some(n as f64),
                    ParamValue::Number(x) if x.is_nan() => None,
                    ParamValue::Number(x) => Some(x),
                    ParamValue::None => None,
                    ParamValue::Text(_) => return Err(bad(name, value, &self.rule())),
                }
            }
            Domain::Integer { field, .. } => {
                *(field.write)(params) = match value {
                    ParamValue::Integer(n) => usize::try_from(n).ok(),
                    ParamValue::Number(x) if x.fract() == 0.0 && (0.0..9.0e15).contains(&x) => {
                        usize::try_from(x as u64).ok()
                    }
                    _ => None,
                }
                .ok_or_else(|| bad(name, value, "must be a non-negative integer"))?
            }
            Domain::Choice { field, .. } => match value {
                ParamValue::Text(text) => {
                    if !(field.write)(params).choose(text) {
                        return Err(bad(name, value, &self.rule()));
                    }
                }
                _ => return Err(bad(name, value, "must be a string")),
            },
        }
        Ok(())
    }
}

/// The value of one parameter, as [`Params::set`] takes it and [`Params::get`] gives it.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum ParamValue<'a> {
    /// A whole number (integer parameters; real ones take it too).
    Integer(u64),
    /// A number (real parameters; integer ones take it when it is whole).
    Number(f64),
    /// A choice's spelling: "range", "cauchy", "most_likely", …
    Text(&'a str),
    /// No value (an optional parameter left unset; `null` in a file).
    None,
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
            ParamValue::None => f.write_str("null"),
        }
    }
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
    /// `null`: none, for an optional parameter (SPEC §8).
    Null,
    /// `true`, `false`, an array or an object, as written (cut short).
    Other(String),
}

/// Written as in the file: `3`, `0.25`, `"cauchy"`, `[0.1]`.
impl std::fmt::Display for Given {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            Given::Integer(n) => write!(f, "{n}"),
            Given::Number(x) => f.write_str(&shown(*x)),
            Given::Text(text) => write!(f, "{}", ParamValue::Text(text)),
            Given::Null => f.write_str("null"),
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
            serde_json::Value::Null => Given::Null,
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

    /// Checks every parameter against SPEC §8, in the table's order; the error names the
    /// first invalid parameter and its value.
    pub fn validate(&self) -> Result<()> {
        PARAMETERS.iter().try_for_each(|row| row.check(self))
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
        let row = parameter(name)?;
        let clears = matches!(row.domain, Domain::Optional { .. });
        if let ParamValue::Number(x) = value {
            if !(x.is_finite() || (clears && x.is_nan())) {
                return Err(bad(name, value, "must be a finite number"));
            }
        }
        let mut next = self.clone();
        row.write(&mut next, value)?;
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
        let domain = parameter(name)?.domain;
        let given = match (domain, value) {
            // A string given to a non-text parameter is shown as written, not copied.
            (Domain::Real { .. } | Domain::Integer { .. }, serde_json::Value::String(_)) => {
                Given::Other(quoted(value))
            }
            _ => Given::of_json(value),
        };
        self.set_given(name, &given)
    }

    /// [`Params::set_json`] of a value as the demo-set loader reads it.
    pub(crate) fn set_given(&mut self, name: &str, given: &Given) -> Result<()> {
        let domain = parameter(name)?.domain;
        let refused = |rule| Err(bad(name, given, rule));
        let value = match (domain, given) {
            (_, Given::Text(text)) => ParamValue::Text(text),
            (Domain::Integer { .. }, Given::Integer(n)) => ParamValue::Integer(*n),
            (Domain::Integer { .. }, _) => return refused("must be a non-negative integer"),
            (_, Given::Integer(n)) => ParamValue::Integer(*n),
            (_, Given::Number(x)) => ParamValue::Number(*x),
            (Domain::Optional { .. }, Given::Null) => ParamValue::None,
            (Domain::Choice { .. }, Given::Null | Given::Other(_)) => {
                return refused("must be a string")
            }
            (_, Given::Null | Given::Other(_)) => return refused("must be a number"),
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
        Ok(parameter(name)?.read(self))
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

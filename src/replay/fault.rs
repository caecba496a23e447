//! Why a step failed, as plain values, and the text that describes it: formatting the
//! text needs no heap, so that a failed step can report itself without allocating.

use crate::channel::Channel;
use crate::error::ErrorKind;

/// Why a step failed.
#[derive(Clone, Copy, Debug, PartialEq)]
pub(super) enum Fault {
    /// The command buffer has room for `len` values, not n_m.
    Command { len: usize },
    /// The observation has `len` values, not n_s.
    Observation { len: usize },
    /// Observation `sensor` is ±∞.
    Infinite { sensor: usize, value: f64 },
    /// The posterior cannot be normalised at step `step`.
    Degenerate { step: u64, why: Degenerate },
}

/// A failed [`Replay::try_step_into`](super::Replay::try_step_into): its [`ErrorKind`],
/// and its message through [`Replay::describe`](super::Replay::describe), both without
/// the heap.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct StepFault(pub(super) Fault);

impl StepFault {
    /// The kind of error.
    pub fn kind(self) -> ErrorKind {
        self.0.kind()
    }
}

/// What made the posterior degenerate.
#[derive(Clone, Copy, Debug, PartialEq)]
pub(super) enum Degenerate {
    Likelihood { demo: usize, mantissa: f64 },
    AllZero,
    Total(f64),
}

impl Fault {
    pub(super) fn kind(self) -> ErrorKind {
        match self {
            Fault::Command { .. } | Fault::Observation { .. } => ErrorKind::SizeMismatch,
            Fault::Infinite { .. } => ErrorKind::InvalidArgument,
            Fault::Degenerate { .. } => ErrorKind::Degenerate,
        }
    }
}

/// The message of a fault of a replay of `motors` motor channels and the sensor
/// channels `sensors`.
pub(super) struct FaultText<'a> {
    pub(super) fault: Fault,
    pub(super) motors: usize,
    pub(super) sensors: &'a [Channel],
}

impl std::fmt::Display for FaultText<'_> {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self.fault {
            Fault::Command { len } => write!(
                f,
                "command has room for {len} values, the model has {} motor channels",
                self.motors
            ),
            Fault::Observation { len } => write!(
                f,
                "observation has {len} values, the model has {} sensor channels",
                self.sensors.len()
            ),
            Fault::Infinite { sensor, value } => write!(
                f,
                "observation[{sensor}] (sensor '{}') is {value}; use NaN for a missing reading",
                self.sensors[sensor].name
            ),
            Fault::Degenerate { step, why } => {
                write!(f, "degenerate posterior at step {step}: ")?;
                match why {
                    Degenerate::Likelihood { demo, mantissa } => {
                        write!(f, "demonstration {demo} has likelihood {mantissa:?}")?
                    }
                    Degenerate::AllZero => f.write_str("every state has likelihood 0")?,
                    Degenerate::Total(total) => write!(f, "posterior total is {total:?}")?,
                }
                f.write_str("; the observation matches no possible state, the state is unchanged")
            }
        }
    }
}

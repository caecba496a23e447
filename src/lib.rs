//! # btr — Bayesian Trajectory Replay
//!
//! A robot is driven through a task a few times; each run is recorded as a
//! *demonstration* (sensor and motor values at a fixed rate). At replay, btr tracks
//! which demonstration and which moment of it the robot most likely is in, given the
//! live sensors, and outputs the probability-weighted mix of the recorded commands
//! (Magnenat & Colas, *Autonomous Robots* 2021). There is no training: the
//! demonstrations are the model; n_s + 3 parameters set its behaviour.
//!
//! "SPEC §N" in these docs, in the C header and in the bindings is section N of
//! `docs/SPEC.md` in the repository, the specification this crate implements.
//!
//! Modules follow the model: [`channel`] (SPEC §2), [`demonstration`] (§3),
//! [`window`] (time transition, §4), [`jump`] (§5), [`observation`] (§6),
//! [`replay`] (the tracker, §7), [`params`] (§8), [`io`] (files, §9).
//!
//! ```
//! use btr::{Channel, Demonstration, Model, Params};
//!
//! // One sensor (distance to a wall), one motor (speed).
//! let channels = vec![
//!     Channel::sensor("distance", 0.0, 2.0, 0.1),
//!     Channel::motor("speed", 0.0, 1.0),
//! ];
//! let mut model = Model::new(channels, Params::default())?;
//! // Drive fast while far from the wall, slow down, stop.
//! model.add_demo(Demonstration::new(
//!     vec![vec![2.0], vec![1.5], vec![1.0], vec![0.5], vec![0.2]],
//!     vec![vec![1.0], vec![1.0], vec![0.6], vec![0.2], vec![0.0]],
//! ))?;
//! let mut replay = model.replay()?;
//! for distance in [2.0, 1.6, 1.1, 0.6, 0.2] {
//!     let step = replay.step(&[distance])?;
//!     println!("speed {:.2}, end probability {:.2}", step.command[0], step.p_end);
//! }
//! # Ok::<(), btr::Error>(())
//! ```

#![warn(missing_docs)]

pub mod calibration;
pub mod case;
pub mod channel;
pub mod demonstration;
pub mod error;
pub mod format;
pub mod io;
pub mod jump;
pub mod keys;
pub mod leave_one_out;
pub mod limits;
pub mod model;
pub mod observation;
pub mod params;
pub mod replay;
#[cfg(feature = "unstable-internals")]
pub mod special;
#[cfg(not(feature = "unstable-internals"))]
pub(crate) mod special;
pub(crate) mod tally;
pub mod tune;
pub mod window;
pub(crate) mod workers;

pub use case::Case;
pub use channel::{Channel, ChannelKind, Normalization};
pub use demonstration::Demonstration;
pub use error::{Error, ErrorKind, Result};
pub use io::case::Expected;
pub use limits::Limits;
pub use model::Model;
pub use params::{CommandMode, ObservationModel, Params};
pub use replay::{LostDetector, Replay, Step, StepFault, StepStatus};
pub use window::TimeWindow;

/// The library version (from Cargo.toml).
pub const VERSION: &str = env!("CARGO_PKG_VERSION");

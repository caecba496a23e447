//! The tracker (SPEC §3, §7): the posterior p(I = i, τ = c) over every latent cell of
//! every demonstration, updated once per sampling period.
//!
//! The demonstrations are split into a few contiguous *blocks* that own their cells
//! and step buffers, so that the blocks can be updated in parallel without sharing
//! anything; every sum over demonstrations is then taken in demonstration order, so
//! the results do not depend on the number of threads.
//!
//! Its files: `tracker.rs`, the API ([`Replay`] and its steps) and the combination of
//! the demonstrations between the passes; `block.rs`, the passes over one block of
//! demonstrations; `kernels.rs`, the numeric loops they run; `setup.rs`, what a replay
//! fixes at its creation; `cost.rs`, what a step costs; `fault.rs`, why a step failed
//! and its message; `lost.rs`, the lost detector on the steps' surprise (SPEC §15, §16).

mod block;
mod cost;
mod fault;
mod kernels;
mod lost;
mod setup;
mod tracker;

pub use cost::{CostTerm, StepCost};
pub use fault::StepFault;
pub use lost::LostDetector;
pub use tracker::{Replay, Step, StepStatus};

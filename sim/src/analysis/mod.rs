//! What a set of trials shows: outcome counts, and the analyses `btr-sim eval`
//! prints after them, each over the trials' [`Trial`](crate::run::trial::Trial)
//! records.

pub mod collisions;
pub mod concentration;
pub mod corridor;
pub mod facing;
pub mod memory;
mod stats;
pub mod summary;
#[cfg(test)]
mod test_trial;

//! Running the simulator with btr: recording demonstrations, building the
//! model, replaying one trial, and running many trials in parallel.
//!
//! Bottom to top: [`streams`] (the random streams), [`record`] (a
//! teleoperator drives a demonstration), [`model`] (the btr model of the
//! recordings), [`poster`] (the memory of the poster during a replay),
//! [`trial`] (what one trial leaves), [`replay`] (one trial), [`spread`] (wider
//! test starts, a diagnosis) and [`parallel`] (many trials).

pub mod model;
pub mod parallel;
pub mod poster;
pub mod record;
pub mod replay;
pub mod spread;
pub mod streams;
pub mod trial;

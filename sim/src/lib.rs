//! A 2D simulation of the paper's capability analysis (§4): an e-puck-sized
//! robot in a corridor maze, teleoperated by scripted drivers to record
//! demonstrations, then driven by Bayesian Trajectory Replay.

pub mod analysis;
pub mod compare;
pub mod demonstrators;
pub mod episode;
pub mod link;
pub mod plots;
pub mod posterior;
pub mod robot;
pub mod run;
pub mod sensors;
pub mod studies;
pub mod tasks;
pub mod world;

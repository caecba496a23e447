//! A 2D simulation of the paper's capability analysis (§4): an e-puck-sized
//! robot in a corridor maze, teleoperated by scripted drivers to record
//! demonstrations, then driven by Bayesian Trajectory Replay.
//!
//! From the bottom up: the world ([`world`], [`robot`], [`sensors`],
//! [`episode`], the faults injected into it: [`inject`]), the people and the tasks
//! ([`demonstrators`], [`tasks`]),
//! recording and replaying ([`run`]), what the trials show ([`analysis`],
//! [`posterior`]), the pictures ([`plots`]), and what is built on them: the
//! parameter studies ([`studies`]), the comparison with Gaussian processes
//! ([`compare`]) and the robot on a pipe ([`link`]).

pub mod analysis;
pub mod compare;
pub mod demonstrators;
pub mod episode;
pub mod inject;
pub mod link;
pub mod plots;
pub mod posterior;
pub mod robot;
pub mod run;
pub mod sensors;
pub mod studies;
pub mod tasks;
pub mod world;

//! The subcommands of `btr-sim`, one module each: its arguments and its `run`.
//! [`args`] holds what several of them share.

pub mod args;
pub mod compare;
pub mod demo;
pub mod eval;
pub mod posterior;
pub mod record;
pub mod redraw;
pub mod robot;
pub mod sweep;
pub mod traces;
pub mod tuning;

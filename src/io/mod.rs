//! Files (SPEC §9): demo-set JSON, demo CSV, observation logs and case files.

pub mod case;
pub mod csv;
pub mod demo_set;

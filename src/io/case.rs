//! The records of a case file (SPEC §9, §12); the file is read by
//! [`read_case_file`](crate::io::demo_set::read_case_file), into a [`Case`](crate::Case).

use serde::Deserialize;

/// The expected record of one step (SPEC §9, §12).
#[derive(Clone, Debug, Deserialize)]
pub struct Expected {
    /// p(I = i) after the observation.
    pub p_trajectory: Vec<f64>,
    /// End probability.
    pub p_end: f64,
    /// End test result.
    pub finished: bool,
    /// U_t.
    pub command: Vec<f64>,
    /// Mass in the very last cell of every demonstration, summed.
    #[serde(default)]
    pub p_last_cell: Option<f64>,
}

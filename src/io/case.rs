//! Case files (SPEC §9): a demo set plus `observations` and, for conformance, `expected`.

use crate::error::Result;
use crate::io::demo_set::load_case_file;
use crate::limits::Limits;
use crate::model::Model;
use serde::Deserialize;
use std::path::Path;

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

/// A demo set with the observations to replay and, possibly, the expected records.
#[derive(Clone, Debug)]
pub struct Case {
    /// The demo set.
    pub model: Model,
    /// One vector per step, NaN = missing reading (`null` in the file).
    pub observations: Vec<Vec<f64>>,
    /// Whether the file has an `observations` key (a plain demo set has none).
    pub has_observations: bool,
    /// Expected records (empty for a plain demo set).
    pub expected: Vec<Expected>,
}

impl Case {
    /// Reads a case file (or a plain demo-set file: no observations) under the default
    /// [`Limits`].
    pub fn from_file(path: &Path) -> Result<Case> {
        Self::from_file_with_limits(path, &Limits::default())
    }

    /// [`Case::from_file`] under `limits`.
    pub fn from_file_with_limits(path: &Path, limits: &Limits) -> Result<Case> {
        let (model, observations, expected) = load_case_file(path, limits)?;
        Ok(Case {
            model,
            has_observations: observations.is_some(),
            observations: observations.unwrap_or_default(),
            expected,
        })
    }
}

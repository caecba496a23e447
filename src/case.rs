//! Case files (SPEC §9): a demo set plus `observations` and, for conformance, `expected`.

use crate::error::Result;
use crate::io::case::Expected;
use crate::io::demo_set::case_parts;
use crate::limits::Limits;
use crate::model::Model;
use std::path::Path;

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
        let (parts, observations, expected) = case_parts(path, limits)?;
        let model = Model::from_parts(parts)?;
        Ok(Case {
            model,
            has_observations: observations.is_some(),
            observations: observations.unwrap_or_default(),
            expected,
        })
    }
}

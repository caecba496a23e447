//! `--param NAME=VALUE`: a parameter of SPEC §8 set from the command line, checked as
//! the file's `params` keys are.

use btr::{Error, Model};

/// One `--param NAME=VALUE`, as given.
#[derive(Clone, Debug)]
pub struct Setting {
    name: String,
    value: serde_json::Value,
    text: String,
}

impl Setting {
    /// The parameter's name.
    pub fn name(&self) -> &str {
        &self.name
    }

    /// The value, as a demo-set file holds it.
    pub fn value(&self) -> &serde_json::Value {
        &self.value
    }
}

/// Parses `NAME=VALUE`: VALUE as in a demo-set file (`0.5`, `3`, `"cauchy"`), or a bare
/// word for a choice (`cauchy`).
pub fn parse(text: &str) -> Result<Setting, String> {
    let Some((name, value)) = text.split_once('=') else {
        return Err(format!(
            "expected NAME=VALUE (e.g. theta_tau=0.2), not {text:?}"
        ));
    };
    let (name, value) = (name.trim(), value.trim());
    if name.is_empty() || value.is_empty() {
        return Err(format!(
            "expected NAME=VALUE (e.g. theta_tau=0.2), not {text:?}"
        ));
    }
    let value = serde_json::from_str(value)
        .unwrap_or_else(|_| serde_json::Value::String(value.to_string()));
    Ok(Setting {
        name: name.to_string(),
        value,
        text: text.to_string(),
    })
}

/// Checks `settings` on their own (on the default parameters), for a file whose own
/// parameters could not be read.
pub fn check(settings: &[Setting]) -> Result<(), Error> {
    let mut params = btr::Params::default();
    for s in settings {
        params
            .set_json(&s.name, &s.value)
            .map_err(|e| e.context(format!("--param {}", s.text)))?;
    }
    Ok(())
}

/// Sets every `settings` on `model`'s parameters, in order; the first refused names it.
pub fn apply(model: &mut Model, settings: &[Setting]) -> Result<(), Error> {
    if settings.is_empty() {
        return Ok(());
    }
    let mut params = model.params().clone();
    for s in settings {
        params
            .set_json(&s.name, &s.value)
            .map_err(|e| e.context(format!("--param {}", s.text)))?;
    }
    model.set_params(params).map_err(|e| e.context("--param"))
}

//! The simulator's btr model: its channels, the paper's parameters, and a
//! model built from recorded demonstrations.

use crate::robot::MAX_WHEEL_SPEED;
use crate::run::record::Recording;
use crate::sensors::{CAMERA, PROXIMETERS, PROX_MAX};
use anyhow::{bail, Context, Result};
use btr::{Channel, Model, Params};

/// σ of the proximeter channels (cm), as in §4.1.
pub const SIGMA_PROXIMETER: f64 = 0.5;
/// σ of the camera channel (10 % of its range), as in §4.1.
pub const SIGMA_CAMERA: f64 = 0.1;

/// The group of the six proximeter channels: one kind of sensor, one σ when tuned.
pub const PROXIMETER_GROUP: &str = "proximeter";

/// The model's channels: six proximeters (cm), the camera pixel, two wheels (cm/s).
pub fn channels() -> Vec<Channel> {
    let mut c: Vec<Channel> = PROXIMETERS
        .iter()
        .map(|p| {
            Channel::sensor(p.name, 0.0, PROX_MAX, SIGMA_PROXIMETER).with_group(PROXIMETER_GROUP)
        })
        .collect();
    c.push(Channel::sensor(CAMERA, 0.0, 1.0, SIGMA_CAMERA));
    c.push(Channel::motor(
        "left_wheel",
        -MAX_WHEEL_SPEED,
        MAX_WHEEL_SPEED,
    ));
    c.push(Channel::motor(
        "right_wheel",
        -MAX_WHEEL_SPEED,
        MAX_WHEEL_SPEED,
    ));
    c
}

/// The paper's defaults θ_τ = 0.3, θ_I = 1e-8, α = 0.01 (also the library's).
pub fn paper_params() -> Params {
    Params {
        theta_tau: 0.3,
        theta_i: 1e-8,
        alpha: 0.01,
        ..Params::default()
    }
}

/// A model of the recordings with `params`.
pub fn build_model(recordings: &[Recording], params: &Params) -> Result<Model> {
    let mut model = Model::new(channels(), params.clone())?;
    for (k, r) in recordings.iter().enumerate() {
        model
            .add_demo(r.demonstration(&format!("{}-{k:03} {}", r.setup.task, r.setup.label())))
            .with_context(|| format!("demonstration {k}"))?;
    }
    Ok(model)
}

/// Checks that a model loaded from a file has this simulator's channels.
pub fn check_channels(model: &Model) -> Result<()> {
    let want: Vec<String> = channels().iter().map(|c| c.name.clone()).collect();
    let got: Vec<String> = model.channels().iter().map(|c| c.name.clone()).collect();
    if want != got {
        bail!("the demo set's channels are {got:?}; the simulator needs {want:?} in this order");
    }
    Ok(())
}

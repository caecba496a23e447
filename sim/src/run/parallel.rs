//! The parallel trial runner: one trial per setup on rayon's threads, trial k
//! from its own random stream, with a progress bar on a terminal.

use crate::run::poster::PosterGroups;
use crate::run::replay::{replay, replay_controller};
use crate::run::streams::{stream_rng, Stream};
use crate::run::trial::Trial;
use crate::sensors::SensorNoise;
use crate::tasks::Setup;
use anyhow::Result;
use btr::Model;
use btr_baselines::Controller;
use indicatif::{ProgressBar, ProgressStyle};
use rand_chacha::ChaCha8Rng;
use rayon::prelude::*;
use std::io::IsTerminal;

/// Replays `model` once per setup, in parallel; trial k draws from stream (seed, Evaluate, k).
/// Shows a progress bar when `label` is given and stderr is a terminal.
pub fn run_trials(
    model: &Model,
    setups: &[Setup],
    seed: u64,
    label: Option<&str>,
) -> Result<Vec<Trial>> {
    let groups = PosterGroups::of(model);
    in_parallel(setups, seed, label, |s, noise, rng| {
        replay(model, s, groups.as_ref(), noise, rng)
    })
}

/// Runs `trial` once per setup, in parallel; trial k draws from stream (seed, Evaluate,
/// k). Shows a progress bar when `label` is given and stderr is a terminal.
fn in_parallel(
    setups: &[Setup],
    seed: u64,
    label: Option<&str>,
    trial: impl Fn(&Setup, &SensorNoise, &mut ChaCha8Rng) -> Result<Trial> + Sync,
) -> Result<Vec<Trial>> {
    let noise = SensorNoise::default();
    let bar = progress(setups.len(), label);
    let trials = setups
        .par_iter()
        .enumerate()
        .map(|(k, s)| {
            let t = trial(s, &noise, &mut stream_rng(seed, Stream::Evaluate, k as u64));
            bar.inc(1);
            t
        })
        .collect::<Result<Vec<_>>>();
    bar.finish_and_clear();
    trials
}

/// Runs `controller` once per setup, in parallel, each trial on its own clone;
/// trial k draws from stream (seed, Evaluate, k), as in [`run_trials`].
/// Shows a progress bar when `label` is given and stderr is a terminal.
pub fn run_controller_trials<C: Controller + Clone + Sync>(
    controller: &C,
    limit: usize,
    setups: &[Setup],
    seed: u64,
    label: Option<&str>,
) -> Result<Vec<Trial>> {
    in_parallel(setups, seed, label, |s, noise, rng| {
        replay_controller(&mut controller.clone(), limit, s, noise, rng)
    })
}

/// A progress bar on stderr if it is a terminal and a label is given, else a hidden one.
pub fn progress(len: usize, label: Option<&str>) -> ProgressBar {
    match label {
        Some(l) if std::io::stderr().is_terminal() => {
            let bar = ProgressBar::new(len as u64);
            bar.set_style(
                ProgressStyle::with_template(
                    "{msg} [{bar:30}] {pos}/{len} {elapsed_precise} eta {eta}",
                )
                .expect("valid template")
                .progress_chars("=> "),
            );
            bar.set_message(l.to_string());
            bar
        }
        _ => ProgressBar::hidden(),
    }
}

//! `btr check`: a summary of a demo set and every problem found in it.

use super::param::{self, Setting};
use btr::format::shown;
use btr::{ChannelKind, Model, TimeWindow};
use std::path::PathBuf;
use std::process::ExitCode;

#[derive(clap::Args, Debug)]
pub struct Args {
    /// Demo-set file (JSON, SPEC §9).
    file: PathBuf,
    /// Set a parameter (SPEC §8) over the file's, checked as the file's keys are:
    /// `--param oversampling=4`. Repeatable.
    #[arg(long = "param", value_name = "NAME=VALUE", value_parser = param::parse)]
    params: Vec<Setting>,
}

fn bytes(n: usize) -> String {
    const UNITS: [&str; 4] = ["B", "KiB", "MiB", "GiB"];
    let mut value = n as f64;
    let mut unit = 0;
    while value >= 1024.0 && unit + 1 < UNITS.len() {
        value /= 1024.0;
        unit += 1;
    }
    if unit == 0 {
        format!("{n} B")
    } else {
        format!("{value:.1} {}", UNITS[unit])
    }
}

pub fn run(args: Args) -> Result<ExitCode, btr::Error> {
    let checked = btr::model::check_file(&args.file)?;
    let mut problems = checked.problems;
    let listed = problems.len(); // the file's: `checked.found` in all
    println!("demo set: {}", args.file.display());
    if let Some(mut model) = checked.model {
        match param::apply(&mut model, &args.params) {
            Ok(()) => summary(&model, &mut problems)?,
            Err(problem) => problems.push(problem),
        }
    } else if let Err(problem) = param::check(&args.params) {
        problems.push(problem);
    }
    if problems.is_empty() {
        println!("ok");
        Ok(ExitCode::SUCCESS)
    } else {
        for problem in &problems {
            println!("problem: {problem}");
        }
        // The file's, those not listed included, and the ones found here.
        println!("{} problem(s)", checked.found + problems.len() - listed);
        Ok(ExitCode::FAILURE)
    }
}

/// The channels, parameters, demonstrations and sizes of `model`, and its warnings;
/// a model without demonstrations adds a problem.
fn summary(model: &Model, problems: &mut Vec<btr::Error>) -> Result<(), btr::Error> {
    let params = model.params();
    println!(
        "channels: {} sensors, {} motors",
        model.sensor_count(),
        model.motor_count()
    );
    for c in model.channels() {
        match c.kind {
            ChannelKind::Sensor => println!(
                "  sensor {:<16} [{}, {}]  sigma {}  weight {}",
                c.name,
                shown(c.min),
                shown(c.max),
                shown(c.sigma.unwrap_or(f64::NAN)),
                shown(c.weight)
            ),
            ChannelKind::Motor => println!(
                "  motor  {:<16} [{}, {}]",
                c.name,
                shown(c.min),
                shown(c.max)
            ),
        }
    }
    println!(
        "parameters: theta_tau {} theta_i {} alpha {} oversampling {} window_cut {} end_steps {} \
         end_probability {} obs_epsilon {:e} normalization {} observation_model {} command_mode {} threads {}",
        shown(params.theta_tau),
        shown(params.theta_i),
        shown(params.alpha),
        params.oversampling,
        shown(params.window_cut),
        params.end_steps,
        shown(params.end_probability),
        params.obs_epsilon,
        params.normalization.name(),
        params.observation_model.name(),
        params.command_mode.name(),
        params.threads
    );
    let lengths = model.demo_lengths();
    let total: usize = lengths.iter().sum();
    if lengths.is_empty() {
        println!("demonstrations: none");
    } else {
        println!(
            "demonstrations: {} ({} samples; shortest {}, longest {}): {}",
            lengths.len(),
            total,
            lengths.iter().min().unwrap(),
            lengths.iter().max().unwrap(),
            lengths
                .iter()
                .map(usize::to_string)
                .collect::<Vec<_>>()
                .join(" ")
        );
    }
    let window = TimeWindow::new(params.theta_tau, params.oversampling, params.window_cut)?;
    println!("time window: W = {} cells", window.len());
    println!("latent cells: {}", model.cell_count());
    // The library's cost model: what max_step_work bounds, and the estimate of a step.
    let cost = model.step_cost()?;
    let threads = cost.threads();
    let seconds = cost.estimate();
    println!(
        "step cost: about {} a step with every cell live on {threads} thread(s) (a replay that \
         has lost track); at worst {} ns of work on one core (limit max_step_work = {}): {}",
        duration(seconds),
        cost.work(),
        model.limits().max_step_work,
        cost.breakdown()
    );
    if seconds > PERIOD {
        println!(
            "warning: with every cell live (a replay that has lost track) a step takes about \
             {}, longer than the 100 ms period of 10 Hz on this machine kind: lower \
             'oversampling' or 'theta_tau', or use fewer demonstrations or sensors",
            duration(seconds)
        );
    }
    let state = match model.replay() {
        Ok(replay) => replay.state_bytes(),
        Err(e) if e.kind() == btr::ErrorKind::NoDemonstrations => 0,
        Err(e) => {
            problems.push(e.context("replay"));
            0
        }
    };
    println!(
        "memory: {} demonstrations + {} per replay",
        bytes(model.data_bytes()),
        bytes(state)
    );
    if lengths.is_empty() && problems.is_empty() {
        problems.push(btr::Error::new(
            btr::ErrorKind::NoDemonstrations,
            "the demo set lists no demonstrations: a replay needs at least one",
        ));
    }
    for warning in warnings(model) {
        println!("warning: {warning}");
    }
    Ok(())
}

/// The period of a 10 Hz control loop, in seconds.
const PERIOD: f64 = 0.1;

fn duration(seconds: f64) -> String {
    if seconds >= 1.0 {
        format!("{seconds:.1} s")
    } else if seconds >= 1e-3 {
        format!("{:.1} ms", seconds * 1e3)
    } else {
        format!("{:.0} µs", (seconds * 1e6).ceil())
    }
}

/// Things that load but may not be what was meant.
fn warnings(model: &Model) -> Vec<String> {
    let mut out = Vec::new();
    let end_steps = model.params().end_steps;
    for (i, &len) in model.demo_lengths().iter().enumerate() {
        if len <= end_steps {
            out.push(format!(
                "demonstration {i} has {len} samples, not more than end_steps = {end_steps}: \
                 it counts as at its end from the start"
            ));
        }
    }
    // SPEC §6: a density below ε is swamped by it, whatever the reading.
    let params = model.params();
    for channel in model.sensor_channels() {
        let sigma = channel.sigma.unwrap_or(f64::NAN) * params.normalization.affine(channel).0;
        let peak = match params.observation_model {
            btr::ObservationModel::Gaussian => 1.0 / (sigma * (2.0 * std::f64::consts::PI).sqrt()),
            btr::ObservationModel::Cauchy => 1.0 / (std::f64::consts::PI * sigma),
        };
        // NaN (no sigma) warns too.
        if peak.partial_cmp(&(1e3 * params.obs_epsilon)) != Some(std::cmp::Ordering::Greater) {
            out.push(format!(
                "sensor '{}': its observation density is at most {} (sigma {} in the units of \
                 normalization '{}'), not above obs_epsilon = {}: every reading looks alike, \
                 the sensor cannot tell samples apart",
                channel.name,
                shown(peak),
                shown(sigma),
                params.normalization.name(),
                shown(params.obs_epsilon)
            ));
        }
    }
    for (k, channel) in model.sensor_channels().iter().enumerate() {
        // Read in place: a copy of every demonstration for every sensor would take
        // sensors × the model's size.
        let constant = (0..model.demo_count()).all(|i| {
            let values = model.recorded_sensor(i, k).expect("index in range");
            values.iter().all(|&v| v == values[0])
        });
        if model.demo_count() > 0 && constant {
            out.push(format!(
                "sensor '{}' is constant in every demonstration: it cannot tell samples apart",
                channel.name
            ));
        }
    }
    out
}

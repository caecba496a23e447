//! `btr check`: a summary of a demo set and every problem found in it.

use btr::format::shown;
use btr::{ChannelKind, Model, TimeWindow};
use std::path::PathBuf;
use std::process::ExitCode;

#[derive(clap::Args, Debug)]
pub struct Args {
    /// Demo-set file (JSON, SPEC §9).
    file: PathBuf,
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
    println!("demo set: {}", args.file.display());
    if let Some(model) = checked.model {
        summary(&model, &mut problems)?;
    }
    if problems.is_empty() {
        println!("ok");
        Ok(ExitCode::SUCCESS)
    } else {
        for problem in &problems {
            println!("problem: {problem}");
        }
        println!("{} problem(s)", problems.len());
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
    let cells = total.saturating_mul(params.oversampling);
    println!("latent cells: {cells}");
    let work = btr::limits::step_work(cells, window.len());
    let threads = match params.threads {
        0 => std::thread::available_parallelism().map_or(1, |n| n.get()),
        t => t,
    };
    // At best `threads` times faster than one thread (measured: 1.6–2 × for 2).
    let one_thread = cells as f64 * SECONDS_PER_CELL + work as f64 * SECONDS_PER_CELL_UPDATE;
    let seconds = one_thread / threads as f64;
    println!(
        "worst-case step work: {work} cell updates (latent cells × W; limit max_step_work = {}), \
         about {} a step at best with {threads} thread(s)",
        model.limits().max_step_work,
        duration(seconds)
    );
    if seconds > PERIOD {
        println!(
            "warning: in the worst case (every cell live, a replay that has lost track) a step \
             takes about {}, longer than the 100 ms period of 10 Hz on this machine kind: lower \
             'oversampling' or 'theta_tau', or use fewer demonstrations",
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

/// Worst-case time of a step with one thread: SECONDS_PER_CELL for every latent cell
/// (its share of the likelihood, the normalisation, the end test and the command, and
/// the memory traffic) plus SECONDS_PER_CELL_UPDATE for every window weight applied to
/// it (SPEC §4). Measured with one thread on this project's machine kind (2 cores of an
/// AMD EPYC with AVX2 and FMA, release build, 2026-12-17): the 1,000×1,000×8 set of
/// `btr bench --scenario unlike` (demonstrations unlike each other, 8 sensors), 22.5 ms
/// a step for 0.70 M live cells, rounded up. SECONDS_PER_CELL_UPDATE was fitted on the
/// corridor example at `oversampling` 300 (194,100 cells, W = 636) with every reading
/// missing, 68 ms a step (on an AVX-512 machine of the same kind; the prediction it
/// times has not changed since, and ran at 1.6 ns a cell for W = 8 on the AVX2 one).
const SECONDS_PER_CELL: f64 = 35e-9;
const SECONDS_PER_CELL_UPDATE: f64 = 0.6e-9;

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

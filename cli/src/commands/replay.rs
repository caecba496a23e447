//! `btr replay`: SPEC §10.

use super::param::{self, Setting};
use btr::{Case, Model};
use std::io::Write;
use std::path::PathBuf;
use std::process::ExitCode;

#[derive(clap::Args, Debug)]
pub struct Args {
    /// Demo-set or case file (JSON, SPEC §9).
    file: PathBuf,
    /// Observation log: CSV with a header of sensor names, one row per step,
    /// an empty field for a missing reading. Default: the file's `observations`.
    #[arg(long, value_name = "OBS.csv")]
    observations: Option<PathBuf>,
    /// Print first a line `{"names": [...]}`: the demonstrations' names in the order
    /// of `p_trajectory` (a CSV demonstration is named by its file's stem, a
    /// demonstration without a name is null).
    #[arg(long)]
    names: bool,
    /// Set a parameter (SPEC §8) over the file's, checked as the file's keys are:
    /// `--param theta_tau=0.2 --param observation_model=cauchy`. Repeatable.
    #[arg(long = "param", value_name = "NAME=VALUE", value_parser = param::parse)]
    params: Vec<Setting>,
}

/// One output line of SPEC §10, keys in this order.
#[derive(serde::Serialize)]
struct Record<'a> {
    step: usize,
    p_trajectory: &'a [f64],
    p_end: f64,
    finished: bool,
    command: &'a [f64],
    /// s_t, nats (SPEC §15).
    surprise: f64,
    /// The lost detector's state (SPEC §16); false without a `lost_threshold`.
    lost: bool,
}

pub fn run(args: Args) -> Result<ExitCode, btr::Error> {
    let (mut model, observations): (Model, Vec<Vec<f64>>) = match &args.observations {
        Some(log) => {
            let model = Model::from_file(&args.file)?;
            let observations = btr::io::csv::read_observations(log, &model.sensor_names())?;
            (model, observations)
        }
        None => {
            let case = Case::from_file(&args.file)?;
            if !case.has_observations {
                return Err(btr::Error::new(
                    btr::ErrorKind::InvalidArgument,
                    format!(
                        "{}: no observations to replay: give a log with --observations OBS.csv \
                         (a header of sensor names, one row per step), or add to the file an \
                         \"observations\" list with one list of {} readings per step",
                        args.file.display(),
                        case.model.sensor_count()
                    ),
                ));
            }
            (case.model, case.observations)
        }
    };
    param::apply(&mut model, &args.params)?;
    let mut replay = model.replay()?;
    let stdout = std::io::stdout();
    let mut out = std::io::BufWriter::new(stdout.lock());
    let io = |e: std::io::Error| btr::Error::new(btr::ErrorKind::Io, format!("stdout: {e}"));
    if args.names {
        let names = serde_json::json!({ "names": model.demo_names() });
        writeln!(out, "{names}").map_err(io)?;
    }
    for (step, observation) in observations.iter().enumerate() {
        let result = replay
            .step(observation)
            .map_err(|e| e.context(format!("step {step}")));
        let result = match result {
            Ok(result) => result,
            Err(e) => {
                out.flush().map_err(io)?;
                return Err(e);
            }
        };
        let record = Record {
            step,
            p_trajectory: replay.trajectory_probabilities(),
            p_end: result.p_end,
            finished: result.finished,
            command: &result.command,
            surprise: result.surprise,
            lost: result.lost,
        };
        let line = serde_json::to_string(&record).expect("records always serialise");
        writeln!(out, "{line}").map_err(io)?;
    }
    out.flush().map_err(io)?;
    Ok(ExitCode::SUCCESS)
}

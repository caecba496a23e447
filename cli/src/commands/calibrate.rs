//! `btr calibrate`: the lost detector's threshold set from the demonstrations alone
//! (SPEC §17), written into a copy of the demo set.

use super::param::{self, Setting};
use super::tune::{check_out, demo_set_document, write_atomically};
use btr::calibration::{self, Calibration, Rule};
use btr::{Error, ErrorKind, Model};
use serde_json::{json, Value};
use std::io::Write;
use std::path::PathBuf;
use std::process::ExitCode;

#[derive(clap::Args, Debug)]
pub struct Args {
    /// Demo-set file (JSON, SPEC §9) to calibrate.
    file: PathBuf,
    /// Where to write the demo set with `lost_threshold` and `lost_level` in its params
    /// (not the input file).
    #[arg(long, value_name = "CALIBRATED.json")]
    out: PathBuf,
    /// Threads for the folds (0: one per core); the result is the same for every count.
    #[arg(long, default_value_t = 0)]
    threads: usize,
    /// Calibrate with these parameters (SPEC §8) over the file's, written too:
    /// `--param lost_level=0.05`, `--param lost_window=10`.
    #[arg(long = "param", value_name = "NAME=VALUE", value_parser = param::parse)]
    params: Vec<Setting>,
    /// Print one JSON object instead of the summary.
    #[arg(long)]
    json: bool,
}

pub fn run(args: Args) -> Result<ExitCode, Error> {
    let mut model = Model::from_file(&args.file)?;
    param::apply(&mut model, &args.params)?;
    check_out(&args.file, &args.out)?;
    let found = calibration::calibrate(&model, args.threads)
        .map_err(|e| e.context(format!("{}", args.file.display())))?;
    let document = demo_set_document(&args.file, &args.out, &args.params, &params(&found))?;
    write_atomically(&args.out, &document)?;
    let stdout = std::io::stdout();
    let mut out = stdout.lock();
    let io = |e: std::io::Error| Error::new(ErrorKind::Io, format!("stdout: {e}"));
    if args.json {
        let mut report = report_json(&model, &found);
        report["file"] = json!(args.file.to_string_lossy());
        report["out"] = json!(args.out.to_string_lossy());
        writeln!(out, "{report}").map_err(io)?;
    } else {
        write!(out, "{}", report_text(&model, &found)).map_err(io)?;
        writeln!(out, "written: {}", args.out.display()).map_err(io)?;
    }
    Ok(ExitCode::SUCCESS)
}

/// The parameters a calibration writes: `lost_threshold`, and the `lost_level` and
/// `lost_margin` it was made with.
pub(super) fn params(found: &Calibration) -> Vec<(String, Value)> {
    vec![
        ("lost_threshold".to_string(), json!(found.threshold)),
        ("lost_level".to_string(), json!(found.level)),
        ("lost_margin".to_string(), json!(found.margin)),
    ]
}

/// The calibration as JSON: the threshold, its rule, and every fold.
pub(super) fn report_json(model: &Model, found: &Calibration) -> Value {
    let names = model.demo_names();
    json!({
        "lost_threshold": found.threshold,
        "fold_level": found.fold_level,
        "allowance": found.allowance,
        "lost_level": found.level,
        "lost_margin": found.margin,
        "lost_window": model.params().lost_window,
        "lost_hysteresis": model.params().lost_hysteresis,
        "rule": found.rule.name(),
        "rank": match found.rule { Rule::Conformal { rank } => Some(rank), Rule::Fitted => None },
        "folds_kept": found.kept,
        "singular": found.singular(),
        "folds": found.folds.iter().map(|f| json!({
            "demo": f.demo,
            "name": names[f.demo],
            "maximum": f.maximum,
            "at": f.at,
            "degenerate_steps": f.degenerate_steps,
            "singular": f.singular,
        })).collect::<Vec<_>>(),
    })
}

/// The calibration in a few lines for people.
pub(super) fn report_text(model: &Model, found: &Calibration) -> String {
    let p = model.params();
    let mut out = format!(
        "lost_threshold {:.4} nats (lost_level {}, lost_window {}, lost_hysteresis {}) from {} \
         of {} folds\n",
        found.threshold,
        found.level,
        p.lost_window,
        p.lost_hysteresis,
        found.kept,
        found.folds.len()
    );
    out.push_str(&format!(
        "  = the folds' level {:.4} + the allowance {:.4} (lost_margin {} nats × sensor weight \
         {}) for a robot driven by the blend, between and beside the demonstrated paths\n",
        found.fold_level,
        found.allowance,
        found.margin,
        model
            .sensor_channels()
            .iter()
            .map(|c| c.weight)
            .sum::<f64>(),
    ));
    out.push_str(&match found.rule {
        Rule::Conformal { rank } => format!(
            "  rule: conformal, the {rank}-th smallest of the {} folds' largest \
             statistic: a run like a held-out demonstration crosses it with probability at \
             most {}\n",
            found.kept, found.level
        ),
        Rule::Fitted => format!(
            "  rule: fitted, {} folds are too few for an order statistic at level {} (it \
             needs {}): a Gumbel law's quantile, at least the largest fold's plus the \
             hysteresis; the level is the fit's, not guaranteed\n",
            found.kept,
            found.level,
            (1.0 / found.level - 1.0).ceil()
        ),
    });
    let names = model.demo_names();
    let label = |d: usize| match names[d] {
        Some(n) => format!("{d} '{n}'"),
        None => d.to_string(),
    };
    let singular = found.singular();
    if !singular.is_empty() {
        let list: Vec<String> = singular.iter().map(|&d| label(d)).collect();
        out.push_str(&format!(
            "  left out as the only ones of their kind (the others explain them far worse): {}\n",
            list.join(", ")
        ));
    }
    let short: Vec<String> = found
        .folds
        .iter()
        .filter(|f| f.maximum.is_none())
        .map(|f| label(f.demo))
        .collect();
    if !short.is_empty() {
        out.push_str(&format!(
            "  too short to fill the window: {}\n",
            short.join(", ")
        ));
    }
    let degenerate: usize = found.folds.iter().map(|f| f.degenerate_steps).sum();
    if degenerate > 0 {
        out.push_str(&format!(
            "  steps matching no state (taken as time updates): {degenerate}\n"
        ));
    }
    out
}

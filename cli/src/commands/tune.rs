//! `btr tune`: θ_τ, θ_I, α and the sensors' σ chosen from the demonstrations alone
//! (SPEC §14), written into a copy of the demo set.

use super::calibrate;
use super::param::{self, Setting};
use btr::calibration::{self, Calibration};
use btr::format::shown;
use btr::tune::{self, Bound, Score, Stop, TuneOptions, Tuning};
use btr::{Error, ErrorKind, Model};
use indicatif::{ProgressBar, ProgressStyle};
use serde_json::{json, Value};
use std::io::{IsTerminal, Write};
use std::path::{Path, PathBuf};
use std::process::ExitCode;

#[derive(clap::Args, Debug)]
pub struct Args {
    /// Demo-set file (JSON, SPEC §9) to tune.
    file: PathBuf,
    /// Where to write the demo set with the chosen parameters (not the input file).
    #[arg(long, value_name = "TUNED.json")]
    out: PathBuf,
    /// The budget: a number of evaluations (`20`; one evaluation replays every
    /// demonstration against the others once) or a time (`90s`, `5m`). Give both to cap
    /// both. Default: 100 evaluations up to 16 demonstrations, 16 from 100 on (SPEC §14.3).
    #[arg(long, value_name = "N|SECONDSs|MINUTESm", value_parser = parse_budget)]
    budget: Vec<Budget>,
    /// Tune only these, comma-separated: theta_tau, theta_i, alpha, sigma (every σ),
    /// sigma.NAME (a group of sensors, or a sensor without one). Default: all.
    #[arg(long, value_delimiter = ',', value_name = "NAME,…")]
    only: Vec<String>,
    /// Seed of the order in which the search tries the parameters.
    #[arg(long, default_value_t = 0)]
    seed: u64,
    /// Threads for the folds (0: one per core); the result is the same for every count.
    #[arg(long, default_value_t = 0)]
    threads: usize,
    /// Start from these parameters (SPEC §8) over the file's: `--param theta_i=1e-4`.
    #[arg(long = "param", value_name = "NAME=VALUE", value_parser = param::parse)]
    params: Vec<Setting>,
    /// Do not calibrate the lost detector after choosing (by default `lost_threshold` is
    /// set with the chosen parameters, SPEC §17, as `btr calibrate` sets it).
    #[arg(long)]
    no_calibrate: bool,
    /// Print one JSON object instead of the table.
    #[arg(long)]
    json: bool,
}

/// One `--budget`.
#[derive(Clone, Copy, Debug, PartialEq)]
enum Budget {
    Evaluations(f64),
    Seconds(f64),
}

fn parse_budget(text: &str) -> Result<Budget, String> {
    let bad = || {
        format!("expected a number of evaluations (20) or a time (90s, 5m) above 0, not {text:?}")
    };
    let t = text.trim();
    let (number, unit) = match t.strip_suffix('s') {
        Some(n) => (n, 1.0),
        None => match t.strip_suffix('m') {
            Some(n) => (n, 60.0),
            None => (t, 0.0),
        },
    };
    let x: f64 = number.trim().parse().map_err(|_| bad())?;
    if !(x.is_finite() && x > 0.0) {
        return Err(bad());
    }
    Ok(if unit == 0.0 {
        Budget::Evaluations(x)
    } else {
        Budget::Seconds(x * unit)
    })
}

pub fn run(args: Args) -> Result<ExitCode, Error> {
    let mut model = Model::from_file(&args.file)?;
    param::apply(&mut model, &args.params)?;
    check_out(&args.file, &args.out)?;
    let mut options = TuneOptions {
        only: args.only.clone(),
        seed: args.seed,
        threads: args.threads,
        ..TuneOptions::default()
    };
    if !args.budget.is_empty() {
        // a time alone: no cap on the evaluations
        options.max_evaluations = f64::INFINITY;
        for b in &args.budget {
            match *b {
                Budget::Evaluations(n) => options.max_evaluations = n,
                Budget::Seconds(s) => options.max_seconds = s,
            }
        }
    }
    let bar = ProgressBar::hidden();
    let terminal = std::io::stderr().is_terminal();
    let tuning = tune::tune_with_progress(&model, &options, &mut |p| {
        if terminal && bar.is_hidden() {
            bar.set_draw_target(indicatif::ProgressDrawTarget::stderr());
            style(&bar, p);
        }
        if p.max_evaluations.is_finite() {
            bar.set_position((p.evaluations * 100.0).round() as u64);
        } else {
            bar.set_position(p.seconds.round() as u64);
        }
        bar.set_message(format!("score {:.5} (start {:.5})", p.best, p.start));
    });
    bar.finish_and_clear();
    let tuning = tuning?;
    let mut tuned = model.clone();
    tuning.apply(&mut tuned)?;
    // A calibration that cannot be made does not lose the tuning: the file is written
    // without a threshold and the report says why.
    let calibration = (!args.no_calibrate).then(|| calibration::calibrate(&tuned, args.threads));
    let document = tuned_document(
        &args.file,
        &args.out,
        &tuning,
        &args.params,
        calibration.as_ref().and_then(|c| c.as_ref().ok()),
    )?;
    write_atomically(&args.out, &document)?;
    let stdout = std::io::stdout();
    let mut out = stdout.lock();
    let io = |e: std::io::Error| Error::new(ErrorKind::Io, format!("stdout: {e}"));
    if args.json {
        let mut report = report_json(&args, &model, &tuning);
        report["calibration"] = match &calibration {
            None => Value::Null,
            Some(Ok(c)) => calibrate::report_json(&tuned, c),
            Some(Err(e)) => json!({"error": e.to_string()}),
        };
        writeln!(out, "{report}").map_err(io)?;
    } else {
        write!(out, "{}", report_table(&args, &model, &tuning)).map_err(io)?;
        match &calibration {
            None => {}
            Some(Ok(c)) => write!(out, "{}", calibrate::report_text(&tuned, c)).map_err(io)?,
            Some(Err(e)) => writeln!(out, "not calibrated: {e}").map_err(io)?,
        }
        writeln!(out, "written: {}", args.out.display()).map_err(io)?;
    }
    if let Some(Err(e)) = &calibration {
        eprintln!("btr tune: the lost detector is not calibrated: {e}");
    }
    Ok(ExitCode::SUCCESS)
}

/// Refuses to write over the input (the start would be lost) or into a folder.
pub(super) fn check_out(file: &Path, out: &Path) -> Result<(), Error> {
    if out.is_dir() {
        return Err(Error::invalid(format!(
            "--out {}: is a folder, not a file",
            out.display()
        )));
    }
    let same = match (file.canonicalize(), out.canonicalize()) {
        (Ok(a), Ok(b)) => a == b,
        _ => false,
    };
    if same {
        return Err(Error::invalid(format!(
            "--out {} is the input file: write the tuned demo set elsewhere and keep the one \
             it started from",
            out.display()
        )));
    }
    Ok(())
}

/// The bar's length and style, from the first progress report (which knows the budget).
fn style(bar: &ProgressBar, p: &tune::Progress) {
    let (len, template) = if p.max_evaluations.is_finite() {
        (
            (p.max_evaluations * 100.0).round() as u64,
            "tuning [{bar:30}] {percent:>3}% of the evaluations, {elapsed_precise} {msg}",
        )
    } else {
        (
            p.max_seconds.round() as u64,
            "tuning [{bar:30}] {pos}/{len} s {msg}",
        )
    };
    bar.set_length(len.max(1));
    bar.set_style(
        ProgressStyle::with_template(template)
            .expect("valid template")
            .progress_chars("=> "),
    );
}

/// The input document with the chosen θ_τ, θ_I, α and σ (and the `--param` settings,
/// and the calibration's `lost_threshold` and `lost_level`); CSV references made absolute
/// when the output is in another folder.
fn tuned_document(
    file: &Path,
    out: &Path,
    tuning: &Tuning,
    settings: &[Setting],
    calibration: Option<&Calibration>,
) -> Result<Value, Error> {
    let mut params: Vec<(String, Value)> = tuning
        .tuned
        .iter()
        .filter(|row| !row.name.starts_with("sigma."))
        .map(|row| (row.name.clone(), json!(row.chosen)))
        .collect();
    if let Some(c) = calibration {
        params.extend(calibrate::params(c));
    }
    let mut document = demo_set_document(file, out, settings, &params)?;
    // σ: the k-th sensor channel of the file is sensor k of the model.
    if let Some(channels) = document["channels"].as_array_mut() {
        let mut k = 0;
        for channel in channels.iter_mut() {
            if channel["kind"] == "sensor" {
                if tuning.tuned.iter().any(|r| r.sensors.contains(&k)) {
                    channel["sigma"] = json!(tuning.sigmas[k]);
                }
                k += 1;
            }
        }
    }
    Ok(document)
}

/// The demo set of `file` with the `--param` settings and then `params` written into its
/// `params`, to be written to `out`: CSV references made absolute when `out` is in
/// another folder.
pub(super) fn demo_set_document(
    file: &Path,
    out: &Path,
    settings: &[Setting],
    params: &[(String, Value)],
) -> Result<Value, Error> {
    let text = std::fs::read_to_string(file)
        .map_err(|e| Error::new(ErrorKind::Io, format!("{}: {e}", file.display())))?;
    let mut document: Value = serde_json::from_str(&text)
        .map_err(|e| Error::parse(format!("{}: {e}", file.display())))?;
    let object = document
        .as_object_mut()
        .ok_or_else(|| Error::parse(format!("{}: not a JSON object", file.display())))?
        .entry("params")
        .or_insert_with(|| json!({}));
    if let Some(object) = object.as_object_mut() {
        for s in settings {
            object.insert(s.name().to_string(), s.value().clone());
        }
        for (name, value) in params {
            object.insert(name.clone(), value.clone());
        }
    }
    let from = folder(file);
    let to = folder(out);
    let moved = match (from.canonicalize(), to.canonicalize()) {
        (Ok(a), Ok(b)) => a != b,
        _ => true,
    };
    if moved {
        if let Some(demos) = document["demos"].as_array_mut() {
            for demo in demos {
                if let Some(csv) = demo["file"].as_str() {
                    let path = from.join(csv);
                    let path = path.canonicalize().unwrap_or(path);
                    demo["file"] = json!(path.to_string_lossy());
                }
            }
        }
    }
    Ok(document)
}

/// The folder of `path` ("." for a bare file name).
fn folder(path: &Path) -> PathBuf {
    match path.parent() {
        Some(p) if !p.as_os_str().is_empty() => p.to_path_buf(),
        _ => PathBuf::from("."),
    }
}

/// The document laid out for people: its top-level keys one per line, each channel and
/// each demonstration on a line of its own.
fn layout(document: &Value) -> String {
    let Some(object) = document.as_object() else {
        return document.to_string();
    };
    const FIRST: [&str; 7] = [
        "name",
        "description",
        "channels",
        "params",
        "demos",
        "observations",
        "expected",
    ];
    let mut keys: Vec<&String> = object
        .keys()
        .filter(|k| FIRST.contains(&k.as_str()))
        .collect();
    keys.sort_by_key(|k| FIRST.iter().position(|f| f == k));
    keys.extend(object.keys().filter(|k| !FIRST.contains(&k.as_str())));
    let mut out = String::from("{\n");
    for (i, key) in keys.iter().enumerate() {
        let value = &object[key.as_str()];
        out.push_str(&format!("  {}: ", Value::from(key.as_str())));
        match value.as_array() {
            Some(items) if !items.is_empty() => {
                out.push_str("[\n");
                for (j, item) in items.iter().enumerate() {
                    let comma = if j + 1 < items.len() { "," } else { "" };
                    out.push_str(&format!("    {item}{comma}\n"));
                }
                out.push_str("  ]");
            }
            _ => out.push_str(&value.to_string()),
        }
        out.push_str(if i + 1 < keys.len() { ",\n" } else { "\n" });
    }
    out.push_str("}\n");
    out
}

/// Writes `document` to `path` through a file beside it, renamed at the end, so that a
/// failure leaves nothing half written.
pub(super) fn write_atomically(path: &Path, document: &Value) -> Result<(), Error> {
    let io = |e: std::io::Error| {
        Error::new(
            ErrorKind::Io,
            format!("cannot write {}: {e}", path.display()),
        )
    };
    let mut partial = path.as_os_str().to_owned();
    partial.push(format!(".partial-{}", std::process::id()));
    let partial = PathBuf::from(partial);
    let written =
        std::fs::write(&partial, layout(document)).and_then(|()| std::fs::rename(&partial, path));
    if let Err(e) = written {
        let _ = std::fs::remove_file(&partial);
        return Err(io(e));
    }
    Ok(())
}

fn stop_name(stop: Stop) -> &'static str {
    match stop {
        Stop::Converged => "converged",
        Stop::Evaluations => "evaluations",
        Stop::Seconds => "seconds",
    }
}

fn bound_name(bound: Option<Bound>) -> Option<&'static str> {
    bound.map(|b| match b {
        Bound::Lower => "lower",
        Bound::Upper => "upper",
    })
}

fn score_json(score: &Score) -> Value {
    json!({
        "value": score.value,
        "surprise": score.surprise,
        "degenerate_steps": score.degenerate_steps,
    })
}

/// The demonstrations the others replay worst with the chosen parameters, worst first.
fn worst_folds(model: &Model, tuning: &Tuning, count: usize) -> Vec<(usize, Option<String>, f64)> {
    let mut folds: Vec<&tune::FoldScore> = tuning.best.folds.iter().collect();
    folds.sort_by(|a, b| b.loss.total_cmp(&a.loss));
    let names = model.demo_names();
    folds
        .into_iter()
        .take(count)
        .map(|f| (f.demo, names[f.demo].map(String::from), f.loss))
        .collect()
}

fn report_json(args: &Args, model: &Model, tuning: &Tuning) -> Value {
    let parameters: Vec<Value> = tuning
        .tuned
        .iter()
        .map(|r| {
            json!({
                "name": r.name,
                "start": r.start,
                "chosen": r.chosen,
                "lower": r.lower,
                "upper": r.upper,
                "zero_allowed": r.name == "theta_i" || r.name == "alpha",
                "bound": bound_name(r.at_bound),
            })
        })
        .collect();
    let worst: Vec<Value> = worst_folds(model, tuning, 5)
        .into_iter()
        .map(|(demo, name, loss)| json!({"demo": demo, "name": name, "loss": loss}))
        .collect();
    json!({
        "file": args.file.to_string_lossy(),
        "out": args.out.to_string_lossy(),
        "demos": model.demo_count(),
        "samples": model.demo_lengths().iter().sum::<usize>(),
        "evaluations": tuning.evaluations,
        "points": tuning.tried.len(),
        "seconds": tuning.seconds,
        "evaluations_per_second": tuning.evaluations / tuning.seconds.max(1e-9),
        "stop": stop_name(tuning.stop),
        "score": {"start": score_json(&tuning.start), "chosen": score_json(&tuning.best)},
        "parameters": parameters,
        "worst_replayed": worst,
        "folds": tuning.best.folds.iter().map(|f| json!({
            "demo": f.demo,
            "samples": f.samples,
            "loss": f.loss,
            "surprise": f.surprise,
            "finished_at": f.finished_at,
            "degenerate_steps": f.degenerate_steps,
        })).collect::<Vec<_>>(),
        "tried": tuning.tried.iter().map(|t| json!({
            "evaluations": t.evaluations,
            "folds": t.folds,
            "score": t.value,
            "theta_tau": t.theta_tau,
            "theta_i": t.theta_i,
            "alpha": t.alpha,
            "sigmas": t.sigmas,
        })).collect::<Vec<_>>(),
    })
}

fn report_table(args: &Args, model: &Model, tuning: &Tuning) -> String {
    let mut out = String::new();
    let samples: usize = model.demo_lengths().iter().sum();
    out.push_str(&format!(
        "tuned {}: {} demonstrations, {} samples\n",
        args.file.display(),
        model.demo_count(),
        samples
    ));
    let points = tuning.tried.len();
    out.push_str(&format!(
        "search: {:.1} evaluations ({points} point{}) in {:.1} s, {:.2} evaluations/s; ended: {}\n",
        tuning.evaluations,
        if points == 1 { "" } else { "s" },
        tuning.seconds,
        tuning.evaluations / tuning.seconds.max(1e-9),
        match tuning.stop {
            Stop::Converged => "converged (every step at its smallest)",
            Stop::Evaluations => "the budget's evaluations were spent",
            Stop::Seconds => "the budget's time ran out",
        }
    ));
    out.push_str(&format!(
        "{:<20} {:>12} {:>12}  {:<22} {}\n",
        "parameter", "start", "chosen", "searched", "bound hit"
    ));
    for r in &tuning.tuned {
        let zero = if r.name == "theta_i" || r.name == "alpha" {
            "0, "
        } else {
            ""
        };
        let range = format!("{zero}[{}, {}]", short(r.lower), short(r.upper));
        let bound = match r.at_bound {
            None => "no".to_string(),
            Some(Bound::Lower) if r.chosen == 0.0 => "lower (0)".to_string(),
            Some(Bound::Lower) => "lower".to_string(),
            Some(Bound::Upper) => "upper".to_string(),
        };
        out.push_str(&format!(
            "{:<20} {:>12} {:>12}  {:<22} {}\n",
            r.name,
            short(r.start),
            short(r.chosen),
            range,
            bound
        ));
    }
    let (a, b) = (&tuning.start, &tuning.best);
    let change = if a.value > 0.0 {
        format!(" ({:+.1} %)", 100.0 * (b.value - a.value) / a.value)
    } else {
        String::new()
    };
    out.push_str(&format!(
        "score, the command error as a share of each motor's range (lower is better): \
         start {:.5}, chosen {:.5}{change}\n",
        a.value, b.value
    ));
    out.push_str(&format!(
        "  surprise per reading (nats): start {:.3}, chosen {:.3}\n",
        a.surprise, b.surprise
    ));
    if a.degenerate_steps + b.degenerate_steps > 0 {
        out.push_str(&format!(
            "  steps matching no state: start {}, chosen {}\n",
            a.degenerate_steps, b.degenerate_steps
        ));
    }
    out.push_str("replayed worst by the others (check these demonstrations):\n");
    for (demo, name, loss) in worst_folds(model, tuning, 3) {
        let name = name.map(|n| format!(" '{n}'")).unwrap_or_default();
        out.push_str(&format!("  demonstration {demo}{name}: loss {loss:.4}\n"));
    }
    out
}

/// A value with 4 significant digits at most.
fn short(x: f64) -> String {
    let magnitude = x.abs();
    if x == 0.0 || !x.is_finite() {
        shown(x)
    } else if (1e-4..1e6).contains(&magnitude) {
        let decimals = (3 - magnitude.log10().floor() as i32).max(0) as usize;
        let rounded: f64 = format!("{x:.decimals$}").parse().unwrap_or(x);
        shown(rounded)
    } else {
        let rounded: f64 = format!("{x:.3e}").parse().unwrap_or(x);
        format!("{rounded:e}")
    }
}

//! CSV files: demonstrations (SPEC §9) and observation logs (one row per step).
//!
//! Files are read under [`Limits`]: the size is checked before reading, the columns of
//! the header and the rows are counted while reading, and only the values of the
//! columns that are used are kept.

use crate::demonstration::Demonstration;
use crate::error::{excerpt, Error, ErrorKind, Result};
use crate::limits::{Guarded, Limits, Syntax};
use std::io::Read;
use std::path::Path;

/// The header of a CSV file; errors name the file, the line and the column.
struct Header {
    origin: String,
    names: Vec<String>,
}

impl Header {
    /// Column index of every name, or an error naming the first missing one or the
    /// first one given twice (with both 1-based column numbers).
    fn columns(&self, names: &[&str]) -> Result<Vec<usize>> {
        names
            .iter()
            .map(|name| {
                let mut at = self.names.iter().enumerate().filter(|(_, h)| h == name);
                let (first, _) = at.next().ok_or_else(|| {
                    Error::parse(format!(
                        "{}: no column '{name}' in the header ({})",
                        self.origin,
                        excerpt(&self.names.join(", "))
                    ))
                })?;
                if let Some((second, _)) = at.next() {
                    return Err(Error::parse(format!(
                        "{}: header: column '{name}' is given twice (columns {} and {})",
                        self.origin,
                        first + 1,
                        second + 1
                    )));
                }
                Ok(first)
            })
            .collect()
    }

    /// The number in `row` at `column`; `None` for an empty field when `allow_missing`.
    fn number(
        &self,
        line: u64,
        row: &csv::StringRecord,
        column: usize,
        allow_missing: bool,
    ) -> Result<Option<f64>> {
        let text = row.get(column).unwrap_or("");
        let name = &self.names[column];
        if text.is_empty() && allow_missing {
            return Ok(None);
        }
        let value: f64 = text.parse().map_err(|_| {
            Error::parse(format!(
                "{}: line {line}, column '{name}': '{}' is not a number",
                self.origin,
                excerpt(text)
            ))
        })?;
        if !value.is_finite() {
            return Err(Error::parse(format!(
                "{}: line {line}, column '{name}': '{}' is not a finite number",
                self.origin,
                excerpt(text)
            )));
        }
        Ok(Some(value))
    }
}

/// How many rows a file may have, and what to say past that.
struct RowCap {
    max: usize,
    message: String,
}

/// Reads a CSV table with a header and returns, for every row, the values of the
/// columns `names` in that order (NaN for an empty field when `allow_missing`).
/// `caps` are checked as rows arrive, in order. Rows are read one at a time, through a
/// reader that stops at `max_file_bytes` and at a line longer than `max_line_bytes`, so
/// that what is held is the values kept and one line.
fn read_columns<R: Read>(
    reader: R,
    origin: &str,
    names: &[&str],
    allow_missing: bool,
    limits: &Limits,
    caps: &[RowCap],
) -> Result<Vec<Vec<f64>>> {
    let guarded = Guarded::new(reader, Syntax::Csv, limits);
    let mut csv = csv::ReaderBuilder::new()
        .has_headers(true)
        .trim(csv::Trim::All)
        .from_reader(guarded);
    let result = read_records(&mut csv, origin, names, allow_missing, limits, caps);
    // A limit reached is the reason, whatever the parser made of the cut-off input.
    match csv.get_ref().limit_error(origin, limits) {
        Some(error) => Err(error),
        None => result,
    }
}

/// A CSV reader's error as the library's: a read failure is Io, the rest Parse.
fn csv_failure(e: &csv::Error, origin: &str, at: &str) -> Error {
    let line = e.position().map_or(0, |p| p.line());
    match e.kind() {
        csv::ErrorKind::Io(io) => Error::new(ErrorKind::Io, format!("{origin}: cannot read: {io}")),
        csv::ErrorKind::UnequalLengths {
            expected_len, len, ..
        } => Error::parse(format!(
            "{origin}: line {line}: {len} fields, the header has {expected_len}"
        )),
        _ if at.is_empty() => Error::parse(format!("{origin}: line {line}: {e}")),
        _ => Error::parse(format!("{origin}: {at}: {e}")),
    }
}

fn read_records<R: Read>(
    csv: &mut csv::Reader<R>,
    origin: &str,
    names: &[&str],
    allow_missing: bool,
    limits: &Limits,
    caps: &[RowCap],
) -> Result<Vec<Vec<f64>>> {
    let header = csv
        .headers()
        .map_err(|e| csv_failure(&e, origin, "header"))?;
    if header.len() > limits.max_channels {
        return Err(Error::parse(format!(
            "{origin}: header: {}",
            Limits::exceeded("columns", limits.max_channels, "max_channels")
        )));
    }
    let header = Header {
        origin: origin.to_string(),
        names: header.iter().map(str::to_string).collect(),
    };
    if header.names.iter().all(String::is_empty) {
        return Err(Error::parse(format!("{origin}: the header row is missing")));
    }
    let columns = header.columns(names)?;
    let mut rows = Vec::new();
    let mut record = csv::StringRecord::new();
    loop {
        match csv.read_record(&mut record) {
            Ok(true) => {}
            Ok(false) => break,
            Err(e) => return Err(csv_failure(&e, origin, "")),
        }
        let line = record.position().map_or(0, |p| p.line());
        for cap in caps {
            if rows.len() == cap.max {
                return Err(Error::parse(format!(
                    "{origin}: line {line}: {}",
                    cap.message
                )));
            }
        }
        let values = columns
            .iter()
            .map(|&c| {
                Ok(header
                    .number(line, &record, c, allow_missing)?
                    .unwrap_or(f64::NAN))
            })
            .collect::<Result<Vec<f64>>>()?;
        rows.push(values);
    }
    Ok(rows)
}

/// Reads a demonstration CSV under the default [`Limits`]: columns matched to the
/// sensor and motor channels named `sensors` and `motors`, other columns ignored, at least 2 rows.
pub fn read_demonstration(path: &Path, sensors: &[&str], motors: &[&str]) -> Result<Demonstration> {
    read_demonstration_with_limits(path, sensors, motors, &Limits::default())
}

/// [`read_demonstration`] under `limits`.
pub fn read_demonstration_with_limits(
    path: &Path,
    sensors: &[&str],
    motors: &[&str],
    limits: &Limits,
) -> Result<Demonstration> {
    read_demonstration_counted(path, sensors, motors, limits, 0)
}

/// [`read_demonstration_with_limits`] in a demo set whose other demonstrations have
/// `samples_before` samples (for `max_total_samples`).
pub(crate) fn read_demonstration_counted(
    path: &Path,
    sensors: &[&str],
    motors: &[&str],
    limits: &Limits,
    samples_before: usize,
) -> Result<Demonstration> {
    let reader = limits.open(path)?;
    let name = path.file_stem().map(|s| s.to_string_lossy().into_owned());
    demonstration_from_reader(
        reader,
        &path.display().to_string(),
        name,
        sensors,
        motors,
        limits,
        samples_before,
    )
}

/// Parses demonstration CSV text held in memory (`origin` names it in errors), under
/// `limits`: the same rules as a demonstration file.
pub fn parse_demonstration(
    bytes: &[u8],
    origin: &str,
    sensors: &[&str],
    motors: &[&str],
    limits: &Limits,
) -> Result<Demonstration> {
    limits.check_text_size(origin, bytes.len())?;
    demonstration_from_reader(bytes, origin, None, sensors, motors, limits, 0)
}

fn demonstration_from_reader<R: Read>(
    reader: R,
    origin: &str,
    name: Option<String>,
    sensors: &[&str],
    motors: &[&str],
    limits: &Limits,
    samples_before: usize,
) -> Result<Demonstration> {
    let names: Vec<&str> = sensors.iter().chain(motors).copied().collect();
    let total = limits.max_total_samples;
    let caps = [
        RowCap {
            max: limits.max_samples_per_demo,
            message: Limits::exceeded(
                "samples in one demonstration",
                limits.max_samples_per_demo,
                "max_samples_per_demo",
            ),
        },
        RowCap {
            max: total.saturating_sub(samples_before),
            message: format!(
                "{}, counting the {samples_before} of the demonstrations before this file",
                Limits::exceeded("samples in all demonstrations", total, "max_total_samples")
            ),
        },
    ];
    let rows = read_columns(reader, origin, &names, false, limits, &caps)?;
    if rows.len() < 2 {
        return Err(Error::invalid(format!(
            "{origin}: a demonstration needs at least 2 samples, the file has {}",
            rows.len()
        )));
    }
    let ns = sensors.len();
    let (sensor_rows, motor_rows) = rows
        .into_iter()
        .map(|mut row| {
            let motors = row.split_off(ns);
            (row, motors)
        })
        .unzip();
    Ok(Demonstration {
        name,
        sensors: sensor_rows,
        motors: motor_rows,
    })
}

/// Reads an observation log under the default [`Limits`]: a header naming the sensor
/// channels `sensors`, one row per step, an empty field for a missing reading (returned as NaN).
pub fn read_observations(path: &Path, sensors: &[&str]) -> Result<Vec<Vec<f64>>> {
    read_observations_with_limits(path, sensors, &Limits::default())
}

/// [`read_observations`] under `limits`: the file (`max_file_bytes`, a regular file),
/// its lines (`max_line_bytes`), columns (`max_channels`) and rows: at most
/// `max_samples_per_demo`, as a demonstration (a log is one run).
pub fn read_observations_with_limits(
    path: &Path,
    sensors: &[&str],
    limits: &Limits,
) -> Result<Vec<Vec<f64>>> {
    let reader = limits.open(path)?;
    let origin = path.display().to_string();
    observations_from_reader(reader, &origin, sensors, limits)
}

fn observations_from_reader<R: Read>(
    reader: R,
    origin: &str,
    sensors: &[&str],
    limits: &Limits,
) -> Result<Vec<Vec<f64>>> {
    let caps = [RowCap {
        max: limits.max_samples_per_demo,
        message: Limits::exceeded(
            "rows in an observation log",
            limits.max_samples_per_demo,
            "max_samples_per_demo",
        ),
    }];
    read_columns(reader, origin, sensors, true, limits, &caps)
}

/// Parses an observation log held in memory (`origin` names it in errors).
pub fn parse_observations(
    bytes: &[u8],
    origin: &str,
    sensors: &[&str],
    limits: &Limits,
) -> Result<Vec<Vec<f64>>> {
    limits.check_text_size(origin, bytes.len())?;
    observations_from_reader(bytes, origin, sensors, limits)
}

/// Writes a demonstration as CSV with the channel-name header (`sensors`, then `motors`).
pub fn write_demonstration(
    path: &Path,
    sensors: &[&str],
    motors: &[&str],
    demo: &Demonstration,
) -> Result<()> {
    let io = |e: &dyn std::fmt::Display| {
        Error::new(
            crate::error::ErrorKind::Io,
            format!("{}: cannot write: {e}", path.display()),
        )
    };
    let mut out = csv::Writer::from_path(path).map_err(|e| io(&e))?;
    let header: Vec<&str> = sensors.iter().chain(motors).copied().collect();
    out.write_record(&header).map_err(|e| io(&e))?;
    for (s, m) in demo.sensors.iter().zip(&demo.motors) {
        out.write_record(s.iter().chain(m).map(|v| v.to_string()))
            .map_err(|e| io(&e))?;
    }
    out.flush().map_err(|e| io(&e))
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::io::FailsMidway;

    #[test]
    fn a_read_failure_mid_file_is_an_io_error() {
        let limits = Limits::default();
        let reader = FailsMidway(b"a,v\n0.1,0.5\n0.2,");
        let error = read_columns(reader, "run.csv", &["a", "v"], false, &limits, &[]).unwrap_err();
        assert_eq!(error.kind(), ErrorKind::Io, "{error}");
        assert!(error.message().contains("run.csv: cannot read"), "{error}");
    }
}

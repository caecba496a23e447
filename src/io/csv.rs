//! CSV files: demonstrations (SPEC §9) and observation logs (one row per step).
//!
//! Files are read under [`Limits`]: the size is checked before reading, the columns of
//! the header and the rows are counted while reading, and only the values of the
//! columns that are used are kept.

use crate::demonstration::Demonstration;
use crate::error::{Error, Result};
use crate::limits::Limits;
use crate::model::Model;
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
                        self.names.join(", ")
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
                "{}: line {line}, column '{name}': '{text}' is not a number",
                self.origin
            ))
        })?;
        if !value.is_finite() {
            return Err(Error::parse(format!(
                "{}: line {line}, column '{name}': '{text}' is not a finite number",
                self.origin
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
/// `caps` are checked as rows arrive, in order. The reader is expected to stop one
/// byte past `limits.max_file_bytes` (see [`Limits::open`]).
fn read_columns<R: Read>(
    reader: R,
    origin: &str,
    names: &[&str],
    allow_missing: bool,
    limits: &Limits,
    caps: &[RowCap],
) -> Result<Vec<Vec<f64>>> {
    let counted = Counted {
        inner: reader,
        bytes: 0,
    };
    let mut csv = csv::ReaderBuilder::new()
        .has_headers(true)
        .trim(csv::Trim::All)
        .from_reader(counted);
    let result = read_records(&mut csv, origin, names, allow_missing, limits, caps);
    // A file that grew past the cap while it was read (a pipe, say) is refused as
    // such, whatever its truncated end looked like.
    limits.check_bytes_read(origin, csv.get_ref().bytes)?;
    result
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
        .map_err(|e| Error::parse(format!("{origin}: header: {e}")))?;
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
            Err(e) => {
                let line = e.position().map_or(0, |p| p.line());
                return Err(Error::parse(match e.kind() {
                    csv::ErrorKind::UnequalLengths {
                        expected_len, len, ..
                    } => format!(
                        "{origin}: line {line}: {len} fields, the header has {expected_len}"
                    ),
                    _ => format!("{origin}: line {line}: {e}"),
                }));
            }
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

/// A reader that counts the bytes it passes on.
struct Counted<R> {
    inner: R,
    bytes: u64,
}

impl<R: Read> Read for Counted<R> {
    fn read(&mut self, buf: &mut [u8]) -> std::io::Result<usize> {
        let n = self.inner.read(buf)?;
        self.bytes += n as u64;
        Ok(n)
    }
}

/// Reads a demonstration CSV under the default [`Limits`]: columns matched to the
/// model's channels by name, other columns ignored, at least 2 rows.
pub fn read_demonstration(path: &Path, model: &Model) -> Result<Demonstration> {
    read_demonstration_with_limits(path, model, &Limits::default())
}

/// [`read_demonstration`] under `limits`.
pub fn read_demonstration_with_limits(
    path: &Path,
    model: &Model,
    limits: &Limits,
) -> Result<Demonstration> {
    read_demonstration_counted(path, model, limits, 0)
}

/// [`read_demonstration_with_limits`] in a demo set whose other demonstrations have
/// `samples_before` samples (for `max_total_samples`).
pub(crate) fn read_demonstration_counted(
    path: &Path,
    model: &Model,
    limits: &Limits,
    samples_before: usize,
) -> Result<Demonstration> {
    let reader = limits.open(path)?;
    let name = path.file_stem().map(|s| s.to_string_lossy().into_owned());
    demonstration_from_reader(
        reader,
        &path.display().to_string(),
        name,
        model,
        limits,
        samples_before,
    )
}

/// Parses demonstration CSV text held in memory (`origin` names it in errors), under
/// `limits`: the same rules as a demonstration file.
pub fn parse_demonstration(
    bytes: &[u8],
    origin: &str,
    model: &Model,
    limits: &Limits,
) -> Result<Demonstration> {
    limits.check_text_size(origin, bytes.len())?;
    demonstration_from_reader(bytes, origin, None, model, limits, 0)
}

fn demonstration_from_reader<R: Read>(
    reader: R,
    origin: &str,
    name: Option<String>,
    model: &Model,
    limits: &Limits,
    samples_before: usize,
) -> Result<Demonstration> {
    let sensors = model.sensor_names();
    let names: Vec<&str> = sensors.iter().copied().chain(model.motor_names()).collect();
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
    let (sensors, motors) = rows
        .into_iter()
        .map(|mut row| {
            let motors = row.split_off(ns);
            (row, motors)
        })
        .unzip();
    Ok(Demonstration {
        name,
        sensors,
        motors,
    })
}

/// Reads an observation log under the default [`Limits`]: a header naming the sensor
/// channels, one row per step, an empty field for a missing reading (returned as NaN).
pub fn read_observations(path: &Path, model: &Model) -> Result<Vec<Vec<f64>>> {
    read_observations_with_limits(path, model, &Limits::default())
}

/// [`read_observations`] under `limits` (file size and columns; a log has no sample cap).
pub fn read_observations_with_limits(
    path: &Path,
    model: &Model,
    limits: &Limits,
) -> Result<Vec<Vec<f64>>> {
    let reader = limits.open(path)?;
    let origin = path.display().to_string();
    read_columns(reader, &origin, &model.sensor_names(), true, limits, &[])
}

/// Parses an observation log held in memory (`origin` names it in errors).
pub fn parse_observations(
    bytes: &[u8],
    origin: &str,
    model: &Model,
    limits: &Limits,
) -> Result<Vec<Vec<f64>>> {
    limits.check_text_size(origin, bytes.len())?;
    read_columns(bytes, origin, &model.sensor_names(), true, limits, &[])
}

/// Writes a demonstration as CSV with the channel-name header (sensors, then motors).
pub fn write_demonstration(path: &Path, model: &Model, demo: &Demonstration) -> Result<()> {
    let io = |e: &dyn std::fmt::Display| {
        Error::new(
            crate::error::ErrorKind::Io,
            format!("{}: cannot write: {e}", path.display()),
        )
    };
    let mut out = csv::Writer::from_path(path).map_err(|e| io(&e))?;
    let header: Vec<&str> = model
        .sensor_names()
        .into_iter()
        .chain(model.motor_names())
        .collect();
    out.write_record(&header).map_err(|e| io(&e))?;
    for (s, m) in demo.sensors.iter().zip(&demo.motors) {
        out.write_record(s.iter().chain(m).map(|v| v.to_string()))
            .map_err(|e| io(&e))?;
    }
    out.flush().map_err(|e| io(&e))
}

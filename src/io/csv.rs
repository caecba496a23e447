//! CSV files: demonstrations (SPEC §9) and observation logs (one row per step).
//!
//! Files are read under [`Limits`] one record at a time by the `csv-core` parser, whose
//! own buffers are the bounds: a record (a line, or lines joined by a quoted line
//! break) of at most `max_line_bytes` bytes, its line end not counted, and at most
//! `max_channels` fields. The limits are counted on what the parser consumes for the
//! record, so no stray quote can make them disagree with it: a quoted field left open
//! holds at most one record's worth before it is refused. Line ends are `\n`, `\r\n`
//! or `\r`, as the parser takes them. Only the values of the columns that are used are
//! kept.

use crate::demonstration::{Demonstration, FlatDemo};
use crate::error::{excerpt, quoted_path, Error, ErrorKind, Result};
use crate::io::file::DataFile;
use crate::limits::Limits;
use std::cell::Cell;
use std::io::{BufRead, BufReader, Read};
use std::path::Path;

/// Why [`Records`] stopped.
enum Stop {
    /// The reader failed.
    Io(std::io::Error),
    /// The record starting on this line has more than `max_line_bytes` bytes.
    Long(u64),
    /// The record starting on this line has more than `max_channels` fields.
    Wide(u64),
}

/// The records of a CSV text, read by `csv-core` with bounded buffers.
struct Records<R> {
    input: BufReader<R>,
    parser: csv_core::Reader,
    /// The current record's field bytes (grown up to `max_line_bytes` + 1).
    fields: Vec<u8>,
    /// Where each field of the current record ends in `fields`.
    ends: Vec<usize>,
    fields_used: usize,
    ends_used: usize,
    max_bytes: usize,
    max_fields: usize,
    /// Line of the next byte (1-based); `\r\n` is one line end.
    line: u64,
    after_cr: bool,
}

impl<R: Read> Records<R> {
    fn new(reader: R, limits: &Limits) -> Self {
        Records {
            input: BufReader::with_capacity(64 << 10, reader),
            parser: csv_core::Reader::new(),
            fields: vec![0; 1024.min(limits.max_line_bytes.saturating_add(1))],
            ends: vec![0; 64.min(limits.max_channels.saturating_add(1))],
            fields_used: 0,
            ends_used: 0,
            max_bytes: limits.max_line_bytes,
            max_fields: limits.max_channels,
            line: 1,
            after_cr: false,
        }
    }

    /// The next record's first line, or `None` at the end. Its fields are then
    /// [`Records::field`] `0..self.len()`.
    fn next(&mut self) -> std::result::Result<Option<u64>, Stop> {
        self.fields_used = 0;
        self.ends_used = 0;
        // Line ends before the record are not part of it (the parser skips them).
        let mut start: Option<u64> = None;
        let mut bytes = 0usize;
        loop {
            let input = self.input.fill_buf().map_err(Stop::Io)?;
            let at_end = input.is_empty();
            let (result, nin, nout, nend) = self.parser.read_record(
                input,
                &mut self.fields[self.fields_used..],
                &mut self.ends[self.ends_used..],
            );
            for &b in &input[..nin] {
                let line_end = b == b'\n' || b == b'\r';
                if start.is_none() && !line_end {
                    start = Some(self.line);
                }
                if start.is_some() {
                    bytes += 1;
                }
                if b == b'\r' || (b == b'\n' && !self.after_cr) {
                    self.line += 1;
                }
                self.after_cr = b == b'\r';
            }
            self.input.consume(nin);
            self.fields_used += nout;
            self.ends_used += nend;
            let line = start.unwrap_or(self.line);
            // The line end that ends the record is not counted.
            let ended = result == csv_core::ReadRecordResult::Record && !at_end;
            if bytes.saturating_sub(ended as usize) > self.max_bytes {
                return Err(Stop::Long(line));
            }
            match result {
                csv_core::ReadRecordResult::InputEmpty => {}
                csv_core::ReadRecordResult::OutputFull => {
                    if self.fields.len() > self.max_bytes {
                        return Err(Stop::Long(line));
                    }
                    let grown =
                        (self.fields.len().saturating_mul(2)).min(self.max_bytes.saturating_add(1));
                    self.fields.resize(grown, 0);
                }
                csv_core::ReadRecordResult::OutputEndsFull => {
                    if self.ends.len() > self.max_fields {
                        return Err(Stop::Wide(line));
                    }
                    let grown =
                        (self.ends.len().saturating_mul(2)).min(self.max_fields.saturating_add(1));
                    self.ends.resize(grown, 0);
                }
                csv_core::ReadRecordResult::Record => {
                    if self.ends_used > self.max_fields {
                        return Err(Stop::Wide(line));
                    }
                    return Ok(Some(line));
                }
                csv_core::ReadRecordResult::End => return Ok(None),
            }
        }
    }

    /// Number of fields of the current record.
    fn len(&self) -> usize {
        self.ends_used
    }

    /// Field `index` of the current record, its bytes as written (quotes removed).
    fn field(&self, index: usize) -> &[u8] {
        let start = if index == 0 { 0 } else { self.ends[index - 1] };
        &self.fields[start..self.ends[index]]
    }

    /// Field `index` as text, white space trimmed; `None` if it is not UTF-8.
    fn text(&self, index: usize) -> Option<&str> {
        std::str::from_utf8(self.field(index)).ok().map(str::trim)
    }
}

/// The header of a CSV file; errors name the file, the line and the column.
struct Header {
    origin: String,
    names: Vec<String>,
}

impl Header {
    /// Column index of every name, or an error naming the first missing one or the
    /// first one given twice (with both 1-based column numbers). One look-up a name,
    /// whatever the names' lengths.
    fn columns(&self, names: &[&str]) -> Result<Vec<usize>> {
        // Each header name's first column, and its second if it has one.
        let mut at: std::collections::HashMap<&str, (usize, Option<usize>)> =
            std::collections::HashMap::new();
        for (column, name) in self.names.iter().enumerate() {
            at.entry(name.as_str())
                .and_modify(|(_, second)| {
                    second.get_or_insert(column);
                })
                .or_insert((column, None));
        }
        names
            .iter()
            .map(|name| {
                let &(first, second) = at.get(name).ok_or_else(|| {
                    Error::parse(format!(
                        "{}: no column '{}' in the header ({})",
                        self.origin,
                        excerpt(name),
                        excerpt(&self.names.join(", "))
                    ))
                })?;
                if let Some(second) = second {
                    return Err(Error::parse(format!(
                        "{}: header: column '{}' is given twice (columns {} and {})",
                        self.origin,
                        excerpt(name),
                        first + 1,
                        second + 1
                    )));
                }
                Ok(first)
            })
            .collect()
    }

    /// The number at `column` of the current record; `None` for an empty field when
    /// `allow_missing`.
    fn number<R: Read>(
        &self,
        line: u64,
        records: &Records<R>,
        column: usize,
        allow_missing: bool,
    ) -> Result<Option<f64>> {
        let name = || excerpt(&self.names[column]);
        let Some(text) = records.text(column) else {
            return Err(Error::parse(format!(
                "{}: line {line}, column '{}': '{}' is not UTF-8 text",
                self.origin,
                name(),
                excerpt(&String::from_utf8_lossy(records.field(column)))
            )));
        };
        if text.is_empty() && allow_missing {
            return Ok(None);
        }
        let value: f64 = text.parse().map_err(|_| {
            Error::parse(format!(
                "{}: line {line}, column '{}': '{}' is not a number",
                self.origin,
                name(),
                excerpt(text)
            ))
        })?;
        if !value.is_finite() {
            return Err(Error::parse(format!(
                "{}: line {line}, column '{}': '{}' is not a finite number",
                self.origin,
                name(),
                excerpt(text)
            )));
        }
        Ok(Some(value))
    }
}

/// How many rows a file may have, and what to say past that; `reached` is set when a
/// cap on all the demonstrations together stops the file.
struct RowCap<'a> {
    max: usize,
    message: String,
    reached: Option<&'a Cell<bool>>,
}

/// Reads a CSV table with a header and gives `row` the values of the columns `names`,
/// in that order (NaN for an empty field when `allow_missing`), one row at a time.
/// `caps` are checked as rows arrive, in order. What is held is one record, within
/// `max_line_bytes` and `max_channels`.
fn read_rows<R: Read>(
    reader: R,
    origin: &str,
    names: &[&str],
    allow_missing: bool,
    limits: &Limits,
    caps: &[RowCap],
    mut row: impl FnMut(&[f64]),
) -> Result<()> {
    let mut records = Records::new(reader, limits);
    let stopped = |stop: Stop, header: bool| match stop {
        Stop::Io(e) => Error::new(ErrorKind::Io, format!("{origin}: cannot read: {e}")),
        Stop::Long(line) => Error::parse(format!(
            "{origin}: line {line}: the line is longer than the limit max_line_bytes = {} bytes",
            limits.max_line_bytes
        )),
        Stop::Wide(_) if header => Error::parse(format!(
            "{origin}: header: {}",
            Limits::exceeded("columns", limits.max_channels, "max_channels")
        )),
        Stop::Wide(line) => Error::parse(format!(
            "{origin}: line {line}: {}",
            Limits::exceeded("fields", limits.max_channels, "max_channels")
        )),
    };
    let Some(header_line) = records.next().map_err(|e| stopped(e, true))? else {
        return Err(Error::parse(format!("{origin}: the header row is missing")));
    };
    let mut header_names = Vec::with_capacity(records.len());
    for index in 0..records.len() {
        let name = records.text(index).ok_or_else(|| {
            Error::parse(format!(
                "{origin}: line {header_line}: header: column {} is not UTF-8 text",
                index + 1
            ))
        })?;
        header_names.push(name.to_string());
    }
    let header = Header {
        origin: origin.to_string(),
        names: header_names,
    };
    if header.names.iter().all(String::is_empty) {
        return Err(Error::parse(format!("{origin}: the header row is missing")));
    }
    let columns = header.columns(names)?;
    let width = header.names.len();
    let mut values = vec![0.0; columns.len()];
    let mut rows = 0usize;
    while let Some(line) = records.next().map_err(|e| stopped(e, false))? {
        if records.len() != width {
            return Err(Error::parse(format!(
                "{origin}: line {line}: {} fields, the header has {width}",
                records.len()
            )));
        }
        for cap in caps {
            if rows == cap.max {
                if let Some(reached) = cap.reached {
                    reached.set(true);
                }
                return Err(Error::parse(format!(
                    "{origin}: line {line}: {}",
                    cap.message
                )));
            }
        }
        for (value, &column) in values.iter_mut().zip(&columns) {
            *value = header
                .number(line, &records, column, allow_missing)?
                .unwrap_or(f64::NAN);
        }
        row(&values);
        rows += 1;
    }
    Ok(())
}

/// [`read_rows`] from a file: a fault of the file (a pseudo file, one changed while
/// read) is the reason, whatever the parser made of what it gave.
fn read_file_rows(
    mut file: DataFile,
    names: &[&str],
    allow_missing: bool,
    limits: &Limits,
    caps: &[RowCap],
    row: impl FnMut(&[f64]),
) -> Result<()> {
    let origin = file.origin().to_string();
    let result = read_rows(&mut file, &origin, names, allow_missing, limits, caps, row);
    if result.is_err() {
        file.check_end();
    }
    match file.fault() {
        Some(fault) => Err(fault),
        None => result,
    }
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
    let name = path.file_stem().map(|s| s.to_string_lossy().into_owned());
    let budget = Budget::default();
    let demo = read_flat_demo(limits.open(path)?, name, sensors, motors, limits, &budget)?;
    Ok(demo.into_demonstration())
}

/// What the demonstrations read before a file used of the caps on all of them.
#[derive(Clone, Debug, Default)]
pub(crate) struct Budget {
    /// Samples of the demonstrations before (for `max_total_samples`).
    pub samples: usize,
    /// Bytes the model holds so far (for `max_model_bytes`).
    pub bytes: u64,
    /// Set when `max_total_samples` or `max_model_bytes` stopped the file: the
    /// demonstrations together reach the cap, whatever comes after.
    pub reached: Cell<bool>,
}

/// A demonstration CSV in `file` (named `name`) as the loaders keep it, under `limits`,
/// after the demonstrations that used `before`.
pub(crate) fn read_flat_demo(
    file: DataFile,
    name: Option<String>,
    sensors: &[&str],
    motors: &[&str],
    limits: &Limits,
    before: &Budget,
) -> Result<FlatDemo> {
    let origin = file.origin().to_string();
    let caps = demo_caps(
        limits,
        before,
        name.as_deref(),
        sensors.len() + motors.len(),
    );
    let names: Vec<&str> = sensors.iter().chain(motors).copied().collect();
    let mut demo = FlatDemo {
        name,
        ..FlatDemo::default()
    };
    read_file_rows(file, &names, false, limits, &caps, |row| {
        push_row(&mut demo, row, sensors.len())
    })?;
    finish_demo(demo, &origin)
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
    let origin = excerpt(origin);
    let budget = Budget::default();
    let caps = demo_caps(limits, &budget, None, sensors.len() + motors.len());
    let names: Vec<&str> = sensors.iter().chain(motors).copied().collect();
    let mut demo = FlatDemo::default();
    read_rows(bytes, &origin, &names, false, limits, &caps, |row| {
        push_row(&mut demo, row, sensors.len())
    })?;
    Ok(finish_demo(demo, &origin)?.into_demonstration())
}

/// One CSV row of a demonstration: its first `sensors` values are the sensors'.
fn push_row(demo: &mut FlatDemo, row: &[f64], sensors: usize) {
    let (s, m) = row.split_at(sensors);
    demo.sensors.values.extend_from_slice(s);
    demo.sensors.end_row(s.len());
    demo.motors.values.extend_from_slice(m);
    demo.motors.end_row(m.len());
}

fn finish_demo(mut demo: FlatDemo, origin: &str) -> Result<FlatDemo> {
    if demo.samples() < 2 {
        return Err(Error::invalid(format!(
            "{origin}: a demonstration needs at least 2 samples, the file has {}",
            demo.samples()
        )));
    }
    demo.sensors.values.shrink_to_fit();
    demo.motors.values.shrink_to_fit();
    Ok(demo)
}

/// The row caps of a demonstration of `width` values a row named `name`, after
/// `before`: `max_samples_per_demo`, `max_total_samples` and `max_model_bytes`.
fn demo_caps<'a>(
    limits: &Limits,
    before: &'a Budget,
    name: Option<&str>,
    width: usize,
) -> [RowCap<'a>; 3] {
    let total = limits.max_total_samples;
    let record = Limits::demo_bytes(0, width, name.map_or(0, str::len));
    let room = limits
        .max_model_bytes
        .saturating_sub(before.bytes)
        .saturating_sub(record);
    let row_bytes = (8 * width as u64).max(1);
    let fits = if before.bytes.saturating_add(record) > limits.max_model_bytes {
        0
    } else {
        usize::try_from(room / row_bytes).unwrap_or(usize::MAX)
    };
    [
        RowCap {
            max: limits.max_samples_per_demo,
            message: Limits::exceeded(
                "samples in one demonstration",
                limits.max_samples_per_demo,
                "max_samples_per_demo",
            ),
            reached: None,
        },
        RowCap {
            max: total.saturating_sub(before.samples),
            message: format!(
                "{}, counting the {} of the demonstrations before this file",
                Limits::exceeded("samples in all demonstrations", total, "max_total_samples"),
                before.samples
            ),
            reached: Some(&before.reached),
        },
        RowCap {
            max: fits,
            message: format!(
                "more than {fits} samples of {width} values fit: the model would hold more \
                 than the limit max_model_bytes = {} bytes, counting the {} of the \
                 demonstrations before this file",
                limits.max_model_bytes, before.bytes
            ),
            reached: Some(&before.reached),
        },
    ]
}

/// Reads an observation log under the default [`Limits`]: a header naming the sensor
/// channels `sensors`, one row per step, an empty field for a missing reading (returned as NaN).
pub fn read_observations(path: &Path, sensors: &[&str]) -> Result<Vec<Vec<f64>>> {
    read_observations_with_limits(path, sensors, &Limits::default())
}

/// [`read_observations`] under `limits`: the file (`max_file_bytes`, a data file),
/// its records (`max_line_bytes`), columns (`max_channels`) and rows: at most
/// `max_samples_per_demo`, as a demonstration (a log is one run), and at most
/// `max_model_bytes` of rows kept.
pub fn read_observations_with_limits(
    path: &Path,
    sensors: &[&str],
    limits: &Limits,
) -> Result<Vec<Vec<f64>>> {
    let file = limits.open(path)?;
    let caps = log_caps(limits, sensors.len());
    let mut rows = Vec::new();
    read_file_rows(file, sensors, true, limits, &caps, |row| {
        rows.push(row.to_vec())
    })?;
    Ok(rows)
}

/// Parses an observation log held in memory (`origin` names it in errors).
pub fn parse_observations(
    bytes: &[u8],
    origin: &str,
    sensors: &[&str],
    limits: &Limits,
) -> Result<Vec<Vec<f64>>> {
    limits.check_text_size(origin, bytes.len())?;
    let caps = log_caps(limits, sensors.len());
    let mut rows = Vec::new();
    read_rows(
        bytes,
        &excerpt(origin),
        sensors,
        true,
        limits,
        &caps,
        |row| rows.push(row.to_vec()),
    )?;
    Ok(rows)
}

/// Bytes one kept row of `width` values costs: its values and its row's header.
pub(crate) fn row_bytes(width: usize) -> u64 {
    8 * width as u64 + std::mem::size_of::<Vec<f64>>() as u64
}

/// The row caps of an observation log of `width` columns used.
fn log_caps(limits: &Limits, width: usize) -> [RowCap<'static>; 2] {
    let fits = usize::try_from(limits.max_model_bytes / row_bytes(width)).unwrap_or(usize::MAX);
    [
        RowCap {
            max: limits.max_samples_per_demo,
            message: Limits::exceeded(
                "rows in an observation log",
                limits.max_samples_per_demo,
                "max_samples_per_demo",
            ),
            reached: None,
        },
        RowCap {
            max: fits,
            message: format!(
                "more than {fits} rows of {width} readings: more than the limit \
                 max_model_bytes = {} bytes kept",
                limits.max_model_bytes
            ),
            reached: None,
        },
    ]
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
            format!("{}: cannot write: {e}", quoted_path(path)),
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
        let error =
            read_rows(reader, "run.csv", &["a", "v"], false, &limits, &[], |_| {}).unwrap_err();
        assert_eq!(error.kind(), ErrorKind::Io, "{error}");
        assert!(error.message().contains("run.csv: cannot read"), "{error}");
    }
}

//! CSV files: demonstrations (SPEC §9) and observation logs (one row per step).

use crate::demonstration::Demonstration;
use crate::error::{Error, ErrorKind, Result};
use crate::model::Model;
use std::path::Path;

/// A CSV file with a header, read whole; errors name the file and the row.
struct Table {
    origin: String,
    header: Vec<String>,
    /// (line number, fields)
    rows: Vec<(u64, csv::StringRecord)>,
}

impl Table {
    fn read(path: &Path) -> Result<Table> {
        let origin = path.display().to_string();
        let file = std::fs::File::open(path)
            .map_err(|e| Error::new(ErrorKind::Io, format!("{origin}: cannot read: {e}")))?;
        Self::from_reader(file, origin)
    }

    fn from_reader(reader: impl std::io::Read, origin: String) -> Result<Table> {
        let mut csv = csv::ReaderBuilder::new()
            .has_headers(true)
            .trim(csv::Trim::All)
            .from_reader(reader);
        let header = csv
            .headers()
            .map_err(|e| Error::parse(format!("{origin}: header: {e}")))?
            .iter()
            .map(str::to_string)
            .collect::<Vec<_>>();
        if header.iter().all(String::is_empty) {
            return Err(Error::parse(format!("{origin}: the header row is missing")));
        }
        let mut rows = Vec::new();
        for record in csv.records() {
            let record = record.map_err(|e| {
                let line = e.position().map_or(0, |p| p.line());
                Error::parse(match e.kind() {
                    csv::ErrorKind::UnequalLengths {
                        expected_len, len, ..
                    } => format!(
                        "{origin}: line {line}: {len} fields, the header has {expected_len}"
                    ),
                    _ => format!("{origin}: line {line}: {e}"),
                })
            })?;
            let line = record.position().map_or(0, |p| p.line());
            rows.push((line, record));
        }
        Ok(Table {
            origin,
            header,
            rows,
        })
    }

    /// Column index of every name, or an error naming the first missing one.
    fn columns(&self, names: &[&str]) -> Result<Vec<usize>> {
        names
            .iter()
            .map(|name| {
                self.header.iter().position(|h| h == name).ok_or_else(|| {
                    Error::parse(format!(
                        "{}: no column '{name}' in the header ({})",
                        self.origin,
                        self.header.join(", ")
                    ))
                })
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
        let name = &self.header[column];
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

/// Reads a demonstration CSV: columns matched to the model's channels by name, other
/// columns ignored, at least 2 rows.
pub fn read_demonstration(path: &Path, model: &Model) -> Result<Demonstration> {
    let table = Table::read(path)?;
    let sensor_columns = table.columns(&model.sensor_names())?;
    let motor_columns = table.columns(&model.motor_names())?;
    if table.rows.len() < 2 {
        return Err(Error::invalid(format!(
            "{}: a demonstration needs at least 2 samples, the file has {}",
            table.origin,
            table.rows.len()
        )));
    }
    let read = |columns: &[usize]| -> Result<Vec<Vec<f64>>> {
        table
            .rows
            .iter()
            .map(|(line, row)| {
                columns
                    .iter()
                    .map(|&c| Ok(table.number(*line, row, c, false)?.expect("not missing")))
                    .collect()
            })
            .collect()
    };
    let name = path.file_stem().map(|s| s.to_string_lossy().into_owned());
    Ok(Demonstration {
        name,
        sensors: read(&sensor_columns)?,
        motors: read(&motor_columns)?,
    })
}

/// Reads an observation log: a header naming the sensor channels, one row per step,
/// an empty field for a missing reading (returned as NaN).
pub fn read_observations(path: &Path, model: &Model) -> Result<Vec<Vec<f64>>> {
    let table = Table::read(path)?;
    let columns = table.columns(&model.sensor_names())?;
    table
        .rows
        .iter()
        .map(|(line, row)| {
            columns
                .iter()
                .map(|&c| Ok(table.number(*line, row, c, true)?.unwrap_or(f64::NAN)))
                .collect()
        })
        .collect()
}

/// Writes a demonstration as CSV with the channel-name header (sensors, then motors).
pub fn write_demonstration(path: &Path, model: &Model, demo: &Demonstration) -> Result<()> {
    let io = |e: &dyn std::fmt::Display| {
        Error::new(
            ErrorKind::Io,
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

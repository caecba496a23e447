//! Demo-set files (SPEC §9): `channels`, `params`, `demos` (inline or `{"file": …}` CSV).

use crate::channel::Channel;
use crate::demonstration::Demonstration;
use crate::error::{Error, ErrorKind, Result};
use crate::model::Model;
use crate::params::Params;
use serde::Deserialize;
use serde_json::{json, Map, Value};
use std::path::{Path, PathBuf};

#[derive(Deserialize)]
struct DemoSetFile {
    channels: Vec<ChannelEntry>,
    #[serde(default)]
    params: Map<String, Value>,
    #[serde(default)]
    demos: Vec<DemoEntry>,
}

#[derive(Deserialize)]
struct ChannelEntry {
    name: String,
    kind: String,
    min: f64,
    max: f64,
    sigma: Option<f64>,
    weight: Option<f64>,
}

#[derive(Deserialize)]
#[serde(untagged)]
enum DemoEntry {
    File {
        file: String,
    },
    Inline {
        name: Option<String>,
        sensors: Vec<Vec<f64>>,
        motors: Vec<Vec<f64>>,
    },
}

/// Parses `text` as JSON of type `T`; errors give the field path, line and column.
pub(crate) fn parse_json<T: serde::de::DeserializeOwned>(text: &str, origin: &str) -> Result<T> {
    let mut de = serde_json::Deserializer::from_str(text);
    serde_path_to_error::deserialize(&mut de).map_err(|e| {
        let path = e.path().to_string();
        let inner = e.into_inner();
        let at = if path == "." || path.is_empty() {
            String::new()
        } else {
            format!(" (at {path})")
        };
        Error::parse(format!("{origin}: {inner}{at}"))
    })
}

/// Reads a demo-set file; `{"file": …}` entries resolve relative to its folder.
pub fn load_file(path: &Path) -> Result<Model> {
    let text = read_text(path)?;
    let dir = path.parent().unwrap_or(Path::new("."));
    load_str(&text, Some(path), dir)
}

pub(crate) fn read_text(path: &Path) -> Result<String> {
    std::fs::read_to_string(path).map_err(|e| {
        Error::new(
            ErrorKind::Io,
            format!("{}: cannot read: {e}", path.display()),
        )
    })
}

/// Parses a demo-set document. `origin` names it in errors; `dir` resolves CSV files.
pub fn load_str(text: &str, origin: Option<&Path>, dir: &Path) -> Result<Model> {
    let (model, mut problems) = load(text, origin, dir, true)?;
    match problems.pop() {
        Some(problem) => Err(problem),
        None => Ok(model),
    }
}

/// Reads a demo-set file, keeping every demonstration that loads and returning the
/// problems of the others (for `btr check`); channel and parameter errors stay fatal.
pub fn load_file_lenient(path: &Path) -> Result<(Model, Vec<Error>)> {
    let text = read_text(path)?;
    let dir = path.parent().unwrap_or(Path::new("."));
    load(&text, Some(path), dir, false)
}

fn load(
    text: &str,
    origin: Option<&Path>,
    dir: &Path,
    strict: bool,
) -> Result<(Model, Vec<Error>)> {
    let origin_name = origin.map_or("demo set".to_string(), |p| p.display().to_string());
    let file: DemoSetFile = parse_json(text, &origin_name)?;
    let here = |e: Error| e.context(&origin_name);
    let mut channels = Vec::with_capacity(file.channels.len());
    for (index, c) in file.channels.iter().enumerate() {
        let kind = match c.kind.as_str() {
            "sensor" => crate::ChannelKind::Sensor,
            "motor" => crate::ChannelKind::Motor,
            other => {
                return Err(here(Error::parse(format!(
                    "channels[{index}] ('{}'): unknown kind '{other}' (expected \"sensor\" or \"motor\")",
                    c.name
                ))))
            }
        };
        channels.push(Channel {
            name: c.name.clone(),
            kind,
            min: c.min,
            max: c.max,
            sigma: c.sigma,
            weight: c.weight.unwrap_or(1.0),
        });
    }
    let params = Params::from_json_object(&file.params).map_err(|e| here(e.context("params")))?;
    let mut model = Model::new(channels, params).map_err(here)?;
    let mut problems = Vec::new();
    for (index, entry) in file.demos.iter().enumerate() {
        let result = read_demo(&model, index, entry, dir).map_err(here);
        match result.and_then(|demo| model.add_demonstration(demo).map_err(here)) {
            Ok(()) => {}
            Err(problem) => {
                problems.push(problem);
                if strict {
                    break;
                }
            }
        }
    }
    Ok((model, problems))
}

/// One `demos[index]` entry, validated against the model's channels.
fn read_demo(model: &Model, index: usize, entry: &DemoEntry, dir: &Path) -> Result<Demonstration> {
    {
        let demo = match entry {
            DemoEntry::Inline {
                name,
                sensors,
                motors,
            } => Demonstration {
                name: name.clone(),
                sensors: sensors.clone(),
                motors: motors.clone(),
            },
            DemoEntry::File { file } => {
                let path: PathBuf = dir.join(file);
                crate::io::csv::read_demonstration(&path, model)
                    .map_err(|e| e.context(format!("demos[{index}]")))?
            }
        };
        let what = match (&entry, &demo.name) {
            (DemoEntry::File { file }, _) => format!("demos[{index}] ({file})"),
            (_, Some(name)) => format!("demos[{index}] ('{name}')"),
            _ => format!("demos[{index}]"),
        };
        let sensors = model.sensor_channels();
        let motors = model.motor_channels();
        demo.validate(&sensors, &motors)
            .map_err(|e| e.context(&what))?;
        Ok(demo)
    }
}

/// The model as a demo-set document with inline demonstrations.
pub fn to_json(model: &Model) -> Value {
    let demos: Vec<Value> = (0..model.demo_count())
        .map(|i| {
            let d = model.demonstration(i).expect("index in range");
            let mut entry = json!({"sensors": d.sensors, "motors": d.motors});
            if let Some(name) = d.name {
                entry["name"] = json!(name);
            }
            entry
        })
        .collect();
    json!({
        "channels": model.channels(),
        "params": model.params().to_json_object(),
        "demos": demos,
    })
}

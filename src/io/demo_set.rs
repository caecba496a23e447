//! Demo-set files (SPEC §9): `channels`, `params`, `demos` (inline or `{"file": …}` CSV).
//!
//! The document is streamed once under [`Limits`]: the channels, demonstrations,
//! samples, row widths and the bytes a model would hold are counted while it is parsed,
//! so an oversized document is refused before its values are stored, and a value that
//! is not kept (an unknown key's, a refused parameter's) is skipped without being built.
//! Each part is checked as soon as it is read: a strict load stops at the first
//! problem, a check ([`check_file`]) goes on and lists every one (at most
//! [`MAX_LISTED`] a part, then how many more). A demonstration is checked against the
//! channels and stored as soon as both are read, so that loading holds little more
//! than what the model keeps.

use crate::channel::Channel;
use crate::demonstration::{DemoStore, Demonstration, FlatDemo};
use crate::error::{quoted_path, Error, Result};
use crate::io::case::Expected;
use crate::io::document::{parse_file, refuse_non_object, run_seed, CaseRecords, DemoSetSeed};
pub use crate::io::document::{CHANNEL_KEYS, DEMO_KEYS, TOP_LEVEL_KEYS};
use crate::io::file::Folder;
pub use crate::io::load::MAX_LISTED;
use crate::io::load::{check_cells, Files, Kept, Load, Mode, Part};
use crate::limits::Limits;
use crate::params::Params;
use serde_json::{json, Value};
use std::path::Path;

/// A demo set as read from its document (SPEC §9): checked channels and parameters,
/// and demonstrations checked against the channels. The model is built from it
/// (`Model::from_demo_set`).
#[derive(Clone, Debug, PartialEq)]
pub struct DemoSet {
    /// Every channel, in file order.
    pub channels: Vec<Channel>,
    /// The parameters.
    pub params: Params,
    /// The demonstrations, in file order.
    pub demos: Vec<Demonstration>,
    /// The caps the demo set was read under, which its model's replays keep.
    pub limits: Limits,
}

// ------------------------------------------------------------------- public API

/// Reads a demo-set file with the default [`Limits`]; `{"file": …}` entries resolve
/// relative to its folder.
pub fn read_file(path: &Path) -> Result<DemoSet> {
    read_file_with_limits(path, &Limits::default())
}

/// Reads a demo-set file, refusing it (and its CSV files) beyond `limits`.
///
/// ```
/// use btr::{ErrorKind, Limits};
/// let dir = tempfile::tempdir()?;
/// let path = dir.path().join("demos.json");
/// std::fs::write(&path, r#"{"channels": [
///     {"name": "d", "kind": "sensor", "min": 0, "max": 1, "sigma": 0.1},
///     {"name": "v", "kind": "motor", "min": 0, "max": 1}],
///   "demos": [{"sensors": [[0], [1]], "motors": [[1], [0]]},
///             {"sensors": [[1], [0]], "motors": [[0], [1]]}]}"#)?;
/// let one_demo = Limits { max_demos: 1, ..Limits::default() };
/// let error = btr::io::demo_set::read_file_with_limits(&path, &one_demo).unwrap_err();
/// assert_eq!(error.kind(), ErrorKind::Parse);
/// assert!(error.message().contains("max_demos"));
/// # Ok::<(), Box<dyn std::error::Error>>(())
/// ```
pub fn read_file_with_limits(path: &Path, limits: &Limits) -> Result<DemoSet> {
    load(Source::File(path), limits, Mode::strict(false), false)?.into_demo_set()
}

/// What a case file holds: the demo set, its observations (NaN for `null`) and expected
/// records.
pub type CaseParts = (DemoSet, Option<Vec<Vec<f64>>>, Vec<Expected>);

/// A case file, read in one streaming pass under `limits`.
pub fn read_case_file(path: &Path, limits: &Limits) -> Result<CaseParts> {
    let mut loaded = load(Source::File(path), limits, Mode::strict(true), false)?;
    let (observations, expected) = loaded.take_records();
    Ok((loaded.into_demo_set()?, observations, expected))
}

/// Parses a demo-set document with the default [`Limits`]. `origin` names it in errors;
/// `dir` resolves CSV files.
pub fn read_str(text: &str, origin: Option<&Path>, dir: &Path) -> Result<DemoSet> {
    read_str_with_limits(text, origin, dir, &Limits::default())
}

/// Parses a demo-set document under `limits` (its CSV files too).
pub fn read_str_with_limits(
    text: &str,
    origin: Option<&Path>,
    dir: &Path,
    limits: &Limits,
) -> Result<DemoSet> {
    let source = Source::Text { text, origin, dir };
    load(source, limits, Mode::strict(false), false)?.into_demo_set()
}

/// A demo set read to the end (for `btr check`): every problem found, and the demo set
/// with every demonstration that loads, when the channels and parameters make a model.
#[derive(Debug)]
pub struct Checked {
    /// The demo set; `None` when the channels (or the parameters together) are invalid.
    pub demo_set: Option<DemoSet>,
    /// Every unknown key, invalid channel or parameter and refused demonstration, part
    /// by part: top level, channels, params, demos; past the first [`MAX_LISTED`] of a
    /// part, one entry saying how many more.
    pub problems: Vec<Error>,
    /// How many problems were found, those past the first [`MAX_LISTED`] of a part
    /// included: `problems.len()` when none was left out.
    pub found: usize,
}

/// Reads a demo-set file to the end, collecting every problem instead of stopping at
/// the first. Only a file that cannot be read, or is not JSON of the demo-set shape,
/// is an error.
pub fn check_file(path: &Path) -> Result<Checked> {
    let mut loaded = load(
        Source::File(path),
        &Limits::default(),
        Mode::checking(),
        false,
    )?;
    let problems = std::mem::take(&mut loaded.problems);
    let found = loaded.found;
    let demo_set = loaded
        .model_ok()
        .then(|| loaded.into_demo_set())
        .transpose()?;
    Ok(Checked {
        demo_set,
        problems,
        found,
    })
}

// ------------------------------------------------------------- the model's path

/// What a load gives the model: its channels, parameters and stored demonstrations.
pub(crate) struct ModelParts {
    pub channels: Vec<Channel>,
    pub params: Params,
    pub store: DemoStore,
    pub limits: Limits,
}

/// Where a document comes from.
pub(crate) enum Source<'a> {
    /// A file; `{"file": …}` entries resolve in its folder.
    File(&'a Path),
    /// A document in memory named `origin`; entries resolve in `dir`.
    Text {
        text: &'a str,
        origin: Option<&'a Path>,
        dir: &'a Path,
    },
}

/// A demo-set document loaded strictly for a model: its demonstrations stored as they
/// are read.
pub(crate) fn model_parts(source: Source, limits: &Limits) -> Result<ModelParts> {
    load(source, limits, Mode::strict(false), true)?.into_model_parts()
}

/// A case file's model, observations (NaN for `null`) and expected records.
pub(crate) type CaseModelParts = (ModelParts, Option<Vec<Vec<f64>>>, Vec<Expected>);

/// A case file loaded for a model, with its observations and expected records.
pub(crate) fn case_parts(path: &Path, limits: &Limits) -> Result<CaseModelParts> {
    let mut loaded = load(Source::File(path), limits, Mode::strict(true), true)?;
    let (observations, expected) = loaded.take_records();
    Ok((loaded.into_model_parts()?, observations, expected))
}

/// A demo-set file checked to the end for a model (`btr check`): the model's parts
/// when the channels and parameters make one, every problem (as [`Checked`] lists
/// them) and how many were found.
pub(crate) fn check_model_parts(
    path: &Path,
    limits: &Limits,
) -> Result<(Option<ModelParts>, Vec<Error>, usize)> {
    let mut loaded = load(Source::File(path), limits, Mode::checking(), true)?;
    let problems = std::mem::take(&mut loaded.problems);
    let found = loaded.found;
    let parts = loaded
        .model_ok()
        .then(|| loaded.into_model_parts())
        .transpose()?;
    Ok((parts, problems, found))
}

/// A load's outcome.
struct Loaded {
    channels: Option<Vec<Channel>>,
    params: Params,
    params_ok: bool,
    kept: Kept,
    problems: Vec<Error>,
    /// How many problems were found: those of `problems` but the "more" entries, and
    /// the ones these count.
    found: usize,
    limits: Limits,
    observations: Option<Vec<Vec<Option<f64>>>>,
    expected: Option<Vec<Expected>>,
}

impl Loaded {
    /// Whether the channels and parameters make a model.
    fn model_ok(&self) -> bool {
        self.channels.is_some() && self.params_ok
    }

    fn take_records(&mut self) -> (Option<Vec<Vec<f64>>>, Vec<Expected>) {
        let observations = self.observations.take().map(|rows| {
            rows.into_iter()
                .map(|o| o.into_iter().map(|v| v.unwrap_or(f64::NAN)).collect())
                .collect()
        });
        (observations, self.expected.take().unwrap_or_default())
    }

    /// The demo set (strict loads have no problem left; checks have a model).
    fn into_demo_set(self) -> Result<DemoSet> {
        if let Some(problem) = self.problems.into_iter().next() {
            return Err(problem);
        }
        let channels = self
            .channels
            .ok_or_else(|| Error::parse("the demo set makes no model"))?;
        let demos = match self.kept {
            Kept::Demos(list) => list.into_iter().map(FlatDemo::into_demonstration).collect(),
            Kept::Store { store, .. } => (0..store.demos.len())
                .map(|i| store.demonstration(i))
                .collect(),
            Kept::Dropped => Vec::new(),
        };
        Ok(DemoSet {
            channels,
            params: self.params,
            demos,
            limits: self.limits,
        })
    }

    fn into_model_parts(self) -> Result<ModelParts> {
        if let Some(problem) = self.problems.into_iter().next() {
            return Err(problem);
        }
        let channels = self
            .channels
            .ok_or_else(|| Error::parse("the demo set makes no model"))?;
        let store = match self.kept {
            Kept::Store { store, .. } => store,
            _ => unreachable!("a model's load stores its demonstrations"),
        };
        Ok(ModelParts {
            channels,
            params: self.params,
            store,
            limits: self.limits,
        })
    }
}

/// Loads a document: parses it (each part checked as it is read), then the checks that
/// need the whole of it.
fn load(source: Source, limits: &Limits, mode: Mode, store: bool) -> Result<Loaded> {
    let (origin, dir) = match &source {
        Source::File(path) => (quoted_path(path), folder(path)),
        Source::Text { origin, dir, .. } => {
            (origin.map_or("demo set".to_string(), quoted_path), *dir)
        }
    };
    let files = if limits.confine_files {
        Files::Confined(Folder::open(dir)?)
    } else {
        Files::In(dir)
    };
    let load = Load::new(*limits, mode, origin, files, store);
    let seed = DemoSetSeed { load: &load };
    let records = match source {
        Source::File(path) => {
            let file = match &load.files {
                Files::Confined(folder) => {
                    let name = path.file_name().unwrap_or(path.as_os_str());
                    folder.open_own(name, limits.max_file_bytes)?
                }
                Files::In(_) => limits.open(path)?,
            };
            parse_file(file, &load, seed)
        }
        Source::Text { text, .. } => {
            limits.check_text_size(&load.origin, text.len())?;
            let text = text.strip_prefix('\u{feff}').unwrap_or(text);
            refuse_non_object(text.as_bytes(), &load.origin)?;
            run_seed(&mut serde_json::Deserializer::from_str(text), &load, seed)
        }
    };
    finish(load, records?)
}

/// The checks that need the whole document, and the outcome.
fn finish(load: Load, records: CaseRecords) -> Result<Loaded> {
    if load.state.borrow().channels.is_none() && !load.stopped() {
        load.problem(Part::Top, || {
            Error::parse("top level: missing key 'channels'")
        });
    }
    if load.state.borrow().params.is_none() {
        load.state.borrow_mut().params = Some(Params::default());
    }
    let oversampling = load
        .state
        .borrow()
        .params
        .as_ref()
        .map_or(1, |p| p.oversampling);
    // The latent cells of the demonstrations kept, in order: the first one past the
    // cap is refused, with those after it.
    if !load.stopped() {
        let lengths = load.state.borrow().lengths.clone();
        let mut samples = 0;
        for (index, len) in lengths.iter().enumerate() {
            samples += len;
            if let Err(e) = check_cells(samples, oversampling, &load.limits) {
                load.problem(Part::Demos, || e.context(format!("demos[{index}]")));
                let mut state = load.state.borrow_mut();
                match &mut state.kept {
                    Kept::Demos(list) => list.truncate(index),
                    Kept::Store { store, .. } => store.truncate(index),
                    Kept::Dropped => {}
                }
                break;
            }
        }
    }
    let state = load.state.into_inner();
    let mut problems = Vec::new();
    let mut found = 0;
    for (part, listed) in state.parts.into_iter().enumerate() {
        found += listed.list.len() + listed.more;
        problems.extend(listed.list);
        if listed.more > 0 {
            let name = ["top level", "channels", "params", "demos"][part];
            problems.push(Error::parse(format!(
                "{}: {name}: {} more problems, not listed",
                load.origin, listed.more
            )));
        }
    }
    let channels = state.channels.filter(|c| c.valid).map(|c| c.channels);
    Ok(Loaded {
        channels,
        params: state.params.unwrap_or_default(),
        params_ok: state.params_ok,
        kept: state.kept,
        problems,
        found,
        limits: load.limits,
        observations: records.observations,
        expected: records.expected,
    })
}

/// The folder `{"file": …}` entries of the demo set at `path` resolve in.
fn folder(path: &Path) -> &Path {
    path.parent().unwrap_or(Path::new("."))
}

impl DemoSet {
    /// The demo set as a document with inline demonstrations (its limits are not part
    /// of the document).
    pub fn to_json(&self) -> Value {
        let demos: Vec<Value> = self
            .demos
            .iter()
            .map(|d| {
                let mut entry = json!({"sensors": d.sensors, "motors": d.motors});
                if let Some(name) = &d.name {
                    entry["name"] = json!(name);
                }
                entry
            })
            .collect();
        json!({
            "channels": self.channels,
            "params": self.params.to_json_object(),
            "demos": demos,
        })
    }
}

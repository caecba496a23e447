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

use crate::channel::{channel_problems, Channel, ChannelKind};
use crate::demonstration::{DemoStore, Demonstration, FlatDemo, Table};
use crate::error::{clip_quotes, excerpt, quoted, quoted_path, Error, ErrorKind, Result};
use crate::io::case::Expected;
use crate::io::csv::{read_flat_demo, row_bytes, Budget};
use crate::io::file::{DataFile, Folder};
use crate::limits::{JsonGuard, Limits};
use crate::params::{Given, Params, PARAMETER_NAMES};
use serde::de::{self, DeserializeSeed, IgnoredAny, MapAccess, SeqAccess, Visitor};
use serde_json::{json, Value};
use std::cell::RefCell;
use std::fmt;
use std::io::BufRead;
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

/// The keys of a demo-set document (SPEC §9): its own, and those of a case file.
pub const TOP_LEVEL_KEYS: [&str; 7] = [
    "channels",
    "params",
    "demos",
    "observations",
    "expected",
    "name",
    "description",
];

/// The keys of one channel (SPEC §2, §9).
pub const CHANNEL_KEYS: [&str; 6] = ["name", "kind", "min", "max", "sigma", "weight"];

/// The keys of one demonstration, inline or a file reference (SPEC §9).
pub const DEMO_KEYS: [&str; 4] = ["name", "sensors", "motors", "file"];

/// Most problems a check lists of one part of the document (top level, channels,
/// parameters, demonstrations); the others are counted.
pub const MAX_LISTED: usize = 100;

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
    /// by part: top level, channels, params, demos.
    pub problems: Vec<Error>,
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
    let demo_set = loaded
        .model_ok()
        .then(|| loaded.into_demo_set())
        .transpose()?;
    Ok(Checked { demo_set, problems })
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
/// when the channels and parameters make one, and every problem.
pub(crate) fn check_model_parts(path: &Path) -> Result<(Option<ModelParts>, Vec<Error>)> {
    let mut loaded = load(
        Source::File(path),
        &Limits::default(),
        Mode::checking(),
        true,
    )?;
    let problems = std::mem::take(&mut loaded.problems);
    let parts = loaded
        .model_ok()
        .then(|| loaded.into_model_parts())
        .transpose()?;
    Ok((parts, problems))
}

// ------------------------------------------------------------------- a load

/// A strict load (the first problem ends it) or a check (every problem).
#[derive(Clone, Copy)]
struct Mode {
    strict: bool,
    /// Read as a case file: `observations` and `expected` kept.
    case: bool,
}

impl Mode {
    fn strict(case: bool) -> Self {
        Mode { strict: true, case }
    }

    fn checking() -> Self {
        Mode {
            strict: false,
            case: false,
        }
    }
}

/// The parts of a document whose problems are listed in this order.
#[derive(Clone, Copy)]
enum Part {
    Top = 0,
    Channels = 1,
    Params = 2,
    Demos = 3,
}

/// The problems of one part: the first [`MAX_LISTED`], and how many more.
#[derive(Default)]
struct Listed {
    list: Vec<Error>,
    more: usize,
}

/// How `{"file": …}` entries are opened.
enum Files<'a> {
    /// Relative to this folder; absolute paths and links followed.
    In(&'a Path),
    /// Beneath this folder only ([`Folder`]).
    Confined(Folder),
}

/// What the demonstrations read so far have become.
enum Kept {
    /// Checked and kept as read (for a [`DemoSet`]).
    Demos(Vec<FlatDemo>),
    /// Checked and stored in the model's layout, with the channels' order.
    Store {
        store: DemoStore,
        sensors: Vec<Channel>,
        motors: Vec<Channel>,
    },
    /// Checked and dropped: the channels make no model.
    Dropped,
}

/// The channels as read: enough to check demonstrations against them.
struct ChannelsRead {
    /// Every entry's name and kind (`None`: missing, or a kind that is unknown).
    view: Vec<(Option<String>, Option<ChannelKind>)>,
    /// The channels, when they are all valid.
    valid: Option<Vec<Channel>>,
}

impl ChannelsRead {
    /// Names of the channels of `kind` (every entry has a name and a known kind).
    fn names(&self, kind: ChannelKind) -> Vec<&str> {
        self.view
            .iter()
            .filter(|(_, k)| *k == Some(kind))
            .filter_map(|(name, _)| name.as_deref())
            .collect()
    }

    /// Whether every entry has a name and a known kind.
    fn complete(&self) -> bool {
        self.view.iter().all(|(n, k)| n.is_some() && k.is_some())
    }
}

/// Everything a load has found so far.
struct State {
    parts: [Listed; 4],
    /// Strict, and a problem found: the parse is being stopped.
    stopped: bool,
    channels: Option<ChannelsRead>,
    params: Option<Params>,
    params_ok: bool,
    /// Demonstrations read before the channels were.
    pending: Vec<DemoEntry>,
    kept: Kept,
    /// Samples and bytes of the demonstrations so far.
    budget: Budget,
    sensor_rows: usize,
    motor_rows: usize,
    /// Bytes of a case file's observations and expected records.
    record_bytes: u64,
    /// Lengths of the demonstrations kept, in order.
    lengths: Vec<usize>,
}

/// One load of one document.
struct Load<'a> {
    limits: Limits,
    mode: Mode,
    origin: String,
    files: Files<'a>,
    store: bool,
    state: RefCell<State>,
}

/// The message that stops a strict parse at its first problem (replaced by the problem).
const STOP: &str = "stopped at the first problem";

impl<'a> Load<'a> {
    fn new(limits: Limits, mode: Mode, origin: String, files: Files<'a>, store: bool) -> Self {
        let state = State {
            parts: Default::default(),
            stopped: false,
            channels: None,
            params: None,
            params_ok: true,
            pending: Vec::new(),
            kept: Kept::Dropped,
            budget: Budget::default(),
            sensor_rows: 0,
            motor_rows: 0,
            record_bytes: 0,
            lengths: Vec::new(),
        };
        Load {
            limits,
            mode,
            origin,
            files,
            store,
            state: RefCell::new(state),
        }
    }

    /// A problem of `part`, made only if it is listed.
    fn problem(&self, part: Part, make: impl FnOnce() -> Error) {
        let mut state = self.state.borrow_mut();
        if state.stopped {
            return; // a strict load reports its first problem
        }
        let listed = &mut state.parts[part as usize];
        if listed.list.len() < MAX_LISTED {
            let error = make().context(&self.origin);
            listed.list.push(error);
        } else {
            listed.more += 1;
        }
        if self.mode.strict {
            state.stopped = true;
        }
    }

    /// `count` problems of `part` more, not listed.
    fn more(&self, part: Part, count: usize) {
        let mut state = self.state.borrow_mut();
        state.parts[part as usize].more += count;
    }

    /// Err (to end the parse) once a strict load has a problem.
    fn halt<E: de::Error>(&self) -> Result<(), E> {
        if self.state.borrow().stopped {
            Err(E::custom(STOP))
        } else {
            Ok(())
        }
    }

    fn stopped(&self) -> bool {
        self.state.borrow().stopped
    }

    /// An unknown key's problem, `at` naming where.
    fn unknown_key(&self, part: Part, at: &str, key: &str, known: &[&str]) {
        self.problem(part, || {
            Error::parse(format!("{at}: {}", crate::keys::unknown("key", key, known)))
        });
    }

    /// A channel entry is read: its unknown keys (already reported), then a kind that
    /// is unknown and the keys left out, which a misspelt key may explain.
    fn channel_done(&self, index: usize, entry: &ChannelEntry) {
        let at = entry.describe(index);
        match &entry.kind {
            Some(KindGiven::Known(_)) => {}
            Some(KindGiven::Unknown(text)) => self.problem(Part::Channels, || {
                Error::parse(format!(
                    "{at}: unknown kind '{text}' (expected \"sensor\" or \"motor\")"
                ))
            }),
            None => self.problem(Part::Channels, || {
                Error::parse(format!("{at}: missing key 'kind'"))
            }),
        }
        for (key, given) in [
            ("name", entry.name.is_some()),
            ("min", entry.min.is_some()),
            ("max", entry.max.is_some()),
        ] {
            if !given {
                self.problem(Part::Channels, || {
                    Error::parse(format!("{at}: missing key '{key}'"))
                });
            }
        }
    }

    /// The channels list is read: the rules across its entries, then the
    /// demonstrations that waited.
    fn channels_done(&self, entries: Vec<ChannelEntry>) {
        let mut view = Vec::with_capacity(entries.len());
        // The entries read whole (name, kind, range), with their index.
        let mut channels = Vec::with_capacity(entries.len());
        for (index, entry) in entries.into_iter().enumerate() {
            let kind = match &entry.kind {
                Some(KindGiven::Known(kind)) => Some(*kind),
                _ => None,
            };
            view.push((entry.name.clone(), kind));
            if let (Some(name), Some(min), Some(max)) = (entry.name, entry.min, entry.max) {
                let channel = Channel {
                    name,
                    kind: kind.unwrap_or(ChannelKind::Motor),
                    min,
                    max,
                    sigma: entry.sigma,
                    weight: entry.weight.unwrap_or(1.0),
                };
                channels.push((index, kind.is_some(), channel));
            }
        }
        let valid = if channels.len() == view.len() && channels.iter().all(|(_, known, _)| *known) {
            let channels: Vec<Channel> = channels.into_iter().map(|(_, _, c)| c).collect();
            let found = channel_problems(&channels);
            let valid = found.is_empty();
            for e in found {
                self.problem(Part::Channels, || e);
            }
            valid.then_some(channels)
        } else {
            // Some entry is not read whole: the rules that hold whatever it is. A
            // channel of unknown kind is held to the rules of every channel.
            for (index, known, channel) in &channels {
                let checked = if *known {
                    channel.validate()
                } else {
                    channel.validate_range()
                };
                if let Err(e) = checked {
                    self.problem(Part::Channels, || e.context(format!("channels[{index}]")));
                }
            }
            for (index, (name, _)) in view.iter().enumerate() {
                let Some(name) = name else { continue };
                if let Some(first) = view[..index]
                    .iter()
                    .position(|(n, _)| n.as_ref() == Some(name))
                {
                    self.problem(Part::Channels, || {
                        Error::invalid(format!(
                            "channels[{index}]: duplicate channel name '{}' (also channels[{first}])",
                            excerpt(name)
                        ))
                    });
                }
            }
            None
        };
        let names: usize = view
            .iter()
            .filter_map(|(n, _)| n.as_ref())
            .map(String::len)
            .sum();
        if let Err(message) = self.add_bytes(names as u64) {
            self.problem(Part::Channels, || {
                Error::parse(format!("channels: their names: {message}"))
            });
        }
        {
            let mut state = self.state.borrow_mut();
            state.kept = match (&valid, self.store) {
                (Some(channels), true) => {
                    let of = |kind| -> Vec<Channel> {
                        channels
                            .iter()
                            .filter(|c| c.kind == kind)
                            .cloned()
                            .collect()
                    };
                    let (sensors, motors) = (of(ChannelKind::Sensor), of(ChannelKind::Motor));
                    Kept::Store {
                        store: DemoStore::new(sensors.len(), motors.len()),
                        sensors,
                        motors,
                    }
                }
                (Some(_), false) => Kept::Demos(Vec::new()),
                (None, _) => Kept::Dropped,
            };
            state.channels = Some(ChannelsRead { view, valid });
        }
        let pending = std::mem::take(&mut self.state.borrow_mut().pending);
        for entry in pending {
            if self.stopped() {
                break;
            }
            self.take_demo(entry);
        }
    }

    /// The parameters are read (those refused left at their defaults): the checks
    /// across them, which decide whether they make a model.
    fn params_done(&self, params: Params) {
        let mut ok = true;
        // Before the time window is made: it is as long as `oversampling`.
        if let Err(e) = check_cells(2, params.oversampling, &self.limits) {
            ok = false;
            self.problem(Part::Params, || {
                e.context("params: parameter 'oversampling'")
            });
        } else if let Err(e) = params.check() {
            ok = false;
            self.problem(Part::Params, || e);
        }
        let mut state = self.state.borrow_mut();
        state.params = Some(params);
        state.params_ok = ok;
    }

    /// A demonstration entry is read: its unknown keys, then it is checked and kept,
    /// or waits for the channels.
    fn demo_done(&self, entry: DemoEntry) {
        let at = entry.describe();
        for message in &entry.unknown {
            self.problem(Part::Demos, || Error::parse(format!("{at}: {message}")));
        }
        self.more(Part::Demos, entry.unknown_more);
        if self.stopped() {
            return;
        }
        let mut state = self.state.borrow_mut();
        if state.channels.is_none() {
            state.pending.push(entry);
            return;
        }
        drop(state);
        self.take_demo(entry);
    }

    /// Checks one demonstration against the channels and keeps it if they make a model.
    fn take_demo(&self, entry: DemoEntry) {
        let at = entry.describe();
        let result = self.read_demo(entry);
        let demo = match result {
            Ok(Some(demo)) => demo,
            Ok(None) => return,
            Err(e) => {
                self.problem(Part::Demos, || e);
                return;
            }
        };
        let mut state = self.state.borrow_mut();
        let samples = demo.samples();
        let pushed = match &mut state.kept {
            Kept::Demos(list) => {
                list.push(demo);
                Ok(())
            }
            Kept::Store {
                store,
                sensors,
                motors,
            } => {
                let (s, m): (Vec<&Channel>, Vec<&Channel>) =
                    (sensors.iter().collect(), motors.iter().collect());
                store.push_flat(demo, &s, &m)
            }
            Kept::Dropped => return,
        };
        match pushed {
            Ok(()) => state.lengths.push(samples),
            Err(e) => {
                drop(state);
                self.problem(Part::Demos, || e.context(&at));
            }
        }
    }

    /// One demonstration entry checked against the channels read: `Some` when it
    /// passes.
    fn read_demo(&self, entry: DemoEntry) -> Result<Option<FlatDemo>> {
        let state = self.state.borrow();
        let channels = state.channels.as_ref().expect("the channels are read");
        let complete = channels.complete();
        let (sensors, motors): (Vec<String>, Vec<String>) = if complete {
            let own = |names: Vec<&str>| names.into_iter().map(str::to_string).collect();
            (
                own(channels.names(ChannelKind::Sensor)),
                own(channels.names(ChannelKind::Motor)),
            )
        } else {
            // Kinds unknown: the columns are looked for by name, all alike.
            let named = channels
                .view
                .iter()
                .filter_map(|(n, _)| n.clone())
                .collect();
            (named, Vec::new())
        };
        let count = |kind| channels.view.iter().filter(|(_, k)| *k == kind).count();
        let widths = Widths {
            channels: channels.view.len(),
            sensors: count(Some(ChannelKind::Sensor)),
            motors: count(Some(ChannelKind::Motor)),
        };
        let budget = Budget {
            samples: state.sensor_rows.max(state.motor_rows),
            bytes: state.budget.bytes,
        };
        drop(state);
        let index = entry.index;
        let at = entry.describe();
        let inline = matches!(entry.source, DemoSource::Inline { .. });
        let demo = match entry.source {
            DemoSource::Inline {
                name,
                sensors: rows_s,
                motors: rows_m,
            } => {
                let missing = |key: &str| Error::parse(format!("{at}: missing key '{key}'"));
                let demo = FlatDemo {
                    name,
                    sensors: rows_s.ok_or_else(|| missing("sensors"))?,
                    motors: rows_m.ok_or_else(|| missing("motors"))?,
                };
                let record = Limits::demo_bytes(0, 0, demo.name.as_ref().map_or(0, String::len));
                self.add_bytes(record)
                    .map_err(|message| Error::parse(format!("{at}: {message}")))?;
                demo
            }
            DemoSource::File { file, name } => {
                let here = |e: Error| e.context(format!("demos[{index}]"));
                let opened = match &self.files {
                    Files::In(dir) => self.limits.open(&dir.join(&file)),
                    Files::Confined(folder) => {
                        folder.open_beneath(&file, self.limits.max_file_bytes)
                    }
                };
                let name = name.or_else(|| {
                    Path::new(&file)
                        .file_stem()
                        .map(|s| s.to_string_lossy().into_owned())
                });
                let s: Vec<&str> = sensors.iter().map(String::as_str).collect();
                let m: Vec<&str> = motors.iter().map(String::as_str).collect();
                let demo =
                    read_flat_demo(opened.map_err(here)?, name, &s, &m, &self.limits, &budget)
                        .map_err(here)?;
                let mut state = self.state.borrow_mut();
                state.sensor_rows += demo.samples();
                state.motor_rows += demo.samples();
                let width = s.len() + m.len();
                let name_bytes = demo.name.as_ref().map_or(0, String::len);
                state.budget.bytes = state.budget.bytes.saturating_add(Limits::demo_bytes(
                    demo.samples(),
                    width,
                    name_bytes,
                ));
                demo
            }
        };
        if complete {
            demo.check(sensors.len(), motors.len())
                .map_err(|e| e.context(&at))?;
            Ok(Some(demo))
        } else {
            // A CSV file read by name only: every column was found.
            if inline {
                check_partly(&demo, &widths).map_err(|e| e.context(&at))?;
            }
            Ok(None)
        }
    }

    /// Counts `bytes` more that the model would hold; the message when they are past
    /// `max_model_bytes`.
    fn add_bytes(&self, bytes: u64) -> std::result::Result<(), String> {
        let mut state = self.state.borrow_mut();
        if let Some(message) = self.limits.model_bytes_exceeded(state.budget.bytes, bytes) {
            return Err(message);
        }
        state.budget.bytes += bytes;
        Ok(())
    }
}

/// How many values a sample has when some channel's kind is not known.
struct Widths {
    /// Channel entries.
    channels: usize,
    /// Of which sensors, and motors, known.
    sensors: usize,
    motors: usize,
}

/// What can be checked of an inline demonstration when some channel's kind is not
/// known: as many sensor rows as motor rows, L ≥ 2, rows of one width each, and as
/// many values a sample as channels, at least as many sensor (motor) values as known
/// sensors (motors).
fn check_partly(demo: &FlatDemo, widths: &Widths) -> Result<()> {
    let (s, m) = (&demo.sensors, &demo.motors);
    if s.rows != m.rows {
        return Err(Error::size(format!(
            "{} sensor rows but {} motor rows",
            s.rows, m.rows
        )));
    }
    if s.rows < 2 {
        return Err(Error::invalid(format!(
            "a demonstration needs at least 2 samples, this one has {}",
            s.rows
        )));
    }
    for (what, table) in [("sensor", s), ("motor", m)] {
        if let Some((t, width)) = table.odd {
            return Err(Error::size(format!(
                "sample {t}: {width} {what} values, but sample 0 has {}",
                table.width
            )));
        }
    }
    if s.width + m.width != widths.channels || s.width < widths.sensors || m.width < widths.motors {
        return Err(Error::size(format!(
            "{} sensor and {} motor values a sample, for {} channels ({} sensors and {} motors \
             known)",
            s.width, m.width, widths.channels, widths.sensors, widths.motors
        )));
    }
    Ok(())
}

/// Refuses `samples` × `oversampling` latent cells above `max_latent_cells`.
fn check_cells(samples: usize, oversampling: usize, limits: &Limits) -> Result<()> {
    let cells = samples.saturating_mul(oversampling);
    if cells > limits.max_latent_cells {
        return Err(Error::parse(format!(
            "{samples} samples × oversampling {oversampling} make {}",
            Limits::exceeded("latent cells", limits.max_latent_cells, "max_latent_cells")
        )));
    }
    Ok(())
}

/// A load's outcome.
struct Loaded {
    channels: Option<Vec<Channel>>,
    params: Params,
    params_ok: bool,
    kept: Kept,
    problems: Vec<Error>,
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
    for (part, listed) in state.parts.into_iter().enumerate() {
        problems.extend(listed.list);
        if listed.more > 0 {
            let name = ["top level", "channels", "params", "demos"][part];
            problems.push(Error::parse(format!(
                "{}: {name}: {} more problems, not listed",
                load.origin, listed.more
            )));
        }
    }
    let channels = state.channels.and_then(|c| c.valid);
    Ok(Loaded {
        channels,
        params: state.params.unwrap_or_default(),
        params_ok: state.params_ok,
        kept: state.kept,
        problems,
        limits: load.limits,
        observations: records.observations,
        expected: records.expected,
    })
}

/// The folder `{"file": …}` entries of the demo set at `path` resolve in.
fn folder(path: &Path) -> &Path {
    path.parent().unwrap_or(Path::new("."))
}

// ------------------------------------------------------------ JSON plumbing

/// Runs `seed` over the whole document in `de`; errors give the field path, line and
/// column, a read failure is Io, and input is quoted short. A strict load stopped at a
/// problem gives that problem.
fn run_seed<'de, R: serde_json::de::Read<'de>, S: DeserializeSeed<'de>>(
    de: &mut serde_json::Deserializer<R>,
    load: &Load,
    seed: S,
) -> Result<S::Value> {
    let mut track = serde_path_to_error::Track::new();
    let value = seed
        .deserialize(serde_path_to_error::Deserializer::new(&mut *de, &mut track))
        .and_then(|value| de.end().map(|()| value));
    value.map_err(|inner| {
        if load.stopped() {
            let mut state = load.state.borrow_mut();
            if let Some(problem) = state.parts.iter_mut().find_map(|p| p.list.pop()) {
                return problem;
            }
        }
        let origin = &load.origin;
        let path = track.path().to_string();
        let at = if path == "." || path.is_empty() {
            String::new()
        } else {
            format!(" (at {})", excerpt(&path))
        };
        if inner.is_io() {
            return Error::new(ErrorKind::Io, format!("{origin}: cannot read: {inner}"));
        }
        let mut message = inner.to_string();
        // A streaming parser has looked one byte ahead: an error at column 0 of a line is
        // at the end of the line before.
        let peeked = format!(" at line {} column 0", inner.line());
        if inner.line() > 1 && message.ends_with(&peeked) {
            message.truncate(message.len() - peeked.len());
            message += &format!(" at the end of line {}", inner.line() - 1);
        }
        Error::parse(format!("{origin}: {}{at}", clip_quotes(&message)))
    })
}

/// Parses `file` with `seed`, streaming: the document is never held whole, and the
/// reader stops at a string or number longer than `max_line_bytes` or nested deeper
/// than the JSON depth limit, so memory follows what is kept. A leading byte-order mark
/// is skipped; a file that does not start as a JSON object is refused saying what it
/// looks like.
fn parse_file<'a, S: DeserializeSeed<'a, Value = CaseRecords>>(
    file: DataFile,
    load: &Load,
    seed: S,
) -> Result<CaseRecords> {
    let mut guarded = JsonGuard::new(file, &load.limits);
    let result = {
        let mut reader = std::io::BufReader::with_capacity(64 << 10, &mut guarded);
        match start(&mut reader, &load.origin) {
            Ok(()) => run_seed(
                &mut serde_json::Deserializer::from_reader(reader),
                load,
                seed,
            ),
            Err(e) => Err(e),
        }
    };
    // A limit reached, or a file that is not what its size says, is the reason,
    // whatever the parser made of the cut-off input.
    if let Some(error) = guarded.limit_error(&load.origin, &load.limits) {
        return Err(error);
    }
    let file = guarded.get_mut();
    if result.is_err() {
        file.check_end();
    }
    match file.fault() {
        Some(fault) => Err(fault),
        None => result,
    }
}

/// Skips a UTF-8 byte-order mark at the start of `reader`, and the white space after,
/// and refuses a document that does not start as a JSON object.
fn start<R: BufRead>(reader: &mut R, origin: &str) -> Result<()> {
    let io = |e: std::io::Error| Error::new(ErrorKind::Io, format!("{origin}: cannot read: {e}"));
    let head = reader.fill_buf().map_err(io)?;
    if head.starts_with(b"\xef\xbb\xbf") {
        reader.consume(3);
    }
    let mut skipped = 0;
    loop {
        let head = reader.fill_buf().map_err(io)?;
        let blank = head.iter().take_while(|b| b" \t\r\n".contains(b)).count();
        if head.is_empty() || blank < head.len() {
            // White space up to the end reads as white space alone.
            let shown: &[u8] = if head.is_empty() && skipped > 0 {
                b" "
            } else {
                head
            };
            return refuse_non_object(shown, origin);
        }
        skipped += blank;
        reader.consume(blank);
    }
}

/// Refuses a document whose first bytes `head` are not the start of a JSON object,
/// saying what was expected and what the file looks like.
fn refuse_non_object(head: &[u8], origin: &str) -> Result<()> {
    let first = head.iter().position(|b| !b" \t\r\n".contains(b));
    let looks = match first.map(|at| (at, head[at])) {
        Some((_, b'{')) => return Ok(()),
        None if head.is_empty() => "the file is empty".to_string(),
        None => "the file holds only white space".to_string(),
        Some((at, _)) => describe_start(&head[at..]),
    };
    Err(Error::parse(format!(
        "{origin}: not a demo set: expected a JSON object ({{\"channels\": […], \"demos\": […]}}), \
         but {looks}"
    )))
}

/// What a file that is not a JSON object looks like, from its first bytes.
fn describe_start(head: &[u8]) -> String {
    let line = head
        .split(|&b| b == b'\n' || b == b'\r')
        .next()
        .unwrap_or(head);
    if head.starts_with(b"\xff\xfe") || head.starts_with(b"\xfe\xff") {
        return "the file is UTF-16 text (it starts with a UTF-16 byte-order mark): a demo set \
                is UTF-8 JSON"
            .to_string();
    }
    let text = match std::str::from_utf8(&line[..line.len().min(512)]) {
        Ok(text) => text,
        Err(e) if e.valid_up_to() > 0 && e.error_len().is_none() => {
            std::str::from_utf8(&line[..e.valid_up_to()]).unwrap_or("")
        }
        Err(_) => "",
    };
    if text.is_empty() || text.contains('\0') {
        let bytes: Vec<String> = head.iter().take(8).map(|b| format!("{b:02x}")).collect();
        return format!(
            "the file holds binary data (it starts with the bytes {})",
            bytes.join(" ")
        );
    }
    let kind = match head[0] {
        b'[' => "a JSON array",
        b'"' => "a JSON string",
        b'-' | b'0'..=b'9' if !text.contains(',') => "a number",
        _ if text.contains(',') || text.contains(';') || text.contains('\t') => {
            "CSV text (a demonstration or an observation log: a demonstration CSV is named \
             in a demo set as {\"file\": \"run.csv\"}, an observation log is given to \
             `btr replay` with --observations)"
        }
        _ => "text",
    };
    format!(
        "the file starts with '{}', which looks like {kind}",
        quoted(text)
    )
}

// ------------------------------------------------------------- the document

/// A case file's own keys, kept when the document is read as a case.
#[derive(Default)]
struct CaseRecords {
    observations: Option<Vec<Vec<Option<f64>>>>,
    expected: Option<Vec<Expected>>,
}

/// The whole document: an object with `channels`, `params` and `demos` (and, read as a
/// case, `observations` and `expected`).
struct DemoSetSeed<'a, 'b> {
    load: &'a Load<'b>,
}

impl<'de> DeserializeSeed<'de> for DemoSetSeed<'_, '_> {
    type Value = CaseRecords;
    fn deserialize<D: de::Deserializer<'de>>(self, d: D) -> Result<CaseRecords, D::Error> {
        d.deserialize_map(self)
    }
}

impl<'de> Visitor<'de> for DemoSetSeed<'_, '_> {
    type Value = CaseRecords;

    fn expecting(&self, f: &mut fmt::Formatter) -> fmt::Result {
        f.write_str("a demo-set object with \"channels\", \"params\" and \"demos\"")
    }

    fn visit_map<A: MapAccess<'de>>(self, mut map: A) -> Result<CaseRecords, A::Error> {
        let load = self.load;
        let limits = &load.limits;
        let mut records = CaseRecords::default();
        let mut seen = [false; 5];
        while let Some(key) = map.next_key::<String>()? {
            let known = ["channels", "params", "demos", "observations", "expected"];
            if let Some(i) = known.iter().position(|k| *k == key) {
                if seen[i] && (i < 3 || load.mode.case) {
                    return Err(de::Error::duplicate_field(known[i]));
                }
                seen[i] = true;
            }
            match key.as_str() {
                "channels" => map.next_value_seed(ChannelsSeed { load })?,
                "params" => map.next_value_seed(ParamsSeed { load })?,
                "demos" => map.next_value_seed(DemosSeed { load })?,
                // A case file's keys, kept when the document is read as a case.
                "observations" if load.mode.case => {
                    records.observations = Some(map.next_value_seed(ObservationsSeed { load })?);
                }
                "expected" if load.mode.case => {
                    records.expected = Some(map.next_value_seed(ExpectedListSeed {
                        load,
                        max: limits.max_samples_per_demo,
                    })?);
                }
                "observations" | "expected" | "name" | "description" => {
                    map.next_value::<IgnoredAny>()?;
                }
                _ => {
                    load.unknown_key(Part::Top, "top level", &key, &TOP_LEVEL_KEYS);
                    load.halt()?;
                    map.next_value::<IgnoredAny>()?;
                }
            }
            load.halt()?;
        }
        Ok(records)
    }
}

/// What a channel entry's `kind` is.
enum KindGiven {
    Known(ChannelKind),
    /// Neither "sensor" nor "motor": as messages quote it.
    Unknown(String),
}

/// One channel as written; a key left out is a problem reported after the unknown
/// keys, which may be the reason it is missing (`"knd"` for `"kind"`).
struct ChannelEntry {
    name: Option<String>,
    kind: Option<KindGiven>,
    min: Option<f64>,
    max: Option<f64>,
    sigma: Option<f64>,
    weight: Option<f64>,
}

impl ChannelEntry {
    /// How problems name the entry: `channels[1] ('side')`.
    fn describe(&self, index: usize) -> String {
        match &self.name {
            Some(name) => format!("channels[{index}] ('{}')", excerpt(name)),
            None => format!("channels[{index}]"),
        }
    }
}

/// `channels`: at most `max_channels` entries.
struct ChannelsSeed<'a, 'b> {
    load: &'a Load<'b>,
}

impl<'de> DeserializeSeed<'de> for ChannelsSeed<'_, '_> {
    type Value = ();
    fn deserialize<D: de::Deserializer<'de>>(self, d: D) -> Result<(), D::Error> {
        d.deserialize_seq(self)
    }
}

impl<'de> Visitor<'de> for ChannelsSeed<'_, '_> {
    type Value = ();

    fn expecting(&self, f: &mut fmt::Formatter) -> fmt::Result {
        f.write_str("a list of channels")
    }

    fn visit_seq<A: SeqAccess<'de>>(self, mut seq: A) -> Result<(), A::Error> {
        let load = self.load;
        let max = load.limits.max_channels;
        let mut entries = Vec::new();
        while let Some(entry) = seq.next_element_seed(ChannelSeed {
            load,
            index: entries.len(),
        })? {
            if entries.len() == max {
                return Err(de::Error::custom(Limits::exceeded(
                    "channels",
                    max,
                    "max_channels",
                )));
            }
            load.halt()?;
            entries.push(entry);
        }
        load.channels_done(entries);
        load.halt()
    }
}

/// One channel entry; its unknown keys are problems, reported with the entry's name
/// when the entry is read.
struct ChannelSeed<'a, 'b> {
    load: &'a Load<'b>,
    index: usize,
}

impl<'de> DeserializeSeed<'de> for ChannelSeed<'_, '_> {
    type Value = ChannelEntry;
    fn deserialize<D: de::Deserializer<'de>>(self, d: D) -> Result<ChannelEntry, D::Error> {
        d.deserialize_map(self)
    }
}

impl<'de> Visitor<'de> for ChannelSeed<'_, '_> {
    type Value = ChannelEntry;

    fn expecting(&self, f: &mut fmt::Formatter) -> fmt::Result {
        f.write_str(
            "a channel: {\"name\": …, \"kind\": \"sensor\" or \"motor\", \"min\": …, \"max\": …}",
        )
    }

    fn visit_map<A: MapAccess<'de>>(self, mut map: A) -> Result<ChannelEntry, A::Error> {
        let mut entry = ChannelEntry {
            name: None,
            kind: None,
            min: None,
            max: None,
            sigma: None,
            weight: None,
        };
        let mut seen = [false; 6];
        let mut unknown = Unknown::new(self.load);
        while let Some(key) = map.next_key::<String>()? {
            let Some(i) = CHANNEL_KEYS.iter().position(|k| *k == key) else {
                unknown.add(&key, &CHANNEL_KEYS);
                map.next_value::<IgnoredAny>()?;
                continue;
            };
            if seen[i] {
                return Err(de::Error::duplicate_field(CHANNEL_KEYS[i]));
            }
            seen[i] = true;
            match i {
                0 => entry.name = map.next_value()?,
                1 => {
                    entry.kind =
                        map.next_value::<Option<String>>()?
                            .map(|kind| match kind.as_str() {
                                "sensor" => KindGiven::Known(ChannelKind::Sensor),
                                "motor" => KindGiven::Known(ChannelKind::Motor),
                                other => KindGiven::Unknown(excerpt(other)),
                            })
                }
                2 => entry.min = map.next_value()?,
                3 => entry.max = map.next_value()?,
                4 => entry.sigma = map.next_value()?,
                _ => entry.weight = map.next_value()?,
            }
        }
        unknown.report(Part::Channels, &entry.describe(self.index));
        self.load.channel_done(self.index, &entry);
        Ok(entry)
    }
}

/// The unknown keys of one entry: their messages (at most [`MAX_LISTED`]), reported with
/// the entry's name once it is read.
struct Unknown<'a, 'b> {
    load: &'a Load<'b>,
    messages: Vec<String>,
    more: usize,
}

impl<'a, 'b> Unknown<'a, 'b> {
    fn new(load: &'a Load<'b>) -> Self {
        Unknown {
            load,
            messages: Vec::new(),
            more: 0,
        }
    }

    /// A strict load keeps only the first.
    fn add(&mut self, key: &str, known: &[&str]) {
        let room = if self.load.mode.strict { 1 } else { MAX_LISTED };
        if self.messages.len() < room {
            self.messages.push(crate::keys::unknown("key", key, known));
        } else {
            self.more += 1;
        }
    }

    fn any(&self) -> bool {
        !self.messages.is_empty()
    }

    fn report(self, part: Part, at: &str) {
        for message in self.messages {
            self.load
                .problem(part, || Error::parse(format!("{at}: {message}")));
        }
        self.load.more(part, self.more);
    }
}

/// `params`: SPEC §8 keys, each at most once; an unknown key or an invalid value is a
/// problem (the value is not kept), the valid ones are set.
struct ParamsSeed<'a, 'b> {
    load: &'a Load<'b>,
}

impl<'de> DeserializeSeed<'de> for ParamsSeed<'_, '_> {
    type Value = ();
    fn deserialize<D: de::Deserializer<'de>>(self, d: D) -> Result<(), D::Error> {
        d.deserialize_map(self)
    }
}

impl<'de> Visitor<'de> for ParamsSeed<'_, '_> {
    type Value = ();

    fn expecting(&self, f: &mut fmt::Formatter) -> fmt::Result {
        f.write_str("an object of parameters")
    }

    fn visit_map<A: MapAccess<'de>>(self, mut map: A) -> Result<(), A::Error> {
        let load = self.load;
        // Every rule of SPEC §8 concerns one parameter alone, so setting them one by one
        // onto the (valid) defaults finds each invalid one by name.
        let mut params = Params::default();
        let mut seen = [false; PARAMETER_NAMES.len()];
        while let Some(key) = map.next_key::<String>()? {
            match PARAMETER_NAMES.iter().position(|n| *n == key) {
                Some(i) => {
                    if seen[i] {
                        return Err(de::Error::duplicate_field(PARAMETER_NAMES[i]));
                    }
                    seen[i] = true;
                    let given = map.next_value_seed(GivenSeed)?;
                    if let Err(e) = params.set_given(PARAMETER_NAMES[i], &given) {
                        load.problem(Part::Params, || e.context("params"));
                    }
                }
                None => {
                    load.problem(Part::Params, || {
                        Error::parse(format!(
                            "params: {}",
                            crate::keys::unknown("parameter", &key, &PARAMETER_NAMES)
                        ))
                    });
                    load.halt()?;
                    map.next_value::<IgnoredAny>()?;
                }
            }
            load.halt()?;
        }
        load.params_done(params);
        load.halt()
    }
}

/// A parameter's value: numbers and strings kept, anything else rendered short (never
/// built whole).
struct GivenSeed;

impl<'de> DeserializeSeed<'de> for GivenSeed {
    type Value = Given;
    fn deserialize<D: de::Deserializer<'de>>(self, d: D) -> Result<Given, D::Error> {
        d.deserialize_any(self)
    }
}

impl<'de> Visitor<'de> for GivenSeed {
    type Value = Given;

    fn expecting(&self, f: &mut fmt::Formatter) -> fmt::Result {
        f.write_str("a parameter value")
    }

    fn visit_u64<E: de::Error>(self, v: u64) -> Result<Given, E> {
        Ok(Given::Integer(v))
    }

    fn visit_i64<E: de::Error>(self, v: i64) -> Result<Given, E> {
        Ok(match u64::try_from(v) {
            Ok(n) => Given::Integer(n),
            Err(_) => Given::Number(v as f64),
        })
    }

    fn visit_f64<E: de::Error>(self, v: f64) -> Result<Given, E> {
        Ok(Given::Number(v))
    }

    fn visit_str<E: de::Error>(self, v: &str) -> Result<Given, E> {
        Ok(Given::Text(v.to_string()))
    }

    fn visit_string<E: de::Error>(self, v: String) -> Result<Given, E> {
        Ok(Given::Text(v))
    }

    fn visit_bool<E: de::Error>(self, v: bool) -> Result<Given, E> {
        Ok(Given::Other(v.to_string()))
    }

    fn visit_unit<E: de::Error>(self) -> Result<Given, E> {
        Ok(Given::Other("null".to_string()))
    }

    fn visit_seq<A: SeqAccess<'de>>(self, seq: A) -> Result<Given, A::Error> {
        let mut sketch = Sketch::default();
        SketchSeed(&mut sketch).visit_seq(seq)?;
        Ok(Given::Other(sketch.finish()))
    }

    fn visit_map<A: MapAccess<'de>>(self, map: A) -> Result<Given, A::Error> {
        let mut sketch = Sketch::default();
        SketchSeed(&mut sketch).visit_map(map)?;
        Ok(Given::Other(sketch.finish()))
    }
}

/// The start of a JSON value as written, at most [`crate::error::EXCERPT_CHARS`]
/// characters; the rest is skipped, not built.
#[derive(Default)]
struct Sketch {
    out: String,
    full: bool,
}

impl Sketch {
    fn push(&mut self, text: &str) {
        for c in text.chars() {
            if self.out.chars().count() >= crate::error::EXCERPT_CHARS {
                self.full = true;
                return;
            }
            self.out.push(c);
        }
    }

    fn finish(mut self) -> String {
        if self.full {
            self.out.push('…');
        }
        self.out
    }
}

struct SketchSeed<'a>(&'a mut Sketch);

impl<'de> DeserializeSeed<'de> for SketchSeed<'_> {
    type Value = ();
    fn deserialize<D: de::Deserializer<'de>>(self, d: D) -> Result<(), D::Error> {
        if self.0.full {
            d.deserialize_ignored_any(IgnoredAny).map(|_| ())
        } else {
            d.deserialize_any(self)
        }
    }
}

impl<'de> Visitor<'de> for SketchSeed<'_> {
    type Value = ();

    fn expecting(&self, f: &mut fmt::Formatter) -> fmt::Result {
        f.write_str("a JSON value")
    }

    fn visit_bool<E: de::Error>(self, v: bool) -> Result<(), E> {
        self.0.push(if v { "true" } else { "false" });
        Ok(())
    }

    fn visit_u64<E: de::Error>(self, v: u64) -> Result<(), E> {
        self.0.push(&v.to_string());
        Ok(())
    }

    fn visit_i64<E: de::Error>(self, v: i64) -> Result<(), E> {
        self.0.push(&v.to_string());
        Ok(())
    }

    fn visit_f64<E: de::Error>(self, v: f64) -> Result<(), E> {
        self.0.push(&crate::format::shown(v));
        Ok(())
    }

    fn visit_str<E: de::Error>(self, v: &str) -> Result<(), E> {
        let start: String = v.chars().take(crate::error::EXCERPT_CHARS).collect();
        self.0.push(&Value::from(start).to_string());
        Ok(())
    }

    fn visit_unit<E: de::Error>(self) -> Result<(), E> {
        self.0.push("null");
        Ok(())
    }

    fn visit_seq<A: SeqAccess<'de>>(self, mut seq: A) -> Result<(), A::Error> {
        self.0.push("[");
        let mut first = true;
        loop {
            if !first && !self.0.full {
                self.0.push(", ");
            }
            if seq.next_element_seed(SketchSeed(self.0))?.is_none() {
                break;
            }
            first = false;
        }
        if !self.0.full {
            let out = self.0.out.trim_end_matches(", ").len();
            self.0.out.truncate(out);
        }
        self.0.push("]");
        Ok(())
    }

    fn visit_map<A: MapAccess<'de>>(self, mut map: A) -> Result<(), A::Error> {
        self.0.push("{");
        let mut first = true;
        while let Some(key) = map.next_key::<String>()? {
            if !first {
                self.0.push(", ");
            }
            first = false;
            let start: String = key.chars().take(crate::error::EXCERPT_CHARS).collect();
            self.0.push(&Value::from(start).to_string());
            self.0.push(": ");
            map.next_value_seed(SketchSeed(self.0))?;
        }
        self.0.push("}");
        Ok(())
    }
}

/// One demonstration entry as read.
struct DemoEntry {
    index: usize,
    source: DemoSource,
    /// Unknown keys' messages (at most [`MAX_LISTED`]), and how many more.
    unknown: Vec<String>,
    unknown_more: usize,
}

enum DemoSource {
    /// A CSV file; named by `name`, else by the file's stem.
    File { file: String, name: Option<String> },
    /// Rows given inline; one left out is a problem reported after the unknown keys.
    Inline {
        name: Option<String>,
        sensors: Option<Table>,
        motors: Option<Table>,
    },
}

impl DemoEntry {
    /// How errors name the entry: `demos[1] ('left')`, `demos[2] (run-3.csv)`.
    fn describe(&self) -> String {
        let index = self.index;
        match &self.source {
            DemoSource::Inline {
                name: Some(name), ..
            } => format!("demos[{index}] ('{}')", excerpt(name)),
            DemoSource::Inline { name: None, .. } => format!("demos[{index}]"),
            DemoSource::File { file, .. } => format!("demos[{index}] ({})", excerpt(file)),
        }
    }
}

/// `demos`: at most `max_demos` entries, each checked and kept as it is read.
struct DemosSeed<'a, 'b> {
    load: &'a Load<'b>,
}

impl<'de> DeserializeSeed<'de> for DemosSeed<'_, '_> {
    type Value = ();
    fn deserialize<D: de::Deserializer<'de>>(self, d: D) -> Result<(), D::Error> {
        d.deserialize_seq(self)
    }
}

impl<'de> Visitor<'de> for DemosSeed<'_, '_> {
    type Value = ();

    fn expecting(&self, f: &mut fmt::Formatter) -> fmt::Result {
        f.write_str("a list of demonstrations")
    }

    fn visit_seq<A: SeqAccess<'de>>(self, mut seq: A) -> Result<(), A::Error> {
        let load = self.load;
        let max = load.limits.max_demos;
        let mut count = 0;
        while let Some(entry) = seq.next_element_seed(DemoSeed { load, index: count })? {
            if count == max {
                return Err(de::Error::custom(Limits::exceeded(
                    "demonstrations",
                    max,
                    "max_demos",
                )));
            }
            count += 1;
            load.demo_done(entry);
            load.halt()?;
        }
        Ok(())
    }
}

/// One demonstration: `{"file": …}`, or `{"name": …, "sensors": […], "motors": […]}`.
struct DemoSeed<'a, 'b> {
    load: &'a Load<'b>,
    index: usize,
}

impl<'de> DeserializeSeed<'de> for DemoSeed<'_, '_> {
    type Value = DemoEntry;
    fn deserialize<D: de::Deserializer<'de>>(self, d: D) -> Result<DemoEntry, D::Error> {
        d.deserialize_map(self)
    }
}

impl<'de> Visitor<'de> for DemoSeed<'_, '_> {
    type Value = DemoEntry;

    fn expecting(&self, f: &mut fmt::Formatter) -> fmt::Result {
        f.write_str(
            "a demonstration: {\"file\": \"run.csv\"} or {\"sensors\": [[…]], \"motors\": [[…]]}",
        )
    }

    fn visit_map<A: MapAccess<'de>>(self, mut map: A) -> Result<DemoEntry, A::Error> {
        let load = self.load;
        let (mut file, mut name, mut sensors, mut motors) = (None, None, None, None);
        let mut seen = [false; 4];
        let mut unknown = Unknown::new(load);
        while let Some(key) = map.next_key::<String>()? {
            let Some(i) = DEMO_KEYS.iter().position(|k| *k == key) else {
                unknown.add(&key, &DEMO_KEYS);
                map.next_value::<IgnoredAny>()?;
                continue;
            };
            if seen[i] {
                return Err(de::Error::duplicate_field(DEMO_KEYS[i]));
            }
            seen[i] = true;
            // A strict load refuses the entry: its rows are skipped, not kept.
            let skip = load.mode.strict && unknown.any();
            match DEMO_KEYS[i] {
                "file" => file = Some(map.next_value::<String>()?),
                "name" => name = map.next_value::<Option<String>>()?,
                "sensors" | "motors" if skip => {
                    map.next_value::<IgnoredAny>()?;
                }
                "sensors" => {
                    sensors = Some(map.next_value_seed(RowsSeed::new(load, Rows::Sensor))?)
                }
                _ => motors = Some(map.next_value_seed(RowsSeed::new(load, Rows::Motor))?),
            }
        }
        if file.is_some() && (seen[1] || seen[2]) {
            return Err(de::Error::custom(
                "a demonstration is either {\"file\": …} or inline \"sensors\" and \"motors\", not both",
            ));
        }
        let source = match file {
            Some(file) => DemoSource::File { file, name },
            None => DemoSource::Inline {
                name,
                sensors,
                motors,
            },
        };
        Ok(DemoEntry {
            index: self.index,
            source,
            unknown: unknown.messages,
            unknown_more: unknown.more,
        })
    }
}

/// Which rows a [`RowsSeed`] reads.
#[derive(Clone, Copy)]
enum Rows {
    Sensor,
    Motor,
}

/// `sensors` or `motors` of one inline demonstration: rows counted against
/// `max_samples_per_demo`, `max_total_samples` and, 8 bytes a value, `max_model_bytes`;
/// each row at most `max_channels` values, appended to one table.
struct RowsSeed<'a, 'b> {
    load: &'a Load<'b>,
    rows: Rows,
}

impl<'a, 'b> RowsSeed<'a, 'b> {
    fn new(load: &'a Load<'b>, rows: Rows) -> Self {
        RowsSeed { load, rows }
    }
}

impl<'de> DeserializeSeed<'de> for RowsSeed<'_, '_> {
    type Value = Table;
    fn deserialize<D: de::Deserializer<'de>>(self, d: D) -> Result<Table, D::Error> {
        d.deserialize_seq(self)
    }
}

impl<'de> Visitor<'de> for RowsSeed<'_, '_> {
    type Value = Table;

    fn expecting(&self, f: &mut fmt::Formatter) -> fmt::Result {
        f.write_str("a list of rows, one list of numbers per sample")
    }

    fn visit_seq<A: SeqAccess<'de>>(self, mut seq: A) -> Result<Table, A::Error> {
        let load = self.load;
        let limits = &load.limits;
        let mut table = Table::default();
        loop {
            let before = table.values.len();
            let row = RowSeed {
                values: &mut table.values,
                max: limits.max_channels,
            };
            if seq.next_element_seed(row)?.is_none() {
                break;
            }
            let width = table.values.len() - before;
            if table.rows == limits.max_samples_per_demo {
                return Err(de::Error::custom(Limits::exceeded(
                    "samples in one demonstration",
                    limits.max_samples_per_demo,
                    "max_samples_per_demo",
                )));
            }
            let mut state = load.state.borrow_mut();
            let total = match self.rows {
                Rows::Sensor => &mut state.sensor_rows,
                Rows::Motor => &mut state.motor_rows,
            };
            if *total == limits.max_total_samples {
                return Err(de::Error::custom(Limits::exceeded(
                    "samples in all demonstrations",
                    limits.max_total_samples,
                    "max_total_samples",
                )));
            }
            *total += 1;
            let bytes = 8 * width as u64;
            if let Some(message) = limits.model_bytes_exceeded(state.budget.bytes, bytes) {
                return Err(de::Error::custom(message));
            }
            state.budget.bytes += bytes;
            table.end_row(width);
        }
        // Rows are many: no spare capacity left.
        table.values.shrink_to_fit();
        Ok(table)
    }
}

/// One row: its numbers appended to `values`, at most `max` of them.
struct RowSeed<'a> {
    values: &'a mut Vec<f64>,
    max: usize,
}

impl<'de> DeserializeSeed<'de> for RowSeed<'_> {
    type Value = ();
    fn deserialize<D: de::Deserializer<'de>>(self, d: D) -> Result<(), D::Error> {
        d.deserialize_seq(self)
    }
}

impl<'de> Visitor<'de> for RowSeed<'_> {
    type Value = ();

    fn expecting(&self, f: &mut fmt::Formatter) -> fmt::Result {
        f.write_str("a list of numbers")
    }

    fn visit_seq<A: SeqAccess<'de>>(self, mut seq: A) -> Result<(), A::Error> {
        let mut count = 0;
        while let Some(value) = seq.next_element::<f64>()? {
            if count == self.max {
                return Err(de::Error::custom(Limits::exceeded(
                    "values in a row",
                    self.max,
                    "max_channels",
                )));
            }
            count += 1;
            self.values.push(value);
        }
        Ok(())
    }
}

/// A case file's `observations`: at most `max_samples_per_demo` rows (steps) of at most
/// `max_channels` values, `null` for a missing reading, within `max_model_bytes`.
struct ObservationsSeed<'a, 'b> {
    load: &'a Load<'b>,
}

impl<'de> DeserializeSeed<'de> for ObservationsSeed<'_, '_> {
    type Value = Vec<Vec<Option<f64>>>;
    fn deserialize<D: de::Deserializer<'de>>(self, d: D) -> Result<Self::Value, D::Error> {
        d.deserialize_seq(self)
    }
}

impl<'de> Visitor<'de> for ObservationsSeed<'_, '_> {
    type Value = Vec<Vec<Option<f64>>>;

    fn expecting(&self, f: &mut fmt::Formatter) -> fmt::Result {
        f.write_str("a list of observations, one list of numbers (or null) per step")
    }

    fn visit_seq<A: SeqAccess<'de>>(self, mut seq: A) -> Result<Self::Value, A::Error> {
        let limits = &self.load.limits;
        let mut rows = Vec::new();
        let row =
            || Capped::<Option<f64>>::new(limits.max_channels, "values in a row", "max_channels");
        while let Some(values) = seq.next_element_seed(row())? {
            if rows.len() == limits.max_samples_per_demo {
                return Err(de::Error::custom(Limits::exceeded(
                    "observations",
                    limits.max_samples_per_demo,
                    "max_samples_per_demo",
                )));
            }
            self.load.count_record(row_bytes(values.len()))?;
            rows.push(values);
        }
        Ok(rows)
    }
}

impl Load<'_> {
    /// Counts `bytes` more of a case file's records against `max_model_bytes`.
    fn count_record<E: de::Error>(&self, bytes: u64) -> Result<(), E> {
        let mut state = self.state.borrow_mut();
        let total = state.record_bytes.saturating_add(bytes);
        if total > self.limits.max_model_bytes {
            return Err(E::custom(format!(
                "the case file's records would take more than the limit max_model_bytes = {} bytes",
                self.limits.max_model_bytes
            )));
        }
        state.record_bytes = total;
        Ok(())
    }
}

/// A case file's `expected`: at most `max` records.
struct ExpectedListSeed<'a, 'b> {
    load: &'a Load<'b>,
    max: usize,
}

impl<'de> DeserializeSeed<'de> for ExpectedListSeed<'_, '_> {
    type Value = Vec<Expected>;
    fn deserialize<D: de::Deserializer<'de>>(self, d: D) -> Result<Vec<Expected>, D::Error> {
        d.deserialize_seq(self)
    }
}

impl<'de> Visitor<'de> for ExpectedListSeed<'_, '_> {
    type Value = Vec<Expected>;

    fn expecting(&self, f: &mut fmt::Formatter) -> fmt::Result {
        f.write_str("a list of expected records")
    }

    fn visit_seq<A: SeqAccess<'de>>(self, mut seq: A) -> Result<Vec<Expected>, A::Error> {
        let limits = &self.load.limits;
        let mut out = Vec::new();
        while let Some(record) = seq.next_element_seed(ExpectedSeed { limits })? {
            if out.len() == self.max {
                return Err(de::Error::custom(Limits::exceeded(
                    "expected records",
                    self.max,
                    "max_samples_per_demo",
                )));
            }
            let values = record.p_trajectory.len() + record.command.len();
            self.load.count_record(Limits::demo_bytes(1, values, 0))?;
            out.push(record);
        }
        Ok(out)
    }
}

/// One expected record (SPEC §9, §12); its lists capped, other keys skipped.
struct ExpectedSeed<'a> {
    limits: &'a Limits,
}

impl<'de> DeserializeSeed<'de> for ExpectedSeed<'_> {
    type Value = Expected;
    fn deserialize<D: de::Deserializer<'de>>(self, d: D) -> Result<Expected, D::Error> {
        d.deserialize_map(self)
    }
}

impl<'de> Visitor<'de> for ExpectedSeed<'_> {
    type Value = Expected;

    fn expecting(&self, f: &mut fmt::Formatter) -> fmt::Result {
        f.write_str("an expected record")
    }

    fn visit_map<A: MapAccess<'de>>(self, mut map: A) -> Result<Expected, A::Error> {
        let limits = self.limits;
        let (mut p_trajectory, mut p_end, mut finished, mut command, mut p_last_cell) =
            (None, None, None, None, None);
        while let Some(key) = map.next_key::<String>()? {
            match key.as_str() {
                "p_trajectory" => {
                    p_trajectory = Some(map.next_value_seed(Capped::<f64>::new(
                        limits.max_demos,
                        "probabilities",
                        "max_demos",
                    ))?)
                }
                "p_end" => p_end = Some(map.next_value::<f64>()?),
                "finished" => finished = Some(map.next_value::<bool>()?),
                "command" => {
                    command = Some(map.next_value_seed(Capped::<f64>::new(
                        limits.max_channels,
                        "commands",
                        "max_channels",
                    ))?)
                }
                "p_last_cell" => p_last_cell = map.next_value::<Option<f64>>()?,
                _ => {
                    map.next_value::<IgnoredAny>()?;
                }
            }
        }
        Ok(Expected {
            p_trajectory: p_trajectory.ok_or_else(|| de::Error::missing_field("p_trajectory"))?,
            p_end: p_end.ok_or_else(|| de::Error::missing_field("p_end"))?,
            finished: finished.ok_or_else(|| de::Error::missing_field("finished"))?,
            command: command.ok_or_else(|| de::Error::missing_field("command"))?,
            p_last_cell,
        })
    }
}

/// A list of at most `max` values of `T`.
struct Capped<T> {
    max: usize,
    what: &'static str,
    cap: &'static str,
    item: std::marker::PhantomData<T>,
}

impl<T> Capped<T> {
    fn new(max: usize, what: &'static str, cap: &'static str) -> Self {
        Capped {
            max,
            what,
            cap,
            item: std::marker::PhantomData,
        }
    }
}

impl<'de, T: serde::Deserialize<'de>> DeserializeSeed<'de> for Capped<T> {
    type Value = Vec<T>;
    fn deserialize<D: de::Deserializer<'de>>(self, d: D) -> Result<Vec<T>, D::Error> {
        d.deserialize_seq(self)
    }
}

impl<'de, T: serde::Deserialize<'de>> Visitor<'de> for Capped<T> {
    type Value = Vec<T>;

    fn expecting(&self, f: &mut fmt::Formatter) -> fmt::Result {
        write!(f, "a list of {}", self.what)
    }

    fn visit_seq<A: SeqAccess<'de>>(self, mut seq: A) -> Result<Vec<T>, A::Error> {
        let mut out = Vec::new();
        while let Some(item) = seq.next_element::<T>()? {
            if out.len() == self.max {
                return Err(de::Error::custom(Limits::exceeded(
                    self.what, self.max, self.cap,
                )));
            }
            out.push(item);
        }
        // Rows are many and short: no spare capacity left in each.
        out.shrink_to_fit();
        Ok(out)
    }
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

#[cfg(test)]
mod tests {
    use super::*;
    use crate::io::FailsMidway;

    #[test]
    fn a_read_failure_mid_document_is_an_io_error() {
        let dir = Path::new(".");
        let reader = FailsMidway(br#"{"channels": [{"name": "a", "kind": "sen"#);
        let origin = "demos.json".to_string();
        let load = Load::new(
            Limits::default(),
            Mode::strict(false),
            origin,
            Files::In(dir),
            false,
        );
        let mut de = serde_json::Deserializer::from_reader(reader);
        let error = run_seed(&mut de, &load, DemoSetSeed { load: &load })
            .map(|_| ())
            .unwrap_err();
        assert_eq!(error.kind(), ErrorKind::Io, "{error}");
        assert!(
            error.message().contains("demos.json: cannot read"),
            "{error}"
        );
    }
}

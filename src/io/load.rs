//! One load of a demo-set document (SPEC §9): what it has found so far, part by part
//! (top level, channels, parameters, demonstrations), and what it keeps. The document
//! is read by [`crate::io::document`], which hands each entry here as soon as it is
//! read: a channel's own problems, then the rules across the channels, the parameters
//! and each demonstration, checked against the channels and kept (stored in the model's
//! layout for a model) as it comes. A strict load stops at its first problem; a check
//! lists every one, at most [`MAX_LISTED`] a part, then how many more.

use crate::channel::{channel_problems, Channel, ChannelKind};
use crate::demonstration::{DemoStore, FlatDemo, Range, Table};
use crate::error::{excerpt, Error, Result};
use crate::io::csv::{read_flat_demo, Budget};
use crate::io::file::Folder;
use crate::limits::Limits;
use crate::params::Params;
use serde::de;
use std::cell::RefCell;
use std::path::Path;

/// Most problems a check lists of one part of the document (top level, channels,
/// parameters, demonstrations); the others are counted.
pub const MAX_LISTED: usize = 100;

/// A strict load (the first problem ends it) or a check (every problem).
#[derive(Clone, Copy)]
pub(crate) struct Mode {
    pub(crate) strict: bool,
    /// Read as a case file: `observations` and `expected` kept.
    pub(crate) case: bool,
}

impl Mode {
    pub(crate) fn strict(case: bool) -> Self {
        Mode { strict: true, case }
    }

    pub(crate) fn checking() -> Self {
        Mode {
            strict: false,
            case: false,
        }
    }
}

/// The parts of a document whose problems are listed in this order.
#[derive(Clone, Copy)]
pub(crate) enum Part {
    Top = 0,
    Channels = 1,
    Params = 2,
    Demos = 3,
}

/// The problems of one part: the first [`MAX_LISTED`], and how many more.
#[derive(Default)]
pub(crate) struct Listed {
    pub(crate) list: Vec<Error>,
    pub(crate) more: usize,
}

/// How `{"file": …}` entries are opened.
pub(crate) enum Files<'a> {
    /// Relative to this folder; absolute paths and links followed.
    In(&'a Path),
    /// Beneath this folder only ([`Folder`]).
    Confined(Folder),
}

/// What the demonstrations read so far have become.
pub(crate) enum Kept {
    /// Checked and kept as read (for a [`DemoSet`](crate::io::demo_set::DemoSet)).
    Demos(Vec<FlatDemo>),
    /// Checked and stored in the model's layout, with the sensors' and the motors'
    /// clamping ranges (SPEC §2).
    Store {
        store: DemoStore,
        sensors: Vec<Range>,
        motors: Vec<Range>,
    },
    /// Checked and dropped: the channels make no model.
    Dropped,
}

/// The channels as read: enough to check demonstrations against them. Each name is
/// held once (names may be long, and there may be a thousand of them).
pub(crate) struct ChannelsRead {
    /// The entries read whole (name, range), with their kind (a motor's stands in
    /// where it is unknown).
    pub(crate) channels: Vec<Channel>,
    /// Whether each of `channels` has a known kind.
    pub(crate) known: Vec<bool>,
    /// Entries in `channels`, read whole or not.
    pub(crate) entries: usize,
    /// Whether `channels` are every entry, all valid.
    pub(crate) valid: bool,
}

impl ChannelsRead {
    /// Whether every entry is read whole with a known kind.
    pub(crate) fn complete(&self) -> bool {
        self.channels.len() == self.entries && self.known.iter().all(|k| *k)
    }

    /// Names of the channels of `kind`, in order.
    fn names(&self, kind: ChannelKind) -> Vec<&str> {
        self.channels
            .iter()
            .filter(|c| c.kind == kind)
            .map(|c| c.name.as_str())
            .collect()
    }

    /// The columns a CSV demonstration is read by: the sensors', the motors'; or, some
    /// kind unknown, every name, as a sensor's.
    fn columns(&self) -> (Vec<&str>, Vec<&str>) {
        if self.complete() {
            (
                self.names(ChannelKind::Sensor),
                self.names(ChannelKind::Motor),
            )
        } else {
            (
                self.channels.iter().map(|c| c.name.as_str()).collect(),
                Vec::new(),
            )
        }
    }

    /// How many values a sample has (for a partial check).
    fn widths(&self) -> Widths {
        let count = |kind| {
            self.channels
                .iter()
                .zip(&self.known)
                .filter(|(c, known)| **known && c.kind == kind)
                .count()
        };
        Widths {
            channels: self.entries,
            sensors: count(ChannelKind::Sensor),
            motors: count(ChannelKind::Motor),
        }
    }

    /// The clamping ranges of the channels of `kind`.
    fn ranges(&self, kind: ChannelKind) -> Vec<Range> {
        self.channels
            .iter()
            .filter(|c| c.kind == kind)
            .map(|c| (c.min, c.max))
            .collect()
    }
}

/// Everything a load has found so far.
pub(crate) struct State {
    pub(crate) parts: [Listed; 4],
    /// Strict, and a problem found: the parse is being stopped.
    pub(crate) stopped: bool,
    pub(crate) channels: Option<ChannelsRead>,
    pub(crate) params: Option<Params>,
    pub(crate) params_ok: bool,
    /// Demonstrations read before the channels were.
    pub(crate) pending: Vec<DemoEntry>,
    pub(crate) kept: Kept,
    /// Samples and bytes of the demonstrations so far.
    pub(crate) budget: Budget,
    pub(crate) sensor_rows: usize,
    pub(crate) motor_rows: usize,
    /// Bytes of a case file's observations and expected records.
    pub(crate) record_bytes: u64,
    /// Lengths of the demonstrations kept, in order.
    pub(crate) lengths: Vec<usize>,
}

/// One load of one document.
pub(crate) struct Load<'a> {
    pub(crate) limits: Limits,
    pub(crate) mode: Mode,
    pub(crate) origin: String,
    pub(crate) files: Files<'a>,
    pub(crate) store: bool,
    pub(crate) state: RefCell<State>,
}

/// The message that stops a strict parse at its first problem (replaced by the problem).
pub(crate) const STOP: &str = "stopped at the first problem";

impl<'a> Load<'a> {
    pub(crate) fn new(
        limits: Limits,
        mode: Mode,
        origin: String,
        files: Files<'a>,
        store: bool,
    ) -> Self {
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
    pub(crate) fn problem(&self, part: Part, make: impl FnOnce() -> Error) {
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
    pub(crate) fn more(&self, part: Part, count: usize) {
        let mut state = self.state.borrow_mut();
        state.parts[part as usize].more += count;
    }

    /// Err (to end the parse) once a strict load has a problem.
    pub(crate) fn halt<E: de::Error>(&self) -> Result<(), E> {
        if self.state.borrow().stopped {
            Err(E::custom(STOP))
        } else {
            Ok(())
        }
    }

    pub(crate) fn stopped(&self) -> bool {
        self.state.borrow().stopped
    }

    /// An unknown key's problem, `at` naming where.
    pub(crate) fn unknown_key(&self, part: Part, at: &str, key: &str, known: &[&str]) {
        self.problem(part, || {
            Error::parse(format!("{at}: {}", crate::keys::unknown("key", key, known)))
        });
    }

    /// A channel entry is read: its unknown keys (already reported), then a kind that
    /// is unknown and the keys left out, which a misspelt key may explain.
    pub(crate) fn channel_done(&self, index: usize, entry: &ChannelEntry) {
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
    pub(crate) fn channels_done(&self, entries: Vec<ChannelEntry>) {
        let count = entries.len();
        let mut read = ChannelsRead {
            channels: Vec::with_capacity(count),
            known: Vec::with_capacity(count),
            entries: count,
            valid: false,
        };
        // Where each channel read whole is among the entries.
        let mut positions = Vec::with_capacity(count);
        for (index, entry) in entries.into_iter().enumerate() {
            let kind = match &entry.kind {
                Some(KindGiven::Known(kind)) => Some(*kind),
                _ => None,
            };
            if let (Some(name), Some(min), Some(max)) = (entry.name, entry.min, entry.max) {
                read.channels.push(Channel {
                    name,
                    kind: kind.unwrap_or(ChannelKind::Motor),
                    min,
                    max,
                    sigma: entry.sigma,
                    weight: entry.weight.unwrap_or(1.0),
                    group: entry.group,
                });
                read.known.push(kind.is_some());
                positions.push(index);
            }
        }
        if read.complete() {
            let found = channel_problems(&read.channels);
            read.valid = found.is_empty();
            for e in found {
                self.problem(Part::Channels, || e);
            }
        } else {
            // Some entry is not read whole: the rules that hold whatever it is. A
            // channel of unknown kind is held to the rules of every channel.
            let mut first_of = std::collections::HashMap::new();
            for ((channel, known), &index) in read.channels.iter().zip(&read.known).zip(&positions)
            {
                let checked = if *known {
                    channel.validate()
                } else {
                    channel.validate_range()
                };
                if let Err(e) = checked {
                    self.problem(Part::Channels, || e.context(format!("channels[{index}]")));
                }
                match first_of.entry(channel.name.as_str()) {
                    std::collections::hash_map::Entry::Vacant(slot) => {
                        slot.insert(index);
                    }
                    std::collections::hash_map::Entry::Occupied(first) => {
                        let first = *first.get();
                        self.problem(Part::Channels, || {
                            Error::invalid(format!(
                                "channels[{index}]: duplicate channel name '{}' (also channels[{first}])",
                                excerpt(&channel.name)
                            ))
                        });
                    }
                }
            }
        }
        let names: usize = read.channels.iter().map(|c| c.name.len()).sum();
        if let Err(message) = self.add_bytes(names as u64) {
            self.problem(Part::Channels, || {
                Error::parse(format!("channels: their names: {message}"))
            });
        }
        {
            let mut state = self.state.borrow_mut();
            state.kept = match (read.valid, self.store) {
                (true, true) => {
                    let (sensors, motors) = (
                        read.ranges(ChannelKind::Sensor),
                        read.ranges(ChannelKind::Motor),
                    );
                    Kept::Store {
                        store: DemoStore::new(sensors.len(), motors.len()),
                        sensors,
                        motors,
                    }
                }
                (true, false) => Kept::Demos(Vec::new()),
                (false, _) => Kept::Dropped,
            };
            state.channels = Some(read);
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
    pub(crate) fn params_done(&self, params: Params) {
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
    pub(crate) fn demo_done(&self, entry: DemoEntry) {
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
    pub(crate) fn take_demo(&self, entry: DemoEntry) {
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
            } => store.push_flat(demo, sensors, motors),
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
    pub(crate) fn read_demo(&self, entry: DemoEntry) -> Result<Option<FlatDemo>> {
        let index = entry.index;
        let at = entry.describe();
        let inline = matches!(entry.source, DemoSource::Inline { .. });
        let demo = match entry.source {
            DemoSource::Inline {
                name,
                sensors,
                motors,
            } => {
                let missing = |key: &str| Error::parse(format!("{at}: missing key '{key}'"));
                let demo = FlatDemo {
                    name,
                    sensors: sensors.ok_or_else(|| missing("sensors"))?,
                    motors: motors.ok_or_else(|| missing("motors"))?,
                };
                let record = Limits::demo_bytes(0, 0, demo.name.as_ref().map_or(0, String::len));
                self.add_bytes(record)
                    .map_err(|message| Error::parse(format!("{at}: {message}")))?;
                demo
            }
            DemoSource::File { file, name } => {
                let here = |e: Error| e.context(format!("demos[{index}]"));
                if self.state.borrow().budget.reached.get() {
                    // A check goes on past a cap on all the demonstrations; reading the
                    // next files would only meet it again (a file named many times).
                    return Err(here(Error::parse(format!(
                        "{}: not read: the demonstrations before it already reach \
                         max_total_samples or max_model_bytes",
                        excerpt(&file)
                    ))));
                }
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
                let (demo, width) = {
                    // The columns borrowed from the channels while the file is read.
                    let state = self.state.borrow();
                    let channels = state.channels.as_ref().expect("the channels are read");
                    let (sensors, motors) = channels.columns();
                    let budget = Budget {
                        samples: state.sensor_rows.max(state.motor_rows),
                        bytes: state.budget.bytes,
                        ..Budget::default()
                    };
                    let demo = read_flat_demo(
                        opened.map_err(here)?,
                        name,
                        &sensors,
                        &motors,
                        &self.limits,
                        &budget,
                    )
                    .map_err(|e| {
                        state.budget.reached.set(budget.reached.get());
                        here(e)
                    })?;
                    (demo, sensors.len() + motors.len())
                };
                let mut state = self.state.borrow_mut();
                state.sensor_rows += demo.samples();
                state.motor_rows += demo.samples();
                let name_bytes = demo.name.as_ref().map_or(0, String::len);
                let bytes = Limits::demo_bytes(demo.samples(), width, name_bytes);
                state.budget.bytes = state.budget.bytes.saturating_add(bytes);
                demo
            }
        };
        let state = self.state.borrow();
        let channels = state.channels.as_ref().expect("the channels are read");
        if channels.complete() {
            let (sensors, motors) = channels.columns();
            demo.check(sensors.len(), motors.len())
                .map_err(|e| e.context(&at))?;
            Ok(Some(demo))
        } else {
            // A CSV file read by name only: every column was found.
            if inline {
                check_partly(&demo, &channels.widths()).map_err(|e| e.context(&at))?;
            }
            Ok(None)
        }
    }

    /// Counts `bytes` more that the model would hold; the message when they are past
    /// `max_model_bytes`.
    pub(crate) fn add_bytes(&self, bytes: u64) -> std::result::Result<(), String> {
        let mut state = self.state.borrow_mut();
        if let Some(message) = self.limits.model_bytes_exceeded(state.budget.bytes, bytes) {
            return Err(message);
        }
        state.budget.bytes += bytes;
        Ok(())
    }
}

/// How many values a sample has when some channel's kind is not known.
pub(crate) struct Widths {
    /// Channel entries.
    pub(crate) channels: usize,
    /// Of which sensors, and motors, known.
    pub(crate) sensors: usize,
    pub(crate) motors: usize,
}

/// What can be checked of an inline demonstration when some channel's kind is not
/// known: as many sensor rows as motor rows, L ≥ 2, rows of one width each, and as
/// many values a sample as channels, at least as many sensor (motor) values as known
/// sensors (motors).
pub(crate) fn check_partly(demo: &FlatDemo, widths: &Widths) -> Result<()> {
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
pub(crate) fn check_cells(samples: usize, oversampling: usize, limits: &Limits) -> Result<()> {
    let cells = samples.saturating_mul(oversampling);
    if cells > limits.max_latent_cells {
        return Err(Error::parse(format!(
            "{samples} samples × oversampling {oversampling} make {}",
            Limits::exceeded("latent cells", limits.max_latent_cells, "max_latent_cells")
        )));
    }
    Ok(())
}

/// What a channel entry's `kind` is.
pub(crate) enum KindGiven {
    Known(ChannelKind),
    /// Neither "sensor" nor "motor": as messages quote it.
    Unknown(String),
}

/// One channel as written; a key left out is a problem reported after the unknown
/// keys, which may be the reason it is missing (`"knd"` for `"kind"`).
pub(crate) struct ChannelEntry {
    pub(crate) name: Option<String>,
    pub(crate) kind: Option<KindGiven>,
    pub(crate) min: Option<f64>,
    pub(crate) max: Option<f64>,
    pub(crate) sigma: Option<f64>,
    pub(crate) weight: Option<f64>,
    pub(crate) group: Option<String>,
}

impl ChannelEntry {
    /// How problems name the entry: `channels[1] ('side')`.
    pub(crate) fn describe(&self, index: usize) -> String {
        match &self.name {
            Some(name) => format!("channels[{index}] ('{}')", excerpt(name)),
            None => format!("channels[{index}]"),
        }
    }
}

/// One demonstration entry as read.
pub(crate) struct DemoEntry {
    pub(crate) index: usize,
    pub(crate) source: DemoSource,
    /// Unknown keys' messages (at most [`MAX_LISTED`]), and how many more.
    pub(crate) unknown: Vec<String>,
    pub(crate) unknown_more: usize,
}

pub(crate) enum DemoSource {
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
    pub(crate) fn describe(&self) -> String {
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

/// The unknown keys of one entry: their messages (at most [`MAX_LISTED`]), reported with
/// the entry's name once it is read.
pub(crate) struct Unknown<'a, 'b> {
    pub(crate) load: &'a Load<'b>,
    pub(crate) messages: Vec<String>,
    pub(crate) more: usize,
}

impl<'a, 'b> Unknown<'a, 'b> {
    pub(crate) fn new(load: &'a Load<'b>) -> Self {
        Unknown {
            load,
            messages: Vec::new(),
            more: 0,
        }
    }

    /// A strict load keeps only the first.
    pub(crate) fn add(&mut self, key: &str, known: &[&str]) {
        let room = if self.load.mode.strict { 1 } else { MAX_LISTED };
        if self.messages.len() < room {
            self.messages.push(crate::keys::unknown("key", key, known));
        } else {
            self.more += 1;
        }
    }

    pub(crate) fn any(&self) -> bool {
        !self.messages.is_empty()
    }

    pub(crate) fn report(self, part: Part, at: &str) {
        for message in self.messages {
            self.load
                .problem(part, || Error::parse(format!("{at}: {message}")));
        }
        self.load.more(part, self.more);
    }
}

impl Load<'_> {
    /// Counts `bytes` more of a case file's records against `max_model_bytes`.
    pub(crate) fn count_record<E: de::Error>(&self, bytes: u64) -> Result<(), E> {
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

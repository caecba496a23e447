//! Demo-set files (SPEC §9): `channels`, `params`, `demos` (inline or `{"file": …}` CSV).
//!
//! The document is read under [`Limits`]: the file size is checked before reading, and
//! the channels, demonstrations, samples and row widths are counted while parsing, so an
//! oversized document is refused before its values are stored.

use crate::channel::{channel_problems, Channel, ChannelKind};
use crate::demonstration::Demonstration;
use crate::error::{clip_quotes, excerpt, Error, ErrorKind, Result};
use crate::io::case::Expected;
use crate::io::csv::read_demonstration_counted;
use crate::limits::{Guarded, Limits, Syntax};
use crate::params::Params;
use serde::de::{self, DeserializeSeed, IgnoredAny, MapAccess, SeqAccess, Visitor};
use serde::Deserialize;
use serde_json::{json, Map, Value};
use std::cell::Cell;
use std::collections::BTreeMap;
use std::fmt;
use std::marker::PhantomData;
use std::path::{Path, PathBuf};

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
pub const CHANNEL_KEYS: [&str; 7] = ["name", "kind", "min", "max", "sigma", "weight", "group"];

/// The keys of one demonstration, inline or a file reference (SPEC §9).
pub const DEMO_KEYS: [&str; 4] = ["name", "sensors", "motors", "file"];

struct DemoSetFile {
    channels: Option<Vec<ChannelEntry>>,
    params: Map<String, Value>,
    demos: Vec<DemoEntry>,
    /// Top-level keys not in [`TOP_LEVEL_KEYS`], in document order.
    unknown: Vec<String>,
    /// A case file's `observations` and `expected`, when read as a case.
    observations: Option<Vec<Vec<Option<f64>>>>,
    expected: Option<Vec<Expected>>,
}

/// One channel as written; a key left out is a problem reported after the unknown
/// keys, which may be the reason it is missing (`"knd"` for `"kind"`).
#[derive(Deserialize)]
struct ChannelEntry {
    name: Option<String>,
    kind: Option<String>,
    min: Option<f64>,
    max: Option<f64>,
    sigma: Option<f64>,
    weight: Option<f64>,
    group: Option<String>,
    /// Keys not in [`CHANNEL_KEYS`].
    #[serde(flatten)]
    unknown: BTreeMap<String, IgnoredAny>,
}

struct DemoEntry {
    source: DemoSource,
    /// Keys not in [`DEMO_KEYS`], in document order.
    unknown: Vec<String>,
}

enum DemoSource {
    /// A CSV file; named by `name`, else by the file's stem.
    File { file: String, name: Option<String> },
    /// Rows given inline; one left out is a problem reported after the unknown keys.
    Inline {
        name: Option<String>,
        sensors: Option<Vec<Vec<f64>>>,
        motors: Option<Vec<Vec<f64>>>,
    },
}

impl DemoEntry {
    /// How errors name the entry: `demos[1] ('left')`, `demos[2] (run-3.csv)`.
    fn describe(&self, index: usize) -> String {
        match &self.source {
            DemoSource::Inline {
                name: Some(name), ..
            } => format!("demos[{index}] ('{}')", excerpt(name)),
            DemoSource::Inline { name: None, .. } => format!("demos[{index}]"),
            DemoSource::File { file, .. } => format!("demos[{index}] ({})", excerpt(file)),
        }
    }
}

/// Samples counted so far in one demo set, against its limits.
struct Tally {
    limits: Limits,
    sensor_rows: Cell<usize>,
    motor_rows: Cell<usize>,
}

impl Tally {
    fn new(limits: &Limits) -> Self {
        Tally {
            limits: *limits,
            sensor_rows: Cell::new(0),
            motor_rows: Cell::new(0),
        }
    }
}

/// Runs `seed` over the whole document in `de`; errors give the field path, line and
/// column, a read failure is Io, and file content is quoted short.
fn run_seed<'de, R: serde_json::de::Read<'de>, S: DeserializeSeed<'de>>(
    de: &mut serde_json::Deserializer<R>,
    origin: &str,
    seed: S,
) -> Result<S::Value> {
    let mut track = serde_path_to_error::Track::new();
    let value = seed
        .deserialize(serde_path_to_error::Deserializer::new(&mut *de, &mut track))
        .and_then(|value| de.end().map(|()| value));
    value.map_err(|inner| {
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

/// Parses `text` as JSON with `seed`.
fn parse_json_seed<'de, S: DeserializeSeed<'de>>(
    text: &'de str,
    origin: &str,
    seed: S,
) -> Result<S::Value> {
    run_seed(&mut serde_json::Deserializer::from_str(text), origin, seed)
}

/// Parses the file at `path` as JSON with `seed`, streaming: the document is never held
/// whole, and the reader stops at `max_file_bytes` and at a string or number longer
/// than `max_line_bytes` (the parser's buffer), so memory follows what is kept.
fn parse_file_seed<'a, S: DeserializeSeed<'a>>(
    path: &Path,
    limits: &Limits,
    seed: S,
) -> Result<S::Value> {
    let origin = path.display().to_string();
    let mut guarded = Guarded::new(limits.open(path)?, Syntax::Json, limits);
    let result = {
        let reader = std::io::BufReader::new(&mut guarded);
        run_seed(
            &mut serde_json::Deserializer::from_reader(reader),
            &origin,
            seed,
        )
    };
    // A limit reached is the reason, whatever the parser made of the cut-off input.
    match guarded.limit_error(&origin, limits) {
        Some(error) => Err(error),
        None => result,
    }
}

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
    let tally = Tally::new(limits);
    let file = parse_file_seed(path, limits, DemoSetSeed::new(&tally, false))?;
    strict(build(file, &tally, Some(path), folder(path), true, limits)?)
}

/// The folder `{"file": …}` entries of the demo set at `path` resolve in.
fn folder(path: &Path) -> &Path {
    path.parent().unwrap_or(Path::new("."))
}

/// What a case file holds: the demo set, its observations (NaN for `null`) and expected
/// records.
pub type CaseParts = (DemoSet, Option<Vec<Vec<f64>>>, Vec<Expected>);

/// A case file, read in one streaming pass under `limits`.
pub fn read_case_file(path: &Path, limits: &Limits) -> Result<CaseParts> {
    let tally = Tally::new(limits);
    let mut file = parse_file_seed(path, limits, DemoSetSeed::new(&tally, true))?;
    let observations = file.observations.take();
    let expected = file.expected.take().unwrap_or_default();
    let demo_set = strict(build(file, &tally, Some(path), folder(path), true, limits)?)?;
    let observations = observations.map(|rows| {
        rows.into_iter()
            .map(|o| o.into_iter().map(|v| v.unwrap_or(f64::NAN)).collect())
            .collect()
    });
    Ok((demo_set, observations, expected))
}

/// The demo set of a strict reading, or its first problem.
fn strict(checked: Checked) -> Result<DemoSet> {
    match (checked.problems.into_iter().next(), checked.demo_set) {
        (Some(problem), _) => Err(problem),
        (None, Some(demo_set)) => Ok(demo_set),
        // Every path that leaves the model out records a problem first.
        (None, None) => Err(Error::parse("the demo set makes no model")),
    }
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
    strict(load(text, origin, dir, true, limits)?)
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
    let limits = Limits::default();
    let tally = Tally::new(&limits);
    let file = parse_file_seed(path, &limits, DemoSetSeed::new(&tally, false))?;
    build(file, &tally, Some(path), folder(path), false, &limits)
}

/// Problems found so far; in strict mode the first one ends the reading.
struct Problems {
    strict: bool,
    list: Vec<Error>,
}

impl Problems {
    fn stop(&self) -> bool {
        self.strict && !self.list.is_empty()
    }
}

fn load(
    text: &str,
    origin: Option<&Path>,
    dir: &Path,
    strict: bool,
    limits: &Limits,
) -> Result<Checked> {
    let origin_name = origin.map_or("demo set".to_string(), |p| p.display().to_string());
    limits.check_text_size(&origin_name, text.len())?;
    let tally = Tally::new(limits);
    let file = parse_json_seed(text, &origin_name, DemoSetSeed::new(&tally, false))?;
    build(file, &tally, origin, dir, strict, limits)
}

/// The demo set of a parsed document, with every problem found (all of them, or the first
/// when `strict`).
fn build(
    file: DemoSetFile,
    tally: &Tally,
    origin: Option<&Path>,
    dir: &Path,
    strict: bool,
    limits: &Limits,
) -> Result<Checked> {
    let origin_name = origin.map_or("demo set".to_string(), |p| p.display().to_string());
    let here = |e: Error| e.context(&origin_name);
    let unknown_key = |at: &str, key: &str, known: &[&str]| {
        here(Error::parse(format!(
            "{at}: {}",
            crate::keys::unknown("key", key, known)
        )))
    };
    let mut problems = Problems {
        strict,
        list: Vec::new(),
    };
    let done = |demo_set, problems: Problems| {
        Ok(Checked {
            demo_set,
            problems: problems.list,
        })
    };
    for key in &file.unknown {
        problems
            .list
            .push(unknown_key("top level", key, &TOP_LEVEL_KEYS));
    }
    if problems.stop() {
        return done(None, problems);
    }

    let mut channels_read = file.channels.is_some();
    if !channels_read {
        problems
            .list
            .push(here(Error::parse("top level: missing key 'channels'")));
    }
    let entries = file.channels.unwrap_or_default();
    let mut channels = Vec::with_capacity(entries.len());
    for (index, c) in entries.into_iter().enumerate() {
        let at = match &c.name {
            Some(name) => format!("channels[{index}] ('{}')", excerpt(name)),
            None => format!("channels[{index}]"),
        };
        for key in c.unknown.keys() {
            problems.list.push(unknown_key(&at, key, &CHANNEL_KEYS));
        }
        match read_channel(c) {
            Ok(channel) => channels.push(channel),
            Err(problem) => {
                problems.list.push(here(problem.context(&at)));
                channels_read = false;
            }
        }
    }
    // With a channel unread (its kind unknown, say), which channel is which is not
    // known: the rules across channels (unique names, a sensor and a motor) wait.
    let channels_valid = channels_read && {
        let found = channel_problems(&channels);
        let valid = found.is_empty();
        problems.list.extend(found.into_iter().map(here));
        valid
    };
    if problems.stop() {
        return done(None, problems);
    }

    let (params, found) = Params::from_json_object_all(&file.params);
    problems
        .list
        .extend(found.into_iter().map(|e| here(e.context("params"))));
    // Before the parameters are checked: their time window is as long as `oversampling`.
    let window_fits = check_cells(2, params.oversampling, limits)
        .map_err(|e| {
            problems
                .list
                .push(here(e.context("params: parameter 'oversampling'")))
        })
        .is_ok();
    if problems.stop() {
        return done(None, problems);
    }
    let mut demo_set = match (channels_valid && window_fits).then(|| params.check()) {
        Some(Ok(())) => Some(DemoSet {
            channels,
            params,
            demos: Vec::new(),
            // Its model's replays are made under the same caps.
            limits: *limits,
        }),
        Some(Err(problem)) => {
            problems.list.push(here(problem));
            None
        }
        None => None,
    };
    if problems.stop() {
        return done(None, problems);
    }

    let mut samples = 0;
    for (index, entry) in file.demos.into_iter().enumerate() {
        let at = entry.describe(index);
        for key in &entry.unknown {
            problems.list.push(unknown_key(&at, key, &DEMO_KEYS));
        }
        if problems.stop() {
            return done(None, problems);
        }
        let Some(demo_set) = demo_set.as_mut() else {
            continue;
        };
        let added =
            read_demo(&demo_set.channels, index, entry.source, dir, tally).and_then(|demo| {
                check_cells(
                    samples + demo.samples(),
                    demo_set.params.oversampling,
                    limits,
                )
                .map_err(|e| e.context(format!("demos[{index}]")))?;
                samples += demo.samples();
                demo_set.demos.push(demo);
                Ok(())
            });
        if let Err(problem) = added {
            problems.list.push(here(problem));
            if problems.stop() {
                return done(None, problems);
            }
        }
    }
    done(demo_set, problems)
}

/// A channel from its entry: every required key there, a known kind.
fn read_channel(c: ChannelEntry) -> Result<Channel> {
    let missing = |key: &str| Error::parse(format!("missing key '{key}'"));
    let kind = match c.kind.as_deref() {
        Some("sensor") => ChannelKind::Sensor,
        Some("motor") => ChannelKind::Motor,
        Some(other) => {
            return Err(Error::parse(format!(
                "unknown kind '{other}' (expected \"sensor\" or \"motor\")"
            )))
        }
        None => return Err(missing("kind")),
    };
    Ok(Channel {
        name: c.name.ok_or_else(|| missing("name"))?,
        kind,
        min: c.min.ok_or_else(|| missing("min"))?,
        max: c.max.ok_or_else(|| missing("max"))?,
        sigma: c.sigma,
        weight: c.weight.unwrap_or(1.0),
        group: c.group,
    })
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

/// One `demos[index]` entry, validated against the demo set's channels.
fn read_demo(
    channels: &[Channel],
    index: usize,
    source: DemoSource,
    dir: &Path,
    tally: &Tally,
) -> Result<Demonstration> {
    let (demo, what) = match source {
        DemoSource::Inline {
            name,
            sensors,
            motors,
        } => {
            let what = match &name {
                Some(name) => format!("demos[{index}] ('{}')", excerpt(name)),
                None => format!("demos[{index}]"),
            };
            let missing = |key: &str| Error::parse(format!("{what}: missing key '{key}'"));
            let sensors = sensors.ok_or_else(|| missing("sensors"))?;
            let motors = motors.ok_or_else(|| missing("motors"))?;
            (
                Demonstration {
                    name,
                    sensors,
                    motors,
                },
                what,
            )
        }
        DemoSource::File { file, name } => {
            let mut path: PathBuf = dir.join(&file);
            if tally.limits.confine_files {
                path = confined(dir, &path).map_err(|e| e.context(format!("demos[{index}]")))?;
            }
            let before = tally.sensor_rows.get().max(tally.motor_rows.get());
            let names = |kind| {
                channels
                    .iter()
                    .filter(|c| c.kind == kind)
                    .map(|c| c.name.as_str())
                    .collect::<Vec<_>>()
            };
            let (sensors, motors) = (names(ChannelKind::Sensor), names(ChannelKind::Motor));
            let mut demo =
                read_demonstration_counted(&path, &sensors, &motors, &tally.limits, before)
                    .map_err(|e| e.context(format!("demos[{index}]")))?;
            let rows = demo.samples();
            tally.sensor_rows.set(tally.sensor_rows.get() + rows);
            tally.motor_rows.set(tally.motor_rows.get() + rows);
            if name.is_some() {
                demo.name = name;
            }
            (demo, format!("demos[{index}] ({})", excerpt(&file)))
        }
    };
    demo.validate_for(channels).map_err(|e| e.context(&what))?;
    Ok(demo)
}

/// `path` resolved (symbolic links followed), if it lies inside `dir`; refused with an
/// Io error otherwise ([`Limits::confine_files`]). The resolved path is the one read, so
/// a link changed after the check is not followed.
fn confined(dir: &Path, path: &Path) -> Result<PathBuf> {
    let cannot = |p: &Path, e: std::io::Error| {
        Error::new(ErrorKind::Io, format!("{}: cannot read: {e}", p.display()))
    };
    let dir = if dir.as_os_str().is_empty() {
        Path::new(".")
    } else {
        dir
    };
    let root = dir.canonicalize().map_err(|e| cannot(dir, e))?;
    let target = path.canonicalize().map_err(|e| cannot(path, e))?;
    if !target.starts_with(&root) {
        return Err(Error::new(
            ErrorKind::Io,
            format!(
                "{}: refused: it is outside the demo set's folder {} (limit confine_files)",
                path.display(),
                dir.display()
            ),
        ));
    }
    Ok(target)
}

// ------------------------------------------------------------------ counted parsing

/// The whole document: an object with `channels`, `params` and `demos` (and, read as a
/// case, `observations` and `expected`).
struct DemoSetSeed<'a> {
    tally: &'a Tally,
    case: bool,
}

impl<'a> DemoSetSeed<'a> {
    fn new(tally: &'a Tally, case: bool) -> Self {
        DemoSetSeed { tally, case }
    }
}

impl<'de> DeserializeSeed<'de> for DemoSetSeed<'_> {
    type Value = DemoSetFile;
    fn deserialize<D: de::Deserializer<'de>>(self, d: D) -> Result<DemoSetFile, D::Error> {
        d.deserialize_map(self)
    }
}

impl<'de> Visitor<'de> for DemoSetSeed<'_> {
    type Value = DemoSetFile;

    fn expecting(&self, f: &mut fmt::Formatter) -> fmt::Result {
        f.write_str("a demo-set object with \"channels\", \"params\" and \"demos\"")
    }

    fn visit_map<A: MapAccess<'de>>(self, mut map: A) -> Result<DemoSetFile, A::Error> {
        let limits = &self.tally.limits;
        let (mut channels, mut params, mut demos) = (None, None, None);
        let (mut observations, mut expected) = (None, None);
        let mut unknown = Vec::new();
        while let Some(key) = map.next_key::<String>()? {
            match key.as_str() {
                "channels" => {
                    once(&channels, "channels")?;
                    channels = Some(map.next_value_seed(Capped::<ChannelEntry>::new(
                        limits.max_channels,
                        "channels",
                        "max_channels",
                    ))?);
                }
                "params" => {
                    once(&params, "params")?;
                    params = Some(map.next_value::<Map<String, Value>>()?);
                }
                "demos" => {
                    once(&demos, "demos")?;
                    demos = Some(map.next_value_seed(DemosSeed { tally: self.tally })?);
                }
                // A case file's keys, kept when the document is read as a case.
                "observations" if self.case => {
                    once(&observations, "observations")?;
                    observations = Some(map.next_value_seed(ObservationsSeed { limits })?);
                }
                "expected" if self.case => {
                    once(&expected, "expected")?;
                    expected = Some(map.next_value_seed(Capped::<Expected>::new(
                        limits.max_samples_per_demo,
                        "expected records",
                        "max_samples_per_demo",
                    ))?);
                }
                "observations" | "expected" | "name" | "description" => {
                    map.next_value::<IgnoredAny>()?;
                }
                _ => {
                    map.next_value::<IgnoredAny>()?;
                    unknown.push(key);
                }
            }
        }
        Ok(DemoSetFile {
            channels,
            params: params.unwrap_or_default(),
            demos: demos.unwrap_or_default(),
            unknown,
            observations,
            expected,
        })
    }
}

fn once<T, E: de::Error>(slot: &Option<T>, field: &'static str) -> Result<(), E> {
    match slot {
        Some(_) => Err(E::duplicate_field(field)),
        None => Ok(()),
    }
}

/// A list of at most `max` values of `T`.
struct Capped<T> {
    max: usize,
    what: &'static str,
    cap: &'static str,
    item: PhantomData<T>,
}

impl<T> Capped<T> {
    fn new(max: usize, what: &'static str, cap: &'static str) -> Self {
        Capped {
            max,
            what,
            cap,
            item: PhantomData,
        }
    }
}

impl<'de, T: Deserialize<'de>> DeserializeSeed<'de> for Capped<T> {
    type Value = Vec<T>;
    fn deserialize<D: de::Deserializer<'de>>(self, d: D) -> Result<Vec<T>, D::Error> {
        d.deserialize_seq(self)
    }
}

impl<'de, T: Deserialize<'de>> Visitor<'de> for Capped<T> {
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

/// `demos`: at most `max_demos` entries.
struct DemosSeed<'a> {
    tally: &'a Tally,
}

impl<'de> DeserializeSeed<'de> for DemosSeed<'_> {
    type Value = Vec<DemoEntry>;
    fn deserialize<D: de::Deserializer<'de>>(self, d: D) -> Result<Vec<DemoEntry>, D::Error> {
        d.deserialize_seq(self)
    }
}

impl<'de> Visitor<'de> for DemosSeed<'_> {
    type Value = Vec<DemoEntry>;

    fn expecting(&self, f: &mut fmt::Formatter) -> fmt::Result {
        f.write_str("a list of demonstrations")
    }

    fn visit_seq<A: SeqAccess<'de>>(self, mut seq: A) -> Result<Vec<DemoEntry>, A::Error> {
        let max = self.tally.limits.max_demos;
        let mut out = Vec::new();
        while let Some(entry) = seq.next_element_seed(DemoSeed { tally: self.tally })? {
            if out.len() == max {
                return Err(de::Error::custom(Limits::exceeded(
                    "demonstrations",
                    max,
                    "max_demos",
                )));
            }
            out.push(entry);
        }
        Ok(out)
    }
}

/// One demonstration: `{"file": …}`, or `{"name": …, "sensors": […], "motors": […]}`.
struct DemoSeed<'a> {
    tally: &'a Tally,
}

impl<'de> DeserializeSeed<'de> for DemoSeed<'_> {
    type Value = DemoEntry;
    fn deserialize<D: de::Deserializer<'de>>(self, d: D) -> Result<DemoEntry, D::Error> {
        d.deserialize_map(self)
    }
}

impl<'de> Visitor<'de> for DemoSeed<'_> {
    type Value = DemoEntry;

    fn expecting(&self, f: &mut fmt::Formatter) -> fmt::Result {
        f.write_str(
            "a demonstration: {\"file\": \"run.csv\"} or {\"sensors\": [[…]], \"motors\": [[…]]}",
        )
    }

    fn visit_map<A: MapAccess<'de>>(self, mut map: A) -> Result<DemoEntry, A::Error> {
        let (mut file, mut name, mut sensors, mut motors) = (None, None, None, None);
        let mut unknown = Vec::new();
        while let Some(key) = map.next_key::<String>()? {
            match key.as_str() {
                "file" => {
                    once(&file, "file")?;
                    file = Some(map.next_value::<String>()?);
                }
                "name" => {
                    once(&name, "name")?;
                    name = Some(map.next_value::<Option<String>>()?);
                }
                "sensors" => {
                    once(&sensors, "sensors")?;
                    sensors = Some(map.next_value_seed(RowsSeed {
                        tally: self.tally,
                        total: &self.tally.sensor_rows,
                    })?);
                }
                "motors" => {
                    once(&motors, "motors")?;
                    motors = Some(map.next_value_seed(RowsSeed {
                        tally: self.tally,
                        total: &self.tally.motor_rows,
                    })?);
                }
                _ => {
                    map.next_value::<IgnoredAny>()?;
                    unknown.push(key);
                }
            }
        }
        let name = name.flatten();
        let source = match file {
            Some(_) if sensors.is_some() || motors.is_some() => {
                return Err(de::Error::custom(
                    "a demonstration is either {\"file\": …} or inline \"sensors\" and \"motors\", not both",
                ))
            }
            Some(file) => DemoSource::File { file, name },
            None => DemoSource::Inline {
                name,
                sensors,
                motors,
            },
        };
        Ok(DemoEntry { source, unknown })
    }
}

/// `sensors` or `motors` of one inline demonstration: rows counted against
/// `max_samples_per_demo` and, with `total`, `max_total_samples`; each row at most
/// `max_channels` values.
struct RowsSeed<'a> {
    tally: &'a Tally,
    total: &'a Cell<usize>,
}

impl<'de> DeserializeSeed<'de> for RowsSeed<'_> {
    type Value = Vec<Vec<f64>>;
    fn deserialize<D: de::Deserializer<'de>>(self, d: D) -> Result<Vec<Vec<f64>>, D::Error> {
        d.deserialize_seq(self)
    }
}

impl<'de> Visitor<'de> for RowsSeed<'_> {
    type Value = Vec<Vec<f64>>;

    fn expecting(&self, f: &mut fmt::Formatter) -> fmt::Result {
        f.write_str("a list of rows, one list of numbers per sample")
    }

    fn visit_seq<A: SeqAccess<'de>>(self, mut seq: A) -> Result<Vec<Vec<f64>>, A::Error> {
        let limits = &self.tally.limits;
        let mut rows = Vec::new();
        let row = || Capped::<f64>::new(limits.max_channels, "values in a row", "max_channels");
        while let Some(values) = seq.next_element_seed(row())? {
            if rows.len() == limits.max_samples_per_demo {
                return Err(de::Error::custom(Limits::exceeded(
                    "samples in one demonstration",
                    limits.max_samples_per_demo,
                    "max_samples_per_demo",
                )));
            }
            if self.total.get() == limits.max_total_samples {
                return Err(de::Error::custom(Limits::exceeded(
                    "samples in all demonstrations",
                    limits.max_total_samples,
                    "max_total_samples",
                )));
            }
            self.total.set(self.total.get() + 1);
            rows.push(values);
        }
        Ok(rows)
    }
}

/// A case file's `observations`: at most `max_samples_per_demo` rows (steps) of at most
/// `max_channels` values, `null` for a missing reading.
struct ObservationsSeed<'a> {
    limits: &'a Limits,
}

impl<'de> DeserializeSeed<'de> for ObservationsSeed<'_> {
    type Value = Vec<Vec<Option<f64>>>;
    fn deserialize<D: de::Deserializer<'de>>(self, d: D) -> Result<Self::Value, D::Error> {
        d.deserialize_seq(self)
    }
}

impl<'de> Visitor<'de> for ObservationsSeed<'_> {
    type Value = Vec<Vec<Option<f64>>>;

    fn expecting(&self, f: &mut fmt::Formatter) -> fmt::Result {
        f.write_str("a list of observations, one list of numbers (or null) per step")
    }

    fn visit_seq<A: SeqAccess<'de>>(self, mut seq: A) -> Result<Self::Value, A::Error> {
        let limits = self.limits;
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
            rows.push(values);
        }
        Ok(rows)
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
        let limits = Limits::default();
        let tally = Tally::new(&limits);
        let reader = FailsMidway(br#"{"channels": [{"name": "a", "kind": "sen"#);
        let mut de = serde_json::Deserializer::from_reader(reader);
        let error = run_seed(&mut de, "demos.json", DemoSetSeed::new(&tally, false))
            .map(|_| ())
            .unwrap_err();
        assert_eq!(error.kind(), ErrorKind::Io, "{error}");
        assert!(
            error.message().contains("demos.json: cannot read"),
            "{error}"
        );
    }
}

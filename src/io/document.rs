//! The JSON of a demo-set document (SPEC §9), read in one streaming pass: each part
//! through a seed that counts it against the [`Limits`] as it comes, hands each entry to
//! the [`Load`] and skips what is not kept (an unknown key's value, a refused
//! parameter's) without building it. The reader refuses a document that does not start
//! as a JSON object, saying what it looks like, and skips a byte-order mark.

use crate::channel::ChannelKind;
use crate::demonstration::Table;
use crate::error::{clip_quotes, excerpt, quoted, Error, ErrorKind, Result};
use crate::io::case::Expected;
use crate::io::csv::row_bytes;
use crate::io::file::DataFile;
use crate::io::load::{ChannelEntry, DemoEntry, DemoSource, KindGiven, Load, Part, Unknown};
use crate::limits::{JsonGuard, Limits};
use crate::params::{Given, Params, PARAMETER_NAMES};
use serde::de::{self, DeserializeSeed, IgnoredAny, MapAccess, SeqAccess, Visitor};
use serde_json::Value;
use std::fmt;
use std::io::BufRead;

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

/// Runs `seed` over the whole document in `de`; errors give the field path, line and
/// column, a read failure is Io, and input is quoted short. A strict load stopped at a
/// problem gives that problem.
pub(crate) fn run_seed<'de, R: serde_json::de::Read<'de>, S: DeserializeSeed<'de>>(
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
pub(crate) fn parse_file<'a, S: DeserializeSeed<'a, Value = CaseRecords>>(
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
pub(crate) fn start<R: BufRead>(reader: &mut R, origin: &str) -> Result<()> {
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
pub(crate) fn refuse_non_object(head: &[u8], origin: &str) -> Result<()> {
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
pub(crate) fn describe_start(head: &[u8]) -> String {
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

/// A case file's own keys, kept when the document is read as a case.
#[derive(Default)]
pub(crate) struct CaseRecords {
    pub(crate) observations: Option<Vec<Vec<Option<f64>>>>,
    pub(crate) expected: Option<Vec<Expected>>,
}

/// The whole document: an object with `channels`, `params` and `demos` (and, read as a
/// case, `observations` and `expected`).
pub(crate) struct DemoSetSeed<'a, 'b> {
    pub(crate) load: &'a Load<'b>,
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

/// `channels`: at most `max_channels` entries.
pub(crate) struct ChannelsSeed<'a, 'b> {
    pub(crate) load: &'a Load<'b>,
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
pub(crate) struct ChannelSeed<'a, 'b> {
    pub(crate) load: &'a Load<'b>,
    pub(crate) index: usize,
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
            group: None,
        };
        let mut seen = [false; CHANNEL_KEYS.len()];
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
                5 => entry.weight = map.next_value()?,
                _ => entry.group = map.next_value()?,
            }
        }
        unknown.report(Part::Channels, &entry.describe(self.index));
        self.load.channel_done(self.index, &entry);
        Ok(entry)
    }
}

/// `params`: SPEC §8 keys, each at most once; an unknown key or an invalid value is a
/// problem (the value is not kept), the valid ones are set.
pub(crate) struct ParamsSeed<'a, 'b> {
    pub(crate) load: &'a Load<'b>,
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
pub(crate) struct GivenSeed;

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
        Ok(Given::Null)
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
pub(crate) struct Sketch {
    pub(crate) out: String,
    pub(crate) full: bool,
}

impl Sketch {
    pub(crate) fn push(&mut self, text: &str) {
        for c in text.chars() {
            if self.out.chars().count() >= crate::error::EXCERPT_CHARS {
                self.full = true;
                return;
            }
            self.out.push(c);
        }
    }

    pub(crate) fn finish(mut self) -> String {
        if self.full {
            self.out.push('…');
        }
        self.out
    }
}

pub(crate) struct SketchSeed<'a>(&'a mut Sketch);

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

/// `demos`: at most `max_demos` entries, each checked and kept as it is read.
pub(crate) struct DemosSeed<'a, 'b> {
    pub(crate) load: &'a Load<'b>,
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
        // An entry past `max_demos` is refused as it starts (DemoSeed), before any of
        // its values is read, as `Model::add_demo` checks the count first.
        while let Some(entry) = seq.next_element_seed(DemoSeed { load, index: count })? {
            debug_assert!(count < max);
            count += 1;
            load.demo_done(entry);
            load.halt()?;
        }
        Ok(())
    }
}

/// One demonstration: `{"file": …}`, or `{"name": …, "sensors": […], "motors": […]}`.
pub(crate) struct DemoSeed<'a, 'b> {
    pub(crate) load: &'a Load<'b>,
    pub(crate) index: usize,
}

impl<'de> DeserializeSeed<'de> for DemoSeed<'_, '_> {
    type Value = DemoEntry;
    fn deserialize<D: de::Deserializer<'de>>(self, d: D) -> Result<DemoEntry, D::Error> {
        let max = self.load.limits.max_demos;
        if self.index >= max {
            return Err(de::Error::custom(Limits::exceeded(
                "demonstrations",
                max,
                "max_demos",
            )));
        }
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
pub(crate) enum Rows {
    Sensor,
    Motor,
}

/// `sensors` or `motors` of one inline demonstration: rows counted against
/// `max_samples_per_demo`, `max_total_samples` and, 8 bytes a value, `max_model_bytes`;
/// each row at most `max_channels` values, appended to one table.
pub(crate) struct RowsSeed<'a, 'b> {
    pub(crate) load: &'a Load<'b>,
    pub(crate) rows: Rows,
}

impl<'a, 'b> RowsSeed<'a, 'b> {
    pub(crate) fn new(load: &'a Load<'b>, rows: Rows) -> Self {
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
pub(crate) struct RowSeed<'a> {
    pub(crate) values: &'a mut Vec<f64>,
    pub(crate) max: usize,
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
pub(crate) struct ObservationsSeed<'a, 'b> {
    pub(crate) load: &'a Load<'b>,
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

/// A case file's `expected`: at most `max` records.
pub(crate) struct ExpectedListSeed<'a, 'b> {
    pub(crate) load: &'a Load<'b>,
    pub(crate) max: usize,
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
pub(crate) struct ExpectedSeed<'a> {
    pub(crate) limits: &'a Limits,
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
pub(crate) struct Capped<T> {
    pub(crate) max: usize,
    pub(crate) what: &'static str,
    pub(crate) cap: &'static str,
    pub(crate) item: std::marker::PhantomData<T>,
}

impl<T> Capped<T> {
    pub(crate) fn new(max: usize, what: &'static str, cap: &'static str) -> Self {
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

#[cfg(test)]
mod tests {
    use super::*;
    use crate::io::load::{Files, Mode};
    use crate::io::FailsMidway;
    use std::path::Path;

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

//! Caps on what the file loaders accept (SPEC §9 files) and on what a model holds, so
//! that an oversized or hostile file is refused with a clear error instead of
//! exhausting memory.
//!
//! The caps are checked before the memory is allocated where that is possible: a
//! file's size before it is read (and the bytes while it is read), the length of lines
//! and tokens, the number of demonstrations, samples, channels and the bytes kept while
//! the document is parsed. Every refusal by a loader cap is an
//! [`ErrorKind::Parse`](crate::ErrorKind::Parse) error naming the file and the cap
//! (`max_file_bytes`, …): the file is what has to change, or the cap, through
//! [`load_file_with_limits`](crate::model::load_file_with_limits).
//!
//! The defaults leave room for 10,000 demonstrations of 1,000 samples with 8 sensors
//! and a few motors, inline in one JSON file or as CSV files, with a margin:
//!
//! | cap | default | what it counts |
//! |---|---|---|
//! | `max_file_bytes` | 4 GiB | bytes of one file (the demo set, each CSV, an observation log) |
//! | `max_demos` | 100,000 | entries of `demos` |
//! | `max_samples_per_demo` | 1,000,000 | rows of one demonstration (sensor rows and motor rows each) |
//! | `max_total_samples` | 20,000,000 | rows of all demonstrations together (sensor rows and motor rows each) |
//! | `max_channels` | 1,024 | entries of `channels`; values in one inline row; columns of a CSV file |
//! | `max_model_bytes` | 2 GiB | bytes a model holds ([`Limits::demo_bytes`]): 8 per recorded value, names, 128 per demonstration; also what one observation log or case file keeps |
//! | `max_latent_cells` | 100,000,000 | latent cells of a replay: all samples × `oversampling` (SPEC §3) |
//! | `max_step_work` | 2,000,000,000 | work of one step at worst, in nanoseconds of one core of the reference machine ([`StepCost`](crate::replay::StepCost)): every term, the sensors' values included |
//! | `max_line_bytes` | 1 MiB | one CSV record (a line, the header too); one JSON string or number |
//! | `confine_files` | off | read `{"file": …}` entries only beneath the demo set's folder |
//!
//! `max_model_bytes` bounds what a load keeps whatever the shape (2 × 10^7 samples of
//! 1,024 channels pass the other caps and would be 164 GB), a file named by many
//! entries counted once per entry. 2 GiB holds the 10,000 × 1,000 × 10 set (0.8 GB)
//! with room; loading keeps little more than the model (the values are stored as they
//! are parsed), so a load of a set at the cap, and a replay of it, fit in a fraction of
//! the 24 GiB of this project's machine kind. [`Model::add_demo`](crate::Model::add_demo)
//! holds a model to the same cap.
//!
//! `max_latent_cells` bounds what a replay of the demo set allocates (about 16 bytes
//! per cell), which the other caps do not when `oversampling` is large; it also refuses
//! an `oversampling` so large that even one demonstration of 2 samples would pass it.
//! `max_step_work` bounds the time of a step: its cost model
//! ([`Model::step_cost`](crate::Model::step_cost)) counts every term of a step with every
//! cell live — the sensors' recorded values (one erf and one factor each), the cells,
//! the prediction (cells × W), the command, the demonstrations, the fixed costs — and
//! what a step may have to do again, each weighed by its time on one core of the
//! reference machine. Its default, 2 s of work, lets the 10,000×1,000×8 set at the default
//! parameters through (about 1.35 s at worst, 0.65 s for a usual step with every cell
//! live) and refuses any set whose step could take longer than that on one core. A
//! model carries its limits ([`Model::limits`](crate::Model::limits), the defaults for
//! [`Model::new`](crate::Model::new)), and both are checked again each time a replay is
//! made, as parameters may have changed ([`Limits::check_replay`],
//! [`StepCost::check`](crate::replay::StepCost::check)): that refusal is
//! [`ErrorKind::InvalidArgument`](crate::ErrorKind::InvalidArgument).
//!
//! Only data files are read ([`Limits::open`], [`crate::io::file`]): FIFOs, devices,
//! sockets, files of the kernel's interface file systems (`/proc`, `/sys`, cgroups, …)
//! and any file whose reads do not give what its size says are refused with
//! [`ErrorKind::Io`](crate::ErrorKind::Io). Files are streamed, and `max_line_bytes`
//! bounds what a parser holds of one record or token, so that the memory of a load
//! follows what is kept, not the file. Observation logs (CSV, or a case file's
//! `observations`) have at most `max_samples_per_demo` rows. `{"file": …}` paths are
//! relative to the demo-set file's folder; absolute paths are followed unless
//! `confine_files` is on.
//!
//! ```
//! use btr::Limits;
//! let small = Limits { max_demos: 10, ..Limits::default() };
//! assert_eq!(small.max_samples_per_demo, Limits::default().max_samples_per_demo);
//! ```

use crate::error::{quoted_path, Error, Result};
use crate::io::file::DataFile;
use std::io::Read;
use std::path::Path;

/// Caps on loader input; [`Limits::default`] gives the documented defaults.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Limits {
    /// Largest file, in bytes (demo set, demo CSV, observation log).
    pub max_file_bytes: u64,
    /// Most demonstrations in one demo set.
    pub max_demos: usize,
    /// Most samples (rows) in one demonstration.
    pub max_samples_per_demo: usize,
    /// Most samples (rows) in all the demonstrations of a demo set together.
    pub max_total_samples: usize,
    /// Most channels in a demo set; also the most values in one inline row and the
    /// most columns in a CSV file.
    pub max_channels: usize,
    /// Most bytes a model holds ([`Limits::demo_bytes`] of all its demonstrations and
    /// its channel names), checked while a demo set is loaded and by
    /// [`Model::add_demo`](crate::Model::add_demo); also the most bytes one observation
    /// log or a case file's records keep.
    pub max_model_bytes: u64,
    /// Most latent cells (samples × oversampling, SPEC §3) of a replay of the demo set;
    /// checked by the loader and again by every replay made (after parameter changes).
    pub max_latent_cells: usize,
    /// Most work of one step in the worst case, in nanoseconds of one core of the
    /// reference machine: [`StepCost::work`](crate::replay::StepCost::work), every term of
    /// a step with every cell live (the sensors' values, the cells, the prediction's
    /// cells × W, …), checked when a replay is made.
    pub max_step_work: u64,
    /// Longest record of a CSV file (a line, or lines joined by a quoted line break;
    /// the header included) and longest string or number in a JSON document, in bytes.
    pub max_line_bytes: usize,
    /// Read `{"file": …}` demonstrations only beneath the folder of the demo-set file:
    /// a relative path through real folders (no symbolic link followed), never above
    /// the folder ([`crate::io::file`]).
    pub confine_files: bool,
}

impl Limits {
    /// No caps at all (every count up to the largest `usize`).
    pub fn unlimited() -> Limits {
        Limits {
            max_file_bytes: u64::MAX,
            max_demos: usize::MAX,
            max_samples_per_demo: usize::MAX,
            max_total_samples: usize::MAX,
            max_channels: usize::MAX,
            max_model_bytes: u64::MAX,
            max_latent_cells: usize::MAX,
            max_step_work: u64::MAX,
            max_line_bytes: usize::MAX,
            confine_files: false,
        }
    }

    /// Refuses a replay of `samples` samples in all, at `oversampling` cells per sample,
    /// beyond `max_latent_cells`. (`max_step_work` is checked against the cost of its
    /// step, [`StepCost::check`](crate::replay::StepCost::check).)
    pub fn check_replay(&self, samples: usize, oversampling: usize) -> Result<()> {
        let cells = samples.saturating_mul(oversampling);
        if cells > self.max_latent_cells {
            return Err(Error::invalid(format!(
                "a replay of {samples} samples × oversampling {oversampling} has {cells} latent \
                 cells, more than the limit max_latent_cells = {}",
                self.max_latent_cells
            )));
        }
        Ok(())
    }

    /// The error for a count above a cap: `what` is counted, `cap` names the field.
    pub(crate) fn exceeded(what: &str, limit: usize, cap: &str) -> String {
        format!("more than {limit} {what} (limit {cap} = {limit})")
    }

    /// Bytes a model holds for one demonstration of `samples` samples of `values`
    /// recorded values each (its sensors and motors), named by `name_bytes` bytes: 8
    /// bytes a value, the name, and [`DEMO_RECORD_BYTES`] for its record. The measure of
    /// `max_model_bytes` ([`Limits::check_model_bytes`]).
    pub fn demo_bytes(samples: usize, values: usize, name_bytes: usize) -> u64 {
        (samples as u64)
            .saturating_mul(values as u64)
            .saturating_mul(8)
            .saturating_add(name_bytes as u64)
            .saturating_add(DEMO_RECORD_BYTES)
    }

    /// Refuses `adding` bytes more to a model that holds `held` bytes
    /// ([`Limits::demo_bytes`]) beyond `max_model_bytes`, as
    /// [`ErrorKind::InvalidArgument`](crate::ErrorKind::InvalidArgument) (the loaders
    /// refuse the same as a parse error naming the file).
    pub fn check_model_bytes(&self, held: u64, adding: u64) -> Result<()> {
        match self.model_bytes_exceeded(held, adding) {
            Some(message) => Err(Error::invalid(message)),
            None => Ok(()),
        }
    }

    /// The message for `held + adding` bytes beyond `max_model_bytes`, if they are.
    pub(crate) fn model_bytes_exceeded(&self, held: u64, adding: u64) -> Option<String> {
        let total = held.saturating_add(adding);
        (total > self.max_model_bytes).then(|| {
            format!(
                "the model would hold {total} bytes ({held} before, {adding} more), more than \
                 the limit max_model_bytes = {}",
                self.max_model_bytes
            )
        })
    }

    /// Reads a whole file as UTF-8 text, refusing it when it is larger than
    /// `max_file_bytes` or not a data file (see [`Limits::open`]).
    pub fn read_text(&self, path: &Path) -> Result<String> {
        let bytes = self.read_bytes(path)?;
        String::from_utf8(bytes).map_err(|e| {
            Error::parse(format!(
                "{}: not UTF-8 text (invalid byte at offset {})",
                quoted_path(path),
                e.utf8_error().valid_up_to()
            ))
        })
    }

    /// Reads a whole file, refusing it when it is larger than `max_file_bytes` or not a
    /// data file.
    pub fn read_bytes(&self, path: &Path) -> Result<Vec<u8>> {
        let mut file = self.open(path)?;
        let mut bytes = Vec::new();
        if let Err(e) = file.read_to_end(&mut bytes) {
            return Err(file.fault().unwrap_or_else(|| {
                Error::new(
                    crate::ErrorKind::Io,
                    format!("{}: cannot read: {e}", file.origin()),
                )
            }));
        }
        Ok(bytes)
    }

    /// Opens a file for reading: a data file only ([`crate::io::file`]), of at most
    /// `max_file_bytes`.
    ///
    /// Anything else is refused with an [`ErrorKind::Io`](crate::ErrorKind::Io) error
    /// before a byte is read: a directory, a FIFO or `/dev/stdin` (whose `open` or read
    /// could wait forever for a writer), a character or block device (`/dev/zero` never
    /// ends), a socket, and the files of the kernel's interface file systems (`/proc`,
    /// `/sys`, cgroups, …). The kind is checked on the path, then the file is opened
    /// without blocking and checked again, so a file swapped in between is refused too.
    /// While it is read, a file that gives more bytes than its size, or fewer, fails
    /// (a pseudo file of any file system, or a file changed under the reader).
    pub fn open(&self, path: &Path) -> Result<DataFile> {
        DataFile::open(path, self.max_file_bytes)
    }

    /// Refuses `path` if its `size` (known before reading) is above `max_file_bytes`.
    pub fn check_file_size(&self, path: &Path, size: u64) -> Result<()> {
        if size > self.max_file_bytes {
            return Err(Error::parse(format!(
                "{}: the file is {size} bytes, larger than the limit max_file_bytes = {} bytes",
                quoted_path(path),
                self.max_file_bytes
            )));
        }
        Ok(())
    }

    /// Refuses a document of `len` bytes given as a string (not read from a file).
    pub(crate) fn check_text_size(&self, origin: &str, len: usize) -> Result<()> {
        if len as u64 > self.max_file_bytes {
            return Err(Error::parse(format!(
                "{origin}: the document is {len} bytes, more than the limit max_file_bytes = {}",
                self.max_file_bytes
            )));
        }
        Ok(())
    }
}

/// What [`Limits::demo_bytes`] counts for a demonstration's record besides its values
/// and name: the record (its length, where it starts, its name and its two blocks of
/// values) and the allocations' own headers.
pub const DEMO_RECORD_BYTES: u64 = 128;

impl Default for Limits {
    /// The defaults (see the module documentation).
    fn default() -> Self {
        Limits {
            max_file_bytes: 4 << 30,
            max_demos: 100_000,
            max_samples_per_demo: 1_000_000,
            max_total_samples: 20_000_000,
            max_channels: 1_024,
            max_model_bytes: 2 << 30,
            max_latent_cells: 100_000_000,
            max_step_work: 2_000_000_000,
            max_line_bytes: 1 << 20,
            confine_files: false,
        }
    }
}

/// Deepest nesting of arrays and objects in a JSON document: the limit of
/// `serde_json` for the values it builds, held for the values it skips as well.
pub const MAX_JSON_DEPTH: usize = 128;

/// Which limit a [`JsonGuard`] stopped at.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub(crate) enum Tripped {
    /// A string or number longer than `max_line_bytes`, on this 1-based line.
    Token(u64),
    /// Arrays and objects nested deeper than [`MAX_JSON_DEPTH`], on this line.
    Depth(u64),
}

/// A reader that follows the tokens of a JSON document as its bytes pass, and fails
/// with an I/O error at the first byte of a string or number longer than
/// `max_line_bytes`, or of an array or object nested deeper than [`MAX_JSON_DEPTH`]:
/// what a parser buffers (a string, a number, the stack of a skipped value) never
/// exceeds them. On a valid prefix of JSON, the only input a parser goes on reading,
/// the scanner's strings, escapes and brackets are the parser's. After a failure,
/// [`JsonGuard::tripped`] says which limit.
pub(crate) struct JsonGuard<R> {
    inner: R,
    max_run: usize,
    run: usize,
    line: u64,
    depth: usize,
    quoted: bool,
    escaped: bool,
    tripped: Option<Tripped>,
}

impl<R: Read> JsonGuard<R> {
    pub(crate) fn new(inner: R, limits: &Limits) -> Self {
        JsonGuard {
            inner,
            max_run: limits.max_line_bytes,
            run: 0,
            line: 1,
            depth: 0,
            quoted: false,
            escaped: false,
            tripped: None,
        }
    }

    pub(crate) fn get_mut(&mut self) -> &mut R {
        &mut self.inner
    }

    /// The error for a limit reached, naming `origin`.
    pub(crate) fn limit_error(&self, origin: &str, limits: &Limits) -> Option<Error> {
        self.tripped.map(|t| match t {
            Tripped::Token(line) => Error::parse(format!(
                "{origin}: line {line}: a string or number is longer than the limit \
                 max_line_bytes = {} bytes",
                limits.max_line_bytes
            )),
            Tripped::Depth(line) => Error::parse(format!(
                "{origin}: line {line}: arrays and objects nested more than {MAX_JSON_DEPTH} deep"
            )),
        })
    }

    /// Scans `bytes`; Err with the limit when one is passed.
    fn scan(&mut self, bytes: &[u8]) -> std::result::Result<(), Tripped> {
        for &b in bytes {
            if b == b'\n' {
                self.line += 1;
            }
            let counted = if self.quoted {
                if self.escaped {
                    self.escaped = false;
                } else if b == b'\\' {
                    self.escaped = true;
                } else if b == b'"' {
                    self.quoted = false;
                }
                self.quoted
            } else {
                match b {
                    b'"' => {
                        self.quoted = true;
                        self.run = 0;
                        false
                    }
                    b'[' | b'{' => {
                        self.depth += 1;
                        if self.depth > MAX_JSON_DEPTH {
                            return Err(Tripped::Depth(self.line));
                        }
                        false
                    }
                    b']' | b'}' => {
                        self.depth = self.depth.saturating_sub(1);
                        false
                    }
                    b' ' | b'\t' | b'\r' | b'\n' | b',' | b':' => false,
                    _ => true,
                }
            };
            if counted {
                self.run += 1;
                if self.run > self.max_run {
                    return Err(Tripped::Token(self.line));
                }
            } else {
                self.run = 0;
            }
        }
        Ok(())
    }
}

impl<R: Read> Read for JsonGuard<R> {
    fn read(&mut self, buf: &mut [u8]) -> std::io::Result<usize> {
        if self.tripped.is_some() {
            return Err(std::io::Error::other("input limit reached"));
        }
        let n = self.inner.read(buf)?;
        if let Err(tripped) = self.scan(&buf[..n]) {
            self.tripped = Some(tripped);
            return Err(std::io::Error::other("input limit reached"));
        }
        Ok(n)
    }
}

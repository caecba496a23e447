//! Caps on what the file loaders accept (SPEC §9 files), so that an oversized or
//! hostile file is refused with a clear error instead of exhausting memory.
//!
//! The caps are checked before the memory is allocated where that is possible: a
//! file's size before it is read (and the bytes while it is read, should it grow), the
//! length of lines and tokens, the number of demonstrations, samples and channels while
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
//! | `max_latent_cells` | 100,000,000 | latent cells of a replay: all samples × `oversampling` (SPEC §3) |
//! | `max_step_work` | 2,000,000,000 | work of one step at worst, in nanoseconds of one core of the reference machine ([`StepCost`](crate::replay::StepCost)): every term, the sensors' values included |
//! | `max_line_bytes` | 1 MiB | one CSV line (the header too); one JSON string or number |
//! | `confine_files` | off | refuse `{"file": …}` entries outside the demo set's folder |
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
//! Only regular files are read ([`Limits::open`]): FIFOs, devices, sockets and the
//! kernel's `/proc` and `/sys` files are refused with
//! [`ErrorKind::Io`](crate::ErrorKind::Io) before a byte is read. Files are streamed,
//! and `max_line_bytes` bounds what a parser holds of one field, so that the memory of
//! a load follows what is kept (a few times the values' 8 bytes each), not the file.
//! Observation logs (CSV, or a case file's `observations`) have at most
//! `max_samples_per_demo` rows. `{"file": …}` paths are relative to the demo-set file's
//! folder; absolute paths are followed unless `confine_files` is on.
//!
//! ```
//! use btr::Limits;
//! let small = Limits { max_demos: 10, ..Limits::default() };
//! assert_eq!(small.max_samples_per_demo, Limits::default().max_samples_per_demo);
//! ```

use crate::error::{Error, Result};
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
    /// Most latent cells (samples × oversampling, SPEC §3) of a replay of the demo set;
    /// checked by the loader and again by every replay made (after parameter changes).
    pub max_latent_cells: usize,
    /// Most work of one step in the worst case, in nanoseconds of one core of the
    /// reference machine: [`StepCost::work`](crate::replay::StepCost::work), every term of
    /// a step with every cell live (the sensors' values, the cells, the prediction's
    /// cells × W, …), checked when a replay is made.
    pub max_step_work: u64,
    /// Longest line of a CSV file (the header included) and longest string in a JSON
    /// document, in bytes.
    pub max_line_bytes: usize,
    /// Refuse `{"file": …}` demonstrations that resolve (after following symbolic links)
    /// outside the folder of the demo-set file.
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

    /// Reads a whole file as UTF-8 text, refusing it when it is larger than
    /// `max_file_bytes` or not a regular file (see [`Limits::open`]).
    pub fn read_text(&self, path: &Path) -> Result<String> {
        let bytes = self.read_bytes(path)?;
        String::from_utf8(bytes).map_err(|e| {
            Error::parse(format!(
                "{}: not UTF-8 text (invalid byte at offset {})",
                path.display(),
                e.utf8_error().valid_up_to()
            ))
        })
    }

    /// Reads a whole file, refusing it when it is larger than `max_file_bytes` or not a
    /// regular file.
    pub fn read_bytes(&self, path: &Path) -> Result<Vec<u8>> {
        let mut file = self.open(path)?;
        let mut bytes = Vec::new();
        file.read_to_end(&mut bytes)
            .map_err(|e| cannot_read(path, &e))?;
        self.check_bytes_read(&path.display().to_string(), bytes.len() as u64)?;
        Ok(bytes)
    }

    /// Opens a file for reading: a regular file only, of at most `max_file_bytes`.
    ///
    /// Anything else is refused with an [`ErrorKind::Io`](crate::ErrorKind::Io) error
    /// before a byte is read: a directory, a FIFO or `/dev/stdin` (whose `open` or read
    /// could wait forever for a writer), a character or block device (`/dev/zero` never
    /// ends), a socket, and the kernel's `/proc` and `/sys` files (their size is not what
    /// they give). The kind is checked on the path, then the file is opened without
    /// blocking and checked again, so a file swapped in between is refused too. The
    /// reader stops one byte past `max_file_bytes` in any case.
    pub fn open(&self, path: &Path) -> Result<std::io::Take<std::fs::File>> {
        let metadata = std::fs::metadata(path).map_err(|e| cannot_read(path, &e))?;
        refuse_special(path, &metadata)?;
        let file = open_nonblocking(path).map_err(|e| cannot_read(path, &e))?;
        let metadata = file.metadata().map_err(|e| cannot_read(path, &e))?;
        refuse_special(path, &metadata)?;
        refuse_kernel_file(path, &file)?;
        self.check_file_size(path, metadata.len())?;
        Ok(file.take(self.max_file_bytes.saturating_add(1)))
    }

    /// Refuses `path` if its `size` (known before reading) is above `max_file_bytes`.
    pub fn check_file_size(&self, path: &Path, size: u64) -> Result<()> {
        if size > self.max_file_bytes {
            return Err(Error::parse(format!(
                "{}: the file is {size} bytes, larger than the limit max_file_bytes = {} bytes",
                path.display(),
                self.max_file_bytes
            )));
        }
        Ok(())
    }

    /// Refuses `path` if more than `max_file_bytes` bytes were read from it.
    pub(crate) fn check_bytes_read(&self, origin: &str, read: u64) -> Result<()> {
        if read > self.max_file_bytes {
            return Err(Error::parse(format!(
                "{origin}: the file is larger than the limit max_file_bytes = {} bytes",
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

impl Default for Limits {
    /// The defaults (see the module documentation).
    fn default() -> Self {
        Limits {
            max_file_bytes: 4 << 30,
            max_demos: 100_000,
            max_samples_per_demo: 1_000_000,
            max_total_samples: 20_000_000,
            max_channels: 1_024,
            max_latent_cells: 100_000_000,
            max_step_work: 2_000_000_000,
            max_line_bytes: 1 << 20,
            confine_files: false,
        }
    }
}

fn io_error(path: &Path, what: impl std::fmt::Display) -> Error {
    Error::new(
        crate::ErrorKind::Io,
        format!("{}: cannot read: {what}", path.display()),
    )
}

/// Refuses everything but a regular file, naming what it is.
fn refuse_special(path: &Path, metadata: &std::fs::Metadata) -> Result<()> {
    let kind = metadata.file_type();
    if kind.is_file() {
        return Ok(());
    }
    if kind.is_dir() {
        return Err(io_error(path, "it is a directory"));
    }
    #[cfg(unix)]
    let what = {
        use std::os::unix::fs::FileTypeExt;
        if kind.is_fifo() {
            "a FIFO (named pipe)"
        } else if kind.is_char_device() {
            "a character device"
        } else if kind.is_block_device() {
            "a block device"
        } else if kind.is_socket() {
            "a socket"
        } else {
            "not a regular file"
        }
    };
    #[cfg(not(unix))]
    let what = "not a regular file";
    Err(io_error(
        path,
        format_args!("it is {what}, not a regular file; only regular files are read"),
    ))
}

/// Opens `path` for reading without waiting for a writer (a FIFO swapped in after the
/// check would otherwise block `open`).
fn open_nonblocking(path: &Path) -> std::io::Result<std::fs::File> {
    let mut options = std::fs::OpenOptions::new();
    options.read(true);
    #[cfg(unix)]
    {
        use std::os::unix::fs::OpenOptionsExt;
        options.custom_flags(libc::O_NONBLOCK);
    }
    options.open(path)
}

/// Refuses a file of the kernel's `/proc` or `/sys` file systems.
#[cfg(target_os = "linux")]
fn refuse_kernel_file(path: &Path, file: &std::fs::File) -> Result<()> {
    use std::os::unix::io::AsRawFd;
    const PROC_SUPER_MAGIC: i64 = 0x9fa0;
    const SYSFS_MAGIC: i64 = 0x6265_6572;
    // SAFETY: fstatfs writes into the zeroed struct it is given, for an open descriptor.
    let mut info: libc::statfs = unsafe { std::mem::zeroed() };
    if unsafe { libc::fstatfs(file.as_raw_fd(), &mut info) } != 0 {
        return Ok(()); // no answer: the other checks still hold
    }
    #[allow(clippy::unnecessary_cast)] // f_type's width differs between targets
    let kind = info.f_type as i64;
    if kind == PROC_SUPER_MAGIC || kind == SYSFS_MAGIC {
        return Err(io_error(
            path,
            "it is a file of the kernel's /proc or /sys interface, not a data file",
        ));
    }
    Ok(())
}

#[cfg(not(target_os = "linux"))]
fn refuse_kernel_file(_path: &Path, _file: &std::fs::File) -> Result<()> {
    Ok(())
}

/// Which limit a [`Guarded`] reader stopped at.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub(crate) enum Tripped {
    /// More than `max_file_bytes` bytes.
    File,
    /// A line (CSV) or a string or number (JSON) longer than `max_line_bytes`, on
    /// this 1-based line.
    Line(u64),
}

/// How a [`Guarded`] reader tells its units of text apart.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub(crate) enum Syntax {
    /// CSV: lines, a newline inside quotes belonging to the field.
    Csv,
    /// JSON: strings and numbers (the tokens a parser buffers).
    Json,
}

/// A reader that counts bytes and the length of the current CSV line or JSON token as
/// the bytes pass, and fails with an I/O error at the first byte past a limit, so that
/// a parser never holds more than `max_line_bytes` of one field and never reads more
/// than `max_file_bytes`. After a failure, [`Guarded::tripped`] says which limit.
pub(crate) struct Guarded<R> {
    inner: R,
    syntax: Syntax,
    max_bytes: u64,
    max_run: usize,
    bytes: u64,
    run: usize,
    line: u64,
    quoted: bool,
    escaped: bool,
    tripped: Option<Tripped>,
}

impl<R: Read> Guarded<R> {
    pub(crate) fn new(inner: R, syntax: Syntax, limits: &Limits) -> Self {
        Guarded {
            inner,
            syntax,
            max_bytes: limits.max_file_bytes,
            max_run: limits.max_line_bytes,
            bytes: 0,
            run: 0,
            line: 1,
            quoted: false,
            escaped: false,
            tripped: None,
        }
    }

    /// The error for a limit reached, naming `origin`.
    pub(crate) fn limit_error(&self, origin: &str, limits: &Limits) -> Option<Error> {
        let what = match self.syntax {
            Syntax::Csv => "the line is",
            Syntax::Json => "a string or number is",
        };
        self.tripped.map(|t| match t {
            Tripped::File => Error::parse(format!(
                "{origin}: the file is larger than the limit max_file_bytes = {} bytes",
                limits.max_file_bytes
            )),
            Tripped::Line(line) => Error::parse(format!(
                "{origin}: line {line}: {what} longer than the limit max_line_bytes = {} bytes",
                limits.max_line_bytes
            )),
        })
    }

    fn trip(&mut self, tripped: Tripped) -> std::io::Error {
        self.tripped = Some(tripped);
        std::io::Error::other("input limit reached")
    }

    /// Scans `bytes`; Err with the limit when one is passed.
    fn scan(&mut self, bytes: &[u8]) -> std::result::Result<(), Tripped> {
        for &b in bytes {
            let counted = match self.syntax {
                Syntax::Csv => {
                    if b == b'"' {
                        self.quoted = !self.quoted; // "" inside quotes toggles twice
                    }
                    if b == b'\n' && !self.quoted {
                        self.line += 1;
                        false
                    } else {
                        if b == b'\n' {
                            self.line += 1;
                        }
                        true
                    }
                }
                Syntax::Json => {
                    if b == b'\n' {
                        self.line += 1;
                    }
                    if self.quoted {
                        if self.escaped {
                            self.escaped = false;
                        } else if b == b'\\' {
                            self.escaped = true;
                        } else if b == b'"' {
                            self.quoted = false;
                        }
                        self.quoted
                    } else if b == b'"' {
                        self.quoted = true;
                        self.run = 0;
                        false
                    } else {
                        !matches!(
                            b,
                            b' ' | b'\t' | b'\r' | b'\n' | b'{' | b'}' | b'[' | b']' | b',' | b':'
                        )
                    }
                }
            };
            if counted {
                self.run += 1;
                if self.run > self.max_run {
                    return Err(Tripped::Line(self.line));
                }
            } else {
                self.run = 0;
            }
        }
        Ok(())
    }
}

impl<R: Read> Read for Guarded<R> {
    fn read(&mut self, buf: &mut [u8]) -> std::io::Result<usize> {
        if self.tripped.is_some() {
            return Err(std::io::Error::other("input limit reached"));
        }
        let n = self.inner.read(buf)?;
        self.bytes += n as u64;
        if self.bytes > self.max_bytes {
            return Err(self.trip(Tripped::File));
        }
        if let Err(tripped) = self.scan(&buf[..n]) {
            return Err(self.trip(tripped));
        }
        Ok(n)
    }
}

fn cannot_read(path: &Path, e: &std::io::Error) -> Error {
    Error::new(
        crate::ErrorKind::Io,
        format!("{}: cannot read: {e}", path.display()),
    )
}

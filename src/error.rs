//! Errors of the library: one kind per cause, with a message that names what was
//! wrong and where (file, line, row, column, field or parameter).

use std::fmt;

/// What went wrong, independent of the message. Each kind has its own C status code.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum ErrorKind {
    /// A parameter, channel or value is outside what SPEC §2/§8 allows.
    InvalidArgument,
    /// A vector or array has the wrong number of elements.
    SizeMismatch,
    /// A file could not be read or written.
    Io,
    /// A file or string is not a valid demo set, demo CSV or observation log.
    Parse,
    /// A replay was requested from a model without demonstrations.
    NoDemonstrations,
    /// The posterior cannot be normalised (total zero, not finite, NaN); the state was kept.
    Degenerate,
}

/// An error with its kind and a message for people.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct Error {
    kind: ErrorKind,
    message: String,
}

impl Error {
    /// An error of `kind` with `message`. Control characters in the message are
    /// escaped (`\u{1b}`), whatever put them there: a message is one printable line.
    pub fn new(kind: ErrorKind, message: impl Into<String>) -> Self {
        Error {
            kind,
            message: printable(message.into()),
        }
    }

    /// An [`ErrorKind::InvalidArgument`] error with `message`.
    pub fn invalid(message: impl Into<String>) -> Self {
        Self::new(ErrorKind::InvalidArgument, message)
    }

    /// An [`ErrorKind::SizeMismatch`] error with `message`.
    pub fn size(message: impl Into<String>) -> Self {
        Self::new(ErrorKind::SizeMismatch, message)
    }

    /// An [`ErrorKind::Parse`] error with `message`.
    pub fn parse(message: impl Into<String>) -> Self {
        Self::new(ErrorKind::Parse, message)
    }

    /// The kind of error.
    pub fn kind(&self) -> ErrorKind {
        self.kind
    }

    /// The message, naming what was wrong and where.
    pub fn message(&self) -> &str {
        &self.message
    }

    /// The same error with `context` (a file name, a field) put in front of the message.
    pub fn context(self, context: impl fmt::Display) -> Self {
        Self::new(self.kind, format!("{context}: {}", self.message))
    }
}

impl fmt::Display for Error {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(&self.message)
    }
}

impl std::error::Error for Error {}

/// Most characters a message quotes of one piece of input (escapes included).
pub(crate) const EXCERPT_CHARS: usize = 80;

/// A piece of input for a message (a name, a key, a field, a value): at most
/// [`EXCERPT_CHARS`] characters, then "…", with control and other invisible characters
/// escaped (`\0`, `\n`, `\u{1b}`, `\u{202e}`), so that a message stays short and
/// printable whatever the input held.
pub(crate) fn excerpt(text: &str) -> String {
    quoted(text)
}

/// [`excerpt`] of what `value` displays as. The value is written into a bounded buffer
/// that stops it after [`EXCERPT_CHARS`] characters: a huge value (a JSON array of 10^7
/// numbers) costs no more to quote than a short one.
pub(crate) fn quoted(value: impl fmt::Display) -> String {
    let mut clip = Clip::default();
    use fmt::Write;
    if write!(clip, "{value}").is_err() && clip.cut {
        clip.out.push('…');
    }
    clip.out
}

/// A path for a message, as [`quoted`] but keeping its end (the file name) when it is
/// cut: `…/runs/run-3.csv`.
pub(crate) fn quoted_path(path: &std::path::Path) -> String {
    let text = path.to_string_lossy();
    // The escaped characters from the end, up to EXCERPT_CHARS of them.
    let mut tail = std::collections::VecDeque::new();
    let mut used = 0;
    let mut chars = text.chars().rev();
    for c in chars.by_ref() {
        let mut piece = String::new();
        used += push_shown(&mut piece, c);
        tail.push_front(piece);
        if used > EXCERPT_CHARS {
            break;
        }
    }
    if used <= EXCERPT_CHARS {
        return tail.into_iter().collect();
    }
    while used > EXCERPT_CHARS - 1 {
        used -= tail.pop_front().map_or(0, |p| p.chars().count());
    }
    format!("…{}", tail.into_iter().collect::<String>())
}

/// Whether a message shows `c` as an escape: a character that is not visible or moves
/// the text (controls, bidirectional overrides, zero-width spaces…).
fn needs_escape(c: char) -> bool {
    if c.is_ascii() {
        return c.is_ascii_control();
    }
    c.is_control() || c.escape_debug().nth(1).is_some()
}

/// Appends `c` as a message shows it to `out`, returning the characters appended.
fn push_shown(out: &mut String, c: char) -> usize {
    if !needs_escape(c) {
        out.push(c);
        return 1;
    }
    let before = out.len();
    if c.is_control() {
        out.extend(c.escape_default());
    } else {
        out.extend(c.escape_unicode());
    }
    out.len() - before // escapes are ASCII
}

/// How many characters `c` takes as a message shows it.
fn shown_len(c: char) -> usize {
    if !needs_escape(c) {
        1
    } else if c.is_control() {
        c.escape_default().count()
    } else {
        c.escape_unicode().count()
    }
}

/// A writer that keeps the first [`EXCERPT_CHARS`] characters written to it (escaped)
/// and fails after, which stops the `Display` that writes.
#[derive(Default)]
struct Clip {
    out: String,
    chars: usize,
    cut: bool,
}

impl fmt::Write for Clip {
    fn write_str(&mut self, s: &str) -> fmt::Result {
        for c in s.chars() {
            if self.chars + shown_len(c) > EXCERPT_CHARS {
                self.cut = true;
                return Err(fmt::Error);
            }
            self.chars += push_shown(&mut self.out, c);
        }
        Ok(())
    }
}

/// `message` with its control characters escaped.
fn printable(message: String) -> String {
    if !message.chars().any(char::is_control) {
        return message;
    }
    message
        .chars()
        .map(|c| {
            if c.is_control() {
                c.escape_default().collect()
            } else {
                c.to_string()
            }
        })
        .collect()
}

/// A parser's message with every quoted part (`"…"` or `` `…` ``, which quote the input)
/// cut to an [`excerpt`].
pub(crate) fn clip_quotes(message: &str) -> String {
    let mut out = String::new();
    let mut rest = message;
    while let Some(open) = rest.find(['"', '`']) {
        let quote = rest.as_bytes()[open] as char;
        out.push_str(&rest[..=open]);
        rest = &rest[open + 1..];
        // The closing quote: the next one not escaped by a backslash.
        let mut end = None;
        let mut escaped = false;
        for (i, c) in rest.char_indices() {
            match c {
                _ if escaped => escaped = false,
                '\\' => escaped = true,
                c if c == quote => {
                    end = Some(i);
                    break;
                }
                _ => {}
            }
        }
        let end = end.unwrap_or(rest.len());
        out.push_str(&excerpt(&rest[..end]));
        out.push_str(&rest[end..(end + quote.len_utf8()).min(rest.len())]);
        rest = &rest[(end + quote.len_utf8()).min(rest.len())..];
    }
    out.push_str(rest);
    out
}

/// Result with the library's [`Error`].
pub type Result<T, E = Error> = std::result::Result<T, E>;

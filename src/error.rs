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
    /// An error of `kind` with `message`.
    pub fn new(kind: ErrorKind, message: impl Into<String>) -> Self {
        Error {
            kind,
            message: message.into(),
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
        Error {
            kind: self.kind,
            message: format!("{context}: {}", self.message),
        }
    }
}

impl fmt::Display for Error {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(&self.message)
    }
}

impl std::error::Error for Error {}

/// Most characters of file content an error message quotes.
pub(crate) const EXCERPT_CHARS: usize = 80;

/// File content for a message: at most [`EXCERPT_CHARS`] characters (then "…"), control
/// characters escaped (`\0`, `\n`, `\u{1b}`), so that a message stays short and
/// printable whatever the file held.
pub(crate) fn excerpt(text: &str) -> String {
    let mut out = String::new();
    for (count, c) in text.chars().enumerate() {
        if count == EXCERPT_CHARS {
            out.push('…');
            break;
        }
        if c.is_control() {
            out.extend(c.escape_default());
        } else {
            out.push(c);
        }
    }
    out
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

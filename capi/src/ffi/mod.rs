//! The C ABI (SPEC §11): `extern "C"` functions over opaque `btr_model` and
//! `btr_replay` handles. `include/btr.h` is generated from this module by cbindgen.
//!
//! Every export runs inside `boundary`: a panic becomes `BTR_ERROR_PANIC` with a
//! message, never an unwind into C. Out-parameters are written only on success, and a
//! failed call changes no state.

#![allow(non_camel_case_types)]
// Safety of every export is the C contract in the header: pointers are NULL or point to
// live objects of the stated type and length, made by this library where opaque.
#![allow(clippy::missing_safety_doc)]

use btr::error::{Error, ErrorKind};
use std::cell::RefCell;
use std::ffi::{c_char, CStr};
use std::fmt::{self, Write as _};
use std::panic::{catch_unwind, AssertUnwindSafe};

mod model;
mod replay;

pub use model::*;
pub use replay::*;

/// Result of a call: `BTR_OK` (0), `BTR_FINISHED` (1), or a negative error code.
pub type btr_status = i32;

/// Success.
pub const BTR_OK: btr_status = 0;
/// Success, and the replay is finished (SPEC §7: p_end > end_probability).
pub const BTR_FINISHED: btr_status = 1;
/// A required pointer argument was NULL.
pub const BTR_ERROR_NULL_ARGUMENT: btr_status = -1;
/// A value is outside what is allowed (parameter, channel, observation, index).
pub const BTR_ERROR_INVALID_ARGUMENT: btr_status = -2;
/// An array length does not match the model (sensors, motors, demonstrations).
pub const BTR_ERROR_SIZE_MISMATCH: btr_status = -3;
/// A file could not be read.
pub const BTR_ERROR_IO: btr_status = -4;
/// A file or string is not a valid demo set or demonstration.
pub const BTR_ERROR_PARSE: btr_status = -5;
/// A replay was requested from a model without demonstrations.
pub const BTR_ERROR_NO_DEMONSTRATIONS: btr_status = -6;
/// The posterior could not be normalised; the replay's state is unchanged.
pub const BTR_ERROR_DEGENERATE: btr_status = -7;
/// An internal error (a caught panic); the object should be freed.
pub const BTR_ERROR_PANIC: btr_status = -8;

/// Library version, major part (checked against Cargo.toml by the tests).
pub const BTR_VERSION_MAJOR: u32 = 0;
/// Library version, minor part.
pub const BTR_VERSION_MINOR: u32 = 1;
/// Library version, patch part.
pub const BTR_VERSION_PATCH: u32 = 0;

/// Bytes of a last-error message, the terminating NUL included; a longer message is
/// cut at a character boundary and ends in "…".
const MESSAGE_BYTES: usize = 4096;

/// A thread's last-error message: a fixed buffer written with `core::fmt`, so that
/// recording an error allocates nothing (a failed `btr_replay_step` stays heap-free).
struct Message {
    bytes: [u8; MESSAGE_BYTES],
    len: usize,
    cut: bool,
}

impl Message {
    const EMPTY: Message = Message {
        bytes: [0; MESSAGE_BYTES],
        len: 0,
        cut: false,
    };

    fn record(&mut self, args: fmt::Arguments) {
        self.len = 0;
        self.cut = false;
        // `write_str` never fails: a message too long is cut.
        let _ = self.write_fmt(args);
        if self.cut {
            const MORE: &str = "…";
            // Back to a character boundary that leaves room for the mark and the NUL.
            let mut end = self.len.min(MESSAGE_BYTES - 1 - MORE.len());
            while end < self.len && (self.bytes[end] as i8) < -0x40 {
                end -= 1;
            }
            self.bytes[end..end + MORE.len()].copy_from_slice(MORE.as_bytes());
            self.len = end + MORE.len();
        }
        self.bytes[self.len] = 0;
    }
}

impl fmt::Write for Message {
    fn write_str(&mut self, s: &str) -> fmt::Result {
        if self.cut {
            return Ok(());
        }
        // Room for the terminating NUL.
        let room = MESSAGE_BYTES - 1 - self.len;
        let take = if s.len() <= room {
            s.len()
        } else {
            self.cut = true;
            (0..=room)
                .rev()
                .find(|&i| s.is_char_boundary(i))
                .unwrap_or(0)
        };
        let out = &mut self.bytes[self.len..self.len + take];
        out.copy_from_slice(&s.as_bytes()[..take]);
        // C reads up to the first NUL: one inside the message would hide the rest.
        out.iter_mut().filter(|b| **b == 0).for_each(|b| *b = b' ');
        self.len += take;
        Ok(())
    }
}

thread_local! {
    // const-initialised and without a destructor: no allocation on first use either.
    static LAST_ERROR: RefCell<Message> = const { RefCell::new(Message::EMPTY) };
}

fn status_of(kind: ErrorKind) -> btr_status {
    match kind {
        ErrorKind::InvalidArgument => BTR_ERROR_INVALID_ARGUMENT,
        ErrorKind::SizeMismatch => BTR_ERROR_SIZE_MISMATCH,
        ErrorKind::Io => BTR_ERROR_IO,
        ErrorKind::Parse => BTR_ERROR_PARSE,
        ErrorKind::NoDemonstrations => BTR_ERROR_NO_DEMONSTRATIONS,
        ErrorKind::Degenerate => BTR_ERROR_DEGENERATE,
    }
}

/// Records the formatted message as this thread's last error, without allocating.
pub(crate) fn set_last_error(args: fmt::Arguments) {
    LAST_ERROR.with(|slot| slot.borrow_mut().record(args));
}

/// Records `error` as this thread's last error and returns its status.
pub(crate) fn fail(error: &Error) -> btr_status {
    set_last_error(format_args!("{}", error.message()));
    status_of(error.kind())
}

/// Records a failure of `kind` with the formatted message (no allocation) and returns
/// its status.
pub(crate) fn fail_with(kind: ErrorKind, args: fmt::Arguments) -> btr_status {
    set_last_error(args);
    status_of(kind)
}

/// A null-argument failure naming the argument.
pub(crate) fn null(function: &str, argument: &str) -> btr_status {
    set_last_error(format_args!("{function}: argument '{argument}' is NULL"));
    BTR_ERROR_NULL_ARGUMENT
}

/// Runs `body`, turning a panic into `fallback` with a recorded message.
pub(crate) fn boundary<T>(function: &str, fallback: T, body: impl FnOnce() -> T) -> T {
    match catch_unwind(AssertUnwindSafe(body)) {
        Ok(value) => value,
        Err(payload) => {
            let what = payload
                .downcast_ref::<&str>()
                .map(|s| s.to_string())
                .or_else(|| payload.downcast_ref::<String>().cloned())
                .unwrap_or_else(|| "unknown panic".to_string());
            set_last_error(format_args!("{function}: internal error: {what}"));
            fallback
        }
    }
}

/// Wraps an export returning `btr_status`: a panic gives `BTR_ERROR_PANIC`.
macro_rules! ffi_status {
    ($name:literal, $body:block) => {
        $crate::ffi::boundary($name, $crate::ffi::BTR_ERROR_PANIC, || -> btr_status {
            $body
        })
    };
}
pub(crate) use ffi_status;

/// Borrows a NUL-terminated UTF-8 string argument.
pub(crate) unsafe fn text<'a>(
    ptr: *const c_char,
    function: &str,
    argument: &str,
) -> Result<&'a str, btr_status> {
    if ptr.is_null() {
        return Err(null(function, argument));
    }
    CStr::from_ptr(ptr).to_str().map_err(|_| {
        fail(&Error::invalid(format!(
            "{function}: argument '{argument}' is not valid UTF-8"
        )))
    })
}

/// Borrows `len` values at `ptr` (NULL allowed only when `len` is 0).
pub(crate) unsafe fn values<'a>(
    ptr: *const f64,
    len: usize,
    function: &str,
    argument: &str,
) -> Result<&'a [f64], btr_status> {
    if len == 0 {
        return Ok(&[]);
    }
    if ptr.is_null() {
        return Err(null(function, argument));
    }
    Ok(std::slice::from_raw_parts(ptr, len))
}

/// The library version, e.g. "0.1.0". Static storage: never free it.
#[no_mangle]
pub extern "C" fn btr_version() -> *const c_char {
    static VERSION: &str = concat!(env!("CARGO_PKG_VERSION"), "\0");
    VERSION.as_ptr().cast()
}

/// A short text for a status code (static storage; "unknown status" for others).
#[no_mangle]
pub extern "C" fn btr_status_string(status: btr_status) -> *const c_char {
    let text: &'static str = match status {
        BTR_OK => "ok\0",
        BTR_FINISHED => "finished\0",
        BTR_ERROR_NULL_ARGUMENT => "null argument\0",
        BTR_ERROR_INVALID_ARGUMENT => "invalid argument\0",
        BTR_ERROR_SIZE_MISMATCH => "size mismatch\0",
        BTR_ERROR_IO => "i/o error\0",
        BTR_ERROR_PARSE => "parse error\0",
        BTR_ERROR_NO_DEMONSTRATIONS => "no demonstrations\0",
        BTR_ERROR_DEGENERATE => "degenerate state\0",
        BTR_ERROR_PANIC => "internal error\0",
        _ => "unknown status\0",
    };
    text.as_ptr().cast()
}

/// The message of this thread's last failed call ("" if none). The text stays valid
/// until the next failing call on the same thread; copy it to keep it.
#[no_mangle]
pub extern "C" fn btr_last_error() -> *const c_char {
    LAST_ERROR.with(|slot| slot.borrow().bytes.as_ptr().cast())
}

//! The C ABI (SPEC §11): `extern "C"` functions over opaque `btr_model` and
//! `btr_replay` handles. `include/btr.h` is generated from this module by cbindgen.
//!
//! Every export has one shape, `#[export]` (the `btr-capi-macros` crate): its body runs
//! in [`call`] under the function's own name, inside the panic boundary (a panic never
//! unwinds into C), and uses `?` on the helpers here, which record the failure's message,
//! naming the function, as this thread's last error. Out-parameters are written only on
//! success, and a failed call changes no state.

#![allow(non_camel_case_types)]
// Safety of every export is the C contract in the header: pointers are NULL or point to
// live objects of the stated type and length, made by this library where opaque.
#![allow(clippy::missing_safety_doc)]

use btr::error::{Error, ErrorKind};
use std::cell::{Cell, RefCell};
use std::ffi::{c_char, c_int, CStr};
use std::fmt::{self, Write as _};
use std::panic::{catch_unwind, AssertUnwindSafe};

pub(crate) use btr_capi_macros::export;

mod model;
mod params;
mod replay;

pub use model::*;
pub use params::*;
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
pub const BTR_VERSION_MINOR: u32 = 2;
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
    /// The export running on this thread: the messages its failures record name it.
    static CALLING: Cell<&'static str> = const { Cell::new("") };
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
fn set_last_error(args: fmt::Arguments) {
    LAST_ERROR.with(|slot| slot.borrow_mut().record(args));
}

/// A failed call, its message recorded as this thread's last error: its status. `?`
/// on it in an export's body returns that status.
#[derive(Debug)]
pub(crate) struct Failed(btr_status);

/// A failure of `kind` whose message is the running export's name, then `message`;
/// formatted into the preallocated message, so that it allocates nothing.
pub(crate) fn fail(kind: ErrorKind, message: fmt::Arguments) -> Failed {
    let function = CALLING.get();
    set_last_error(format_args!("{function}: {message}"));
    Failed(status_of(kind))
}

/// A library error, its message after the running export's name.
impl From<Error> for Failed {
    fn from(error: Error) -> Failed {
        fail(error.kind(), format_args!("{}", error.message()))
    }
}

/// A library error whose message stands as the library wrote it: a loader's, which
/// starts with the file it read, or a replay's that could not be made.
pub(crate) fn as_is(error: Error) -> Failed {
    set_last_error(format_args!("{}", error.message()));
    Failed(status_of(error.kind()))
}

/// A NULL pointer argument, by its name.
pub(crate) fn null(argument: impl fmt::Display) -> Failed {
    let function = CALLING.get();
    set_last_error(format_args!("{function}: argument '{argument}' is NULL"));
    Failed(BTR_ERROR_NULL_ARGUMENT)
}

/// What an export's body evaluates to, and what the export then returns to C.
pub(crate) trait Outcome {
    /// The C return type.
    type C;
    /// The value returned when the body ran to its end (or stopped at a `?`).
    fn returned(self) -> Self::C;
    /// The value returned when the body panicked.
    fn panicked() -> Self::C;
}

/// A status: its own value, or the status of the failure it stopped at.
impl Outcome for Result<btr_status, Failed> {
    type C = btr_status;
    fn returned(self) -> btr_status {
        self.unwrap_or_else(|Failed(status)| status)
    }
    fn panicked() -> btr_status {
        BTR_ERROR_PANIC
    }
}

/// A query's answer, [`Neutral`] when there is none (a NULL object, an index out of
/// range).
impl<T: Neutral> Outcome for Option<T> {
    type C = T;
    fn returned(self) -> T {
        self.unwrap_or_else(T::neutral)
    }
    fn panicked() -> T {
        T::neutral()
    }
}

/// The answer of a query that has none: 0 for a count or a flag, NaN for a
/// probability, NULL for a string, nothing for nothing.
pub(crate) trait Neutral {
    fn neutral() -> Self;
}

impl Neutral for usize {
    fn neutral() -> usize {
        0
    }
}

impl Neutral for u64 {
    fn neutral() -> u64 {
        0
    }
}

impl Neutral for c_int {
    fn neutral() -> c_int {
        0
    }
}

impl Neutral for f64 {
    fn neutral() -> f64 {
        f64::NAN
    }
}

impl Neutral for *const c_char {
    fn neutral() -> *const c_char {
        std::ptr::null()
    }
}

impl Neutral for () {
    fn neutral() {}
}

/// Runs the body of the export `function` (what `#[export]` makes of it): a panic
/// becomes the outcome's [`Outcome::panicked`] value with a recorded message.
pub(crate) fn call<O: Outcome>(function: &'static str, body: impl FnOnce() -> O) -> O::C {
    let outer = CALLING.replace(function);
    let outcome = catch_unwind(AssertUnwindSafe(body));
    CALLING.set(outer);
    match outcome {
        Ok(outcome) => outcome.returned(),
        Err(payload) => {
            let what = payload
                .downcast_ref::<&str>()
                .map(|s| s.to_string())
                .or_else(|| payload.downcast_ref::<String>().cloned())
                .unwrap_or_else(|| "unknown panic".to_string());
            set_last_error(format_args!("{function}: internal error: {what}"));
            O::panicked()
        }
    }
}

/// Borrows the object at `ptr`, NULL refused.
pub(crate) unsafe fn arg<'a, T>(ptr: *const T, argument: &str) -> Result<&'a T, Failed> {
    ptr.as_ref().ok_or_else(|| null(argument))
}

/// Borrows the object or out-parameter at `ptr` to change it, NULL refused.
pub(crate) unsafe fn arg_mut<'a, T>(ptr: *mut T, argument: &str) -> Result<&'a mut T, Failed> {
    ptr.as_mut().ok_or_else(|| null(argument))
}

/// Borrows a NUL-terminated UTF-8 string argument.
pub(crate) unsafe fn text<'a>(
    ptr: *const c_char,
    argument: impl fmt::Display,
) -> Result<&'a str, Failed> {
    if ptr.is_null() {
        return Err(null(argument));
    }
    CStr::from_ptr(ptr).to_str().map_err(|_| {
        fail(
            ErrorKind::InvalidArgument,
            format_args!("argument '{argument}' is not valid UTF-8"),
        )
    })
}

/// Refuses `len` items of `T` that no memory can hold (more than `isize::MAX` bytes):
/// a length that cannot be right, refused before it is used.
fn addressable<T>(len: usize, argument: &str) -> Result<(), Failed> {
    if len.saturating_mul(std::mem::size_of::<T>()) > isize::MAX as usize {
        return Err(fail(
            ErrorKind::InvalidArgument,
            format_args!("argument '{argument}': {len} items, more than memory can hold"),
        ));
    }
    Ok(())
}

/// Borrows the `len` items at `ptr`, NULL refused.
pub(crate) unsafe fn items<'a, T>(
    ptr: *const T,
    len: usize,
    argument: &str,
) -> Result<&'a [T], Failed> {
    if ptr.is_null() {
        return Err(null(argument));
    }
    addressable::<T>(len, argument)?;
    Ok(std::slice::from_raw_parts(ptr, len))
}

/// Borrows the `len` values at `ptr` (NULL allowed only when `len` is 0).
pub(crate) unsafe fn values<'a>(
    ptr: *const f64,
    len: usize,
    argument: &str,
) -> Result<&'a [f64], Failed> {
    if len == 0 {
        return Ok(&[]);
    }
    items(ptr, len, argument)
}

/// Borrows the `len` values at `ptr` to write them, NULL refused.
pub(crate) unsafe fn values_mut<'a>(
    ptr: *mut f64,
    len: usize,
    argument: &str,
) -> Result<&'a mut [f64], Failed> {
    if ptr.is_null() {
        return Err(null(argument));
    }
    addressable::<f64>(len, argument)?;
    Ok(std::slice::from_raw_parts_mut(ptr, len))
}

/// The library version, e.g. "0.2.0". Static storage: never free it.
#[export]
#[no_mangle]
pub extern "C" fn btr_version() -> *const c_char {
    static VERSION: &str = concat!(env!("CARGO_PKG_VERSION"), "\0");
    Some(VERSION.as_ptr().cast())
}

/// A short text for a status code (static storage; "unknown status" for others).
#[export]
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
    Some(text.as_ptr().cast())
}

/// The message of this thread's last failed call ("" if none). The text stays valid
/// until the next failing call on the same thread; copy it to keep it.
#[export]
#[no_mangle]
pub extern "C" fn btr_last_error() -> *const c_char {
    Some(LAST_ERROR.with(|slot| slot.borrow().bytes.as_ptr().cast()))
}

#[cfg(test)]
mod tests {
    use super::*;

    fn last_error() -> String {
        unsafe { CStr::from_ptr(btr_last_error()) }
            .to_str()
            .unwrap()
            .to_string()
    }

    // One export of every return type, panicking when asked: the fallback comes from
    // the return type, the message from the function's name.
    #[export]
    extern "C" fn status_export(panic: bool, fail_with: btr_status) -> btr_status {
        if panic {
            panic!("status on purpose");
        }
        if fail_with < 0 {
            return Err(Failed(fail_with));
        }
        Ok(BTR_FINISHED)
    }

    #[export]
    extern "C" fn count_export(panic: bool) -> usize {
        assert!(!panic, "count on purpose");
        Some(7)
    }

    #[export]
    extern "C" fn steps_export(panic: bool) -> u64 {
        assert!(!panic, "steps on purpose");
        Some(8)
    }

    #[export]
    extern "C" fn flag_export(panic: bool) -> c_int {
        assert!(!panic, "flag on purpose");
        Some(1)
    }

    #[export]
    extern "C" fn probability_export(panic: bool) -> f64 {
        assert!(!panic, "probability on purpose");
        Some(0.25)
    }

    #[export]
    extern "C" fn name_export(panic: bool) -> *const c_char {
        assert!(!panic, "name on purpose");
        Some(c"name".as_ptr())
    }

    #[export]
    extern "C" fn nothing_export(panic: bool) {
        if panic {
            panic!("{} on purpose", "nothing");
        }
        Some(())
    }

    #[export]
    extern "C" fn none_export() -> usize {
        None
    }

    #[export]
    unsafe extern "C" fn null_export(model: *const u8, name: *const c_char) -> btr_status {
        arg(model, "model")?;
        text(name, "name")?;
        Err(fail(ErrorKind::Degenerate, format_args!("after {}", 2)))
    }

    #[test]
    fn a_panic_returns_the_fallback_of_the_return_type_and_names_the_function() {
        assert_eq!(status_export(true, 0), BTR_ERROR_PANIC);
        assert_eq!(
            last_error(),
            "status_export: internal error: status on purpose"
        );
        assert_eq!(count_export(true), 0);
        assert_eq!(
            last_error(),
            "count_export: internal error: count on purpose"
        );
        assert_eq!(steps_export(true), 0);
        assert_eq!(
            last_error(),
            "steps_export: internal error: steps on purpose"
        );
        assert_eq!(flag_export(true), 0);
        assert_eq!(last_error(), "flag_export: internal error: flag on purpose");
        assert!(probability_export(true).is_nan());
        assert!(last_error().starts_with("probability_export: internal error: "));
        assert!(name_export(true).is_null());
        assert_eq!(last_error(), "name_export: internal error: name on purpose");
        nothing_export(true);
        // a formatted panic message (a String payload)
        assert_eq!(
            last_error(),
            "nothing_export: internal error: nothing on purpose"
        );
    }

    #[test]
    fn a_call_that_does_not_panic_returns_its_value() {
        assert_eq!(status_export(false, 0), BTR_FINISHED);
        assert_eq!(count_export(false), 7);
        assert_eq!(steps_export(false), 8);
        assert_eq!(flag_export(false), 1);
        assert_eq!(probability_export(false), 0.25);
        assert!(!name_export(false).is_null());
        nothing_export(false);
        assert_eq!(none_export(), 0);
    }

    #[test]
    fn a_failure_returns_its_status_and_its_message_names_the_function() {
        for status in [BTR_ERROR_IO, BTR_ERROR_DEGENERATE, -100] {
            assert_eq!(status_export(false, status), status);
        }
        let byte = 0u8;
        let object: *const u8 = &byte;
        unsafe {
            assert_eq!(
                null_export(std::ptr::null(), std::ptr::null()),
                BTR_ERROR_NULL_ARGUMENT
            );
            assert_eq!(last_error(), "null_export: argument 'model' is NULL");
            assert_eq!(
                null_export(object, std::ptr::null()),
                BTR_ERROR_NULL_ARGUMENT
            );
            assert_eq!(last_error(), "null_export: argument 'name' is NULL");
            assert_eq!(
                null_export(object, c"\xff".as_ptr()),
                BTR_ERROR_INVALID_ARGUMENT
            );
            assert_eq!(
                last_error(),
                "null_export: argument 'name' is not valid UTF-8"
            );
            assert_eq!(null_export(object, c"x".as_ptr()), BTR_ERROR_DEGENERATE);
            assert_eq!(last_error(), "null_export: after 2");
        }
        // after a panic, the next call's messages name the next call
        assert_eq!(count_export(true), 0);
        unsafe { null_export(std::ptr::null(), std::ptr::null()) };
        assert_eq!(last_error(), "null_export: argument 'model' is NULL");
    }
}

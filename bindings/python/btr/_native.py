"""Loading libbtr.so, the function prototypes of btr.h, and turning status codes
into exceptions.

The library is looked up on first use, not at import, so ``import btr`` works on a
machine without it and the first call says what to set. tests/test_header.py checks
the prototypes and constants here against include/btr.h.
"""

from __future__ import annotations

import contextlib
import ctypes
import ctypes.util
import enum
import numbers
import operator
import os
import pathlib
import threading

import numpy as np

# The ABI this binding is written against (btr.h); 0.x releases break on the minor.
ABI_VERSION = (0, 2)
SONAME = "libbtr.so.0"


class Status(enum.IntEnum):
    """The btr_status codes of btr.h (BTR_OK, BTR_FINISHED, BTR_ERROR_*)."""

    OK = 0
    FINISHED = 1
    ERROR_NULL_ARGUMENT = -1
    ERROR_INVALID_ARGUMENT = -2
    ERROR_SIZE_MISMATCH = -3
    ERROR_IO = -4
    ERROR_PARSE = -5
    ERROR_NO_DEMONSTRATIONS = -6
    ERROR_DEGENERATE = -7
    ERROR_PANIC = -8


class Error(Exception):
    """A failed btr call: ``status`` is the btr_status code (a :class:`Status` when
    known), ``message`` what the library said was wrong."""

    def __init__(self, status: int, message: str):
        super().__init__(status, message)
        try:
            self.status = Status(status)
        except ValueError:
            self.status = int(status)
        self.message = message

    def __str__(self) -> str:
        return self.message

    def __repr__(self) -> str:
        return f"btr.Error({self.status!r}, {self.message!r})"


class LibraryError(OSError):
    """libbtr.so could not be found or loaded, or does not match this binding."""


class _Channel(ctypes.Structure):
    """struct btr_channel."""

    _fields_ = [
        ("name", ctypes.c_char_p),
        ("kind", ctypes.c_int32),
        ("min", ctypes.c_double),
        ("max", ctypes.c_double),
        ("sigma", ctypes.c_double),
        ("weight", ctypes.c_double),
    ]


CHANNEL_SENSOR = 0
CHANNEL_MOTOR = 1

# btr_param_type: what a parameter's value is (btr_param_kind).
PARAM_REAL = 0
PARAM_INTEGER = 1
PARAM_STRING = 2

# btr_tune_stop: why btr_model_tune ended.
TUNE_CONVERGED = 0
TUNE_EVALUATIONS = 1
TUNE_SECONDS = 2


class CTuneOptions(ctypes.Structure):
    """struct btr_tune_options."""

    _fields_ = [
        ("max_evaluations", ctypes.c_double),
        ("max_seconds", ctypes.c_double),
        ("only", ctypes.c_char_p),
        ("seed", ctypes.c_uint64),
        ("threads", ctypes.c_size_t),
    ]


class CScore(ctypes.Structure):
    """struct btr_score."""

    _fields_ = [
        ("value", ctypes.c_double),
        ("surprise", ctypes.c_double),
        ("degenerate_steps", ctypes.c_size_t),
        ("folds", ctypes.c_size_t),
    ]


class CTuneResult(ctypes.Structure):
    """struct btr_tune_result."""

    _fields_ = [
        ("start", CScore),
        ("chosen", CScore),
        ("evaluations", ctypes.c_double),
        ("points", ctypes.c_size_t),
        ("seconds", ctypes.c_double),
        ("stop", ctypes.c_int32),
    ]


_status = ctypes.c_int32
_handle = ctypes.c_void_p
_values = ctypes.c_void_p  # double arrays are passed as addresses
_size = ctypes.c_size_t
_text = ctypes.c_char_p
_out_handle = ctypes.POINTER(ctypes.c_void_p)

# name: (result type, argument types), in the order of btr.h.
_PROTOTYPES = {
    "btr_version": (_text, []),
    "btr_status_string": (_text, [_status]),
    "btr_last_error": (_text, []),
    "btr_model_from_file": (_status, [_text, _out_handle]),
    "btr_model_from_file_confined": (_status, [_text, _out_handle]),
    "btr_model_from_json": (_status, [_text, _size, _out_handle]),
    "btr_model_new": (_status, [ctypes.POINTER(_Channel), _size, _out_handle]),
    "btr_model_set_param": (_status, [_handle, _text, ctypes.c_double]),
    "btr_model_set_param_string": (_status, [_handle, _text, _text]),
    "btr_model_get_param": (_status, [_handle, _text, ctypes.POINTER(ctypes.c_double)]),
    "btr_model_calibrate": (_status, [_handle, _size, ctypes.POINTER(ctypes.c_double)]),
    "btr_model_add_demo": (_status, [_handle, _values, _values, _size]),
    "btr_model_sensor_count": (_size, [_handle]),
    "btr_model_motor_count": (_size, [_handle]),
    "btr_model_demo_count": (_size, [_handle]),
    "btr_model_demo_length": (_size, [_handle, _size]),
    "btr_model_sensor_name": (_text, [_handle, _size]),
    "btr_model_motor_name": (_text, [_handle, _size]),
    "btr_model_sensor_weight": (_status, [_handle, _size, ctypes.POINTER(ctypes.c_double)]),
    "btr_model_free": (None, [_handle]),
    "btr_param_count": (_size, []),
    "btr_param_name": (_text, [_size]),
    "btr_param_kind": (_status, [_size, ctypes.POINTER(ctypes.c_int32)]),
    "btr_replay_new": (_status, [_handle, _out_handle]),
    "btr_replay_step": (_status, [_handle, _values, _size, _values, _size]),
    "btr_replay_finished": (ctypes.c_int, [_handle]),
    "btr_replay_end_probability": (ctypes.c_double, [_handle]),
    "btr_replay_surprise": (ctypes.c_double, [_handle]),
    "btr_replay_lost": (ctypes.c_int, [_handle]),
    "btr_replay_lost_statistic": (ctypes.c_double, [_handle]),
    "btr_replay_demo_count": (_size, [_handle]),
    "btr_replay_sensor_count": (_size, [_handle]),
    "btr_replay_motor_count": (_size, [_handle]),
    "btr_replay_demo_length": (_size, [_handle, _size]),
    "btr_replay_step_count": (ctypes.c_uint64, [_handle]),
    "btr_replay_trajectory_probabilities": (_status, [_handle, _values, _size]),
    "btr_replay_time_distribution": (_status, [_handle, _size, _values, _size]),
    "btr_replay_most_likely": (
        _status,
        [_handle, ctypes.POINTER(ctypes.c_size_t), ctypes.POINTER(ctypes.c_size_t)],
    ),
    "btr_replay_reset": (_status, [_handle]),
    "btr_replay_free": (None, [_handle]),
    "btr_tune_options_default": (_status, [ctypes.POINTER(CTuneOptions)]),
    "btr_model_score": (_status, [_handle, _size, ctypes.POINTER(CScore)]),
    "btr_model_tune": (_status, [_handle, ctypes.POINTER(CTuneOptions), ctypes.POINTER(CTuneResult)]),
    "btr_model_sensor_sigma": (_status, [_handle, _size, ctypes.POINTER(ctypes.c_double)]),
}

_HOW_TO_FIX = (
    "Reinstall the package from the btr repository (pip install ./bindings/python builds "
    "and bundles libbtr), or install btr (scripts/install.sh PREFIX) and set "
    "BTR_LIBRARY=PREFIX/lib/libbtr.so or add PREFIX/lib to LD_LIBRARY_PATH."
)

# The library bundled by `pip install` (setup.py): setuptools-rust names the copy after
# the extension, libbtr.abi3.so, whichever crate builds it; the pattern also matches a
# cargo artefact copied in by hand (libbtr.so, libbtr_capi.so).
_BUNDLED = "libbtr*.so*"

_lock = threading.Lock()
_library: ctypes.CDLL | None = None


def bundled_libraries() -> list[str]:
    """The copies of libbtr inside this package (normally one, none in a source tree)."""
    return sorted(str(p) for p in pathlib.Path(__file__).resolve().parent.glob(_BUNDLED))


def _open() -> ctypes.CDLL:
    """$BTR_LIBRARY, else the copy bundled in the package, else what
    ctypes.util.find_library finds, else the soname on the loader path."""
    path = os.environ.get("BTR_LIBRARY")
    if path:
        try:
            return ctypes.CDLL(path)
        except OSError as e:
            raise LibraryError(f"BTR_LIBRARY={path!r} could not be loaded: {e}") from None
    candidates = bundled_libraries()
    found = ctypes.util.find_library("btr")
    if found:
        candidates.append(found)
    if SONAME not in candidates:
        candidates.append(SONAME)
    failures = []
    for name in candidates:
        try:
            return ctypes.CDLL(name)
        except OSError as e:
            failures.append(str(e))
    raise LibraryError(
        "libbtr.so not found: BTR_LIBRARY is not set, the package carries no library and "
        f"the loader found no {SONAME} ({'; '.join(failures)}). {_HOW_TO_FIX}"
    )


def _declare(library: ctypes.CDLL) -> ctypes.CDLL:
    where = getattr(library, "_name", "libbtr")
    for name, (result, arguments) in _PROTOTYPES.items():
        try:
            function = getattr(library, name)
        except AttributeError:
            raise LibraryError(f"{where} has no function {name}: it is not a btr library "
                               f"of version {ABI_VERSION[0]}.{ABI_VERSION[1]}") from None
        function.restype = result
        function.argtypes = arguments
    version = library.btr_version().decode()
    if tuple(int(part) for part in version.split(".")[:2]) != ABI_VERSION:
        raise LibraryError(
            f"{where} is btr {version}; this binding needs {ABI_VERSION[0]}.{ABI_VERSION[1]}.x"
        )
    return library


def lib() -> ctypes.CDLL:
    """The loaded library, with prototypes; raises LibraryError if there is none."""
    global _library
    if _library is None:
        with _lock:
            if _library is None:
                _library = _declare(_open())
    return _library


def error(status: int) -> Error:
    """The exception for a failed call, with this thread's last error message."""
    library = lib()
    message = library.btr_last_error()
    if not message:
        message = library.btr_status_string(status)
    return Error(status, message.decode("utf-8", errors="replace"))


def check(status: int) -> int:
    """Raises Error for a negative status; returns it otherwise."""
    if status < 0:
        raise error(status)
    return status


def text(value: str, what: str) -> bytes:
    """A str argument as NUL-terminated UTF-8; NUL inside it is an error."""
    if not isinstance(value, str):
        raise TypeError(f"{what} must be a str, not {type(value).__name__}")
    if "\0" in value:
        raise Error(Status.ERROR_INVALID_ARGUMENT,
                    f"{what} {_short(value)} contains a NUL character (at {value.index(chr(0))})")
    return value.encode("utf-8")


def path(value, what: str) -> bytes:
    """A file path (str, bytes or os.PathLike) as bytes; NUL inside it is an error (the
    C library would see the path cut at the NUL)."""
    try:
        encoded = os.fsencode(value)
    except TypeError:
        raise TypeError(f"{what} must be a str, bytes or os.PathLike, not {type(value).__name__}") from None
    if b"\0" in encoded:
        raise Error(Status.ERROR_INVALID_ARGUMENT,
                    f"{what} {_short(os.fsdecode(encoded))} contains a NUL character (at byte {encoded.index(0)})")
    return encoded


# What a reading, a bound or a parameter value may be: a real number (int, float,
# fractions.Fraction, numpy integers and floats). Not a bool, a complex number or a
# string holding a number. None stands for a missing reading where one is allowed.
def is_real(value) -> bool:
    return isinstance(value, numbers.Real) and not isinstance(value, (bool, np.bool_))


# A masked entry of a numpy masked array (numpy.ma) is a value that is not there: numpy
# itself keeps some value under the mask, which is never taken. In an observation it
# is a missing reading (NaN); wherever a value is needed (a demonstration, a parameter,
# a channel's bound, an index) the argument is refused, naming the entry.
_MASKED = object()  # a masked entry, inside nested sequences of cells


def is_masked(value) -> bool:
    """Whether ``value`` is a masked scalar: numpy.ma.masked, or a 0-d masked array
    whose mask is set."""
    return isinstance(value, np.ma.MaskedArray) and value.ndim == 0 and bool(np.ma.getmaskarray(value))


def _masked_entry(where: str) -> Error:
    return Error(Status.ERROR_INVALID_ARGUMENT,
                 f"{where} is masked (numpy.ma): it has no value, and one is needed here; "
                 f"fill it (.filled(value)) or leave it out")


def real(value, what: str) -> float:
    """One real number as a float; btr.Error otherwise (also for ints too large and
    masked scalars)."""
    if is_masked(value):
        raise _masked_entry(what)
    if not is_real(value):
        raise Error(Status.ERROR_INVALID_ARGUMENT, f"{what} must be a real number, not {type(value).__name__} "
                                                   f"{_short(value)}")
    try:
        return float(value)
    except (OverflowError, ValueError, TypeError) as e:
        raise Error(Status.ERROR_INVALID_ARGUMENT, f"{what} {_short(value)} is not a float: {e}") from None


def index(value, what: str) -> int:
    """A whole number used as an index (operator.index), refusing masked scalars, to
    which operator.index gives the value under the mask."""
    if is_masked(value):
        raise _masked_entry(what)
    return operator.index(value)


def _short(value) -> str:
    """repr(value), cut to 40 characters (an int too long for repr is described): the
    form in which messages quote a caller's value, whatever its size. repr escapes
    control characters."""
    try:
        text = repr(value)
    except ValueError:  # an int beyond sys.get_int_max_str_digits()
        return f"<int of {value.bit_length()} bits>"
    return text if len(text) <= 40 else text[:37] + "..."


def _cells(values):
    """``values`` with each masked array in it (itself, or an element of its lists and
    tuples at any depth) as an object array holding _MASKED at its masked entries: numpy
    would otherwise read the data under the masks of nested masked arrays."""
    if isinstance(values, np.ma.MaskedArray) and values.ndim > 0:
        cells = np.array(np.ma.getdata(values), dtype=object)
        cells[np.ma.getmaskarray(values)] = _MASKED
        return cells
    if isinstance(values, (list, tuple)):
        return [_cells(v) for v in values]
    return values


def _where(what: str, position) -> str:
    return what + "".join(f"[{i}]" for i in position)


def _unmasked(values: np.ndarray, what: str, masked_missing: bool) -> np.ndarray:
    """A masked array as a plain one: its data when nothing is masked (or when its dtype
    is refused anyway); else a float64 copy with NaN at the masked entries
    (``masked_missing``), an object array holding _MASKED there, or btr.Error naming the
    first masked entry."""
    mask = np.ma.getmaskarray(values)
    data = np.ma.getdata(values)
    if not mask.any() or data.dtype.kind not in "iufO":
        return data
    if data.dtype.kind == "O":
        return _cells(values)
    if not masked_missing:
        raise _masked_entry(_where(what, np.argwhere(mask)[0]))
    array = np.array(data, dtype=np.float64, order="C")  # a copy: the caller's data stay
    array[mask] = np.nan
    return array


def real_array(values, what: str, missing_allowed: bool, masked_missing: bool = False) -> np.ndarray:
    """A float64 C-order array of real numbers, of the shape given, from an array or
    nested sequences (None is NaN when ``missing_allowed``; a masked entry of a numpy
    masked array, at any depth, is NaN when ``masked_missing`` and refused otherwise);
    btr.Error naming the first element that is not a real number (bool, complex, str,
    ...) or is masked."""
    if isinstance(values, np.ma.MaskedArray):
        values = _unmasked(values, what, masked_missing)
    if isinstance(values, np.ndarray) and values.dtype.kind in "iuf":
        return np.asarray(values, dtype=np.float64, order="C")
    if isinstance(values, np.ndarray) and values.dtype.kind != "O":
        raise Error(Status.ERROR_INVALID_ARGUMENT,
                    f"{what} has dtype {values.dtype}: the values must be real numbers")
    if isinstance(values, (str, bytes)):
        raise Error(Status.ERROR_INVALID_ARGUMENT, f"{what} must be a sequence of real numbers, not a string")
    try:
        cells = np.asarray(_cells(values), dtype=object)
    except (TypeError, ValueError) as e:
        raise Error(Status.ERROR_INVALID_ARGUMENT,
                    f"{what} is not a rectangular array of numbers: {e}") from None
    out = np.empty(cells.shape, dtype=np.float64)
    for position, cell in np.ndenumerate(cells):
        if cell is _MASKED or is_masked(cell):
            if not masked_missing:
                raise _masked_entry(_where(what, position))
            out[position] = np.nan
        elif cell is None and missing_allowed:
            out[position] = np.nan
        elif isinstance(cell, (list, tuple, np.ndarray)):
            raise Error(Status.ERROR_INVALID_ARGUMENT, f"{what} is not a rectangular array of numbers")
        else:
            out[position] = real(cell, _where(what, position))
    return out


class Handle:
    """What Model and Replay share: one owned C object, freed by :meth:`close`, at the
    end of a ``with`` block or when garbage-collected.

    Every library call on the object runs under the object's lock (:meth:`_using`), so
    :meth:`close` on one thread waits for a call in flight on another (ctypes releases
    the GIL during the call) instead of freeing the object under it."""

    _handle = None
    _free = None
    _lock = None

    def _own(self, handle: ctypes.c_void_p, free) -> None:
        self._lock = threading.RLock()
        self._free = free
        self._handle = handle

    def _live(self) -> ctypes.c_void_p:
        """The handle; only to be called with the lock held (inside :meth:`_using`)."""
        if self._handle is None:
            raise Error(Status.ERROR_NULL_ARGUMENT, f"btr.{type(self).__name__}: used after close()")
        return self._handle

    @contextlib.contextmanager
    def _using(self):
        """Holds the object's lock for one or more library calls; yields the live handle."""
        lock = self._lock
        if lock is None:
            raise Error(Status.ERROR_NULL_ARGUMENT, f"btr.{type(self).__name__}: used after close()")
        with lock:
            yield self._live()

    def close(self) -> None:
        """Frees the C object now, after a call in flight on another thread has
        returned. Safe to call twice, and from several threads."""
        lock = self._lock
        if lock is None:
            return
        with lock:
            handle, self._handle = self._handle, None
            if handle is not None:
                self._free(handle)

    def __enter__(self):
        return self

    def __exit__(self, *exc) -> None:
        self.close()

    def __del__(self) -> None:
        self.close()

    @property
    def closed(self) -> bool:
        return self._handle is None

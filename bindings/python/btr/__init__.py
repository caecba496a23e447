"""btr: Bayesian Trajectory Replay from Python, over the C library libbtr.so.

    import btr
    model = btr.Model.from_file("demos.json")
    with btr.Replay(model) as replay:
        command = replay.step(observation)   # NaN = missing reading

The library is found through $BTR_LIBRARY (full path to libbtr.so), else the copy
bundled by pip install, else ctypes.util.find_library("btr"), else libbtr.so.0 on the
loader path; it is loaded on first use, so importing works without it.
"""

import ctypes

from . import _native
from ._model import Channel, Model
from ._native import Error, LibraryError, Status
from ._native import lib as _lib
from ._replay import Replay

__version__ = "0.2.0"

for _public in (Channel, Error, LibraryError, Model, Replay, Status):
    _public.__module__ = __name__
del _public

__all__ = ["Channel", "Error", "LibraryError", "Model", "Replay", "Status", "parameters", "version"]


def version() -> str:
    """The version of the loaded libbtr, e.g. "0.2.0"."""
    return _lib().btr_version().decode()


# What btr_param_kind reports, as parameters() names it.
_KINDS = {_native.PARAM_REAL: "real", _native.PARAM_INTEGER: "integer", _native.PARAM_STRING: "string"}


def parameters() -> dict:
    """Every SPEC §8 parameter of the loaded libbtr, in SPEC §8's order, as a dict from
    its name (what Model.set_param and Model.param take) to its kind: "real", "integer"
    (set as a number with an integral value) or "string" (set as a str)."""
    library = _lib()
    found = {}
    for index in range(library.btr_param_count()):
        kind = ctypes.c_int32()
        _native.check(library.btr_param_kind(index, ctypes.byref(kind)))
        name = library.btr_param_name(index).decode()
        if kind.value not in _KINDS:
            raise Error(Status.ERROR_INVALID_ARGUMENT, f"parameter {name!r} has unknown kind {kind.value}")
        found[name] = _KINDS[kind.value]
    return found

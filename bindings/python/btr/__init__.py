"""btr: Bayesian Trajectory Replay from Python, over the C library libbtr.so.

    import btr
    model = btr.Model.from_file("demos.json")
    with btr.Replay(model) as replay:
        command = replay.step(observation)   # NaN = missing reading

The library is found through $BTR_LIBRARY (full path to libbtr.so), else the copy
bundled by pip install, else ctypes.util.find_library("btr"), else libbtr.so.0 on the
loader path; it is loaded on first use, so importing works without it.
"""

from ._model import Channel, Model
from ._native import Error, LibraryError, Status
from ._native import lib as _lib
from ._replay import Replay

__version__ = "0.1.0"

for _public in (Channel, Error, LibraryError, Model, Replay, Status):
    _public.__module__ = __name__
del _public

__all__ = ["Channel", "Error", "LibraryError", "Model", "Replay", "Status", "version"]


def version() -> str:
    """The version of the loaded libbtr, e.g. "0.1.0"."""
    return _lib().btr_version().decode()

"""Replays: stepping the Bayesian filter with live observations."""

from __future__ import annotations

import ctypes
from typing import Tuple

import numpy as np

from . import _native
from ._model import Model
from ._native import Error, Status


class Replay(_native.Handle):
    """One replay's tracking state (owns a btr_replay), at the initial state.

    It holds the library's own reference to the model's current demonstrations and
    parameters: the Model may be changed or closed afterwards. Calls on one replay from
    several threads are serialised by the replay's lock (so :meth:`close` waits for a
    step in flight); distinct replays run in parallel.
    """

    def __init__(self, model: Model):
        self._handle = None
        if not isinstance(model, Model):
            raise TypeError(f"btr.Replay needs a btr.Model, not {type(model).__name__}")
        library = model._lib
        handle = ctypes.c_void_p()
        with model._using() as model_handle:
            _native.check(library.btr_replay_new(model_handle, ctypes.byref(handle)))
            self._sensor_names = model.sensor_names
        self._lib = library
        self._step = library.btr_replay_step
        self._own(handle, library.btr_replay_free)
        self._sensors = library.btr_replay_sensor_count(handle)
        self._motors = library.btr_replay_motor_count(handle)
        # Buffers of every step, allocated once: the C call then only gets addresses.
        self._observation = np.zeros(self._sensors, dtype=np.float64)
        self._command = np.zeros(self._motors, dtype=np.float64)
        self._observation_address = ctypes.c_void_p(self._observation.ctypes.data)
        self._command_address = ctypes.c_void_p(self._command.ctypes.data)

    # Lifetime: close(), ``with``, ``closed`` (btr._native.Handle).

    # Stepping

    def _values(self, observation, what: str) -> np.ndarray:
        """The observation as a 1-D float64 array of sensor_count values: real numbers,
        NaN, None or a masked entry (numpy.ma) for a missing reading. Checked here, so
        that the message names only what the caller passed."""
        if type(observation) is np.ndarray and observation.dtype == np.float64:
            values = observation  # the allocation-free path of a control loop
        else:  # lists, other dtypes, masked arrays and other subclasses
            values = _native.real_array(observation, f"{what}: observation", missing_allowed=True,
                                        masked_missing=True)
        if values.ndim != 1:
            raise Error(Status.ERROR_SIZE_MISMATCH,
                        f"{what}: observation must be one-dimensional ({self._sensors} sensor "
                        f"values), got shape {values.shape}")
        if values.shape[0] != self._sensors:
            raise Error(Status.ERROR_SIZE_MISMATCH,
                        f"{what}: observation has {values.shape[0]} values, the replay has "
                        f"{self._sensors} sensors ({', '.join(self._sensor_names)})")
        return values

    def _advance(self, values: np.ndarray) -> bool:
        """One btr_replay_step into the command buffer; True when finished. The caller
        holds the lock."""
        handle = self._live()
        self._observation[:] = values
        status = self._step(handle, self._observation_address, self._sensors, self._command_address,
                            self._motors)
        if status < 0:
            raise _native.error(status)
        return status == Status.FINISHED

    def step(self, observation) -> np.ndarray:
        """One step (SPEC §7): ``observation`` holds sensor_count raw values (real
        numbers; NaN, None or a masked entry of a numpy masked array = missing reading;
        ±inf is an error). Returns the command
        (a new array of motor_count values); :attr:`finished` tells whether the replay
        is done. On error the state is unchanged."""
        values = self._values(observation, "Replay.step")
        with self._using():
            self._advance(values)
            return self._command.copy()

    def step_into(self, observation, out: np.ndarray) -> bool:
        """One step writing the command into ``out`` (a writable array of motor_count
        values of a real float dtype, not complex nor a masked array); returns True when the replay is
        finished. ``out`` is checked before the step: a bad ``out`` leaves the replay
        unchanged. Allocates nothing for plain numpy float64 observations."""
        if not isinstance(out, np.ndarray):
            raise TypeError(f"Replay.step_into: out must be a numpy array, not {type(out).__name__}")
        if isinstance(out, np.ma.MaskedArray):
            raise Error(Status.ERROR_INVALID_ARGUMENT,
                        "Replay.step_into: out is a masked array (numpy.ma), whose mask would hide "
                        "the command written under it; pass a plain array")
        if out.shape != (self._motors,):
            raise Error(Status.ERROR_SIZE_MISMATCH,
                        f"Replay.step_into: out must have shape ({self._motors},), got {out.shape}")
        if not out.flags.writeable:
            raise Error(Status.ERROR_INVALID_ARGUMENT, "Replay.step_into: out is read-only")
        # A real float dtype only: numpy casts float64 into complex as "same kind" too,
        # and a complex out would hold the command beside an imaginary part of 0.
        if out.dtype.kind != "f":
            raise Error(Status.ERROR_INVALID_ARGUMENT,
                        f"Replay.step_into: out has dtype {out.dtype}; the command is float64 "
                        f"(use a real float array)")
        values = self._values(observation, "Replay.step_into")
        with self._using():
            finished = self._advance(values)
            np.copyto(out, self._command, casting="same_kind")
            return finished

    def reset(self) -> None:
        """Back to the initial state, step count 0."""
        with self._using() as handle:
            _native.check(self._lib.btr_replay_reset(handle))

    # State

    @property
    def finished(self) -> bool:
        """Whether the last step found p_end > end_probability."""
        with self._using() as handle:
            return self._lib.btr_replay_finished(handle) != 0

    @property
    def end_probability(self) -> float:
        """p_end of the last step (of the initial state before any)."""
        with self._using() as handle:
            return self._lib.btr_replay_end_probability(handle)

    @property
    def surprise(self) -> float:
        """s_t of the last step, nats (SPEC §15): −ln p(z_t | z_1…z_{t−1},
        demonstrations); 0 before any step, after a reset and for a step without readings."""
        with self._using() as handle:
            return self._lib.btr_replay_surprise(handle)

    @property
    def lost(self) -> bool:
        """Whether the lost detector finds the replay lost (SPEC §16); always False
        without a calibration (the parameter ``lost_threshold``)."""
        with self._using() as handle:
            return self._lib.btr_replay_lost(handle) != 0

    @property
    def lost_statistic(self) -> float:
        """The detector's statistic: the mean surprise of the last ``lost_window`` steps
        with readings (fewer before the window fills, 0 before any), nats."""
        with self._using() as handle:
            return self._lib.btr_replay_lost_statistic(handle)

    @property
    def step_count(self) -> int:
        """Steps taken since creation or the last reset."""
        with self._using() as handle:
            return self._lib.btr_replay_step_count(handle)

    @property
    def demo_count(self) -> int:
        with self._using() as handle:
            return self._lib.btr_replay_demo_count(handle)

    @property
    def sensor_count(self) -> int:
        return self._sensors

    @property
    def motor_count(self) -> int:
        return self._motors

    def demo_length(self, demo: int) -> int:
        """Number of samples of demonstration ``demo`` in this replay."""
        demo = _native.index(demo, "Replay.demo_length: demo")
        with self._using() as handle:
            count = self._lib.btr_replay_demo_count(handle)
            if not 0 <= demo < count:
                raise IndexError(f"demonstration {demo} out of range (the replay has {count})")
            return self._lib.btr_replay_demo_length(handle, demo)

    def trajectory_probabilities(self) -> np.ndarray:
        """p(I = i) for every demonstration i."""
        with self._using() as handle:
            p = np.empty(self._lib.btr_replay_demo_count(handle), dtype=np.float64)
            _native.check(self._lib.btr_replay_trajectory_probabilities(handle, p.ctypes.data, p.size))
            return p

    def time_distribution(self, demo: int) -> np.ndarray:
        """p(τ | I = demo), one value per sample of that demonstration (all zeros for a
        demonstration without mass)."""
        demo = _native.index(demo, "Replay.time_distribution: demo")
        with self._using() as handle:
            p = np.empty(self.demo_length(demo), dtype=np.float64)
            _native.check(self._lib.btr_replay_time_distribution(handle, demo, p.ctypes.data, p.size))
            return p

    def most_likely(self) -> Tuple[int, int]:
        """The most likely demonstration and, in it, the most likely sample."""
        demo, sample = ctypes.c_size_t(), ctypes.c_size_t()
        with self._using() as handle:
            _native.check(self._lib.btr_replay_most_likely(handle, ctypes.byref(demo), ctypes.byref(sample)))
        return demo.value, sample.value

    def __repr__(self) -> str:
        if self._handle is None:
            return "<btr.Replay closed>"
        return (f"<btr.Replay demos={self.demo_count} steps={self.step_count} "
                f"finished={self.finished} lost={self.lost}>")

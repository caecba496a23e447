"""Replays: stepping the Bayesian filter with live observations."""

from __future__ import annotations

import ctypes
import operator
from typing import Tuple

import numpy as np

from . import _native
from ._model import Model
from ._native import Error, Status


class Replay(_native.Handle):
    """One replay's tracking state (owns a btr_replay), at the initial state.

    It holds the library's own reference to the model's current demonstrations and
    parameters: the Model may be changed or closed afterwards. Like the C object, one
    replay must not be stepped from two threads at once; distinct replays may.
    """

    def __init__(self, model: Model):
        self._handle = None
        if not isinstance(model, Model):
            raise TypeError(f"btr.Replay needs a btr.Model, not {type(model).__name__}")
        library = model._lib
        handle = ctypes.c_void_p()
        _native.check(library.btr_replay_new(model._live(), ctypes.byref(handle)))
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

    def _advance(self, observation) -> bool:
        """One btr_replay_step into the command buffer; True when finished."""
        handle = self._live()
        try:
            values = np.asarray(observation, dtype=np.float64)
        except (TypeError, ValueError) as e:
            raise Error(Status.ERROR_INVALID_ARGUMENT,
                        f"Replay.step: observation is not a sequence of numbers: {e}") from None
        if values.ndim != 1:
            raise Error(Status.ERROR_SIZE_MISMATCH,
                        f"Replay.step: observation must be one-dimensional ({self._sensors} sensor "
                        f"values), got shape {values.shape}")
        if values.shape[0] == self._sensors:
            self._observation[:] = values
            address = self._observation_address
        else:
            # The library reports the mismatch in its own words.
            values = np.ascontiguousarray(values)
            address = values.ctypes.data
        status = self._step(handle, address, values.shape[0], self._command_address, self._motors)
        if status < 0:
            raise _native.error(status)
        return status == Status.FINISHED

    def step(self, observation) -> np.ndarray:
        """One step (SPEC §7): ``observation`` holds sensor_count raw values (NaN or
        None = missing reading; ±inf is an error). Returns the command (a new array of
        motor_count values); :attr:`finished` tells whether the replay is done. On error
        the state is unchanged."""
        self._advance(observation)
        return self._command.copy()

    def step_into(self, observation, out: np.ndarray) -> bool:
        """One step writing the command into ``out`` (an array of motor_count values);
        returns True when the replay is finished. Allocates nothing for numpy float64
        observations."""
        if not isinstance(out, np.ndarray):
            raise TypeError(f"Replay.step_into: out must be a numpy array, not {type(out).__name__}")
        if out.shape != (self._motors,):
            raise Error(Status.ERROR_SIZE_MISMATCH,
                        f"Replay.step_into: out must have shape ({self._motors},), got {out.shape}")
        finished = self._advance(observation)
        np.copyto(out, self._command)
        return finished

    def reset(self) -> None:
        """Back to the initial state, step count 0."""
        _native.check(self._lib.btr_replay_reset(self._live()))

    # State

    @property
    def finished(self) -> bool:
        """Whether the last step found p_end > end_probability."""
        return self._lib.btr_replay_finished(self._live()) != 0

    @property
    def end_probability(self) -> float:
        """p_end of the last step (of the initial state before any)."""
        return self._lib.btr_replay_end_probability(self._live())

    @property
    def step_count(self) -> int:
        """Steps taken since creation or the last reset."""
        return self._lib.btr_replay_step_count(self._live())

    @property
    def demo_count(self) -> int:
        return self._lib.btr_replay_demo_count(self._live())

    @property
    def sensor_count(self) -> int:
        return self._sensors

    @property
    def motor_count(self) -> int:
        return self._motors

    def demo_length(self, demo: int) -> int:
        """Number of samples of demonstration ``demo`` in this replay."""
        demo = operator.index(demo)
        if not 0 <= demo < self.demo_count:
            raise IndexError(f"demonstration {demo} out of range (the replay has {self.demo_count})")
        return self._lib.btr_replay_demo_length(self._live(), demo)

    def trajectory_probabilities(self) -> np.ndarray:
        """p(I = i) for every demonstration i."""
        handle = self._live()
        p = np.empty(self._lib.btr_replay_demo_count(handle), dtype=np.float64)
        _native.check(self._lib.btr_replay_trajectory_probabilities(handle, p.ctypes.data, p.size))
        return p

    def time_distribution(self, demo: int) -> np.ndarray:
        """p(τ | I = demo), one value per sample of that demonstration (all zeros for a
        demonstration without mass)."""
        p = np.empty(self.demo_length(demo), dtype=np.float64)
        _native.check(self._lib.btr_replay_time_distribution(self._live(), demo, p.ctypes.data, p.size))
        return p

    def most_likely(self) -> Tuple[int, int]:
        """The most likely demonstration and, in it, the most likely sample."""
        demo, sample = ctypes.c_size_t(), ctypes.c_size_t()
        _native.check(self._lib.btr_replay_most_likely(self._live(), ctypes.byref(demo), ctypes.byref(sample)))
        return demo.value, sample.value

    def __repr__(self) -> str:
        if self._handle is None:
            return "<btr.Replay closed>"
        return (f"<btr.Replay demos={self.demo_count} steps={self.step_count} "
                f"finished={self.finished}>")

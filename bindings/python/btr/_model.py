"""Channels and models: demonstrations, channel descriptions and parameters."""

from __future__ import annotations

import ctypes
import math
import os
from dataclasses import dataclass
from typing import List, Optional, Sequence, Union

import numpy as np

from . import _native
from ._native import Error, Status


@dataclass(frozen=True)
class Channel:
    """One channel of a model (SPEC §2). Make them with :meth:`sensor` and
    :meth:`motor`; the library checks the values when the model is built."""

    name: str
    kind: str
    min: float
    max: float
    sigma: Optional[float] = None
    weight: float = 1.0

    def __post_init__(self) -> None:
        if self.kind not in ("sensor", "motor"):
            raise Error(
                Status.ERROR_INVALID_ARGUMENT,
                f"channel {self.name!r}: kind must be 'sensor' or 'motor', not {self.kind!r}",
            )
        # Bounds, sigma and weight are real numbers (no bools, complex numbers or
        # numeric strings); stored as floats.
        for field in ("min", "max", "sigma", "weight"):
            value = getattr(self, field)
            if value is not None or field != "sigma":
                object.__setattr__(self, field, _native.real(value, f"channel {self.name!r}: {field}"))

    @classmethod
    def sensor(cls, name: str, min: float, max: float, sigma: float, weight: float = 1.0) -> "Channel":
        """A sensor read at replay: range [min, max], noise scale sigma (raw units, > 0)
        and likelihood exponent weight (>= 0; 0 ignores the sensor)."""
        return cls(name, "sensor", min, max, sigma, weight)

    @classmethod
    def motor(cls, name: str, min: float, max: float) -> "Channel":
        """A motor commanded at replay, range [min, max]."""
        return cls(name, "motor", min, max)


def _matrix(values, what: str) -> np.ndarray:
    """A samples × channels float64 C-order array from an array or nested lists of
    real numbers (None = NaN, which the library then judges; a masked entry of a numpy
    masked array is refused: a recorded sample has every value)."""
    array = _native.real_array(values, what, missing_allowed=True, masked_missing=False)
    if array.ndim != 2:
        raise Error(Status.ERROR_SIZE_MISMATCH,
                    f"{what} must be two-dimensional (samples × channels), got shape {array.shape}")
    return array


class Model(_native.Handle):
    """Demonstrations, channels and parameters (owns a btr_model).

    ``Model(channels)`` makes a model without demonstrations (add them with
    :meth:`add_demo`); :meth:`from_file` and :meth:`from_json` load a demo set.
    Free it with :meth:`close` or a ``with`` block; replays made from it stay valid.
    """

    def __init__(self, channels: Sequence[Channel]):
        self._handle = None
        channels = list(channels)
        for index, channel in enumerate(channels):
            if not isinstance(channel, Channel):
                raise TypeError(f"channels[{index}] must be a btr.Channel, not {type(channel).__name__}")
        library = _native.lib()
        descriptions = (_native._Channel * max(len(channels), 1))()
        for slot, channel in zip(descriptions, channels):
            slot.name = _native.text(channel.name, "channel name")
            if channel.kind == "sensor":
                slot.kind = _native.CHANNEL_SENSOR
                slot.sigma = float("nan") if channel.sigma is None else channel.sigma
                slot.weight = channel.weight
            else:
                slot.kind = _native.CHANNEL_MOTOR
                slot.weight = 1.0
            slot.min = channel.min
            slot.max = channel.max
        handle = ctypes.c_void_p()
        _native.check(library.btr_model_new(descriptions, len(channels), ctypes.byref(handle)))
        self._adopt(library, handle)

    @classmethod
    def from_file(cls, path: Union[str, os.PathLike], confined: bool = False) -> "Model":
        """Loads a demo-set file (SPEC §9: JSON, demonstrations inline or as CSV files
        beside it). A golden case file is also a demo-set file. With ``confined``, a
        ``{"file": ...}`` demonstration is read only through real folders beneath the
        demo set's folder: an absolute path, a ``..`` above the folder or any symbolic
        link on the way is refused (``ERROR_IO``)."""
        library = _native.lib()
        handle = ctypes.c_void_p()
        load = library.btr_model_from_file_confined if confined else library.btr_model_from_file
        _native.check(load(_native.path(path, "Model.from_file: path"), ctypes.byref(handle)))
        model = cls.__new__(cls)
        model._adopt(library, handle)
        return model

    @classmethod
    def from_json(cls, document: Union[str, bytes]) -> "Model":
        """Parses a demo-set JSON document; ``{"file": ...}`` demonstrations resolve
        relative to the current directory."""
        if isinstance(document, str):
            data = document.encode("utf-8")
        elif isinstance(document, (bytes, bytearray, memoryview)):
            data = bytes(document)
        else:
            raise TypeError(f"Model.from_json: document must be a str or bytes, not {type(document).__name__}")
        if b"\0" in data:
            raise Error(Status.ERROR_INVALID_ARGUMENT,
                        f"Model.from_json: the document contains a NUL character (at byte {data.index(0)})")
        library = _native.lib()
        handle = ctypes.c_void_p()
        _native.check(library.btr_model_from_json(data, len(data), ctypes.byref(handle)))
        model = cls.__new__(cls)
        model._adopt(library, handle)
        return model

    def _adopt(self, library: ctypes.CDLL, handle: ctypes.c_void_p) -> None:
        self._lib = library
        self._own(handle, library.btr_model_free)

    # Lifetime: close(), ``with``, ``closed`` (btr._native.Handle); replays made from
    # a closed model live on.

    # Channels and demonstrations

    @property
    def sensor_count(self) -> int:
        with self._using() as handle:
            return self._lib.btr_model_sensor_count(handle)

    @property
    def motor_count(self) -> int:
        with self._using() as handle:
            return self._lib.btr_model_motor_count(handle)

    @property
    def demo_count(self) -> int:
        with self._using() as handle:
            return self._lib.btr_model_demo_count(handle)

    def demo_length(self, demo: int) -> int:
        """Number of samples of demonstration ``demo``."""
        demo = _native.index(demo, "Model.demo_length: demo")
        with self._using() as handle:
            count = self._lib.btr_model_demo_count(handle)
            if not 0 <= demo < count:
                raise IndexError(f"demonstration {demo} out of range (the model has {count})")
            return self._lib.btr_model_demo_length(handle, demo)

    @property
    def sensor_names(self) -> List[str]:
        with self._using() as handle:
            count = self._lib.btr_model_sensor_count(handle)
            return [self._lib.btr_model_sensor_name(handle, i).decode() for i in range(count)]

    @property
    def sensor_weights(self) -> List[float]:
        """Each sensor's weight (SPEC §2), in channel order, as the library holds it."""
        with self._using() as handle:
            weights = []
            for i in range(self._lib.btr_model_sensor_count(handle)):
                value = ctypes.c_double()
                _native.check(self._lib.btr_model_sensor_weight(handle, i, ctypes.byref(value)))
                weights.append(value.value)
            return weights

    @property
    def motor_names(self) -> List[str]:
        with self._using() as handle:
            count = self._lib.btr_model_motor_count(handle)
            return [self._lib.btr_model_motor_name(handle, i).decode() for i in range(count)]

    def add_demo(self, sensors, motors) -> None:
        """Adds a demonstration: ``sensors`` is samples × sensor_count and ``motors``
        samples × motor_count, raw units (numpy arrays or nested lists); both are
        copied. Replays made before keep the demonstrations they had."""
        sensors = _matrix(sensors, "Model.add_demo: sensors")
        motors = _matrix(motors, "Model.add_demo: motors")
        with self._using() as handle:
            ns, nm = self._lib.btr_model_sensor_count(handle), self._lib.btr_model_motor_count(handle)
            if sensors.shape[1] != ns or motors.shape[1] != nm or sensors.shape[0] != motors.shape[0]:
                raise Error(
                    Status.ERROR_SIZE_MISMATCH,
                    f"Model.add_demo: sensors has shape {sensors.shape} and motors {motors.shape}; "
                    f"the model needs (samples, {ns}) and (samples, {nm})",
                )
            _native.check(self._lib.btr_model_add_demo(
                handle, sensors.ctypes.data, motors.ctypes.data, sensors.shape[0]))

    # Parameters

    def set_param(self, name: str, value: Union[float, str, None]) -> None:
        """Sets a SPEC §8 parameter by name: a number (``"theta_tau"``, ``"oversampling"``,
        ...) or a string (``"normalization"``, ``"observation_model"``, ``"command_mode"``);
        ``None`` removes an optional one (``"lost_threshold"``: no calibration; the others
        refuse it). Replays made before keep their parameters."""
        key = _native.text(name, "parameter name")
        if value is None:
            with self._using() as handle:
                _native.check(self._lib.btr_model_set_param(handle, key, math.nan))
        elif isinstance(value, str):
            encoded = _native.text(value, f"parameter {name!r}")
            with self._using() as handle:
                _native.check(self._lib.btr_model_set_param_string(handle, key, encoded))
        elif _native.is_real(value):
            number = _native.real(value, f"parameter {name!r}")
            with self._using() as handle:
                _native.check(self._lib.btr_model_set_param(handle, key, number))
        elif _native.is_masked(value):
            raise Error(Status.ERROR_INVALID_ARGUMENT,
                        f"parameter {name!r}: value is masked (numpy.ma): it needs a number or a str")
        else:
            raise Error(Status.ERROR_INVALID_ARGUMENT,
                        f"parameter {name!r}: value must be a number or a str, not {type(value).__name__}")

    def param(self, name: str) -> Optional[float]:
        """Reads a numeric parameter by name (integer parameters come back as floats);
        ``None`` for an optional one left unset (``"lost_threshold"`` without a
        calibration)."""
        value = ctypes.c_double()
        key = _native.text(name, "parameter name")
        with self._using() as handle:
            _native.check(self._lib.btr_model_get_param(handle, key, ctypes.byref(value)))
        return None if math.isnan(value.value) else value.value

    # The lost detector

    def calibrate(self, threads: int = 0) -> float:
        """Calibrates the lost detector from the demonstrations alone (SPEC §17): each
        is replayed by a model of the others, and ``"lost_threshold"`` is set at the level
        that the share ``"lost_level"`` of such runs would cross plus the closed-loop
        allowance (``"lost_margin"`` nats per unit of sensor weight); returns it. ``threads``
        replay the folds (0: one per core, at most 256; the result is the same for every
        count). It replays every demonstration once: it takes that long. btr.Error
        (nothing changed) with fewer than 2 demonstrations long enough to fill the
        detector's window."""
        count = _native.index(threads, "Model.calibrate: threads")
        if not 0 <= count < 2**64:
            raise Error(Status.ERROR_INVALID_ARGUMENT,
                        f"Model.calibrate: threads must be a count >= 0 (0: one per core), not {count}")
        threshold = ctypes.c_double()
        with self._using() as handle:
            _native.check(self._lib.btr_model_calibrate(handle, count, ctypes.byref(threshold)))
        return threshold.value

    @property
    def sigmas(self) -> List[float]:
        """σ of every sensor channel (raw units, SPEC §2), in the model's order."""
        values = []
        with self._using() as handle:
            for k in range(self._lib.btr_model_sensor_count(handle)):
                sigma = ctypes.c_double()
                _native.check(self._lib.btr_model_sensor_sigma(handle, k, ctypes.byref(sigma)))
                values.append(sigma.value)
        return values

    def __repr__(self) -> str:
        if self._handle is None:
            return "<btr.Model closed>"
        return (f"<btr.Model sensors={self.sensor_names} motors={self.motor_names} "
                f"demos={self.demo_count}>")

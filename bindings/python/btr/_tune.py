"""The leave-one-out score of a model's parameters and the tuner that chooses θ_τ, θ_I,
α and the sensors' σ from the demonstrations alone (SPEC §14), over btr_model_score
and btr_model_tune."""

from __future__ import annotations

import ctypes
import math
from dataclasses import dataclass
from typing import List, Optional, Sequence, Union

from . import _native
from ._model import Model
from ._native import Error, Status

_STOPS = {_native.TUNE_CONVERGED: "converged", _native.TUNE_EVALUATIONS: "evaluations",
          _native.TUNE_SECONDS: "seconds"}


@dataclass(frozen=True)
class Score:
    """The score of a set of parameters (SPEC §14.2); lower is better.

    ``value`` is S, the mean over the demonstrations of their replay's mean command
    error, each motor's error a share of its range (0 to 1); ``surprise`` the mean
    surprise per reading, −ln Z_t / n_s; ``degenerate_steps`` the steps that matched no
    state; ``folds`` the demonstrations scored."""

    value: float
    surprise: float
    degenerate_steps: int
    folds: int

    @classmethod
    def _of(cls, c: _native.CScore) -> "Score":
        return cls(c.value, c.surprise, int(c.degenerate_steps), int(c.folds))


@dataclass(frozen=True)
class Tuning:
    """What :func:`tune` did: the start's and the chosen parameters' scores, the budget
    spent, why it stopped ("converged", "evaluations", "seconds"), and the chosen θ_τ,
    θ_I, α and σ (one per sensor, in the model's order), already set in the model."""

    start: Score
    chosen: Score
    evaluations: float
    points: int
    seconds: float
    stop: str
    theta_tau: float
    theta_i: float
    alpha: float
    sigmas: List[float]


def _model(model) -> Model:
    if not isinstance(model, Model):
        raise Error(Status.ERROR_INVALID_ARGUMENT,
                    f"model must be a btr.Model, not {type(model).__name__}")
    return model


def _count(value, what: str) -> int:
    if isinstance(value, bool) or not isinstance(value, int) or value < 0:
        raise Error(Status.ERROR_INVALID_ARGUMENT, f"{what} must be a whole number >= 0, not {value!r}")
    return value


def score(model: Model, threads: int = 0) -> Score:
    """The leave-one-out score of the model's parameters (SPEC §14.2): each
    demonstration replayed, open loop, by a model of the others. ``threads``: folds at
    once (0: every core; the score does not depend on it). A demo set that cannot be
    scored (fewer than two demonstrations, no motor, a demonstration shorter than the
    end window) raises :class:`btr.Error` naming why."""
    model = _model(model)
    threads = _count(threads, "threads")
    out = _native.CScore()
    with model._using() as handle:
        _native.check(model._lib.btr_model_score(handle, threads, ctypes.byref(out)))
    return Score._of(out)


def tune(model: Model, *, evaluations: Optional[float] = None, seconds: Optional[float] = None,
         only: Union[None, str, Sequence[str]] = None, seed: int = 0, threads: int = 0) -> Tuning:
    """Chooses θ_τ, θ_I, α and the sensors' σ of ``model`` from its demonstrations alone
    (SPEC §14) and sets them in the model. ``evaluations`` and ``seconds`` cap the
    search (one evaluation replays every demonstration against the others once;
    neither: the default budget for the demo set's size); ``only`` names what to move
    ("theta_tau", "theta_i", "alpha", "sigma", "sigma.GROUP"); the same ``seed`` gives
    the same result on any number of ``threads``. The chosen parameters never score
    worse than the start. On error nothing changes."""
    model = _model(model)
    options = _native.CTuneOptions()
    _native.check(model._lib.btr_tune_options_default(ctypes.byref(options)))
    if evaluations is not None:
        options.max_evaluations = _budget(evaluations, "evaluations")
    if seconds is not None:
        options.max_seconds = _budget(seconds, "seconds")
    if only is not None:
        names = [only] if isinstance(only, str) else list(only)
        for name in names:
            if not isinstance(name, str) or not name or "," in name:
                raise Error(Status.ERROR_INVALID_ARGUMENT,
                            f"only: each entry must be one name such as 'theta_tau', not {name!r}")
        if not names:
            raise Error(Status.ERROR_INVALID_ARGUMENT, "only: an empty list would tune nothing; "
                        "leave it out to tune everything")
        encoded = _native.text(",".join(names), "only")
        options.only = encoded
    options.seed = _count(seed, "seed")
    options.threads = _count(threads, "threads")
    result = _native.CTuneResult()
    with model._using() as handle:
        _native.check(model._lib.btr_model_tune(handle, ctypes.byref(options), ctypes.byref(result)))
    return Tuning(
        start=Score._of(result.start),
        chosen=Score._of(result.chosen),
        evaluations=result.evaluations,
        points=int(result.points),
        seconds=result.seconds,
        stop=_STOPS.get(result.stop, str(result.stop)),
        theta_tau=model.param("theta_tau"),
        theta_i=model.param("theta_i"),
        alpha=model.param("alpha"),
        sigmas=model.sigmas,
    )


def _budget(value, what: str) -> float:
    if not _native.is_real(value):
        raise Error(Status.ERROR_INVALID_ARGUMENT, f"{what} must be a number, not {type(value).__name__}")
    x = float(value)
    if math.isnan(x) or x <= 0:
        raise Error(Status.ERROR_INVALID_ARGUMENT, f"{what} = {value!r} is invalid: it must be > 0 "
                    "(leave it out for the default)")
    return x

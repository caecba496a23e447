"""Shared test helpers: where the golden cases are, the SPEC §12 tolerance, and a
small two-demonstration model built in code."""

import json
import math
from pathlib import Path

import numpy as np
import pytest

import btr

REPO = Path(__file__).resolve().parents[3]


def golden_dir() -> Path:
    """The golden cases: tests/golden of the repository."""
    return REPO / "tests" / "golden"


def golden_cases():
    return sorted(golden_dir().glob("*.json"))


def assert_close(got, want, what):
    """SPEC §12: |got − want| ≤ 1e-9 + 1e-6·|want|, element-wise."""
    np.testing.assert_allclose(got, want, rtol=1e-6, atol=1e-9, err_msg=what)


def observations_of(case):
    """A case's observations as float arrays, JSON null as NaN."""
    return [np.array([math.nan if v is None else v for v in obs]) for obs in case["observations"]]


def load_case(path):
    return json.loads(Path(path).read_text())


# Two demonstrations of one sensor ("distance") and two motors: the first drives the
# distance down from 1 to 0, the second up from 0 to 1, with different commands.
RAMP = np.linspace(0.0, 1.0, 20)
DEMO_DOWN = (RAMP[::-1, None], np.column_stack([np.full(20, 0.5), np.full(20, -0.2)]))
DEMO_UP = (RAMP[:, None], np.column_stack([np.full(20, -0.5), np.full(20, 0.3)]))
CHANNELS = [
    btr.Channel.sensor("distance", 0.0, 1.0, 0.05),
    btr.Channel.motor("left", -1.0, 1.0),
    btr.Channel.motor("right", -1.0, 1.0),
]


def two_ramps() -> btr.Model:
    model = btr.Model(CHANNELS)
    model.add_demo(*DEMO_DOWN)
    model.add_demo(DEMO_UP[0].tolist(), DEMO_UP[1].tolist())
    return model


@pytest.fixture
def model():
    with two_ramps() as m:
        yield m
